//! The tracker's body model: round capsules on the canonical skeleton's bones, posed by one world
//! rotation per joint.
//!
//! The tracker's own model, deliberately not the studio's mannequin (whose torso sections are
//! elliptical and tapered): a tracker of real dancers cannot know their exact shape either, so
//! the model error is part of what the harness measures.
//!
//! Pose state is the root position and every joint's *world* rotation. A joint's rotation orients
//! the bones to its children; the joint positions follow by forward kinematics with the bone
//! lengths fixed (paper eq. 10 inside the model). Increments are world-frame rotation vectors, so
//! the Jacobian of any body point is a cross product with its lever arm (see [`Pose::levers`]).

use glam::{Quat, Vec3};

use crate::skeleton::{JOINT_COUNT, Joint, JointPositions, Skeleton};

/// Parameters of a pose increment: root translation, then a rotation vector per joint.
pub const PARAMS: usize = 3 + 3 * JOINT_COUNT;

/// The parameter index of joint `j`'s rotation vector.
#[inline]
pub const fn rotation_param(j: usize) -> usize {
    3 + 3 * j
}

/// Bone-length groups estimated while tracking: one per bone, left and right sharing one.
pub const LENGTH_GROUPS: usize = 12;

/// The parameter block of bone lengths follows the pose's.
pub const LENGTH_PARAMS_START: usize = PARAMS;

/// The length group of the bone from `joint`'s parent to `joint` (`None` for the root).
pub const fn length_group(joint: Joint) -> Option<usize> {
    use Joint::*;
    Some(match joint {
        SpineBase => return None,
        SpineMid => 0,
        SpineShoulder => 1,
        Neck => 2,
        Head => 3,
        ShoulderLeft | ShoulderRight => 4,
        ElbowLeft | ElbowRight => 5,
        WristLeft | WristRight => 6,
        HandLeft | HandRight => 7,
        HipLeft | HipRight => 8,
        KneeLeft | KneeRight => 9,
        AnkleLeft | AnkleRight => 10,
        FootLeft | FootRight => 11,
    })
}

/// A skeleton with each length group changed by `delta` metres (kept above 2 cm).
pub fn with_length_steps(skeleton: &Skeleton, delta: &[f64]) -> Skeleton {
    let mut lengths = skeleton.bone_lengths_m;
    for joint in Joint::ALL {
        if let Some(g) = length_group(joint) {
            let l = &mut lengths[joint.index()];
            *l = (*l + delta[g] as f32).max(0.02);
        }
    }
    Skeleton::from_bone_lengths(lengths)
}

/// A round capsule between two joints (a sphere when both are the same joint).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Capsule {
    /// The parent end; the capsule moves with this joint's rotation.
    pub from: Joint,
    pub to: Joint,
    pub radius_m: f32,
}

/// Which limb a joint belongs to, for recovery and reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Limb {
    Torso,
    ArmLeft,
    ArmRight,
    LegLeft,
    LegRight,
}

impl Limb {
    pub const LIMBS: [Self; 4] = [Self::ArmLeft, Self::ArmRight, Self::LegLeft, Self::LegRight];

    /// The joint where the limb hangs from the torso.
    pub const fn base(self) -> Joint {
        match self {
            Self::Torso => Joint::SpineBase,
            Self::ArmLeft => Joint::ShoulderLeft,
            Self::ArmRight => Joint::ShoulderRight,
            Self::LegLeft => Joint::HipLeft,
            Self::LegRight => Joint::HipRight,
        }
    }

    /// The limb a joint belongs to.
    pub const fn of(joint: Joint) -> Self {
        use Joint::*;
        match joint {
            ShoulderLeft | ElbowLeft | WristLeft | HandLeft => Self::ArmLeft,
            ShoulderRight | ElbowRight | WristRight | HandRight => Self::ArmRight,
            HipLeft | KneeLeft | AnkleLeft | FootLeft => Self::LegLeft,
            HipRight | KneeRight | AnkleRight | FootRight => Self::LegRight,
            SpineBase | SpineMid | SpineShoulder | Neck | Head => Self::Torso,
        }
    }

    /// The joints of the limb whose rotations move it (base first).
    pub fn rotating_joints(self) -> [Joint; 3] {
        use Joint::*;
        match self {
            Self::Torso => [SpineBase, SpineMid, SpineShoulder],
            Self::ArmLeft => [ShoulderLeft, ElbowLeft, WristLeft],
            Self::ArmRight => [ShoulderRight, ElbowRight, WristRight],
            Self::LegLeft => [HipLeft, KneeLeft, AnkleLeft],
            Self::LegRight => [HipRight, KneeRight, AnkleRight],
        }
    }
}

/// The tracked body: fixed bone lengths and capsules.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyModel {
    pub skeleton: Skeleton,
    pub capsules: Vec<Capsule>,
}

