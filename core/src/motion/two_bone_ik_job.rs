//! Analytic two-bone IK (after ozz-animation's `ik_two_bone_job`): rotate the start and middle
//! joints of a chain (hip–knee–ankle, shoulder–elbow–wrist) so that its end reaches a target.
//!
//! Inputs and outputs are in one common space (usually `world`). The job returns world-space
//! corrections; [`TwoBoneIkJob::apply`] turns them into new local rotations of a pose.

use glam::{Quat, Vec3};

use crate::skeleton::Joint;

/// One two-bone IK problem.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoBoneIkJob {
    /// Position of the start joint (e.g. HipLeft), metres.
    pub start_m: Vec3,
    /// Position of the middle joint (e.g. KneeLeft), metres.
    pub mid_m: Vec3,
    /// Position of the end joint (e.g. AnkleLeft), metres.
    pub end_m: Vec3,
    /// Where the end joint should go, metres.
    pub target_m: Vec3,
    /// The direction the middle joint bends towards when the chain is straight (the knee's
    /// forward), any length.
    pub pole_hint: Vec3,
    /// Never stretch the chain beyond this fraction of its full length, so the middle joint does
    /// not snap straight (0.999 keeps a little bend).
    pub max_reach_ratio: f32,
}

/// The rotations that solve a [`TwoBoneIkJob`], in the job's space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoBoneIkCorrection {
    /// Rotates the whole chain about the start joint (applied last).
    pub start_rotation: Quat,
    /// Rotates the lower bone about the middle joint (applied first).
    pub mid_rotation: Quat,
    /// Whether the target was within reach (otherwise the end points at it as far as it goes).
    pub reached: bool,
}

impl TwoBoneIkJob {
    /// Solves the chain: bends the middle joint so the start–end distance matches the target's,
    /// then swings the chain about the start joint to point at the target.
    pub fn run(&self) -> TwoBoneIkCorrection {
        let Self {
            start_m,
            mid_m,
            end_m,
            target_m,
            pole_hint,
            max_reach_ratio,
        } = *self;
        let upper = mid_m - start_m;
        let lower = end_m - mid_m;
        let a = upper.length();
        let b = lower.length();
        let identity = TwoBoneIkCorrection {
            start_rotation: Quat::IDENTITY,
            mid_rotation: Quat::IDENTITY,
            reached: false,
        };
        if !(a > 1e-6 && b > 1e-6 && target_m.is_finite()) {
            return identity;
        }
        let wanted = (target_m - start_m).length();
        let min_reach = (a - b).abs() * 1.001;
        let max_reach = (a + b) * max_reach_ratio.clamp(0.5, 1.0);
        // Within a millimetre counts as reached: a straight leg asked to stay straight is fine.
        let reached = (min_reach - 1e-3..=max_reach + 1e-3).contains(&wanted);
        let d = wanted.clamp(min_reach, max_reach);

        // Bend axis: the chain's plane, or the pole hint's when the chain is straight.
        let to_start = -upper;
        let axis = to_start
            .cross(lower)
            .try_normalize()
            .or_else(|| upper.cross(pole_hint).try_normalize())
            .or_else(|| upper.any_orthonormal_vector().try_normalize())
            .unwrap_or(Vec3::X);
        let current = to_start.angle_between(lower);
        let desired = ((a * a + b * b - d * d) / (2.0 * a * b))
            .clamp(-1.0, 1.0)
            .acos();
        let mid_rotation = Quat::from_axis_angle(axis, desired - current);
        let new_end = mid_m + mid_rotation * lower;
        let start_rotation = match (
            (new_end - start_m).try_normalize(),
            (target_m - start_m).try_normalize(),
        ) {
            (Some(from), Some(to)) => Quat::from_rotation_arc(from, to),
            _ => Quat::IDENTITY,
        };
        TwoBoneIkCorrection {
            start_rotation,
            mid_rotation,
            reached,
        }
    }

