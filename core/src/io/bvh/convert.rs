//! [`BvhFile`] → canonical [`Clip`]: source forward kinematics, retarget map, units and up axis,
//! IK onto the 21-joint skeleton with the source's own rotations as twist hints, resampling.
//!
//! Steps, each recorded in the [`ImportReport`]:
//! 1. Drop `skip_leading_frames` (cgspeed's prepended T-pose).
//! 2. Pick the retarget map (stated, or the first preset whose names all occur) and resolve it;
//!    a mapped point that coincides with its canonical parent's (cgspeed's FingerBase on the
//!    wrist) moves on to its only child, so no canonical bone has zero length.
//! 3. Forward kinematics in the source skeleton (position channels add to the OFFSET; rotation
//!    channels in degrees, composed in file order) gives world positions of the mapped points
//!    and world rotations of the source joints that drive them.
//! 4. Z-up files are turned Y-up ((x, y, z) → (x, z, −y), so a Z-up file facing −Y faces +Z);
//!    positions are scaled to metres (stated units, or the unit that makes the body's standing
//!    height closest to 1.7 m), then optionally to a stated standing height.
//! 5. IK ([`crate::motion::ik`]) solves the canonical clip; each hint is the source joint's world
//!    rotation times the fixed rotation that takes the canonical rest bone onto the source's rest
//!    bone, so twists carry over even when the source rest pose is not a T-pose.
//! 6. Resampling to `resample_to_fps` (default 30 fps) with slerp.

use std::collections::HashMap;

use glam::{Quat, Vec3};
use rayon::prelude::*;

use super::error::ConvertError;
use super::parse::BvhFile;
use crate::motion::ik::{self, IkResidual, RotationHints};
use crate::motion::{ARCHIVE_FPS, Clip, ClipMeta, resample};
use crate::skeleton::retarget::{RetargetMap, SourcePoint, name_key};
use crate::skeleton::{JOINT_COUNT, Joint, JointPositions, Skeleton};

/// The standing height that unit detection aims for, in metres (and salsa is rescaled to).
pub const TYPICAL_HEIGHT_M: f32 = 1.7;

/// Length units of a BVH file's offsets and position channels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Units {
    /// Pick metres, centimetres, millimetres or inches, whichever gives the body a standing
    /// height closest to 1.7 m.
    Auto,
    Metres,
    Centimetres,
    Millimetres,
    Inches,
    /// Metres per file unit.
    Factor(f32),
}

impl Units {
    /// Metres per file unit; `None` for [`Units::Auto`].
    pub fn metres_per_unit(self) -> Option<f32> {
        match self {
            Self::Auto => None,
            Self::Metres => Some(1.0),
            Self::Centimetres => Some(0.01),
            Self::Millimetres => Some(0.001),
            Self::Inches => Some(0.0254),
            Self::Factor(factor) => Some(factor),
        }
    }

    /// A name for reports.
    pub fn label(self) -> String {
        match self {
            Self::Auto => "auto".to_owned(),
            Self::Metres => "metres".to_owned(),
            Self::Centimetres => "centimetres".to_owned(),
            Self::Millimetres => "millimetres".to_owned(),
            Self::Inches => "inches".to_owned(),
            Self::Factor(factor) => format!("{factor} m per unit"),
        }
    }
}

/// Which source axis points up.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UpAxis {
    /// Y if the rest pose's head is above its feet along Y, else Z if along Z.
    Auto,
    Y,
    Z,
}

/// How to turn a BVH file into a canonical clip. `Default` suits a well-formed file: units and
/// up axis detected, header frame rate trusted, resampled to the archive's 30 fps.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportOptions {
    /// The true frame rate when the header's `Frame Time` is wrong.
    pub fps_override: Option<f32>,
    pub units: Units,
    pub up_axis: UpAxis,
    /// Rescale the body (and its root path) to this standing height
    /// ([`Skeleton::standing_height_m`]), in metres.
    pub target_height_m: Option<f32>,
    /// Frames to drop from the start (a prepended T-pose).
    pub skip_leading_frames: u32,
    /// Resample to this rate; `None` keeps the source rate.
    pub resample_to_fps: Option<f32>,
    /// The retarget map; `None` picks the first of [`RetargetMap::presets`] that fits.
    pub retarget: Option<RetargetMap>,
}

