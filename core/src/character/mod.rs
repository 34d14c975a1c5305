//! Characters: skinned meshes driven by the canonical skeleton (pure data, no GPU).
//!
//! A [`SkinnedCharacter`] is a triangle mesh in its own `model` space (Y up, facing +Z, the body's left
//! on +X, in the file's units), a joint hierarchy with its rest pose, and a retarget that maps
//! canonical local rotations onto those joints. Two kinds exist: the project's own
//! [`mannequin`](mannequin::mannequin), built from any [`Skeleton`](crate::skeleton::Skeleton),
//! and skinned glTF characters ([`gltf_character::load`]).
//!
//! Posing is two caller-owned passes that never allocate: [`SkinnedCharacter::pose_joints`] (canonical
//! pose → `world_from_joint` for every character joint) and [`SkinnedCharacter::skinning_matrices`]
//! (`world_from_joint · joint_from_model` at rest, which [`SkinnedCharacter::skin_mesh`] blends per
//! vertex).

pub mod gltf_character;
pub mod mannequin;
mod retarget;

use glam::{Mat4, Quat, Vec3};

use crate::skeleton::{JOINT_COUNT, Joint, Skeleton};
use retarget::Retarget;

/// Most joint influences per vertex (as in glTF's `JOINTS_0`/`WEIGHTS_0`).
pub const INFLUENCES_PER_VERTEX: usize = 4;

/// Why a character can't be built, loaded or posed.
#[derive(Debug, thiserror::Error)]
pub enum CharacterError {
    #[error("{path}: reading glTF: {source}")]
    Gltf {
        path: String,
        #[source]
        source: gltf::Error,
    },
    #[error("{path}: {what}")]
    Invalid { path: String, what: String },
    #[error("mesh: {0}")]
    BadMesh(String),
    #[error("joint {joint}: parent {parent} does not come before it")]
    ParentOrder { joint: usize, parent: usize },
    #[error("no character joint maps to the canonical {0} joint, needed to retarget")]
    MissingJoint(Joint),
    #[error("output holds {got} joints, the character has {needed}")]
    OutputTooShort { needed: usize, got: usize },
    #[error("pose has {got} local rotations, expected {JOINT_COUNT}")]
    PoseLength { got: usize },
}

/// A rigid transform with uniform scale: `translation · rotation · scale`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointTransform {
    pub translation: Vec3,
    pub rotation: Quat,
    pub scale: f32,
}

impl JointTransform {
    /// The identity transform.
    pub const IDENTITY: Self = Self {
        translation: Vec3::ZERO,
        rotation: Quat::IDENTITY,
        scale: 1.0,
    };

    /// Splits an affine matrix, averaging a slightly non-uniform scale (exporters leave
    /// 0.9999999-style noise).
    pub fn from_mat4(m: Mat4) -> Self {
        let (scale, rotation, translation) = m.to_scale_rotation_translation();
        Self {
            translation,
            rotation: rotation.normalize(),
            scale: (scale.x + scale.y + scale.z) / 3.0,
        }
    }

    /// The matrix of this transform.
    pub fn to_mat4(self) -> Mat4 {
        Mat4::from_scale_rotation_translation(
            Vec3::splat(self.scale),
            self.rotation,
            self.translation,
        )
    }
}

impl std::ops::Mul for JointTransform {
    type Output = Self;

    /// `parent_from_a · a_from_b = parent_from_b`, applied right to left.
    fn mul(self, child: Self) -> Self {
        Self {
            translation: self.translation + self.rotation * (self.scale * child.translation),
            rotation: self.rotation * child.rotation,
            scale: self.scale * child.scale,
        }
    }
}

/// One joint of a character.
#[derive(Clone, Debug, PartialEq)]
pub struct CharacterJoint {
    /// The name in the source file (canonical names for the mannequin).
    pub name: String,
    /// Index of the parent joint in [`SkinnedCharacter::joints`]; parents come first. `None` for roots.
    pub parent: Option<usize>,
    /// `model_from_joint` in the rest pose.
    pub model_from_joint_rest: JointTransform,
    /// The canonical joint whose rotation drives this one; `None` keeps the rest rotation relative
    /// to the parent (fingers, collarbones, helper bones).
    pub canonical: Option<Joint>,
}

/// A triangle mesh in the character's model space at rest, with up to four joint influences per
/// vertex.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SkinnedMesh {
    /// Vertex positions in model space at rest.
    pub positions: Vec<Vec3>,
    /// Unit vertex normals in model space at rest.
    pub normals: Vec<Vec3>,
    /// Linear RGB base colour per vertex, in [0, 1]; the renderer multiplies a dancer tint.
    pub colors_linear: Vec<Vec3>,
    /// Indices into [`SkinnedCharacter::joints`], one set per vertex.
    pub joint_indices: Vec<[u16; INFLUENCES_PER_VERTEX]>,
    /// Weights of `joint_indices`, summing to 1 per vertex.
    pub joint_weights: Vec<[f32; INFLUENCES_PER_VERTEX]>,
    /// Triangle list, counter-clockwise seen from outside.
    pub indices: Vec<u32>,
}

