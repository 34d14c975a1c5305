//! Retargeting canonical poses onto a character's own joints.
//!
//! Each mapped joint gets an alignment rotation, computed once from the rest poses, that turns the
//! character's rest bone onto the canonical T-pose bone; a canonical world rotation is then applied
//! on top (`world_rotation · align · model_from_joint_rest.rotation`). Unmapped joints keep their
//! rest rotation relative to their parent; roots of the joint forest (e.g. an armature bone above
//! the hips) move rigidly with the canonical root.

use glam::{Quat, Vec3};

use super::{CharacterError, CharacterJoint, JointTransform};
use crate::motion::fk;
use crate::skeleton::{JOINT_COUNT, Joint, Skeleton};

/// Precomputed rest-pose data for posing one character.
#[derive(Clone, Debug)]
pub(super) struct Retarget {
    /// Parent of each joint for posing (see [`effective_parents`]).
    parents: Vec<Option<usize>>,
    /// Joints in an order with parents first.
    order: Vec<usize>,
    /// `parent_from_joint` at rest, per joint (roots hold `model_from_joint`).
    parent_from_joint_rest: Vec<JointTransform>,
    /// Rest alignment per joint (identity for unmapped joints).
    align: Vec<Quat>,
    /// The joint driven by the canonical root.
    pivot: usize,
    /// Mean hip-to-ankle distance at rest, in model units.
    leg_length_model: f32,
    /// Standing height at rest, in model units.
    standing_height_model: f32,
    /// Centre of the two hip joints relative to the pivot at rest, in model space.
    hip_centre_from_pivot_model: Vec3,
}

impl Retarget {
    /// `standing_height_model` is the character's height in model units, which is scaled to the
    /// dancer's standing height.
    pub(super) fn new(
        joints: &[CharacterJoint],
        standing_height_model: f32,
    ) -> Result<Self, CharacterError> {
        let find = |canonical: Joint| joints.iter().position(|j| j.canonical == Some(canonical));
        let require =
            |canonical: Joint| find(canonical).ok_or(CharacterError::MissingJoint(canonical));
        let rest = |k: usize| joints[k].model_from_joint_rest;
        let position = |k: usize| rest(k).translation;

        let pivot = require(Joint::SpineBase)?;
        let [hip_left, hip_right, ankle_left, ankle_right] = [
            Joint::HipLeft,
            Joint::HipRight,
            Joint::AnkleLeft,
            Joint::AnkleRight,
        ]
        .map(require);
        let (hip_left, hip_right) = (hip_left?, hip_right?);
        let (ankle_left, ankle_right) = (ankle_left?, ankle_right?);
        let leg_length_model = 0.5
            * (position(hip_left).distance(position(ankle_left))
                + position(hip_right).distance(position(ankle_right)));
        for (what, value) in [
            ("hip-to-ankle length", leg_length_model),
            ("standing height", standing_height_model),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(CharacterError::BadMesh(format!(
                    "{what} is {value} at rest"
                )));
            }
        }
        let hip_centre_from_pivot_model =
            0.5 * (position(hip_left) + position(hip_right)) - position(pivot);

        let effective = effective_parents(joints, find);
        let (parents, order) = match parents_first_order(&effective) {
            Some(order) => (effective, order),
            // Re-parenting made a cycle: pose with the file's hierarchy (already parents first).
            None => (
                joints.iter().map(|j| j.parent).collect(),
                (0..joints.len()).collect(),
            ),
        };
        let parent_from_joint_rest = joints
            .iter()
            .zip(&parents)
            .map(|(joint, parent)| match parent {
                Some(parent) => inverse(rest(*parent)) * joint.model_from_joint_rest,
                None => joint.model_from_joint_rest,
            })
            .collect();

