//! Mirror images of motion: reflected across the world plane x = 0 (the stage's centre line),
//! with left and right swapped so every joint keeps its name. A reflection `M = diag(−1, 1, 1)`
//! turns a rotation `R` into `M·R·M`; for a unit quaternion that keeps x and w and negates y and
//! z, and forward kinematics of the mirrored rotations on the side-swapped skeleton gives the
//! mirrored joint positions.

use glam::{Quat, Vec3};

use super::Clip;
use crate::skeleton::{JOINT_COUNT, Joint, JointPositions, Skeleton};

/// A point reflected across the stage's centre line (x → −x).
pub fn mirror_point(point_m: Vec3) -> Vec3 {
    Vec3::new(-point_m.x, point_m.y, point_m.z)
}

/// A local rotation reflected across the x = 0 plane: `M·R·M` with `M = diag(−1, 1, 1)`.
pub fn mirror_rotation(rotation: Quat) -> Quat {
    Quat::from_xyzw(rotation.x, -rotation.y, -rotation.z, rotation.w)
}

/// Joint positions mirrored: reflected, and left and right swapped so the labels stay true.
pub fn mirror_joints(positions_m: &JointPositions) -> JointPositions {
    let mut mirrored = *positions_m;
    for joint in Joint::ALL {
        mirrored[joint.index()] = mirror_point(positions_m[joint.mirrored().index()]);
    }
    mirrored
}

/// A skeleton with left and right bone lengths swapped.
pub fn mirror_skeleton(skeleton: &Skeleton) -> Skeleton {
    let mut mirrored = skeleton.clone();
    for joint in Joint::ALL {
        mirrored.bone_lengths_m[joint.index()] = skeleton.bone_lengths_m[joint.mirrored().index()];
    }
    mirrored
}

/// The mirror image of a clip: each joint takes its mirror joint's reflected rotation, the root
/// path is reflected and the skeleton's sides are swapped, so forward kinematics of the result
/// equals the mirrored joint positions of the original.
pub fn mirror_clip(clip: &Clip) -> Clip {
    let mut mirrored = clip.clone();
    mirrored.skeleton = mirror_skeleton(&clip.skeleton);
    for root in &mut mirrored.root_positions_m {
        *root = mirror_point(*root);
    }
    for (target, source) in mirrored
        .local_rotations
        .chunks_exact_mut(JOINT_COUNT)
        .zip(clip.local_rotations.chunks_exact(JOINT_COUNT))
    {
        for joint in Joint::ALL {
            target[joint.index()] = mirror_rotation(source[joint.mirrored().index()]);
        }
    }
    mirrored
}
