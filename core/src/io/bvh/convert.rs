//! [`BvhFile`] → canonical [`Clip`]: source forward kinematics, retarget map, units and up axis,
//! IK onto the 21-joint skeleton with the source's own rotations as twist hints, resampling.
//!
//! Steps, each recorded in the [`ImportReport`]:
//! 1. Drop `skip_leading_frames` (cgspeed's prepended T-pose).
//! 2. Pick the retarget map (stated, else the first preset whose names all occur, else the
//!    automatic map of [`super::automap`] with its confidence) and resolve it;
//!    a mapped point that coincides with its canonical parent's (cgspeed's FingerBase on the
//!    wrist) moves on to its only child, so no canonical bone has zero length.
//! 3. Forward kinematics in the source skeleton ([`super::pose`]: position channels on any joint
//!    replace its OFFSET; rotation channels in degrees, composed in file order) gives world
//!    positions of the mapped points and world rotations of the source joints that drive them.
//!    The up axis is read from the rest pose, or from the first kept frame when the rest pose
//!    does not stand (Unity exports with every bone along X).
//! 4. Z-up files are turned Y-up ((x, y, z) → (x, z, −y), so a Z-up file facing −Y faces +Z);
//!    positions are scaled to metres (stated units, or the unit that makes the body's standing
//!    height closest to 1.7 m), then optionally to a stated standing height.
//! 5. IK ([`crate::motion::ik`]) solves the canonical clip; each hint is the source joint's world
//!    rotation times the fixed rotation that takes the canonical rest bone onto the source's rest
//!    bone, so twists carry over even when the source rest pose is not a T-pose.
//! 6. Resampling to `resample_to_fps` (default 30 fps) with slerp.
//! 7. Checks for the user: the most stretched bone where position channels animate bone lengths,
//!    and a warning naming the likely cause when the standing height is outside 1.2–2.2 m or the
//!    automatic mapping is unsure.

use std::collections::HashMap;

use glam::{Quat, Vec3};
use rayon::prelude::*;

use super::automap::{AutoMap, auto_map};
use super::error::ConvertError;
use super::options::{ImportOptions, TYPICAL_HEIGHT_M, Units, UpAxis};
use super::parse::BvhFile;
use super::pose::{frame_pose, rest_pose, source_pose};
use super::report::{BoneStretch, ImportReport};
use crate::motion::ik::{self, RotationHints};
use crate::motion::{Clip, ClipMeta, resample};
use crate::skeleton::retarget::{RetargetMap, SourcePoint, name_key};
use crate::skeleton::{JOINT_COUNT, Joint, JointPositions, Skeleton};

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

/// The map to use: the stated one, else the first preset whose names all occur in the file, else
/// the automatic map ([`auto_map`], measured in `frame`) with its confidence.
fn choose_map(
    file: &BvhFile,
    stated: Option<&RetargetMap>,
    frame: usize,
) -> Result<(RetargetMap, Option<AutoMap>), ConvertError> {
    if let Some(map) = stated {
        return Ok((map.clone(), None));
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
            return Ok((preset, None));
        }
        if closest
            .as_ref()
            .is_none_or(|(_, m)| missing.len() < m.len())
        {
            closest = Some((preset.name, missing));
        }
    }
    match auto_map(file, frame) {
        Ok(auto) => Ok((auto.map.clone(), Some(auto))),
        Err(reason) => {
            let (preset, missing) = closest.unwrap_or_default();
            Err(ConvertError::NoRetargetMap {
                preset,
                missing,
                reason,
            })
        }
    }
}

