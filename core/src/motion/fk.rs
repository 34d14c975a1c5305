//! Forward kinematics: local rotations → world rotations and joint positions, one pass parents first.

use glam::{Quat, Vec3};

use crate::skeleton::{JOINT_COUNT, Joint, Skeleton};

/// World rotations of all joints from local ones (`local[j]` relative to the parent's frame).
pub fn world_rotations(local: &[Quat], out_world: &mut [Quat; JOINT_COUNT]) {
    debug_assert_eq!(local.len(), JOINT_COUNT, "one rotation per joint");
    for joint in Joint::ALL {
        let j = joint.index();
        out_world[j] = match joint.parent() {
            Some(parent) => out_world[parent.index()] * local[j],
            None => local[j],
        };
    }
}

/// World joint positions from a root position and local rotations.
///
/// A joint's rest offset is expressed in its parent's frame (as in BVH), so it is rotated by the
/// parent's world rotation.
pub fn positions(
    skeleton: &Skeleton,
    root_m: Vec3,
    local: &[Quat],
    out_positions_m: &mut [Vec3; JOINT_COUNT],
) {
    let mut world = [Quat::IDENTITY; JOINT_COUNT];
    positions_and_rotations(skeleton, root_m, local, out_positions_m, &mut world);
}

/// World joint positions and world rotations in one pass.
pub fn positions_and_rotations(
    skeleton: &Skeleton,
    root_m: Vec3,
    local: &[Quat],
    out_positions_m: &mut [Vec3; JOINT_COUNT],
    out_world: &mut [Quat; JOINT_COUNT],
) {
    world_rotations(local, out_world);
    for joint in Joint::ALL {
        let j = joint.index();
        out_positions_m[j] = match joint.parent() {
            Some(parent) => {
                out_positions_m[parent.index()]
                    + out_world[parent.index()] * skeleton.offset_m(joint)
            }
            None => root_m,
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identity_pose_is_rest_pose_and_rotation_moves_children() {
        let skeleton = Skeleton::default();
        let local = [Quat::IDENTITY; JOINT_COUNT];
        let mut p = [Vec3::ZERO; JOINT_COUNT];
        positions(&skeleton, Vec3::new(1.0, 1.0, 0.0), &local, &mut p);
        let rest = skeleton.rest_positions_m();
        for j in 0..JOINT_COUNT {
            assert!((p[j] - Vec3::new(1.0, 1.0, 0.0) - rest[j]).length() < 1e-6);
        }
        // Raise the left arm by rotating the shoulder 90° about +Z: the hand goes up.
        let mut local = local;
        local[Joint::ShoulderLeft.index()] = Quat::from_rotation_z(std::f32::consts::FRAC_PI_2);
        positions(&skeleton, Vec3::ZERO, &local, &mut p);
        let arm = p[Joint::HandLeft.index()] - p[Joint::ShoulderLeft.index()];
        assert!(arm.x.abs() < 1e-5 && arm.y > 0.6, "{arm}");
    }
}