impl SkinnedMesh {
    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// Checks that the arrays agree, indices and joint indices are in range, values are finite
    /// and weights sum to 1.
    pub fn validate(&self, joint_count: usize) -> Result<(), CharacterError> {
        let n = self.positions.len();
        let bad = |what: String| Err(CharacterError::BadMesh(what));
        for (name, len) in [
            ("normals", self.normals.len()),
            ("colors", self.colors_linear.len()),
            ("joint indices", self.joint_indices.len()),
            ("joint weights", self.joint_weights.len()),
        ] {
            if len != n {
                return bad(format!("{n} positions but {len} {name}"));
            }
        }
        if !self.indices.len().is_multiple_of(3) {
            return bad(format!(
                "{} indices is not a triangle list",
                self.indices.len()
            ));
        }
        if let Some(i) = self.indices.iter().position(|&i| i as usize >= n) {
            return bad(format!(
                "index {i} is {}, past {n} vertices",
                self.indices[i]
            ));
        }
        for v in 0..n {
            if !self.positions[v].is_finite() || !self.normals[v].is_finite() {
                return bad(format!("vertex {v}: non-finite position or normal"));
            }
            let sum: f32 = self.joint_weights[v].iter().sum();
            if (sum - 1.0).abs() > 1e-3
                || self.joint_weights[v]
                    .iter()
                    .any(|w| !(0.0..=1.0).contains(w))
            {
                return bad(format!(
                    "vertex {v}: weights {:?} do not sum to 1",
                    self.joint_weights[v]
                ));
            }
            if let Some(j) = self.joint_indices[v]
                .iter()
                .find(|&&j| j as usize >= joint_count)
            {
                return bad(format!("vertex {v}: joint {j} past {joint_count} joints"));
            }
        }
        Ok(())
    }

    /// Appends `other`, shifting its indices.
    pub fn append(&mut self, other: &Self) {
        let base = self.positions.len() as u32;
        self.positions.extend_from_slice(&other.positions);
        self.normals.extend_from_slice(&other.normals);
        self.colors_linear.extend_from_slice(&other.colors_linear);
        self.joint_indices.extend_from_slice(&other.joint_indices);
        self.joint_weights.extend_from_slice(&other.joint_weights);
        self.indices.extend(other.indices.iter().map(|i| i + base));
    }

    /// Axis-aligned bounds `(min, max)` of the rest positions; zero for an empty mesh.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        if self.positions.is_empty() {
            return (Vec3::ZERO, Vec3::ZERO);
        }
        self.positions
            .iter()
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &p| {
                (lo.min(p), hi.max(p))
            })
    }
}

/// A skinned character that the canonical skeleton can drive.
#[derive(Clone, Debug)]
pub struct SkinnedCharacter {
    /// Display name ("Mannequin", the glTF file stem).
    pub name: String,
    /// The mesh in model space at rest.
    pub mesh: SkinnedMesh,
    /// Joints, parents first.
    pub joints: Vec<CharacterJoint>,
    /// `joint_from_model` at rest (the glTF inverse bind matrices), one per joint.
    joint_from_model_rest: Vec<Mat4>,
    retarget: Retarget,
}

impl SkinnedCharacter {
    /// Builds a character, checking the mesh and hierarchy and preparing the retarget. The
    /// canonical SpineBase, hips and ankles must each be mapped to a joint.
    /// `standing_height_model` (model units, usually the mesh's rest height) is what gets scaled
    /// to a dancer's [`Skeleton::standing_height_m`].
    pub fn new(
        name: impl Into<String>,
        mesh: SkinnedMesh,
        joints: Vec<CharacterJoint>,
        standing_height_model: f32,
    ) -> Result<Self, CharacterError> {
        mesh.validate(joints.len())?;
        for (k, joint) in joints.iter().enumerate() {
            if let Some(parent) = joint.parent
                && parent >= k
            {
                return Err(CharacterError::ParentOrder { joint: k, parent });
            }
        }
        let joint_from_model_rest = joints
            .iter()
            .map(|j| j.model_from_joint_rest.to_mat4().inverse())
            .collect();
        let retarget = Retarget::new(&joints, standing_height_model)?;
        Ok(Self {
            name: name.into(),
            mesh,
            joints,
            joint_from_model_rest,
            retarget,
        })
    }

    /// Number of joints.
    pub fn joint_count(&self) -> usize {
        self.joints.len()
    }

