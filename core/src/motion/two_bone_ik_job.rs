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

/// A two-bone chain measured once (bone lengths, bend plane, current bend) so it can be solved
/// for many targets: a planted foot is solved every frame of its contact against the same
/// recorded leg.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoBoneChain {
    start_m: Vec3,
    mid_m: Vec3,
    end_m: Vec3,
    /// `end_m − mid_m`.
    lower_m: Vec3,
    upper_length_m: f32,
    lower_length_m: f32,
    /// `a² + b²` and `2ab` of the bone lengths (the law of cosines' constant parts). A division,
    /// not a reciprocal's product: at a straight knee the bend's half-angle square root turns one
    /// ulp of its cosine into 10⁻⁴ rad.
    length_sq_sum_m2: f32,
    two_ab_m2: f32,
    /// The bend axis: the chain's plane, or the pole hint's when the chain is straight.
    axis: Vec3,
    /// Cosine and sine of half the current angle at the middle joint between its two bones.
    half_bend_cos_sin: (f32, f32),
}

impl TwoBoneChain {
    /// Measures a chain; `None` if a bone has (nearly) zero length. `pole_hint` is the direction
    /// the middle joint bends towards when the chain is straight, any length.
    pub fn new(start_m: Vec3, mid_m: Vec3, end_m: Vec3, pole_hint: Vec3) -> Option<Self> {
        let upper = mid_m - start_m;
        let lower = end_m - mid_m;
        let a = upper.length();
        let b = lower.length();
        if !(a > 1e-6 && b > 1e-6) {
            return None;
        }
        let to_start = -upper;
        let axis = to_start
            .cross(lower)
            .try_normalize()
            .or_else(|| upper.cross(pole_hint).try_normalize())
            .or_else(|| upper.any_orthonormal_vector().try_normalize())
            .unwrap_or(Vec3::X);
        // Half the bend from its cosine by the half-angle identities (the bend is in [0, π]),
        // without an arccosine and a sine and cosine per chain.
        let cos_bend = (to_start.dot(lower) / (a * b)).clamp(-1.0, 1.0);
        let half_bend_cos = (0.5 * (1.0 + cos_bend)).sqrt();
        let half_bend_sin = (0.5 * (1.0 - cos_bend)).sqrt();
        Some(Self {
            start_m,
            mid_m,
            end_m,
            lower_m: lower,
            upper_length_m: a,
            lower_length_m: b,
            length_sq_sum_m2: a * a + b * b,
            two_ab_m2: 2.0 * a * b,
            axis,
            half_bend_cos_sin: (half_bend_cos, half_bend_sin),
        })
    }

    /// Position of the end joint, metres.
    pub fn end_m(&self) -> Vec3 {
        self.end_m
    }

    /// Solves the chain for a target: bends the middle joint so the start–end distance matches
    /// the target's, then swings the chain about the start joint to point at the target. The
    /// chain never stretches beyond `max_reach_ratio` of its full length (clamped to [0.5, 1]).
    // Inlined so a batch of solves is one tight loop (see `synth::foot_contact::pin_feet`).
    #[inline]
    pub fn solve(&self, target_m: Vec3, max_reach_ratio: f32) -> TwoBoneIkCorrection {
        let Self {
            start_m,
            mid_m,
            lower_m,
            upper_length_m: a,
            lower_length_m: b,
            length_sq_sum_m2,
            two_ab_m2,
            axis,
            half_bend_cos_sin: (cos_b, sin_b),
            ..
        } = *self;
        if !target_m.is_finite() {
            return TwoBoneIkCorrection::NONE;
        }
        let to_target = target_m - start_m;
        let wanted_sq = to_target.length_squared();
        let wanted = wanted_sq.sqrt();
        let min_reach = (a - b).abs() * 1.001;
        let max_reach = (a + b) * max_reach_ratio.clamp(0.5, 1.0);
        // Within a millimetre counts as reached: a straight leg asked to stay straight is fine.
        let reached = (min_reach - 1e-3..=max_reach + 1e-3).contains(&wanted);
        let d = wanted.clamp(min_reach, max_reach);
        // The bend that gives the reach (law of cosines), and the turn from the current bend to
        // it about the bend axis, from half-angle identities (both angles lie in [0, π]).
        let cos_desired = ((length_sq_sum_m2 - d * d) / two_ab_m2).clamp(-1.0, 1.0);
        let cos_d = (0.5 * (1.0 + cos_desired)).sqrt();
        let sin_d = (0.5 * (1.0 - cos_desired)).sqrt();
        let half_turn_sin = sin_d * cos_b - cos_d * sin_b;
        let half_turn_cos = cos_d * cos_b + sin_d * sin_b;
        let mid_rotation = Quat::from_xyzw(
            axis.x * half_turn_sin,
            axis.y * half_turn_sin,
            axis.z * half_turn_sin,
            half_turn_cos,
        );
        let new_end = mid_m + mid_rotation * lower_m;
        TwoBoneIkCorrection {
            start_rotation: rotation_between(new_end - start_m, to_target, wanted_sq),
            mid_rotation,
            reached,
        }
    }
}

/// The shortest rotation turning the direction of `from` into that of `to` (`to_sq` is
/// `|to|²`), identity if either is zero. From the unnormalised vectors, `(from × to,
/// |from| |to| + from · to)` is that rotation scaled, so one square root gives both lengths and
/// one normalisation the quaternion (where normalising each vector first costs three).
fn rotation_between(from: Vec3, to: Vec3, to_sq: f32) -> Quat {
    let lengths = (from.length_squared() * to_sq).sqrt();
    let w = lengths + from.dot(to);
    if w > 1e-6 * lengths {
        let axis = from.cross(to);
        return Quat::from_xyzw(axis.x, axis.y, axis.z, w).normalize();
    }
    // Opposite directions (or a zero vector): any half turn will do.
    match (from.try_normalize(), to.try_normalize()) {
        (Some(from), Some(to)) => Quat::from_rotation_arc(from, to),
        _ => Quat::IDENTITY,
    }
}

impl TwoBoneIkCorrection {
    /// No correction (a degenerate chain or target).
    pub const NONE: Self = Self {
        start_rotation: Quat::IDENTITY,
        mid_rotation: Quat::IDENTITY,
        reached: false,
    };
}

impl TwoBoneIkJob {
    /// Solves the chain (see [`TwoBoneChain::solve`]); a chain with a zero-length bone gets no
    /// correction.
    pub fn run(&self) -> TwoBoneIkCorrection {
        TwoBoneChain::new(self.start_m, self.mid_m, self.end_m, self.pole_hint)
            .map_or(TwoBoneIkCorrection::NONE, |chain| {
                chain.solve(self.target_m, self.max_reach_ratio)
            })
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
        // Products of unit quaternions are unit to a few ulps; each is computed afresh from the
        // unchanged pose, so no error accumulates and none is renormalised.
        local[start.index()] = parent_world.inverse() * start_world;
        local[mid.index()] = start_world.inverse() * mid_world;
        local[end.index()] = mid_world.inverse() * chain_world[2];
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
