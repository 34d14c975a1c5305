//! BVH out: any [`BvhFile`] as text, and canonical [`Clip`]s as BVH files.
//!
//! [`to_text`] writes every number in Rust's shortest round-trip form, so parsing its output gives
//! back the same `BvhFile`, value for value.
//!
//! [`from_clip`] lays a clip out as the 21 canonical joints with their Kinect names: the root has
//! 6 channels (`Xposition Yposition Zposition Zrotation Yrotation Xrotation`), every other joint 3
//! rotation channels in the same Z-Y-X order; OFFSETs are the skeleton's rest offsets, and end
//! joints (Head, hands, feet) get an End Site half their bone length further along their rest
//! direction, so viewers draw a last bone. By default it writes metres, Y up, the dancer facing
//! +Z; [`ExportOptions`] can ask for other units or Z up.
//!
//! Blender's BVH importer (File ▸ Import ▸ Motion Capture) reads the default export at its own
//! defaults: Scale 1.0 (one BVH unit is one Blender unit, a metre), Forward −Z and Up Y, which turn
//! the file's Y up into Blender's Z up and the file's +Z, where the dancer faces, into Blender's
//! −Y, so the dancer stands at real size and faces the Front view: a file point (x, y, z) lands at
//! Blender (x, −z, y). Checked with Blender 3.4 in background mode on an exported CMU clip: every
//! joint where this mapping puts it, to 0.1 mm, the rest pose's feet pointing to −Y and its left
//! hand on +X. Blender keeps its scene rate (24 fps) and maps one BVH frame to one scene frame
//! unless the importer's "Scale FPS" or "Update Scene FPS" option is on.

use glam::{EulerRot, Quat, Vec3};

use super::options::{Units, UpAxis};
use super::parse::{BvhFile, BvhJoint, Channel};
use crate::motion::Clip;
use crate::skeleton::{JOINT_COUNT, Joint, Skeleton};

/// Units and axes of an exported file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExportOptions {
    /// Length unit of offsets and root positions; [`Units::Auto`] means metres.
    pub units: Units,
    /// [`UpAxis::Z`] writes Z up with the dancer facing −Y (Blender's and 3ds Max's convention);
    /// anything else writes Y up, facing +Z.
    pub up_axis: UpAxis,
}

impl Default for ExportOptions {
    fn default() -> Self {
        Self {
            units: Units::Metres,
            up_axis: UpAxis::Y,
        }
    }
}

const ROOT_CHANNELS: [Channel; 6] = [
    Channel::Xposition,
    Channel::Yposition,
    Channel::Zposition,
    Channel::Zrotation,
    Channel::Yrotation,
    Channel::Xrotation,
];

const JOINT_CHANNELS: [Channel; 3] = [Channel::Zrotation, Channel::Yrotation, Channel::Xrotation];

/// A canonical clip laid out as a BVH file (see the module docs).
pub fn from_clip(clip: &Clip, options: &ExportOptions) -> BvhFile {
    let units_per_metre = options.units.metres_per_unit().unwrap_or(1.0).recip();
    // The inverse of import's Z-up → Y-up turn: (x, y, z) → (x, −z, y).
    let file_from_y_up = match options.up_axis {
        UpAxis::Z => Quat::from_rotation_x(std::f32::consts::FRAC_PI_2),
        UpAxis::Auto | UpAxis::Y => Quat::IDENTITY,
    };
    let to_file = |v: Vec3| file_from_y_up * v * units_per_metre;
    let mut joints = Vec::with_capacity(JOINT_COUNT);
    let mut order = Vec::with_capacity(JOINT_COUNT);
    push_depth_first(
        &clip.skeleton,
        Joint::ROOT,
        None,
        &mut joints,
        &mut order,
        &to_file,
    );
    let mut motion = Vec::with_capacity(clip.frame_count() * (3 + 3 * JOINT_COUNT));
    let file_from_y_up = file_from_y_up.as_dquat();
    for frame in 0..clip.frame_count() {
        motion.extend_from_slice(&to_file(clip.root_positions_m[frame]).to_array());
        let pose = clip.pose(frame);
        for joint in &order {
            let local = file_from_y_up
                * pose[joint.index()].normalize().as_dquat()
                * file_from_y_up.conjugate();
            // Double precision keeps the decomposition exact near ±90° about Y.
            let (z, y, x) = local.normalize().to_euler(EulerRot::ZYX);
            motion.extend([z, y, x].map(|a| a.to_degrees() as f32));
        }
    }
    BvhFile {
        joints,
        frame_count: clip.frame_count(),
        frame_time_s: 1.0 / f64::from(clip.fps),
        motion,
    }
}

