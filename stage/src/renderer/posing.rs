//! Dancer poses to GPU data: each dancer is posed on the CPU (`choreo_core::character`) into
//! skinning matrices and an instance record, dancers sharing a character are grouped into one
//! instanced draw, and a view's matrices and records go up in one storage buffer each per frame.
//! Posing is separate from drawing so a frame's CPU cost (the benchmark's "prepare") is one place.

use choreo_core::character::JointTransform;
use glam::{Mat4, Vec3};

use super::meshes::GpuCharacter;
use crate::DancerPose;
use crate::gpu_types::DancerInstance;

/// A run of dancers sharing one character: one instanced draw.
#[derive(Clone, Copy, Debug)]
pub(super) struct DrawBatch {
    /// Index into the renderer's characters.
    pub character: usize,
    pub first_instance: u32,
    pub instance_count: u32,
}

/// One frame's posed dancers, reused between frames so posing allocates nothing once warm.
#[derive(Default)]
pub(super) struct PosedDancers {
    /// Draws, grouped by character.
    pub batches: Vec<DrawBatch>,
    /// Every posed dancer's joint positions (for fitting the shadow map), in world (m).
    pub joints_m: Vec<Vec3>,
    /// All dancers' skinning matrices, one run per dancer.
    pub matrices: Vec<Mat4>,
    pub instances: Vec<DancerInstance>,
    /// Pose scratch for one dancer.
    world_from_joint: Vec<JointTransform>,
}

impl PosedDancers {
    /// Poses `dancers`, grouped by character. Dancers naming unknown characters, or whose pose
    /// fails, are skipped.
    pub fn pose(&mut self, characters: &[GpuCharacter], dancers: &[DancerPose]) {
        self.matrices.clear();
        self.instances.clear();
        self.batches.clear();
        self.joints_m.clear();
        let mut order: Vec<usize> = (0..dancers.len())
            .filter(|&d| (dancers[d].character.0 as usize) < characters.len())
            .collect();
        order.sort_by_key(|&d| dancers[d].character);
        for &d in &order {
            let dancer = &dancers[d];
            let character_index = dancer.character.0 as usize;
            let character = &characters[character_index].character;
            let joints = character.joint_count();
            self.world_from_joint
                .resize(joints, JointTransform::IDENTITY);
            let offset = self.matrices.len();
            self.matrices.resize(offset + joints, Mat4::IDENTITY);
            let posed = character
                .pose_joints(
                    &dancer.skeleton,
                    dancer.root_m,
                    &dancer.local_rotations,
                    &mut self.world_from_joint,
                )
                .and_then(|()| {
                    character
                        .skinning_matrices(&self.world_from_joint, &mut self.matrices[offset..])
                });
            if posed.is_err() {
                self.matrices.truncate(offset);
                continue;
            }
            self.joints_m
                .extend(self.world_from_joint.iter().map(|j| j.translation));
            let instance = self.instances.len() as u32;
            self.instances.push(DancerInstance {
                tint: [dancer.tint[0], dancer.tint[1], dancer.tint[2], 1.0],
                joint_offset: offset as u32,
                _pad: [0; 3],
            });
            match self.batches.last_mut() {
                Some(batch) if batch.character == character_index => batch.instance_count += 1,
                _ => self.batches.push(DrawBatch {
                    character: character_index,
                    first_instance: instance,
                    instance_count: 1,
                }),
            }
        }
    }
}

/// Per-view storage buffers of skinning matrices and dancer records, grown by doubling.
pub(super) struct DancerBuffers {
    matrices: wgpu::Buffer,
    matrix_capacity: usize,
    instances: wgpu::Buffer,
    instance_capacity: usize,
    pub group: wgpu::BindGroup,
}

impl DancerBuffers {
    pub fn new(
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        matrix_capacity: usize,
        instance_capacity: usize,
    ) -> Self {
        let storage = |label: &str, size: usize| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: size as u64,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let matrices = storage(
            "stage skinning matrices",
            matrix_capacity * size_of::<Mat4>(),
        );
        let instances = storage(
            "stage dancers",
            instance_capacity * size_of::<DancerInstance>(),
        );
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("stage dancers"),
            layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: matrices.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: instances.as_entire_binding(),
                },
            ],
        });
        Self {
            matrices,
            matrix_capacity,
            instances,
            instance_capacity,
            group,
        }
    }

    /// Writes this frame's data, growing the buffers (and rebuilding the bind group) if needed.
    pub fn upload(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        layout: &wgpu::BindGroupLayout,
        posed: &PosedDancers,
    ) {
        let PosedDancers {
            matrices,
            instances,
            ..
        } = posed;
        if matrices.len() > self.matrix_capacity || instances.len() > self.instance_capacity {
            *self = Self::new(
                device,
                layout,
                matrices.len().next_power_of_two().max(self.matrix_capacity),
                instances
                    .len()
                    .next_power_of_two()
                    .max(self.instance_capacity),
            );
        }
        if !matrices.is_empty() {
            queue.write_buffer(&self.matrices, 0, bytemuck::cast_slice(matrices));
            queue.write_buffer(&self.instances, 0, bytemuck::cast_slice(instances));
        }
    }
}