    /// Applies a correction to a pose's local rotations. `parent_world` is the world rotation of
    /// the start joint's parent and `chain_world` those of the three chain joints before the
    /// correction. The start and middle joints turn, and the end joint keeps its world rotation
    /// (a planted foot stays flat).
    pub fn apply(
        correction: &TwoBoneIkCorrection,
        chain: [Joint; 3],
        parent_world: Quat,
        chain_world: [Quat; 3],
        local: &mut [Quat],
    ) {
        let [start, mid, end] = chain;
        let start_world = correction.start_rotation * chain_world[0];
        let mid_world = correction.start_rotation * correction.mid_rotation * chain_world[1];
        local[start.index()] = (parent_world.inverse() * start_world).normalize();
        local[mid.index()] = (start_world.inverse() * mid_world).normalize();
        local[end.index()] = (mid_world.inverse() * chain_world[2]).normalize();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::fk;
    use crate::skeleton::{JOINT_COUNT, Skeleton};

    #[test]
    fn leg_reaches_targets_and_keeps_the_foot_orientation() {
        let skeleton = Skeleton::default();
        let mut local = [Quat::IDENTITY; JOINT_COUNT];
        // A slightly bent knee, so the bend plane is defined.
        local[Joint::KneeLeft.index()] = Quat::from_rotation_x(0.3);
        local[Joint::HipLeft.index()] = Quat::from_rotation_x(-0.15);
        let root = Vec3::new(0.0, 0.95, 0.0);
        let chain = [Joint::HipLeft, Joint::KneeLeft, Joint::AnkleLeft];
        for target_offset in [
            Vec3::new(0.0, 0.1, 0.05),
            Vec3::new(0.1, 0.08, -0.1),
            Vec3::new(-0.05, 0.25, 0.2),
        ] {
            let mut positions = [Vec3::ZERO; JOINT_COUNT];
            let mut world = [Quat::IDENTITY; JOINT_COUNT];
            fk::positions_and_rotations(&skeleton, root, &local, &mut positions, &mut world);
            let p = |j: Joint| positions[j.index()];
            let target = p(Joint::AnkleLeft) + target_offset;
            let job = TwoBoneIkJob {
                start_m: p(Joint::HipLeft),
                mid_m: p(Joint::KneeLeft),
                end_m: p(Joint::AnkleLeft),
                target_m: target,
                pole_hint: Vec3::Z,
                max_reach_ratio: 0.999,
            };
            let correction = job.run();
            assert!(correction.reached, "{target_offset}");
            let mut solved = local;
            let chain_world = chain.map(|j| world[j.index()]);
            TwoBoneIkJob::apply(
                &correction,
                chain,
                world[Joint::SpineBase.index()],
                chain_world,
                &mut solved,
            );
            let mut after = [Vec3::ZERO; JOINT_COUNT];
            let mut world_after = [Quat::IDENTITY; JOINT_COUNT];
            fk::positions_and_rotations(&skeleton, root, &solved, &mut after, &mut world_after);
            let miss = (after[Joint::AnkleLeft.index()] - target).length();
            assert!(miss < 1e-4, "missed by {miss} m for {target_offset}");
            let foot_turn = world_after[Joint::AnkleLeft.index()]
                .angle_between(world[Joint::AnkleLeft.index()]);
            assert!(foot_turn < 1e-3, "{foot_turn}");
            // The knee still bends forwards (+Z), as knees do.
            let knee = after[Joint::KneeLeft.index()];
            let line = (after[Joint::AnkleLeft.index()] - after[Joint::HipLeft.index()])
                .normalize_or_zero();
            let off_line = (knee - after[Joint::HipLeft.index()]).reject_from(line);
            assert!(off_line.z > 0.0, "{off_line}");
        }
    }

    #[test]
    fn out_of_reach_points_the_chain_at_the_target() {
        let job = TwoBoneIkJob {
            start_m: Vec3::ZERO,
            mid_m: Vec3::new(0.0, -0.4, 0.05),
            end_m: Vec3::new(0.0, -0.8, 0.0),
            target_m: Vec3::new(2.0, -2.0, 0.0),
            pole_hint: Vec3::Z,
            max_reach_ratio: 0.999,
        };
        let correction = job.run();
        assert!(!correction.reached);
        let end = job.mid_m + correction.mid_rotation * (job.end_m - job.mid_m);
        let end = correction.start_rotation * end;
        let direction = end.normalize_or_zero();
        assert!(direction.dot(Vec3::new(1.0, -1.0, 0.0).normalize_or_zero()) > 0.9999);
    }
}