impl Default for ImportOptions {
    fn default() -> Self {
        Self {
            fps_override: None,
            units: Units::Auto,
            up_axis: UpAxis::Auto,
            target_height_m: None,
            skip_leading_frames: 0,
            resample_to_fps: Some(ARCHIVE_FPS),
            retarget: None,
        }
    }
}

/// Metres per CMU ASF length unit (the ASF files' `length 0.45` in inches).
pub const CMU_ASF_METRES_PER_UNIT: f32 = 0.0254 / 0.45;

impl ImportOptions {
    /// Options for the folders of the shared data (`mocap/<name>`), from the data README:
    ///
    /// | folder | options | why |
    /// |---|---|---|
    /// | `cmu-modern` | skip frame 0, units × 0.056444 | cgspeed prepends a T-pose; CMU ASF units |
    /// | `cmu-salsa` | 60 fps, standing height 1.70 m | CMU's index says 60 fps (header 120); bodies about 0.7× adult size |
    /// | `cmu-charleston`, `cmu-chicken-dance` | defaults | metres, 120 fps, no T-pose frame |
    ///
    /// Both salsa subjects (60, 61) share one skeleton, so rescaling both to one height keeps the
    /// couple's relative size; 1.70 m is the typical adult the unit detection also assumes. Other
    /// names get the defaults.
    pub fn for_shared_folder(name: &str) -> Self {
        match name {
            "cmu-modern" => Self {
                skip_leading_frames: 1,
                units: Units::Factor(CMU_ASF_METRES_PER_UNIT),
                ..Self::default()
            },
            "cmu-salsa" => Self {
                fps_override: Some(60.0),
                units: Units::Metres,
                target_height_m: Some(TYPICAL_HEIGHT_M),
                ..Self::default()
            },
            _ => Self::default(),
        }
    }

    /// The options for a file under the shared data's `mocap/` folder, by its parent folder name.
    pub fn for_shared_file(path: &std::path::Path) -> Self {
        let folder = path
            .parent()
            .and_then(std::path::Path::file_name)
            .and_then(std::ffi::OsStr::to_str)
            .unwrap_or("");
        Self::for_shared_folder(folder)
    }
}

/// What import did, for the user and for the clip's `meta.notes`.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportReport {
    /// Joints in the source hierarchy.
    pub source_joint_count: usize,
    /// Frame rate from the header's `Frame Time` (unrounded).
    pub header_fps: f64,
    /// The rate the motion was taken to have (header rate snapped to a whole number when within
    /// 0.01 %, or the override).
    pub source_fps: f32,
    pub fps_overridden: bool,
    /// Frames in the file.
    pub frames_in_file: usize,
    pub frames_skipped: usize,
    /// Frames of the clip at `source_fps`, before resampling.
    pub frames_at_source_fps: usize,
    /// Frames and rate of the returned clip.
    pub frames_out: usize,
    pub fps_out: f32,
    /// The retarget map used.
    pub retarget_map: String,
    /// Mapped points that sat on their canonical parent and moved to a child (map point, used).
    pub zero_length_skipped: Vec<(Joint, String)>,
    /// Source joints with no canonical joint of their own, and the canonical joint they fold into.
    pub folded: Vec<(String, Joint)>,
    /// The units used, and whether they were detected.
    pub units: Units,
    pub units_detected: bool,
    pub metres_per_unit: f32,
    pub up_axis: UpAxis,
    /// Standing height after unit conversion and after rescaling, in metres.
    pub standing_height_before_m: f32,
    pub standing_height_after_m: f32,
    /// How far the canonical clip's joints are from the source's mapped points (at the source
    /// rate, after scaling).
    pub retarget_residual: IkResidual,
}