/// The map [`convert`] would use with `options`, without converting: the stated one, else the
/// first preset that fits, else the automatic map with its confidence (the second value).
pub fn propose_map(
    file: &BvhFile,
    options: &ImportOptions,
) -> Result<(RetargetMap, Option<AutoMap>), ConvertError> {
    choose_map(
        file,
        options.retarget.as_ref(),
        options.skip_leading_frames as usize,
    )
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
    let (map, auto) = choose_map(file, options.retarget.as_ref(), skip)?;
    let names = name_index(file);
    let mut points: Vec<Point> = map
        .points
        .iter()
        .map(|p| resolve_point(p, &names, file, &map.name))
        .collect::<Result<_, _>>()?;
    let (rest_positions, rest_rotations) = rest_pose(file, skip);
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
    // A pose stands when its head is above its feet mostly along Y or Z. Rest poses that do not
    // (Unity exports with every bone along X) leave the decision to the first kept frame.
    let standing_axis = |positions: &[Vec3], rotations: &[Quat]| {
        let at = |joint: Joint| points[joint.index()].position(positions, rotations, file);
        let up = at(Joint::Head) - 0.5 * (at(Joint::AnkleLeft) + at(Joint::AnkleRight));
        (up.y.abs().max(up.z.abs()) > 0.7 * up.length()).then_some(if up.z.abs() > up.y.abs() {
            UpAxis::Z
        } else {
            UpAxis::Y
        })
    };
    let rest_axis = standing_axis(&rest_positions, &rest_rotations);
    let up_axis = match options.up_axis {
        UpAxis::Auto => rest_axis
            .or_else(|| {
                let (positions, rotations) = frame_pose(file, skip);
                standing_axis(&positions, &rotations)
            })
            .unwrap_or(UpAxis::Y),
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
    let (clip, retarget_residual) = ik::solve_clip(meta, source_fps, &positions, Some(&hints))?;
    let standing_height_after_m = clip.skeleton.standing_height_m();
    let frames_at_source_fps = clip.frame_count();
    // Bones of the body: below the joint the root follows (its own translation is the root path).
    let pelvis = anchors[Joint::ROOT.index()];
    let body_bones =
        (0..file.joints.len()).filter(|&j| j != pelvis && is_ancestor_or_self(file, pelvis, j));
    let bone_stretch = BoneStretch::measure(file, body_bones, skip..file.frame_count, scale);
    let mut warnings = Vec::new();
    if let Some(auto) = auto.as_ref().filter(|auto| !auto.is_confident()) {
        let (weakest, confidence) = auto.weakest();
        warnings.push(format!(
            "the automatic joint mapping is not confident ({confidence:.1}, least sure: \
             {weakest}); check it and write a map file (docs/retarget-maps.md)"
        ));
    }
    if !(MIN_PLAUSIBLE_HEIGHT_M..=MAX_PLAUSIBLE_HEIGHT_M).contains(&standing_height_after_m) {
        warnings.push(height_warning(
            standing_height_after_m,
            (raw_height, units, units_detected),
            bone_stretch.as_ref(),
            rest_axis.is_some(),
        ));
    }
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
        mapped_points: Joint::ALL.map(|j| points[j.index()].describe(file)),
        auto_map: auto,
        bone_stretch,
        warnings,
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

/// Standing heights outside this range get a warning naming the likely cause, in metres.
pub const MIN_PLAUSIBLE_HEIGHT_M: f32 = 1.2;
pub const MAX_PLAUSIBLE_HEIGHT_M: f32 = 2.2;

/// Why a dancer came out at an implausible height, most likely cause first: units that another
/// standard unit would fix, bones that the position channels stretch, a rest pose that does not
/// stand (so the map may have picked the wrong points), detected units that no standard unit
/// could make plausible (a unit of the file's own), else an unusual body given in explicit units.
fn height_warning(
    height_m: f32,
    (raw_height, units, units_detected): (f32, Units, bool),
    stretch: Option<&BoneStretch>,
    rest_stands: bool,
) -> String {
    let detected = detect_units(raw_height);
    let cause = if !units_detected && detected != units {
        format!(
            "units: read as {} the dancer would stand {:.2} m (--units)",
            detected.label(),
            raw_height * detected.metres_per_unit().unwrap_or(1.0)
        )
    } else if let Some(stretch) = stretch.filter(|s| s.ratio() > 0.1) {
        format!(
            "position channels: they stretch the bones over time ({})",
            stretch.summary()
        )
    } else if !rest_stands {
        "the rest pose does not stand, so the mapped points may be wrong (choreo db map)".to_owned()
    } else if units_detected {
        // The nearest standard unit was already taken: the file has a length unit of its own.
        format!(
            "units: no standard unit gives a standing dancer (read as {}), so the file has its \
             own length unit, such as CMU's ASF units (--preset cmu-asf-units, or --units with \
             metres per unit)",
            units.label()
        )
    } else {
        "an unusual body or skeleton".to_owned()
    };
    format!(
        "standing height {height_m:.2} m is outside 1.2–2.2 m; likely cause: {cause}; --height-m rescales"
    )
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