impl BodyModel {
    /// Capsules sized for this skeleton's stature (radii of a 1.75 m adult, scaled).
    pub fn new(skeleton: Skeleton) -> Self {
        use Joint::*;
        let k = skeleton.standing_height_m() / 1.75;
        let c = |from, to, radius_m: f32| Capsule {
            from,
            to,
            radius_m: radius_m * k,
        };
        let capsules = vec![
            c(SpineBase, SpineMid, 0.125),
            c(SpineMid, SpineShoulder, 0.13),
            c(SpineBase, HipLeft, 0.1),
            c(SpineBase, HipRight, 0.1),
            c(SpineShoulder, ShoulderLeft, 0.07),
            c(SpineShoulder, ShoulderRight, 0.07),
            c(SpineShoulder, Neck, 0.05),
            c(Neck, Head, 0.045),
            c(Head, Head, 0.095),
            c(ShoulderLeft, ElbowLeft, 0.05),
            c(ElbowLeft, WristLeft, 0.04),
            c(WristLeft, HandLeft, 0.04),
            c(ShoulderRight, ElbowRight, 0.05),
            c(ElbowRight, WristRight, 0.04),
            c(WristRight, HandRight, 0.04),
            c(HipLeft, KneeLeft, 0.075),
            c(KneeLeft, AnkleLeft, 0.055),
            c(AnkleLeft, FootLeft, 0.045),
            c(HipRight, KneeRight, 0.075),
            c(KneeRight, AnkleRight, 0.055),
            c(AnkleRight, FootRight, 0.045),
        ];
        Self { skeleton, capsules }
    }
}

/// Where the shoulders face, on the floor (as the search's torso normal).
pub fn torso_facing(joints_m: &JointPositions) -> Option<Vec3> {
    let p = |j: Joint| joints_m[j.index()];
    let mid = p(Joint::SpineMid);
    (p(Joint::ShoulderLeft) - mid)
        .cross(p(Joint::ShoulderRight) - mid)
        .with_y(0.0)
        .try_normalize()
}

/// Root position and world rotations; joint positions follow by forward kinematics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub root_m: Vec3,
    pub world: [Quat; JOINT_COUNT],
}

impl Pose {
    /// The rest T-pose facing +Z with the root at `root_m`.
    pub fn rest(root_m: Vec3) -> Self {
        Self {
            root_m,
            world: [Quat::IDENTITY; JOINT_COUNT],
        }
    }

    /// A pose whose joints are `positions_m` as nearly as the skeleton allows: each joint's world
    /// rotation is the minimal swing from its primary child's rest direction.
    pub fn from_positions(skeleton: &Skeleton, positions_m: &JointPositions) -> Self {
        let mut world = [Quat::IDENTITY; JOINT_COUNT];
        for joint in Joint::ALL {
            if let Some(child) = joint.primary_child() {
                let measured =
                    (positions_m[child.index()] - positions_m[joint.index()]).normalize_or_zero();
                let rest = Skeleton::rest_direction(child);
                if measured != Vec3::ZERO && skeleton.bone_lengths_m[child.index()] > 0.0 {
                    world[joint.index()] = Quat::from_rotation_arc(rest, measured);
                }
            } else if let Some(parent) = joint.parent() {
                world[joint.index()] = world[parent.index()];
            }
        }
        Self {
            root_m: positions_m[Joint::ROOT.index()],
            world,
        }
    }

    /// The pose of `posture_m` (joint positions in any frame and of any body size, as the
    /// motion database holds them) turned so its torso faces `facing` on the floor, with its root
    /// at `root_m`; `None` when the posture has no torso to face with.
    pub fn from_posture_facing(
        skeleton: &Skeleton,
        posture_m: &JointPositions,
        facing: Vec3,
        root_m: Vec3,
    ) -> Option<Self> {
        let own = torso_facing(posture_m)?;
        // Facing +Z first, so the hips' rest frame (which a pose from positions keeps) is right,
        // then turned to `facing`.
        let to_rest = Quat::from_rotation_arc(own, Vec3::Z);
        let own_root_m = posture_m[Joint::ROOT.index()];
        let upright: JointPositions =
            std::array::from_fn(|j| to_rest * (posture_m[j] - own_root_m));
        let mut start = Self::from_positions(skeleton, &upright);
        start.root_m = Vec3::ZERO;
        let mut start = start.turned(Quat::from_rotation_arc(
            Vec3::Z,
            facing.with_y(0.0).try_normalize()?,
        ));
        start.root_m = root_m;
        Some(start)
    }

    /// The pose turned by `yaw` about its root.
    pub fn turned(&self, yaw: Quat) -> Self {
        let mut out = *self;
        for w in &mut out.world {
            *w = (yaw * *w).normalize();
        }
        out
    }

    /// World joint positions with this skeleton's bone lengths.
    pub fn positions(&self, skeleton: &Skeleton) -> JointPositions {
        let mut positions = [Vec3::ZERO; JOINT_COUNT];
        for joint in Joint::ALL {
            let j = joint.index();
            positions[j] = match joint.parent() {
                Some(parent) => {
                    positions[parent.index()]
                        + self.world[parent.index()] * skeleton.offset_m(joint)
                }
                None => self.root_m,
            };
        }
        positions
    }

