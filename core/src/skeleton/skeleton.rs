//! Bone lengths over the fixed canonical hierarchy, and the rest pose they define.

use glam::Vec3;
use serde::{Deserialize, Serialize};

use super::joint::{JOINT_COUNT, Joint};

/// Stature divided by the Head-joint-to-ankle-joint chain of the canonical skeleton.
///
/// The Head joint sits at the centre of the head and the ankle joint about 7 cm above the floor,
/// so the chain misses the crown and the ankle height; in adult anthropometric tables that chain is
/// about 90 % of stature.
pub const STATURE_PER_HEAD_ANKLE_CHAIN: f32 = 1.107;

/// A skeleton: the canonical 21-joint hierarchy with this body's bone lengths.
///
/// The rest pose is a T-pose in model space: Y up, facing +Z, the body's left on +X. Every bone
/// points along a fixed canonical direction ([`Skeleton::rest_direction`]); only lengths vary
/// between bodies, so local rotations of any two clips mean the same thing and can be blended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Skeleton {
    /// Length of the bone from each joint's parent to the joint, in metres; 0 for the root.
    pub bone_lengths_m: [f32; JOINT_COUNT],
}

impl Default for Skeleton {
    /// An adult of about 1.75 m.
    fn default() -> Self {
        use Joint::*;
        let mut bone_lengths_m = [0.0; JOINT_COUNT];
        for joint in Joint::ALL {
            bone_lengths_m[joint.index()] = match joint {
                SpineBase => 0.0,
                SpineMid => 0.22,
                SpineShoulder => 0.24,
                Neck => 0.06,
                Head => 0.14,
                ShoulderLeft | ShoulderRight => 0.17,
                ElbowLeft | ElbowRight => 0.28,
                WristLeft | WristRight => 0.25,
                HandLeft | HandRight => 0.08,
                HipLeft | HipRight => 0.12,
                KneeLeft | KneeRight => 0.42,
                AnkleLeft | AnkleRight => 0.41,
                FootLeft | FootRight => 0.13,
            };
        }
        Self { bone_lengths_m }
    }
}

impl Skeleton {
    /// A skeleton with these bone lengths (metres, indexed by joint; the root's is ignored).
    pub fn from_bone_lengths(mut bone_lengths_m: [f32; JOINT_COUNT]) -> Self {
        bone_lengths_m[Joint::ROOT.index()] = 0.0;
        Self { bone_lengths_m }
    }

    /// Unit direction of the bone from `joint`'s parent to `joint` in the rest pose (model space).
    pub fn rest_direction(joint: Joint) -> Vec3 {
        use Joint::*;
        match joint {
            SpineBase => Vec3::ZERO,
            SpineMid | SpineShoulder | Neck | Head => Vec3::Y,
            ShoulderLeft | ElbowLeft | WristLeft | HandLeft => Vec3::X,
            ShoulderRight | ElbowRight | WristRight | HandRight => Vec3::NEG_X,
            HipLeft => Vec3::new(0.6, -0.8, 0.0),
            HipRight => Vec3::new(-0.6, -0.8, 0.0),
            KneeLeft | AnkleLeft | KneeRight | AnkleRight => Vec3::NEG_Y,
            FootLeft | FootRight => Vec3::Z,
        }
    }

    /// Offset of `joint` from its parent in the parent's frame at rest, in metres.
    #[inline]
    pub fn offset_m(&self, joint: Joint) -> Vec3 {
        Self::rest_direction(joint) * self.bone_lengths_m[joint.index()]
    }

    /// All rest offsets, indexed by joint.
    pub fn offsets_m(&self) -> [Vec3; JOINT_COUNT] {
        Joint::ALL.map(|j| self.offset_m(j))
    }

    /// Joint positions of the rest T-pose in model space with the root at the origin.
    pub fn rest_positions_m(&self) -> [Vec3; JOINT_COUNT] {
        let mut positions = [Vec3::ZERO; JOINT_COUNT];
        for joint in Joint::ALL {
            if let Some(parent) = joint.parent() {
                positions[joint.index()] = positions[parent.index()] + self.offset_m(joint);
            }
        }
        positions
    }

    /// Estimated standing height in metres, from the Head-to-ankle chain (legs averaged).
    pub fn standing_height_m(&self) -> f32 {
        use Joint::*;
        let l = |j: Joint| self.bone_lengths_m[j.index()];
        let hip_drop = 0.5
            * (l(HipLeft) * -Self::rest_direction(HipLeft).y
                + l(HipRight) * -Self::rest_direction(HipRight).y);
        let leg = 0.5 * (l(KneeLeft) + l(AnkleLeft) + l(KneeRight) + l(AnkleRight));
        let trunk = l(SpineMid) + l(SpineShoulder) + l(Neck) + l(Head);
        (leg + hip_drop + trunk) * STATURE_PER_HEAD_ANKLE_CHAIN
    }

    /// Bone lengths measured in one posture (distances between each joint and its parent).
    pub fn measure(positions_m: &[Vec3; JOINT_COUNT]) -> Self {
        let mut bone_lengths_m = [0.0; JOINT_COUNT];
        for joint in Joint::ALL {
            if let Some(parent) = joint.parent() {
                bone_lengths_m[joint.index()] =
                    positions_m[joint.index()].distance(positions_m[parent.index()]);
            }
        }
        Self { bone_lengths_m }
    }

    /// This skeleton uniformly scaled.
    #[must_use]
    pub fn scaled(&self, factor: f32) -> Self {
        Self {
            bone_lengths_m: self.bone_lengths_m.map(|l| l * factor),
        }
    }

    /// Sum of all bone lengths, a size measure used to normalise errors.
    pub fn total_bone_length_m(&self) -> f32 {
        self.bone_lengths_m.iter().sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_adult_is_plausible() {
        let skeleton = Skeleton::default();
        let height = skeleton.standing_height_m();
        assert!((1.65..1.85).contains(&height), "height {height}");
        let rest = skeleton.rest_positions_m();
        // Facing +Z with Y up: the left hand is on +X, the head above the root, feet below.
        assert!(rest[Joint::HandLeft.index()].x > 0.5);
        assert!(rest[Joint::HandRight.index()].x < -0.5);
        assert!(rest[Joint::Head.index()].y > 0.6);
        assert!(rest[Joint::FootLeft.index()].z > 0.1);
        assert!((skeleton.scaled(0.5).standing_height_m() - 0.5 * height).abs() < 1e-5);
        for joint in Joint::ALL {
            let d = Skeleton::rest_direction(joint);
            assert!(
                joint == Joint::ROOT || (d.length() - 1.0).abs() < 1e-6,
                "{joint}"
            );
        }
    }
}