    /// `joint_from_model` at rest per joint: glTF's inverse bind matrices.
    pub fn inverse_bind_matrices(&self) -> &[Mat4] {
        &self.joint_from_model_rest
    }

    /// The index of the joint with this name.
    pub fn joint_named(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// The index of the joint driven by this canonical joint.
    pub fn joint_for(&self, canonical: Joint) -> Option<usize> {
        self.joints
            .iter()
            .position(|j| j.canonical == Some(canonical))
    }

    /// Poses the character from a canonical pose: `world_from_joint` for every joint.
    ///
    /// The character is scaled uniformly to `skeleton`'s standing height, its hip centre is placed
    /// over the canonical one (at a height scaled by the ratio of leg lengths, so feet stay on the
    /// floor), and each mapped joint takes the canonical world
    /// rotation on top of its rest-pose alignment (so the rest T-pose shows the character in a
    /// T-pose). `root_m` is the canonical SpineBase in world space; `local_rotations` holds the
    /// 21 canonical local rotations.
    pub fn pose_joints(
        &self,
        skeleton: &Skeleton,
        root_m: Vec3,
        local_rotations: &[Quat],
        out_world_from_joint: &mut [JointTransform],
    ) -> Result<(), CharacterError> {
        if local_rotations.len() != JOINT_COUNT {
            return Err(CharacterError::PoseLength {
                got: local_rotations.len(),
            });
        }
        if out_world_from_joint.len() < self.joints.len() {
            return Err(CharacterError::OutputTooShort {
                needed: self.joints.len(),
                got: out_world_from_joint.len(),
            });
        }
        self.retarget.run(
            &self.joints,
            skeleton,
            root_m,
            local_rotations,
            out_world_from_joint,
        );
        Ok(())
    }

    /// Skinning matrices `world_from_joint · joint_from_model_rest`, which take a rest vertex
    /// of [`SkinnedCharacter::mesh`] to world space.
    pub fn skinning_matrices(
        &self,
        world_from_joint: &[JointTransform],
        out_world_from_model: &mut [Mat4],
    ) -> Result<(), CharacterError> {
        let needed = self.joints.len();
        let got = world_from_joint.len().min(out_world_from_model.len());
        if got < needed {
            return Err(CharacterError::OutputTooShort { needed, got });
        }
        for ((out, joint), rest) in out_world_from_model
            .iter_mut()
            .zip(world_from_joint)
            .zip(&self.joint_from_model_rest)
        {
            *out = joint.to_mat4() * *rest;
        }
        Ok(())
    }

    /// A rest vertex skinned on the CPU with matrices from [`SkinnedCharacter::skinning_matrices`]
    /// (tests, picking, exports).
    pub fn skin_vertex(&self, vertex: usize, world_from_model: &[Mat4]) -> Vec3 {
        self.blended_matrix(vertex, world_from_model)
            .transform_point3(self.mesh.positions[vertex])
    }

    /// The whole mesh skinned on the CPU with matrices from
    /// [`SkinnedCharacter::skinning_matrices`]: `visit(vertex, position, normal)` in world for
    /// each vertex in order. Normals keep the joints' uniform scale (normalise before use).
    pub fn skin_mesh(&self, world_from_model: &[Mat4], mut visit: impl FnMut(usize, Vec3, Vec3)) {
        for (v, (p, n)) in self
            .mesh
            .positions
            .iter()
            .zip(&self.mesh.normals)
            .enumerate()
        {
            let m = self.blended_matrix(v, world_from_model);
            visit(v, m.transform_point3(*p), m.transform_vector3(*n));
        }
    }

    /// Linear-blend skinning: the vertex's joints' matrices weighted by its weights.
    fn blended_matrix(&self, vertex: usize, world_from_model: &[Mat4]) -> Mat4 {
        let joints = self.mesh.joint_indices[vertex];
        let weights = self.mesh.joint_weights[vertex];
        joints.iter().zip(weights).fold(Mat4::ZERO, |m, (&j, w)| {
            m + world_from_model[j as usize] * w
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joint_transform_composes_like_matrices() {
        let a = JointTransform {
            translation: Vec3::new(1.0, 2.0, 3.0),
            rotation: Quat::from_rotation_y(0.7),
            scale: 2.0,
        };
        let b = JointTransform {
            translation: Vec3::new(-0.5, 0.1, 0.4),
            rotation: Quat::from_rotation_x(-0.3),
            scale: 0.5,
        };
        let m = a.to_mat4() * b.to_mat4();
        let c = (a * b).to_mat4();
        assert!(m.abs_diff_eq(c, 1e-5), "{m} vs {c}");
        let round = JointTransform::from_mat4(m);
        assert!(round.to_mat4().abs_diff_eq(m, 1e-5));
    }
}