    /// Applies an increment: `delta[0..3]` moves the root, `delta[rotation_param(j)..+3]` rotates
    /// joint `j` in the world frame. Rotations are re-normalised so they stay unit.
    pub fn apply(&mut self, delta: &[f64]) {
        self.root_m += Vec3::new(delta[0] as f32, delta[1] as f32, delta[2] as f32);
        for j in 0..JOINT_COUNT {
            let i = rotation_param(j);
            let omega = Vec3::new(delta[i] as f32, delta[i + 1] as f32, delta[i + 2] as f32);
            if omega != Vec3::ZERO {
                self.world[j] = (Quat::from_scaled_axis(omega) * self.world[j]).normalize();
            }
        }
    }

    /// The lever arms of a body point: for every joint whose rotation moves the point, the vector
    /// from that joint to where its rotation acts on the point. A point `q` attached to the bone
    /// `from → to` at `q` moves by `ω × lever` when joint `j` turns by `ω`, and by `t` when the
    /// root translates by `t`.
    ///
    /// Calls `visit(joint, lever)` for the joint `from` (lever `q − p_from`) and each strict
    /// ancestor `a` of `from` (lever: `a`'s bone toward `from`).
    pub fn levers(
        positions_m: &JointPositions,
        from: Joint,
        q: Vec3,
        mut visit: impl FnMut(usize, Vec3),
    ) {
        visit(from.index(), q - positions_m[from.index()]);
        let mut child = from;
        while let Some(parent) = child.parent() {
            visit(
                parent.index(),
                positions_m[child.index()] - positions_m[parent.index()],
            );
            child = parent;
        }
    }
}

/// The closest point to `x` on the segment `a → b` and its parameter in [0, 1].
#[inline]
pub fn closest_on_segment(a: Vec3, b: Vec3, x: Vec3) -> (Vec3, f32) {
    let ab = b - a;
    let length_sq = ab.length_squared();
    if length_sq < 1e-12 {
        return (a, 0.0);
    }
    let t = ((x - a).dot(ab) / length_sq).clamp(0.0, 1.0);
    (a + ab * t, t)
}

/// Signed distance from `x` to the capsule's surface (negative inside), the closest axis point,
/// and the outward direction.
#[inline]
pub fn capsule_distance(
    positions_m: &JointPositions,
    capsule: &Capsule,
    x: Vec3,
) -> (f32, Vec3, Vec3) {
    let (q, _) = closest_on_segment(
        positions_m[capsule.from.index()],
        positions_m[capsule.to.index()],
        x,
    );
    let to_x = x - q;
    let length = to_x.length();
    let normal = if length > 1e-9 {
        to_x / length
    } else {
        Vec3::Y
    };
    (length - capsule.radius_m, q, normal)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lever_arms_give_the_derivative_of_a_body_point() {
        let skeleton = Skeleton::default();
        let mut pose = Pose::rest(Vec3::new(0.1, 1.0, 0.2));
        pose.world[Joint::ShoulderLeft.index()] = Quat::from_rotation_z(0.7);
        pose.world[Joint::ElbowLeft.index()] = Quat::from_rotation_y(-0.4);
        let p = pose.positions(&skeleton);
        // A point on the forearm, 30 % of the way from elbow to wrist.
        let (a, b) = (p[Joint::ElbowLeft.index()], p[Joint::WristLeft.index()]);
        let q = a.lerp(b, 0.3);
        let mut levers = Vec::new();
        Pose::levers(&p, Joint::ElbowLeft, q, |j, lever| levers.push((j, lever)));
        assert_eq!(
            levers.len(),
            5,
            "elbow, shoulder, spine shoulder, spine mid, spine base"
        );
        for (j, lever) in levers {
            for axis in [Vec3::X, Vec3::Y, Vec3::Z] {
                let h = 1e-3;
                let mut moved = pose;
                let mut delta = vec![0.0; PARAMS];
                for k in 0..3 {
                    delta[rotation_param(j) + k] = f64::from(axis[k] * h);
                }
                moved.apply(&delta);
                let pm = moved.positions(&skeleton);
                let qm = pm[Joint::ElbowLeft.index()].lerp(pm[Joint::WristLeft.index()], 0.3);
                let numeric = (qm - q) / h;
                let analytic = axis.cross(lever);
                assert!(
                    (numeric - analytic).length() < 2e-3,
                    "joint {j} axis {axis}: {numeric} vs {analytic}"
                );
            }
        }
    }

    #[test]
    fn from_positions_reproduces_a_pose_with_the_same_bones() {
        let skeleton = Skeleton::default();
        let mut pose = Pose::rest(Vec3::new(0.0, 0.95, 0.0));
        pose.world[Joint::HipLeft.index()] = Quat::from_rotation_x(-0.8);
        pose.world[Joint::ShoulderRight.index()] = Quat::from_rotation_y(0.9);
        let positions = pose.positions(&skeleton);
        let again = Pose::from_positions(&skeleton, &positions).positions(&skeleton);
        for j in 0..JOINT_COUNT {
            assert!(positions[j].distance(again[j]) < 1e-4, "joint {j}");
        }
    }
}