/// Appends `joint` and its subtree in depth-first order (BVH nests children inside parents, so
/// file order is depth-first, which differs from the canonical index order).
fn push_depth_first(
    skeleton: &Skeleton,
    joint: Joint,
    parent: Option<usize>,
    joints: &mut Vec<BvhJoint>,
    order: &mut Vec<Joint>,
    to_file: &impl Fn(Vec3) -> Vec3,
) {
    let index = joints.len();
    let channels: Vec<Channel> = if parent.is_some() {
        JOINT_CHANNELS.to_vec()
    } else {
        ROOT_CHANNELS.to_vec()
    };
    let first_channel = joints.iter().map(|j| j.channels.len()).sum();
    let mut children = joint.children().peekable();
    let end_site = children.peek().is_none().then(|| {
        to_file(Skeleton::rest_direction(joint) * (0.5 * skeleton.bone_lengths_m[joint.index()]))
    });
    joints.push(BvhJoint {
        name: joint.name().to_owned(),
        parent,
        offset: to_file(skeleton.offset_m(joint)),
        channels,
        first_channel,
        end_site,
    });
    order.push(joint);
    for child in children {
        push_depth_first(skeleton, child, Some(index), joints, order, to_file);
    }
}

/// A BVH file as text (tab-indented, LF line endings, one frame a line).
pub fn to_text(file: &BvhFile) -> String {
    let mut out = String::with_capacity(4096 + file.motion.len() * 10);
    // Formatting into a String cannot fail.
    write_to(&mut out, file).ok();
    out
}

/// A canonical clip as BVH text, metres, Y up ([`from_clip`] with default options).
pub fn write_clip(clip: &Clip) -> String {
    to_text(&from_clip(clip, &ExportOptions::default()))
}

/// Writes a canonical clip as a BVH file, metres, Y up.
pub fn write_file(path: &std::path::Path, clip: &Clip) -> std::io::Result<()> {
    std::fs::write(path, write_clip(clip))
}

/// Writes a BVH file as text to any formatter.
pub fn write_to(out: &mut impl std::fmt::Write, file: &BvhFile) -> std::fmt::Result {
    out.write_str("HIERARCHY\n")?;
    for (index, joint) in file.joints.iter().enumerate() {
        if joint.parent.is_none() {
            write_joint(out, file, index, 0)?;
        }
    }
    out.write_str("MOTION\n")?;
    writeln!(out, "Frames: {}", file.frame_count)?;
    writeln!(out, "Frame Time: {}", file.frame_time_s)?;
    let stride = file.channel_count();
    if stride > 0 {
        for values in file.motion.chunks(stride) {
            let mut first = true;
            for value in values {
                if !first {
                    out.write_char(' ')?;
                }
                first = false;
                write!(out, "{value}")?;
            }
            out.write_char('\n')?;
        }
    }
    Ok(())
}

fn write_joint(
    out: &mut impl std::fmt::Write,
    file: &BvhFile,
    index: usize,
    depth: usize,
) -> std::fmt::Result {
    let joint = &file.joints[index];
    let indent = "\t".repeat(depth);
    let keyword = if joint.parent.is_some() {
        "JOINT"
    } else {
        "ROOT"
    };
    writeln!(out, "{indent}{keyword} {}", joint.name)?;
    writeln!(out, "{indent}{{")?;
    let o = joint.offset;
    writeln!(out, "{indent}\tOFFSET {} {} {}", o.x, o.y, o.z)?;
    if !joint.channels.is_empty() {
        write!(out, "{indent}\tCHANNELS {}", joint.channels.len())?;
        for channel in &joint.channels {
            write!(out, " {}", channel.name())?;
        }
        out.write_char('\n')?;
    }
    for child in (index + 1..file.joints.len()).filter(|&c| file.joints[c].parent == Some(index)) {
        write_joint(out, file, child, depth + 1)?;
    }
    if let Some(end) = joint.end_site {
        writeln!(out, "{indent}\tEnd Site")?;
        writeln!(out, "{indent}\t{{")?;
        writeln!(out, "{indent}\t\tOFFSET {} {} {}", end.x, end.y, end.z)?;
        writeln!(out, "{indent}\t}}")?;
    }
    writeln!(out, "{indent}}}")
}

#[cfg(test)]
mod tests {
    use glam::DQuat;

    use super::*;

    #[test]
    fn euler_order_matches_the_channel_order() {
        // ZYX Euler angles (a, b, c) mean Rz(a)·Ry(b)·Rx(c): the order the channels are listed,
        // which is how import composes them.
        let (a, b, c) = (0.3, -1.2, 2.5);
        let q = DQuat::from_euler(EulerRot::ZYX, a, b, c);
        let composed =
            DQuat::from_rotation_z(a) * DQuat::from_rotation_y(b) * DQuat::from_rotation_x(c);
        assert!(q.dot(composed).abs() > 1.0 - 1e-12, "{q} vs {composed}");
    }
}