        let mut align = vec![Quat::IDENTITY; joints.len()];
        for &k in &order {
            let Some(canonical) = joints[k].canonical else {
                continue;
            };
            let canonical_direction = canonical.primary_child().map_or(
                Skeleton::rest_direction(canonical),
                Skeleton::rest_direction,
            );
            let tip = canonical
                .primary_child()
                .and_then(find)
                .map(position)
                .or_else(|| children_centre(joints, &parents, k));
            let character_direction = tip.and_then(|tip| (tip - position(k)).try_normalize());
            align[k] = match character_direction {
                Some(direction) => Quat::from_rotation_arc(direction, canonical_direction),
                // An end joint without any child: keep the parent's alignment.
                None => nearest_mapped_ancestor(joints, &parents, k)
                    .map_or(Quat::IDENTITY, |a| align[a]),
            };
        }
        Ok(Self {
            parents,
            order,
            parent_from_joint_rest,
            align,
            pivot,
            leg_length_model,
            standing_height_model,
            hip_centre_from_pivot_model,
        })
    }

    /// Writes `world_from_joint` for every joint; `out` holds at least one entry per joint and
    /// `local_rotations` exactly 21 (the caller checks both).
    pub(super) fn run(
        &self,
        joints: &[CharacterJoint],
        skeleton: &Skeleton,
        root_m: Vec3,
        local_rotations: &[Quat],
        out: &mut [JointTransform],
    ) {
        let mut world_rotations = [Quat::IDENTITY; JOINT_COUNT];
        fk::world_rotations(local_rotations, &mut world_rotations);
        let length = |j: Joint| skeleton.bone_lengths_m[j.index()];
        let canonical_leg_m = 0.5
            * (length(Joint::KneeLeft)
                + length(Joint::AnkleLeft)
                + length(Joint::KneeRight)
                + length(Joint::AnkleRight));
        let world_per_model = skeleton.standing_height_m() / self.standing_height_model;
        // Hip height above the floor scales with leg length, so straight legs still reach it.
        let leg_ratio = self.leg_length_model * world_per_model / canonical_leg_m.max(f32::EPSILON);

        let root_rotation = world_rotations[Joint::ROOT.index()];
        let body_rotation = root_rotation * self.align[self.pivot];
        let canonical_hip_centre_m = root_m
            + root_rotation
                * (0.5 * (skeleton.offset_m(Joint::HipLeft) + skeleton.offset_m(Joint::HipRight)));
        let hip_centre_m = canonical_hip_centre_m.with_y(canonical_hip_centre_m.y * leg_ratio);
        let pivot_m =
            hip_centre_m - body_rotation * (self.hip_centre_from_pivot_model * world_per_model);
        let pivot_rest = joints[self.pivot].model_from_joint_rest.translation;

        for &k in &self.order {
            let joint = &joints[k];
            let rest = joint.model_from_joint_rest;
            let mut world = match self.parents[k] {
                Some(parent) => out[parent] * self.parent_from_joint_rest[k],
                None => JointTransform {
                    translation: pivot_m
                        + body_rotation * ((rest.translation - pivot_rest) * world_per_model),
                    rotation: body_rotation * rest.rotation,
                    scale: rest.scale * world_per_model,
                },
            };
            if let Some(canonical) = joint.canonical {
                world.rotation =
                    (world_rotations[canonical.index()] * self.align[k] * rest.rotation)
                        .normalize();
            }
            out[k] = world;
        }
    }
}

/// Parents for posing: the file's, except that a mapped joint hanging outside its canonical
/// parent's chain (an IK-driven foot under the armature root) is moved under that parent.
fn effective_parents(
    joints: &[CharacterJoint],
    find: impl Fn(Joint) -> Option<usize>,
) -> Vec<Option<usize>> {
    let is_ancestor = |a: usize, k: usize| {
        std::iter::successors(joints[k].parent, |&p| joints[p].parent).any(|p| p == a)
    };
    joints
        .iter()
        .enumerate()
        .map(|(k, joint)| {
            let canonical_parent = joint
                .canonical
                .and_then(|c| std::iter::successors(c.parent(), |j| j.parent()).find_map(&find));
            match canonical_parent {
                Some(a) if a != k && !is_ancestor(a, k) && !is_ancestor(k, a) => Some(a),
                _ => joint.parent,
            }
        })
        .collect()
}

/// Joint indices with every parent before its children, `None` on a cycle.
fn parents_first_order(parents: &[Option<usize>]) -> Option<Vec<usize>> {
    let mut order = Vec::with_capacity(parents.len());
    let mut placed = vec![false; parents.len()];
    while order.len() < parents.len() {
        let before = order.len();
        for k in 0..parents.len() {
            if !placed[k] && parents[k].is_none_or(|p| placed[p]) {
                placed[k] = true;
                order.push(k);
            }
        }
        if order.len() == before {
            return None;
        }
    }
    Some(order)
}

/// The inverse of a uniform-scale rigid transform.
fn inverse(t: JointTransform) -> JointTransform {
    let rotation = t.rotation.inverse();
    let scale = 1.0 / t.scale;
    JointTransform {
        translation: rotation * (-t.translation * scale),
        rotation,
        scale,
    }
}

/// Mean rest position of the joint's direct children, if it has any.
fn children_centre(joints: &[CharacterJoint], parents: &[Option<usize>], k: usize) -> Option<Vec3> {
    let (sum, count) = joints
        .iter()
        .zip(parents)
        .filter(|(_, parent)| **parent == Some(k))
        .map(|(j, _)| j)
        .fold((Vec3::ZERO, 0_u32), |(sum, n), j| {
            (sum + j.model_from_joint_rest.translation, n + 1)
        });
    (count > 0).then(|| sum / count as f32)
}

fn nearest_mapped_ancestor(
    joints: &[CharacterJoint],
    parents: &[Option<usize>],
    k: usize,
) -> Option<usize> {
    std::iter::successors(parents[k], |&p| parents[p]).find(|&p| joints[p].canonical.is_some())
}
