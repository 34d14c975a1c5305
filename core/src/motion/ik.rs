//! Positions → rotations (paper eqs. 9–10): fixed bone lengths from a sequence of world joint
//! positions, then per-frame local rotations whose forward kinematics reproduce the positions.
//!
//! Joints are solved parents first, each aiming from where forward kinematics put it (not where
//! it was measured), so an error at one joint is not inherited by the rest of its limb: the error
//! at a single-child joint's child is only the difference between measured and fixed bone length.
//!
//! - A joint with one child (limbs, neck) gets the minimal swing that turns its child's rest
//!   direction onto the measured one, starting from its parent's frame, or from a world-rotation
//!   hint when one is given: the hint supplies the twist about the bone that positions cannot.
//! - SpineBase (SpineMid and both hips) and SpineShoulder (Neck and both shoulders) get the
//!   rotation that best maps all child rest offsets onto the measured ones (the Kabsch objective),
//!   found by Müller et al.'s rotation extraction ("A Robust Method to Extract the Rotational Part
//!   of Deformations", 2016) from a closed-form triad start. That needs only glam, where an SVD
//!   would need nalgebra, and stays well defined when the child directions are nearly collinear.
//! - End joints (Head, hands, feet) keep their parent's rotation, or take the hint.
//!
//! Rotations are made sign-continuous over time (q and −q are the same rotation, but blending and
//! resampling need neighbouring frames on the same side).

use glam::{DQuat, Quat, Vec3};

use super::{Clip, ClipError, ClipMeta, fk};
use crate::skeleton::{JOINT_COUNT, Joint, JointPositions, Skeleton};

/// World rotations suggested for each joint of one frame (twist sources), indexed by joint.
pub type RotationHints = [Quat; JOINT_COUNT];

/// Bone lengths below this are treated as absent (no direction can be measured along them).
const MIN_BONE_M: f32 = 1e-5;

/// Rotation-extraction iterations; it converges in a handful from the triad start.
const MAX_ITERATIONS: usize = 32;

/// Why IK cannot run.
#[derive(Debug, PartialEq, thiserror::Error)]
pub enum IkError {
    #[error("no frames to solve")]
    Empty,
    #[error("frame {frame}: position of {joint} is not finite")]
    NonFinite { frame: usize, joint: Joint },
    #[error("frame {frame}: rotation hint of {joint} is not a finite unit quaternion")]
    BadHint { frame: usize, joint: Joint },
    #[error("expected {expected} frames of rotation hints, got {actual}")]
    HintCount { expected: usize, actual: usize },
    #[error(transparent)]
    Clip(#[from] ClipError),
}

/// How closely forward kinematics of a solved clip reproduces the positions it was solved from.
#[derive(Clone, Debug, PartialEq)]
pub struct IkResidual {
    /// Mean joint position error over all joints and frames, in metres.
    pub mean_m: f32,
    /// Largest joint position error, in metres.
    pub max_m: f32,
    /// Where the largest error occurred.
    pub max_frame: usize,
    pub max_joint: Joint,
    /// Mean error of each joint over all frames, in metres.
    pub per_joint_mean_m: [f32; JOINT_COUNT],
    /// Largest error of each joint, in metres.
    pub per_joint_max_m: [f32; JOINT_COUNT],
}

impl IkResidual {
    /// Compares a clip's forward kinematics with reference positions (frame by frame, up to the
    /// shorter of the two).
    pub fn measure(clip: &Clip, reference: &[JointPositions]) -> Self {
        let mut sum = [0.0f64; JOINT_COUNT];
        let mut per_joint_max_m = [0.0f32; JOINT_COUNT];
        let (mut max_m, mut max_frame, mut max_joint) = (0.0f32, 0, Joint::ROOT);
        let frames = clip.frame_count().min(reference.len());
        for (frame, expected) in reference.iter().enumerate().take(frames) {
            let actual = clip.joint_positions(frame);
            for joint in Joint::ALL {
                let j = joint.index();
                let error = actual[j].distance(expected[j]);
                sum[j] += f64::from(error);
                per_joint_max_m[j] = per_joint_max_m[j].max(error);
                if error > max_m {
                    (max_m, max_frame, max_joint) = (error, frame, joint);
                }
            }
        }
        let denominator = frames.max(1) as f64;
        let per_joint_mean_m = sum.map(|s| (s / denominator) as f32);
        Self {
            mean_m: per_joint_mean_m.iter().sum::<f32>() / JOINT_COUNT as f32,
            max_m,
            max_frame,
            max_joint,
            per_joint_mean_m,
            per_joint_max_m,
        }
    }