impl ImportReport {
    /// One line per step, for `ClipMeta::notes`.
    pub fn notes(&self) -> String {
        let mut lines = Vec::new();
        lines.push(format!(
            "BVH: {} joints, {} frames at {:.4} fps (header); retarget map {}",
            self.source_joint_count, self.frames_in_file, self.header_fps, self.retarget_map
        ));
        if self.frames_skipped > 0 {
            lines.push(format!("skipped {} leading frame(s)", self.frames_skipped));
        }
        if self.fps_overridden {
            lines.push(format!(
                "frame rate overridden: {} fps instead of the header's {:.4}",
                self.source_fps, self.header_fps
            ));
        }
        let how = if self.units_detected {
            "detected"
        } else {
            "stated"
        };
        lines.push(match self.units {
            Units::Factor(_) | Units::Auto => format!(
                "units: {} m per unit ({how}); up axis {:?}",
                self.metres_per_unit, self.up_axis
            ),
            named => format!(
                "units: {} ({how}); up axis {:?}",
                named.label(),
                self.up_axis
            ),
        });
        for (joint, used) in &self.zero_length_skipped {
            lines.push(format!(
                "{joint}: its mapped joint sits on its parent, so it follows {used}"
            ));
        }
        if (self.standing_height_after_m - self.standing_height_before_m).abs() > 1e-4 {
            lines.push(format!(
                "rescaled from a standing height of {:.3} m to {:.3} m",
                self.standing_height_before_m, self.standing_height_after_m
            ));
        } else {
            lines.push(format!(
                "standing height {:.3} m",
                self.standing_height_after_m
            ));
        }
        if self.fps_out != self.source_fps {
            lines.push(format!(
                "resampled {} frames at {} fps to {} frames at {} fps",
                self.frames_at_source_fps, self.source_fps, self.frames_out, self.fps_out
            ));
        }
        lines.push(format!(
            "retarget residual: {}",
            self.retarget_residual.summary()
        ));
        if !self.folded.is_empty() {
            let folded: Vec<String> = self
                .folded
                .iter()
                .map(|(name, joint)| format!("{name}→{joint}"))
                .collect();
            lines.push(format!("folded: {}", folded.join(", ")));
        }
        lines.join("\n")
    }
}

/// A resolved source point: indices into the file's joints.
#[derive(Clone, Debug, PartialEq)]
enum Point {
    Joint(usize),
    EndSite(usize),
    Midpoint(Box<Self>, Box<Self>),
}

impl Point {
    fn position(&self, positions: &[Vec3], rotations: &[Quat], file: &BvhFile) -> Vec3 {
        match self {
            Self::Joint(j) => positions[*j],
            Self::EndSite(j) => {
                positions[*j] + rotations[*j] * file.joints[*j].end_site.unwrap_or(Vec3::ZERO)
            }
            Self::Midpoint(a, b) => {
                0.5 * (a.position(positions, rotations, file)
                    + b.position(positions, rotations, file))
            }
        }
    }

    /// The source joint whose rotation turns what lies beyond this point.
    fn anchor(&self, file: &BvhFile) -> usize {
        match self {
            Self::Joint(j) | Self::EndSite(j) => *j,
            Self::Midpoint(a, b) => common_ancestor(file, a.anchor(file), b.anchor(file)),
        }
    }

    fn describe(&self, file: &BvhFile) -> String {
        match self {
            Self::Joint(j) => file.joints[*j].name.clone(),
            Self::EndSite(j) => format!("{}/end", file.joints[*j].name),
            Self::Midpoint(a, b) => format!("{}+{}", a.describe(file), b.describe(file)),
        }
    }
}

fn is_ancestor_or_self(file: &BvhFile, ancestor: usize, mut joint: usize) -> bool {
    loop {
        if joint == ancestor {
            return true;
        }
        match file.joints[joint].parent {
            Some(parent) => joint = parent,
            None => return false,
        }
    }
}

fn common_ancestor(file: &BvhFile, a: usize, b: usize) -> usize {
    let mut candidate = a;
    loop {
        if is_ancestor_or_self(file, candidate, b) {
            return candidate;
        }
        match file.joints[candidate].parent {
            Some(parent) => candidate = parent,
            // Separate roots: the first point's root stands in.
            None => return candidate,
        }
    }
}

/// Source joint indices by [`name_key`] (first occurrence wins).
fn name_index(file: &BvhFile) -> HashMap<String, usize> {
    let mut index = HashMap::with_capacity(file.joints.len());
    for (i, joint) in file.joints.iter().enumerate() {
        index.entry(name_key(&joint.name)).or_insert(i);
    }
    index
}

