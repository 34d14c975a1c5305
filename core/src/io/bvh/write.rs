//! Canonical [`Clip`] → BVH text: the 21 joints with their Kinect names, metres, Y up, facing +Z.
//!
//! The root has 6 channels (`Xposition Yposition Zposition Zrotation Yrotation Xrotation`), every
//! other joint 3 rotation channels in the same Z-Y-X order; OFFSETs are the skeleton's rest
//! offsets, and end joints (Head, hands, feet) get an End Site half their bone length further
//! along their rest direction, so viewers draw a last bone.
//!
//! Blender's BVH importer (File ▸ Import ▸ Motion Capture) reads this at its defaults: Scale 1.0
//! (one BVH unit is one Blender unit, a metre), Forward −Z and Up Y, which turn the file's Y up
//! into Blender's Z up and the file's +Z (where the dancer faces) into Blender's −Y, so the dancer
//! stands at real size and faces the Front view. Rotation channels are written in degrees with
//! six decimals from a double-precision Euler decomposition, and positions in metres with six
//! decimals, so importing the file again reproduces joint positions within a few micrometres.

use glam::EulerRot;

use crate::motion::Clip;
use crate::skeleton::{JOINT_COUNT, Joint, Skeleton};

/// A clip as BVH text.
pub fn write_clip(clip: &Clip) -> String {
    let mut out = String::with_capacity(2048 + clip.frame_count() * JOINT_COUNT * 3 * 12);
    // Formatting into a String cannot fail.
    write_to(&mut out, clip).ok();
    out
}

/// Writes a clip as BVH to a file.
pub fn write_file(path: &std::path::Path, clip: &Clip) -> std::io::Result<()> {
    std::fs::write(path, write_clip(clip))
}

/// Writes a clip as BVH text to any formatter.
pub fn write_to(out: &mut impl std::fmt::Write, clip: &Clip) -> std::fmt::Result {
    out.write_str("HIERARCHY\n")?;
    write_joint(out, &clip.skeleton, Joint::ROOT, 0)?;
    out.write_str("MOTION\n")?;
    writeln!(out, "Frames: {}", clip.frame_count())?;
    writeln!(out, "Frame Time: {:.9}", 1.0 / f64::from(clip.fps))?;
    for frame in 0..clip.frame_count() {
        let root = clip.root_positions_m[frame];
        write!(out, "{:.6} {:.6} {:.6}", root.x, root.y, root.z)?;
        for rotation in clip.pose(frame) {
            let (z, y, x) = rotation
                .normalize()
                .as_dquat()
                .normalize()
                .to_euler(EulerRot::ZYX);
            write!(
                out,
                " {:.6} {:.6} {:.6}",
                z.to_degrees(),
                y.to_degrees(),
                x.to_degrees()
            )?;
        }
        out.write_char('\n')?;
    }
    Ok(())
}

fn write_joint(
    out: &mut impl std::fmt::Write,
    skeleton: &Skeleton,
    joint: Joint,
    depth: usize,
) -> std::fmt::Result {
    let indent = "\t".repeat(depth);
    let keyword = if joint.parent().is_some() {
        "JOINT"
    } else {
        "ROOT"
    };
    let offset = skeleton.offset_m(joint);
    writeln!(out, "{indent}{keyword} {}", joint.name())?;
    writeln!(out, "{indent}{{")?;
    writeln!(
        out,
        "{indent}\tOFFSET {:.6} {:.6} {:.6}",
        offset.x, offset.y, offset.z
    )?;
    if joint.parent().is_some() {
        writeln!(out, "{indent}\tCHANNELS 3 Zrotation Yrotation Xrotation")?;
    } else {
        writeln!(
            out,
            "{indent}\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation"
        )?;
    }
    let mut children = joint.children().peekable();
    if children.peek().is_none() {
        let end = Skeleton::rest_direction(joint) * (0.5 * skeleton.bone_lengths_m[joint.index()]);
        writeln!(out, "{indent}\tEnd Site")?;
        writeln!(out, "{indent}\t{{")?;
        writeln!(
            out,
            "{indent}\t\tOFFSET {:.6} {:.6} {:.6}",
            end.x, end.y, end.z
        )?;
        writeln!(out, "{indent}\t}}")?;
    }
    for child in children {
        write_joint(out, skeleton, child, depth + 1)?;
    }
    writeln!(out, "{indent}}}")
}
