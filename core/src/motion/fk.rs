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

/// The world position of one joint: [`positions`] along the joint's ancestors only, with the
/// same operations in the same order, so it equals `positions(..)[joint]` exactly (foot contact
/// detection reads two ankles of every frame of a clip, not 21 joints).
pub fn joint_position(skeleton: &Skeleton, root_m: Vec3, local: &[Quat], joint: Joint) -> Vec3 {
    debug_assert_eq!(local.len(), JOINT_COUNT, "one rotation per joint");
    // Ancestors from the joint up to the root; the hierarchy is at most this deep.
    let mut chain = [joint; JOINT_COUNT];
    let mut depth = 1;
    while let Some(parent) = chain[depth - 1].parent() {
        chain[depth] = parent;
        depth += 1;
    }
    let mut position_m = root_m;
    let mut world = local[chain[depth - 1].index()];
    for (k, &child) in chain[..depth - 1].iter().rev().enumerate() {
        position_m += world * skeleton.offset_m(child);
        if k + 2 < depth {
            world *= local[child.index()];
        }
    }
    position_m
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

    #[test]
    fn one_joint_equals_the_full_pass_exactly() {
        let skeleton = Skeleton::default();
        let local: Vec<Quat> = (0..JOINT_COUNT)
            .map(|j| Quat::from_euler(glam::EulerRot::YXZ, 0.3 * j as f32, 0.2, -0.1 * j as f32))
            .collect();
        let root_m = Vec3::new(0.4, 0.9, -1.2);
        let mut p = [Vec3::ZERO; JOINT_COUNT];
        positions(&skeleton, root_m, &local, &mut p);
        for joint in Joint::ALL {
            assert_eq!(
                joint_position(&skeleton, root_m, &local, joint),
                p[joint.index()],
                "{joint}"
            );
        }
    }
}
