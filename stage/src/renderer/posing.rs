//! Dancer poses to GPU data: each dancer is posed and skinned on the CPU
//! (`choreo_core::character`) into vertices in world with its tint applied, a view's vertices go
//! up in one vertex buffer per frame, and each dancer is one indexed draw of its character's
//! triangles. Posing is separate from drawing so a frame's CPU cost (the benchmark's "prepare")
//! is one place.
//!
//! Skinning on the CPU, once per frame, because the vertices are drawn up to three times (the
//! sun's shadow, the mirror, the view) and software rasterisers run vertex shaders on one thread,
//! where fetching four joint matrices per vertex is a gather each (slow on AMD's cores: four
//! dancers cost 0.7–1.0× an empty window's frame there). A dancer's few thousand vertices skin in a
//! fraction of a millisecond.

use choreo_core::character::JointTransform;
use glam::{Mat4, Vec3};

use super::meshes::GpuCharacter;
use crate::DancerPose;
use crate::gpu_types::PosedVertex;

/// One dancer's draw: its character's triangles over its run of posed vertices.
#[derive(Clone, Copy, Debug)]
pub(super) struct DancerDraw {
    /// Index into the renderer's characters.
    pub character: usize,
    /// The dancer's first vertex in the view's vertex buffer.
    pub first_vertex: u32,
}

/// One frame's posed dancers, reused between frames so posing allocates nothing once warm.
#[derive(Default)]
pub(super) struct PosedDancers {
    pub draws: Vec<DancerDraw>,
    /// Every posed dancer's joint positions (for fitting the shadow map), in world (m).
    pub joints_m: Vec<Vec3>,
    /// All dancers' skinned vertices, one run per dancer.
    pub vertices: Vec<PosedVertex>,
    /// Scratch for one dancer.
    world_from_joint: Vec<JointTransform>,
    world_from_model: Vec<Mat4>,
}

impl PosedDancers {
    /// Poses and skins `dancers`. Dancers naming unknown characters, or whose pose fails, are
    /// skipped.
    pub fn pose(&mut self, characters: &[GpuCharacter], dancers: &[DancerPose]) {
        self.draws.clear();
        self.joints_m.clear();
        self.vertices.clear();
        for dancer in dancers {
            let character_index = dancer.character.0 as usize;
            let Some(gpu) = characters.get(character_index) else {
                continue;
            };
            let character = &gpu.character;
            let joints = character.joint_count();
            self.world_from_joint
                .resize(joints, JointTransform::IDENTITY);
            self.world_from_model.resize(joints, Mat4::IDENTITY);
            let posed = character
                .pose_joints(
                    &dancer.skeleton,
                    dancer.root_m,
                    &dancer.local_rotations,
                    &mut self.world_from_joint,
                )
                .and_then(|()| {
                    character.skinning_matrices(&self.world_from_joint, &mut self.world_from_model)
                });
            if posed.is_err() {
                continue;
            }
            self.joints_m
                .extend(self.world_from_joint.iter().map(|j| j.translation));
            self.draws.push(DancerDraw {
                character: character_index,
                first_vertex: self.vertices.len() as u32,
            });
            let tint = Vec3::from_array(dancer.tint);
            let colors = &character.mesh.colors_linear;
            let vertices = &mut self.vertices;
            vertices.reserve(character.mesh.vertex_count());
            character.skin_mesh(&self.world_from_model, |v, position, normal| {
                vertices.push(PosedVertex {
                    position: position.to_array(),
                    normal: normal.to_array(),
                    color: (colors[v] * tint).to_array(),
                });
            });
        }
    }
}
