// Skinned characters, lit per pixel: the main pass and the sun's shadow pass.
#include "common/lighting.wgsl"
#include "common/skinning.wgsl"

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec3<f32>,
    @location(3) joints: vec4<u32>,
    @location(4) weights: vec4<f32>,
    @builtin(instance_index) dancer: u32,
};

struct VertexOut {
    @builtin(position) position: vec4<f32>,
    @location(0) world_pos: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec3<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    let dancer = dancers[v.dancer];
    let m = skinning_matrix(v.joints, v.weights, dancer.joint_offset);
    let world = m * vec4<f32>(v.position, 1.0);
    var out: VertexOut;
    out.position = frame.projection_from_world * world;
    out.world_pos = world.xyz;
    // Joint transforms have uniform scale, so the matrix itself carries normals.
    out.normal = (m * vec4<f32>(v.normal, 0.0)).xyz;
    out.color = v.color * dancer.tint.rgb;
    return out;
}

@vertex
fn vs_shadow(v: VertexIn) -> @builtin(position) vec4<f32> {
    let dancer = dancers[v.dancer];
    let m = skinning_matrix(v.joints, v.weights, dancer.joint_offset);
    return frame.light_projection_from_world * (m * vec4<f32>(v.position, 1.0));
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