fn resolve_point(
    point: &SourcePoint,
    names: &HashMap<String, usize>,
    file: &BvhFile,
    map: &str,
) -> Result<Point, ConvertError> {
    let lookup = |name: &str| {
        names
            .get(&name_key(name))
            .copied()
            .ok_or_else(|| ConvertError::MissingSourceJoint {
                map: map.to_owned(),
                name: name.to_owned(),
            })
    };
    Ok(match point {
        SourcePoint::Joint(name) => Point::Joint(lookup(name)?),
        SourcePoint::EndSite(name) => {
            let j = lookup(name)?;
            if file.joints[j].end_site.is_none() {
                return Err(ConvertError::MissingEndSite {
                    map: map.to_owned(),
                    name: name.clone(),
                });
            }
            Point::EndSite(j)
        }
        SourcePoint::Midpoint(a, b) => Point::Midpoint(
            Box::new(resolve_point(a, names, file, map)?),
            Box::new(resolve_point(b, names, file, map)?),
        ),
    })
}

/// The map to use: the stated one, or the first preset whose names all occur in the file.
fn choose_map(file: &BvhFile, stated: Option<&RetargetMap>) -> Result<RetargetMap, ConvertError> {
    if let Some(map) = stated {
        return Ok(map.clone());
    }
    let names = name_index(file);
    let mut closest: Option<(String, Vec<String>)> = None;
    for preset in RetargetMap::presets() {
        let mut missing: Vec<String> = preset
            .source_names()
            .into_iter()
            .filter(|name| !names.contains_key(&name_key(name)))
            .map(str::to_owned)
            .collect();
        missing.dedup();
        if missing.is_empty() {
            return Ok(preset);
        }
        if closest
            .as_ref()
            .is_none_or(|(_, m)| missing.len() < m.len())
        {
            closest = Some((preset.name, missing));
        }
    }
    let (preset, missing) = closest.unwrap_or_default();
    Err(ConvertError::NoRetargetMap { preset, missing })
}

/// Source FK of one frame: world positions and rotations of every source joint, file units.
fn source_pose(file: &BvhFile, values: &[f32], positions: &mut [Vec3], rotations: &mut [Quat]) {
    for (j, joint) in file.joints.iter().enumerate() {
        let mut translation = joint.offset;
        let mut local = Quat::IDENTITY;
        for (k, channel) in joint.channels.iter().enumerate() {
            let value = values.get(joint.first_channel + k).copied().unwrap_or(0.0);
            if channel.is_rotation() {
                local *= Quat::from_axis_angle(channel.axis(), value.to_radians());
            } else {
                translation += channel.axis() * value;
            }
        }
        let (parent_position, parent_rotation) = match joint.parent {
            Some(p) => (positions[p], rotations[p]),
            None => (Vec3::ZERO, Quat::IDENTITY),
        };
        positions[j] = parent_position + parent_rotation * translation;
        rotations[j] = (parent_rotation * local).normalize();
    }
}

/// The rest pose (no channel values) of the source skeleton.
fn rest_pose(file: &BvhFile) -> (Vec<Vec3>, Vec<Quat>) {
    let mut positions = vec![Vec3::ZERO; file.joints.len()];
    let mut rotations = vec![Quat::IDENTITY; file.joints.len()];
    let zeros = vec![0.0; file.channel_count()];
    source_pose(file, &zeros, &mut positions, &mut rotations);
    (positions, rotations)
}

