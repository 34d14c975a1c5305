// Dancers, skinned on the CPU (their vertices arrive in world) and lit per pixel: the main pass,
// the mirror's reflection and the sun's shadow pass.
#include "common/lighting.wgsl"

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec3<f32>,
};

struct VertexOut {
    @builtin(position) position: vec4<f32>,
    @location(0) world_pos: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec3<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.position = frame.projection_from_world * vec4<f32>(v.position, 1.0);
    out.world_pos = v.position;
    out.normal = v.normal;
    out.color = v.color;
    return out;
}

@vertex
fn vs_shadow(v: VertexIn) -> @builtin(position) vec4<f32> {
    return frame.light_projection_from_world * vec4<f32>(v.position, 1.0);
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    let n = normalize(in.normal);
    let light = irradiance(n, in.world_pos, 0.35);
    let visibility = sun_visibility(sun_ndc(in.world_pos, n));
    return vec4<f32>(finish(radiance(in.color, light, visibility), fog_amount(in.world_pos)), 1.0);
}

// Dancers in the mirror, seen small through tinted glass: neither highlights nor shadows show
// there, and each costs per pixel on software rasterisers.
@fragment
fn fs_reflected(in: VertexOut) -> @location(0) vec4<f32> {
    let light = irradiance(in.normal, in.world_pos, 0.0);
    return vec4<f32>(finish(radiance(in.color, light, 1.0), fog_amount(in.world_pos)), 1.0);
}
