//! `#[repr(C)]` data shared with the WGSL shaders, padded to WGSL's uniform and storage layout.
//! `stage/tests/shaders.rs` checks every size against naga's layout of the same-named WGSL struct.

use bytemuck::{Pod, Zeroable};

/// Most spot lights per view (`array<SpotLight, 4>` in `common/frame.wgsl`).
pub const MAX_SPOT_LIGHTS: usize = 4;

/// A cone light (`SpotLight` in `common/frame.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct SpotLight {
    /// xyz: position in world (m); w: range (m).
    pub position_range: [f32; 4],
    /// xyz: unit direction of the cone; w: cosine of the outer half-angle.
    pub direction_cos_outer: [f32; 4],
    /// rgb: linear intensity; w: cosine of the inner half-angle.
    pub color_cos_inner: [f32; 4],
}

/// Per-view frame data (`FrameUniform` in `common/frame.wgsl`); field docs are there.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct FrameUniform {
    pub projection_from_world: [[f32; 4]; 4],
    pub world_from_projection: [[f32; 4]; 4],
    pub light_projection_from_world: [[f32; 4]; 4],
    pub eye_world: [f32; 4],
    pub sun_direction: [f32; 4],
    pub sun_color: [f32; 4],
    pub sky_color: [f32; 4],
    pub ground_color: [f32; 4],
    pub horizon_color: [f32; 4],
    pub floor_a: [f32; 4],
    pub floor_b: [f32; 4],
    pub floor_rect: [f32; 4],
    pub grid: [f32; 4],
    pub params: [f32; 4],
    /// x: width of marker points (m); y, z, w: unused.
    pub markers: [f32; 4],
    pub spots: [SpotLight; MAX_SPOT_LIGHTS],
}

/// A dancer's vertex posed and skinned on the CPU (`VertexIn` of `skinned.wgsl`), in world.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct PosedVertex {
    pub position: [f32; 3],
    /// Scaled by the skinning blend: the shader normalises.
    pub normal: [f32; 3],
    /// Linear RGB, the dancer's tint applied.
    pub color: [f32; 3],
}

impl PosedVertex {
    /// The vertex buffer layout matching `skinned.wgsl`.
    pub const LAYOUT: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
        array_stride: size_of::<Self>() as wgpu::BufferAddress,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x3],
    };
}

/// A set-piece vertex (`VertexIn` of `scenery.wgsl`), in world space.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct SceneryVertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    /// rgb: linear albedo; a: emission in [0, 1] (or opacity for mirror glass).
    pub color: [f32; 4],
}

impl SceneryVertex {
    /// The vertex buffer layout matching `scenery.wgsl`.
    pub const LAYOUT: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
        array_stride: size_of::<Self>() as wgpu::BufferAddress,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4],
    };
}

/// A marker point or line end (`MarkerIn` of `markers.wgsl`), in world space.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuMarker {
    pub position: [f32; 3],
    /// Linear RGB, 8 bits each, alpha unused.
    pub color_rgba8: [u8; 4],
}

impl GpuMarker {
    /// Points: one instance per point, its six corners made in the shader.
    pub const POINT_LAYOUT: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
        array_stride: size_of::<Self>() as wgpu::BufferAddress,
        step_mode: wgpu::VertexStepMode::Instance,
        attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Unorm8x4],
    };
    /// Lines: one vertex per line end.
    pub const LINE_LAYOUT: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
        array_stride: size_of::<Self>() as wgpu::BufferAddress,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Unorm8x4],
    };

    /// A marker's GPU vertex.
    pub fn new(vertex: &crate::MarkerVertex) -> Self {
        let channel = |c: f32| (c.clamp(0.0, 1.0) * 255.0).round() as u8;
        let [r, g, b] = vertex.color;
        Self {
            position: vertex.position_m.to_array(),
            color_rgba8: [channel(r), channel(g), channel(b), 255],
        }
    }
}

// WGSL layout: 16-byte aligned structs, `mat4x4` 64 bytes, `array<SpotLight, 4>` stride 48.
const _: () = assert!(size_of::<SpotLight>() == 48);
const _: () = assert!(size_of::<FrameUniform>() == 3 * 64 + 12 * 16 + 4 * 48);
const _: () = assert!(size_of::<PosedVertex>() == 36);
const _: () = assert!(size_of::<SceneryVertex>() == 40);
const _: () = assert!(size_of::<GpuMarker>() == 16);
