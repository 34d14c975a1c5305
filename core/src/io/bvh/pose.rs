//! Forward kinematics of a source skeleton as the file describes it: world positions and
//! rotations of every joint in one frame, in file units.
//!
//! A position channel, on any joint, is that joint's local translation and replaces the matching
//! component of its OFFSET (as Blender and MotionBuilder read them); rotation channels are in
//! degrees, composed in file order.

use glam::{Quat, Vec3};

use super::parse::{BvhFile, BvhJoint};

/// A joint's local translation and rotation in one frame's channel values.
pub(crate) fn local_transform(joint: &BvhJoint, values: &[f32]) -> (Vec3, Quat) {
    let mut translation = joint.offset;
    let mut rotation = Quat::IDENTITY;
    for (k, channel) in joint.channels.iter().enumerate() {
        let value = values.get(joint.first_channel + k).copied().unwrap_or(0.0);
        let axis = channel.axis();
        if channel.is_rotation() {
            rotation *= Quat::from_axis_angle(axis, value.to_radians());
        } else {
            translation += axis * (value - translation.dot(axis));
        }
    }
    (translation, rotation)
}

/// Source FK of one frame's channel values.
pub(crate) fn source_pose(
    file: &BvhFile,
    values: &[f32],
    positions: &mut [Vec3],
    rotations: &mut [Quat],
) {
    for (j, joint) in file.joints.iter().enumerate() {
        let (translation, local) = local_transform(joint, values);
        let (parent_position, parent_rotation) = match joint.parent {
            Some(p) => (positions[p], rotations[p]),
            None => (Vec3::ZERO, Quat::IDENTITY),
        };
        positions[j] = parent_position + parent_rotation * translation;
        rotations[j] = (parent_rotation * local).normalize();
    }
}

/// One frame posed by the file, as (world positions, world rotations).
pub(crate) fn frame_pose(file: &BvhFile, frame: usize) -> (Vec<Vec3>, Vec<Quat>) {
    let mut positions = vec![Vec3::ZERO; file.joints.len()];
    let mut rotations = vec![Quat::IDENTITY; file.joints.len()];
    source_pose(
        file,
        file.frame(frame).unwrap_or(&[]),
        &mut positions,
        &mut rotations,
    );
    (positions, rotations)
}

/// The rest pose: every rotation channel at zero and the root's channels too, and the position
/// channels of `frame` below the root, so bone lengths come from the channels where a joint has
/// them (with no position channel a joint sits at its OFFSET, as in every frame).
pub(crate) fn rest_pose(file: &BvhFile, frame: usize) -> (Vec<Vec3>, Vec<Quat>) {
    let mut values = file.frame(frame).map_or_else(Vec::new, <[f32]>::to_vec);
    values.resize(file.channel_count(), 0.0);
    for joint in &file.joints {
        for (k, channel) in joint.channels.iter().enumerate() {
            if channel.is_rotation() || joint.parent.is_none() {
                values[joint.first_channel + k] = 0.0;
            }
        }
    }
    let mut positions = vec![Vec3::ZERO; file.joints.len()];
    let mut rotations = vec![Quat::IDENTITY; file.joints.len()];
    source_pose(file, &values, &mut positions, &mut rotations);
    (positions, rotations)
}
