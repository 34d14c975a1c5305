// Per-view frame data shared by every stage shader (bind group 0).
// Mirrors `FrameUniform` and `SpotLight` in stage/src/gpu_types.rs.

struct SpotLight {
    // xyz: position in world (m); w: range (m).
    position_range: vec4<f32>,
    // xyz: unit direction the cone points along; w: cosine of the outer half-angle.
    direction_cos_outer: vec4<f32>,
    // rgb: linear intensity; w: cosine of the inner half-angle.
    color_cos_inner: vec4<f32>,
};

struct FrameUniform {
    // Includes the mirror reflection in a mirror pass; lighting uses unreflected positions.
    projection_from_world: mat4x4<f32>,
    world_from_projection: mat4x4<f32>,
    light_projection_from_world: mat4x4<f32>,
    // xyz: camera position (reflected in a mirror pass).
    eye_world: vec4<f32>,
    // xyz: unit direction towards the sun; w: shadow strength in [0, 1].
    sun_direction: vec4<f32>,
    // rgb: linear sun intensity; w: exposure.
    sun_color: vec4<f32>,
    // Hemisphere ambient from above (rgb) and below (rgb).
    sky_color: vec4<f32>,
    ground_color: vec4<f32>,
    // rgb: horizon and fog colour; w: fog density per metre.
    horizon_color: vec4<f32>,
    // rgb: floor colour A; w: floor pattern (0 stage boards, 1 maple strips, 2 vinyl).
    floor_a: vec4<f32>,
    // rgb: floor colour B; w: board width (m).
    floor_b: vec4<f32>,
    // Floor rectangle in world x/z: min x, min z, max x, max z (m).
    floor_rect: vec4<f32>,
    // x: grid spacing (m); y: grid line opacity; z: floor gloss; w: number of spot lights.
    grid: vec4<f32>,
    // x: brightness of the sun's disc in the sky (0 indoors); y: 1 to encode sRGB in the shader
    // (non-sRGB target), else 0; z, w: floor cells along x and z.
    params: vec4<f32>,
    // x: width of marker points (m); y, z, w: unused.
    markers: vec4<f32>,
    spots: array<SpotLight, 4>,
};

@group(0) @binding(0) var<uniform> frame: FrameUniform;
@group(0) @binding(1) var shadow_map: texture_depth_2d;
@group(0) @binding(2) var shadow_sampler: sampler_comparison;
