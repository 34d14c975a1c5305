//! Meshes on the GPU: characters' triangles and stage presets' set geometry, uploaded once when
//! registered (they never change afterwards, so they are shared by every view). Characters'
//! vertices are skinned on the CPU each frame (`posing`).

use choreo_core::character::SkinnedCharacter;
use glam::Vec3;
use wgpu::util::DeviceExt as _;

use crate::scenery::{Look, Scenery};

/// Index and vertex buffers of one triangle list.
pub(super) struct GpuMesh {
    pub vertices: wgpu::Buffer,
    pub indices: wgpu::Buffer,
    pub index_count: u32,
}

/// A character's triangles on the GPU with the data to pose and skin it.
pub(super) struct GpuCharacter {
    pub character: SkinnedCharacter,
    /// `character.mesh.indices` on the GPU.
    pub indices: wgpu::Buffer,
}

/// A stage preset's geometry on the GPU.
pub(super) struct GpuScenery {
    pub look: Look,
    pub opaque: GpuMesh,
    pub glass: Option<GpuMesh>,
    /// The glass's vertices in world (m): the reflection is drawn only inside their screen box.
    pub glass_corners_m: Vec<Vec3>,
}

impl GpuCharacter {
    pub fn upload(device: &wgpu::Device, character: SkinnedCharacter) -> Self {
        let label = format!("character {}", character.name);
        Self {
            indices: index_buffer(device, &label, &character.mesh.indices),
            character,
        }
    }
}

impl GpuScenery {
    pub fn upload(device: &wgpu::Device, scenery: Scenery) -> Self {
        let opaque = GpuMesh::upload(
            device,
            "stage set",
            &scenery.opaque.vertices,
            &scenery.opaque.indices,
        );
        let glass = (!scenery.glass.indices.is_empty()).then(|| {
            GpuMesh::upload(
                device,
                "stage mirror glass",
                &scenery.glass.vertices,
                &scenery.glass.indices,
            )
        });
        Self {
            look: scenery.look,
            opaque,
            glass,
            glass_corners_m: scenery
                .glass
                .vertices
                .iter()
                .map(|v| Vec3::from_array(v.position))
                .collect(),
        }
    }
}

impl GpuMesh {
    fn upload<V: bytemuck::Pod>(
        device: &wgpu::Device,
        label: &str,
        vertices: &[V],
        indices: &[u32],
    ) -> Self {
        Self {
            vertices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytemuck::cast_slice(vertices),
                usage: wgpu::BufferUsages::VERTEX,
            }),
            indices: index_buffer(device, label, indices),
            index_count: indices.len() as u32,
        }
    }

    /// Binds the mesh and draws `instances` of it.
    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>, instances: std::ops::Range<u32>) {
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..self.index_count, 0, instances);
    }
}

fn index_buffer(device: &wgpu::Device, label: &str, indices: &[u32]) -> wgpu::Buffer {
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents: bytemuck::cast_slice(indices),
        usage: wgpu::BufferUsages::INDEX,
    })
}
