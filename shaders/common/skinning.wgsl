// Dancers (bind group 1): one joint-matrix array for all dancers of a frame and one record per
// dancer. Mirrors `DancerInstance` in stage/src/gpu_types.rs.

struct DancerInstance {
    // rgb: linear tint multiplied into the character's colours; a: unused.
    tint: vec4<f32>,
    // Index of the dancer's first matrix in `world_from_model`.
    joint_offset: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
};

// `world_from_joint · joint_from_model` at rest, per joint of every dancer.
@group(1) @binding(0) var<storage, read> world_from_model: array<mat4x4<f32>>;
@group(1) @binding(1) var<storage, read> dancers: array<DancerInstance>;

// Linear-blend skinning matrix of one vertex.
fn skinning_matrix(joints: vec4<u32>, weights: vec4<f32>, joint_offset: u32) -> mat4x4<f32> {
    return world_from_model[joint_offset + joints.x] * weights.x
        + world_from_model[joint_offset + joints.y] * weights.y
        + world_from_model[joint_offset + joints.z] * weights.z
        + world_from_model[joint_offset + joints.w] * weights.w;
}