/// Converts a parsed BVH file to a canonical clip.
pub fn convert(
    file: &BvhFile,
    meta: ClipMeta,
    options: &ImportOptions,
) -> Result<(Clip, ImportReport), ConvertError> {
    for fps in [options.fps_override, options.resample_to_fps]
        .into_iter()
        .flatten()
    {
        if !(fps.is_finite() && fps > 0.0) {
            return Err(ConvertError::BadFrameRate(fps));
        }
    }
    if let Some(height) = options.target_height_m
        && !(height.is_finite() && height > 0.0)
    {
        return Err(ConvertError::BadTargetHeight(height));
    }
    if let Some(factor) = options.units.metres_per_unit()
        && !(factor.is_finite() && factor > 0.0)
    {
        return Err(ConvertError::BadUnitFactor(factor));
    }
    let skip = options.skip_leading_frames as usize;
    if skip >= file.frame_count {
        return Err(ConvertError::SkipTooMany {
            skip: options.skip_leading_frames,
            frames: file.frame_count,
        });
    }

    // Retarget map, resolved, with zero-length canonical bones moved on to a child.
    let map = choose_map(file, options.retarget.as_ref())?;
    let names = name_index(file);
    let mut points: Vec<Point> = map
        .points
        .iter()
        .map(|p| resolve_point(p, &names, file, &map.name))
        .collect::<Result<_, _>>()?;
    let (rest_positions, rest_rotations) = rest_pose(file);
    let size = rest_positions
        .iter()
        .map(|p| p.distance(rest_positions[0]))
        .fold(0.0f32, f32::max);
    if size.is_nan() || size <= 0.0 {
        return Err(ConvertError::DegenerateSkeleton);
    }
    let mut zero_length_skipped = Vec::new();
    for joint in Joint::ALL {
        let Some(parent) = joint.parent() else {
            continue;
        };
        let parent_at = points[parent.index()].position(&rest_positions, &rest_rotations, file);
        let mut moved = false;
        while let Point::Joint(j) = points[joint.index()] {
            let at = rest_positions[j];
            if at.distance(parent_at) > 1e-4 * size {
                break;
            }
            let mut children = (0..file.joints.len()).filter(|&c| file.joints[c].parent == Some(j));
            let next = match (children.next(), children.next(), file.joints[j].end_site) {
                (Some(child), None, _) => Point::Joint(child),
                (None, None, Some(_)) => Point::EndSite(j),
                _ => break,
            };
            points[joint.index()] = next;
            moved = true;
        }
        if moved {
            zero_length_skipped.push((joint, points[joint.index()].describe(file)));
        }
    }
    for joint in Joint::ALL {
        let Some(parent) = joint.parent() else {
            continue;
        };
        let (parent_anchor, anchor) = (
            points[parent.index()].anchor(file),
            points[joint.index()].anchor(file),
        );
        // The canonical parent may sit below the source joint that forks (salsa's collars hang
        // from the chest, its SpineShoulder is the neck), but never below its own child.
        if anchor != parent_anchor && is_ancestor_or_self(file, anchor, parent_anchor) {
            return Err(ConvertError::ChildAboveParent {
                map: map.name.clone(),
                child: joint,
                parent,
            });
        }
    }
    let anchors: [usize; JOINT_COUNT] = Joint::ALL.map(|j| points[j.index()].anchor(file));

    // Up axis and the rotation that makes the file Y-up.
    let rest_point =
        |joint: Joint| points[joint.index()].position(&rest_positions, &rest_rotations, file);
    let up_axis = match options.up_axis {
        UpAxis::Auto => {
            let feet = 0.5 * (rest_point(Joint::AnkleLeft) + rest_point(Joint::AnkleRight));
            let up = rest_point(Joint::Head) - feet;
            if up.z.abs() > up.y.abs() {
                UpAxis::Z
            } else {
                UpAxis::Y
            }
        }
        stated => stated,
    };
    let y_up_from_file = match up_axis {
        UpAxis::Z => Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2),
        UpAxis::Auto | UpAxis::Y => Quat::IDENTITY,
    };

    // Rest alignment: canonical rest bone → source rest bone, per canonical joint.
    let source_rest: [Vec3; JOINT_COUNT] = Joint::ALL.map(|j| y_up_from_file * rest_point(j));
    let mut rest_alignment = [Quat::IDENTITY; JOINT_COUNT];
    for joint in Joint::ALL {
        let pairs: Vec<(Vec3, Vec3)> = joint
            .children()
            .map(|c| {
                (
                    Skeleton::rest_direction(c),
                    source_rest[c.index()] - source_rest[joint.index()],
                )
            })
            .filter(|(_, target)| target.length() > 1e-4 * size)
            .collect();
        // Put the primary child first: its direction is matched exactly.
        let mut pairs = pairs;
        if let Some(primary) = joint.primary_child() {
            let d = Skeleton::rest_direction(primary);
            if let Some(i) = pairs.iter().position(|(rest, _)| *rest == d) {
                pairs.swap(0, i);
            }
        }
        rest_alignment[joint.index()] = match (pairs.len(), joint.parent()) {
            (0, Some(parent)) => rest_alignment[parent.index()],
            (0, None) => Quat::IDENTITY,
            _ => ik::best_fit_rotation(&pairs),
        };
    }

    // Source FK over the kept frames: mapped positions (file units, Y up) and hints.
    let frames: Vec<usize> = (skip..file.frame_count).collect();
    let file_to_y_up = y_up_from_file;
    let per_frame: Vec<(JointPositions, RotationHints)> = frames
        .par_iter()
        .map_init(
            || {
                (
                    vec![Vec3::ZERO; file.joints.len()],
                    vec![Quat::IDENTITY; file.joints.len()],
                )
            },
            |(positions, rotations), &frame| {
                let values = file.frame(frame).unwrap_or(&[]);
                source_pose(file, values, positions, rotations);
                let mapped = Joint::ALL
                    .map(|j| file_to_y_up * points[j.index()].position(positions, rotations, file));
                let hints = Joint::ALL.map(|j| {
                    let world =
                        file_to_y_up * rotations[anchors[j.index()]] * file_to_y_up.conjugate();
                    (world * rest_alignment[j.index()]).normalize()
                });
                (mapped, hints)
            },
        )
        .collect();
    let (mut positions, hints): (Vec<JointPositions>, Vec<RotationHints>) =
        per_frame.into_iter().unzip();

    // Units.
    let raw_height = ik::estimate_bone_lengths(&positions).standing_height_m();
    if !(raw_height.is_finite() && raw_height > 0.0) {
        return Err(ConvertError::DegenerateSkeleton);
    }
    let (units, units_detected) = match options.units {
        Units::Auto => (detect_units(raw_height), true),
        stated => (stated, false),
    };
    let metres_per_unit = units.metres_per_unit().unwrap_or(1.0);
    let standing_height_before_m = raw_height * metres_per_unit;
    let height_scale = options
        .target_height_m
        .map_or(1.0, |target| target / standing_height_before_m);
    let scale = metres_per_unit * height_scale;
    for frame in &mut positions {
        for p in frame.iter_mut() {
            *p *= scale;
        }
    }

    // IK at the source rate.
    let header_fps = file.fps();
    let snapped = header_fps.round();
    let header_fps_f32 = if ((header_fps - snapped) / snapped).abs() < 1e-4 {
        snapped as f32
    } else {
        header_fps as f32
    };
    let source_fps = options.fps_override.unwrap_or(header_fps_f32);
    let (clip, retarget_residual) =
        ik::clip_from_positions(meta, source_fps, &positions, Some(&hints))?;
    let standing_height_after_m = clip.skeleton.standing_height_m();
    let frames_at_source_fps = clip.frame_count();
    let clip = match options.resample_to_fps {
        Some(fps) => resample::to_fps(&clip, fps)?,
        None => clip,
    };

    let report = ImportReport {
        source_joint_count: file.joints.len(),
        header_fps,
        source_fps,
        fps_overridden: options.fps_override.is_some(),
        frames_in_file: file.frame_count,
        frames_skipped: skip,
        frames_at_source_fps,
        frames_out: clip.frame_count(),
        fps_out: clip.fps,
        retarget_map: map.name.clone(),
        zero_length_skipped,
        folded: folded_joints(file, &anchors),
        units,
        units_detected,
        metres_per_unit,
        up_axis,
        standing_height_before_m,
        standing_height_after_m,
        retarget_residual,
    };
    Ok((clip, report))
}