    /// One line for reports: "mean 1.2 mm, max 8.0 mm (HandLeft, frame 120)".
    pub fn summary(&self) -> String {
        format!(
            "mean {:.1} mm, max {:.1} mm ({}, frame {})",
            self.mean_m * 1e3,
            self.max_m * 1e3,
            self.max_joint,
            self.max_frame
        )
    }
}

/// Fixed bone lengths from measured positions (paper eq. 10).
///
/// Eq. 10 sums ‖J_i − (J_{i−1} + d·l)‖ over frames with d the measured unit direction, which is
/// |measured length − l|: its minimiser is the median. The median alone ignores the precision of
/// the good frames, so this takes the mean of the frames within 3 robust standard deviations
/// (1.4826 × median absolute deviation) of it: least squares over the inliers, unmoved by a few
/// bad frames. Non-finite frames are skipped.
pub fn estimate_bone_lengths(positions: &[JointPositions]) -> Skeleton {
    let mut bone_lengths_m = [0.0; JOINT_COUNT];
    let mut lengths = Vec::with_capacity(positions.len());
    for joint in Joint::ALL {
        let Some(parent) = joint.parent() else {
            continue;
        };
        lengths.clear();
        lengths.extend(
            positions
                .iter()
                .map(|p| p[joint.index()].distance(p[parent.index()]))
                .filter(|l| l.is_finite()),
        );
        bone_lengths_m[joint.index()] = robust_mean(&mut lengths);
    }
    Skeleton::from_bone_lengths(bone_lengths_m)
}

/// Mean of the values within 3 robust standard deviations of the median; 0 for no values.
fn robust_mean(values: &mut [f32]) -> f32 {
    let Some(middle) = median(values) else {
        return 0.0;
    };
    let mut deviations: Vec<f32> = values.iter().map(|v| (v - middle).abs()).collect();
    let mad = median(&mut deviations).unwrap_or(0.0);
    // The floor keeps exact data (MAD 0) from rejecting frames over float rounding.
    let tolerance = (3.0 * 1.4826 * mad).max(1e-6 + 1e-4 * middle);
    let (sum, count) = values
        .iter()
        .filter(|v| (*v - middle).abs() <= tolerance)
        .fold((0.0f64, 0usize), |(s, n), &v| (s + f64::from(v), n + 1));
    if count == 0 {
        middle
    } else {
        (sum / count as f64) as f32
    }
}

fn median(values: &mut [f32]) -> Option<f32> {
    if values.is_empty() {
        return None;
    }
    let middle = values.len() / 2;
    let (_, m, _) = values.select_nth_unstable_by(middle, f32::total_cmp);
    Some(*m)
}

/// Estimates bone lengths ([`estimate_bone_lengths`]) and solves a clip from world positions.
///
/// `hints`, when given, holds one set of world rotations per frame (see [`solve`]). Returns the
/// clip and how closely it reproduces `positions`.
pub fn solve_clip(
    meta: ClipMeta,
    fps: f32,
    positions: &[JointPositions],
    hints: Option<&[RotationHints]>,
) -> Result<(Clip, IkResidual), IkError> {
    check_positions(positions)?;
    let skeleton = estimate_bone_lengths(positions);
    solve(meta, fps, skeleton, positions, hints)
}

/// Solves local rotations for a given skeleton so that forward kinematics follows `positions`.
///
/// `hints[frame][joint]`, when given, is the world rotation the joint would have if its bone
/// pointed exactly where the hint says; the solver keeps the hint's twist and swings it onto the
/// measured direction. The root's position and rotation are the rigid motion that best fits the
/// measured pelvis (SpineBase, SpineMid and both hips).
pub fn solve(
    meta: ClipMeta,
    fps: f32,
    skeleton: Skeleton,
    positions: &[JointPositions],
    hints: Option<&[RotationHints]>,
) -> Result<(Clip, IkResidual), IkError> {
    check_positions(positions)?;
    if let Some(hints) = hints {
        if hints.len() != positions.len() {
            return Err(IkError::HintCount {
                expected: positions.len(),
                actual: hints.len(),
            });
        }
        for (frame, hint) in hints.iter().enumerate() {
            if let Some(joint) = Joint::ALL
                .into_iter()
                .find(|j| !(hint[j.index()].is_finite() && hint[j.index()].is_normalized()))
            {
                return Err(IkError::BadHint { frame, joint });
            }
        }
    }
    let mut local_rotations = Vec::with_capacity(positions.len() * JOINT_COUNT);
    let mut root_positions_m = Vec::with_capacity(positions.len());
    let mut previous: Option<[Quat; JOINT_COUNT]> = None;
    for (frame, measured) in positions.iter().enumerate() {
        let hint = hints.and_then(|h| h.get(frame));
        let (root_m, mut local) = solve_frame(&skeleton, measured, hint);
        root_positions_m.push(root_m);
        if let Some(previous) = &previous {
            for (q, p) in local.iter_mut().zip(previous) {
                if q.dot(*p) < 0.0 {
                    *q = -*q;
                }
            }
        }
        local_rotations.extend_from_slice(&local);
        previous = Some(local);
    }
    let clip = Clip::new(meta, fps, skeleton, root_positions_m, local_rotations)?;
    let residual = IkResidual::measure(&clip, positions);
    Ok((clip, residual))
}

fn check_positions(positions: &[JointPositions]) -> Result<(), IkError> {
    if positions.is_empty() {
        return Err(IkError::Empty);
    }
    for (frame, p) in positions.iter().enumerate() {
        if let Some(joint) = Joint::ALL.into_iter().find(|j| !p[j.index()].is_finite()) {
            return Err(IkError::NonFinite { frame, joint });
        }
    }
    Ok(())
}

/// Root position and local rotations of one frame.
fn solve_frame(
    skeleton: &Skeleton,
    measured: &JointPositions,
    hint: Option<&RotationHints>,
) -> (Vec3, [Quat; JOINT_COUNT]) {
    let mut world = [Quat::IDENTITY; JOINT_COUNT];
    let mut local = [Quat::IDENTITY; JOINT_COUNT];
    let mut solved = [Vec3::ZERO; JOINT_COUNT];
    let mut pairs: Vec<(Vec3, Vec3)> = Vec::with_capacity(4);
    let root = Joint::ROOT.index();
    let root_hint = hint.map_or(Quat::IDENTITY, |h| h[root]);
    (world[root], solved[root]) = fit_root(skeleton, measured, root_hint, &mut pairs);
    local[root] = world[root];
    for child in Joint::ROOT.children() {
        solved[child.index()] = solved[root] + world[root] * skeleton.offset_m(child);
    }
    for joint in Joint::ALL.into_iter().skip(1) {
        let j = joint.index();
        let parent_world = joint.parent().map_or(Quat::IDENTITY, |p| world[p.index()]);
        let base = hint.map_or(parent_world, |h| h[j]);
        pairs.clear();
        pairs.extend(
            joint
                .children()
                .filter(|c| skeleton.bone_lengths_m[c.index()] > MIN_BONE_M)
                .map(|c| (skeleton.offset_m(c), measured[c.index()] - solved[j])),
        );
        world[j] = match pairs.as_slice() {
            [] => base,
            [(rest, target)] => swing_onto(base, *rest, *target),
            _ => {
                let primary = joint
                    .primary_child()
                    .map(|c| (skeleton.offset_m(c), measured[c.index()] - solved[j]));
                best_rotation(&pairs, primary, base)
            }
        };
        local[j] = (parent_world.conjugate() * world[j]).normalize();
        for child in joint.children() {
            solved[child.index()] = solved[j] + world[j] * skeleton.offset_m(child);
        }
    }
    (solved[root], local)
}

/// World rotation and position of the root: the rigid motion that best maps the rest pelvis
/// (SpineBase and its children) onto the measured one. Fitting the position too, rather than
/// pinning SpineBase where it was measured, spreads a measurement error of one of the four
/// points over all of them.
fn fit_root(
    skeleton: &Skeleton,
    measured: &JointPositions,
    hint: Quat,
    pairs: &mut Vec<(Vec3, Vec3)>,
) -> (Quat, Vec3) {
    let root = Joint::ROOT;
    let points = std::iter::once((Vec3::ZERO, measured[root.index()])).chain(
        root.children()
            .filter(|c| skeleton.bone_lengths_m[c.index()] > MIN_BONE_M)
            .map(|c| (skeleton.offset_m(c), measured[c.index()])),
    );
    pairs.clear();
    pairs.extend(points);
    let n = pairs.len() as f32;
    let rest_centre = pairs.iter().map(|(r, _)| *r).sum::<Vec3>() / n;
    let measured_centre = pairs.iter().map(|(_, m)| *m).sum::<Vec3>() / n;
    for (r, m) in pairs.iter_mut() {
        (*r, *m) = (*r - rest_centre, *m - measured_centre);
    }
    let primary = root.primary_child().map(|c| {
        (
            skeleton.offset_m(c),
            measured[c.index()] - measured[root.index()],
        )
    });
    let rotation = match pairs.len() {
        0 | 1 => hint,
        _ => best_rotation(pairs, primary, hint),
    };
    (rotation, measured_centre - rotation * rest_centre)
}

/// `base` turned by the smallest rotation that takes `base * rest` onto `target`.
///
/// The arc is built in double precision: for nearly opposite directions the single-precision
/// construction loses half its digits (0.1 mm at the end of a 10 cm bone folded back on itself).
fn swing_onto(base: Quat, rest: Vec3, target: Vec3) -> Quat {
    let (Some(from), Some(to)) = (
        (base * rest).as_dvec3().try_normalize(),
        target.as_dvec3().try_normalize(),
    ) else {
        return base;
    };
    (DQuat::from_rotation_arc(from, to) * base.as_dquat())
        .normalize()
        .as_quat()
}

/// The rotation R maximising Σ target·(R rest) over `pairs` (the Kabsch objective), starting
/// from the triad of the first pair. Used by import to align a source rest pose with the
/// canonical one.
pub fn best_fit_rotation(pairs: &[(Vec3, Vec3)]) -> Quat {
    best_rotation(pairs, pairs.first().copied(), Quat::IDENTITY)
}

/// The rotation R maximising Σ target·(R rest) over `pairs`.
///
/// Starts from the triad of the primary pair (exact primary direction, best twist about it for
/// the rest) and refines with Müller et al.'s fixed-point iteration. Falls back to `fallback`
/// when the primary pair is degenerate.
fn best_rotation(pairs: &[(Vec3, Vec3)], primary: Option<(Vec3, Vec3)>, fallback: Quat) -> Quat {
    let mut q = match primary {
        Some((rest, target)) => {
            let swung = swing_onto(fallback, rest, target);
            match target.try_normalize() {
                Some(axis) => twist_to_fit(swung, axis, pairs),
                None => swung,
            }
        }
        None => fallback,
    };
    for _ in 0..MAX_ITERATIONS {
        let (torque, alignment) =
            pairs
                .iter()
                .fold((Vec3::ZERO, 0.0f32), |(t, a), (rest, target)| {
                    let turned = q * *rest;
                    (t + turned.cross(*target), a + turned.dot(*target))
                });
        let omega = torque / (alignment.abs() + 1e-9);
        let angle = omega.length();
        if angle.is_nan() || angle <= 1e-7 {
            break;
        }
        q = (Quat::from_axis_angle(omega / angle, angle) * q).normalize();
    }
    q
}

/// `q` turned about `axis` by the angle that best aligns the pairs' rest vectors with targets.
fn twist_to_fit(q: Quat, axis: Vec3, pairs: &[(Vec3, Vec3)]) -> Quat {
    // For a rotation by θ about the axis, Σ target·(R turned) = A cos θ + B sin θ + const, where
    // A sums the in-plane dot products and B the in-plane cross products along the axis.
    let (a, b) = pairs
        .iter()
        .fold((0.0f32, 0.0f32), |(a, b), (rest, target)| {
            let turned = q * *rest;
            let u = turned - axis * turned.dot(axis);
            let v = *target - axis * target.dot(axis);
            (a + u.dot(v), b + axis.dot(u.cross(v)))
        });
    if a.abs() + b.abs() < 1e-12 {
        return q;
    }
    (Quat::from_axis_angle(axis, b.atan2(a)) * q).normalize()
}

/// World rotations of every frame of a clip (for use as hints, or to compare solutions).
pub fn world_rotations(clip: &Clip) -> Vec<RotationHints> {
    (0..clip.frame_count())
        .map(|frame| {
            let mut world = [Quat::IDENTITY; JOINT_COUNT];
            fk::world_rotations(clip.pose(frame), &mut world);
            world
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random_clip(frames: usize, seed: u64) -> Clip {
        use rand::{Rng as _, SeedableRng as _};
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let mut rotations = Vec::new();
        let mut roots = Vec::new();
        for frame in 0..frames {
            roots.push(Vec3::new(0.01 * frame as f32, 0.9, 0.0));
            for _ in 0..JOINT_COUNT {
                let axis = Vec3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                )
                .normalize_or_zero();
                let angle: f32 = rng.random_range(-1.2..1.2);
                rotations.push(Quat::from_axis_angle(axis, angle));
            }
        }
        Clip::new(
            ClipMeta::default(),
            30.0,
            Skeleton::default(),
            roots,
            rotations,
        )
        .unwrap()
    }

    #[test]
    fn exact_positions_and_world_hints_reproduce_the_clip() {
        let clip = random_clip(50, 7);
        let positions = clip.all_joint_positions();
        let hints = world_rotations(&clip);
        let (solved, residual) =
            solve_clip(ClipMeta::default(), 30.0, &positions, Some(&hints)).unwrap();
        assert!(residual.max_m < 1e-5, "{}", residual.summary());
        for (a, b) in solved.local_rotations.iter().zip(&clip.local_rotations) {
            assert!(a.dot(*b).abs() > 0.9999, "{a} vs {b}");
        }
        for (a, b) in solved
            .skeleton
            .bone_lengths_m
            .iter()
            .zip(&clip.skeleton.bone_lengths_m)
        {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
    }

    #[test]
    fn positions_alone_are_reproduced() {
        let clip = random_clip(50, 8);
        let positions = clip.all_joint_positions();
        let (solved, residual) = solve_clip(ClipMeta::default(), 30.0, &positions, None).unwrap();
        assert!(residual.max_m < 1e-5, "{}", residual.summary());
        // Sign continuity: neighbouring frames stay on the same hemisphere.
        for frame in 1..solved.frame_count() {
            for (a, b) in solved.pose(frame).iter().zip(solved.pose(frame - 1)) {
                assert!(a.dot(*b) >= 0.0, "frame {frame}");
            }
        }
    }

    #[test]
    fn bone_lengths_ignore_a_few_bad_frames() {
        let clip = random_clip(40, 9);
        let mut positions = clip.all_joint_positions();
        for frame in [3, 17, 30] {
            positions[frame][Joint::ElbowLeft.index()] += Vec3::new(0.3, -0.2, 0.5);
        }
        let skeleton = estimate_bone_lengths(&positions);
        for joint in Joint::ALL {
            let (a, b) = (
                skeleton.bone_lengths_m[joint.index()],
                clip.skeleton.bone_lengths_m[joint.index()],
            );
            assert!((a - b).abs() < 1e-5, "{joint}: {a} vs {b}");
        }
    }

    #[test]
    fn bad_input_is_an_error() {
        assert_eq!(
            solve_clip(ClipMeta::default(), 30.0, &[], None).unwrap_err(),
            IkError::Empty
        );
        let mut positions = random_clip(2, 1).all_joint_positions();
        positions[1][Joint::Head.index()].y = f32::NAN;
        assert_eq!(
            solve_clip(ClipMeta::default(), 30.0, &positions, None).unwrap_err(),
            IkError::NonFinite {
                frame: 1,
                joint: Joint::Head
            }
        );
    }
}