/// The standard unit that makes a body of `height` file units closest to 1.7 m (in log scale).
fn detect_units(height: f32) -> Units {
    let candidates = [
        Units::Metres,
        Units::Centimetres,
        Units::Millimetres,
        Units::Inches,
    ];
    let misfit = |u: &Units| {
        (height * u.metres_per_unit().unwrap_or(1.0) / TYPICAL_HEIGHT_M)
            .ln()
            .abs()
    };
    candidates
        .into_iter()
        .min_by(|a, b| misfit(a).total_cmp(&misfit(b)))
        .unwrap_or(Units::Metres)
}

/// Source joints that anchor no canonical joint, with the canonical joint they fold into (the
/// deepest canonical joint anchored at their nearest anchored ancestor).
fn folded_joints(file: &BvhFile, anchors: &[usize; JOINT_COUNT]) -> Vec<(String, Joint)> {
    let canonical_at = |source: usize| {
        Joint::ALL
            .into_iter()
            .rev()
            .find(|j| anchors[j.index()] == source)
    };
    let mut folded = Vec::new();
    for (j, joint) in file.joints.iter().enumerate() {
        if canonical_at(j).is_some() {
            continue;
        }
        let mut ancestor = joint.parent;
        let target = loop {
            match ancestor {
                Some(a) => {
                    if let Some(target) = canonical_at(a) {
                        break target;
                    }
                    ancestor = file.joints[a].parent;
                }
                None => break Joint::ROOT,
            }
        };
        folded.push((joint.name.clone(), target));
    }
    folded
}
