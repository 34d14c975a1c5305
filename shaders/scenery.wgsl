// Static set pieces of a virtual stage (walls, curtains, truss, seats) and the studio's mirror glass.
#include "common/lighting.wgsl"

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    // rgb: linear albedo; a: emission (0 = lit surface, 1 = light source).
    @location(2) color: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world_pos: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = frame.clip_from_world * vec4<f32>(v.position, 1.0);
    out.world_pos = v.position;
    out.normal = v.normal;
    out.color = v.color;
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    let lit = shade(in.color.rgb, in.normal, in.world_pos, 0.1);
    let radiance = mix(lit, in.color.rgb * 4.0, in.color.a);
    return vec4<f32>(finish(radiance, in.world_pos), 1.0);
}

// Mirror glass over the reflected scene: a faint tint and the lights' highlights, mostly clear.
@fragment
fn fs_glass(in: VertexOut) -> @location(0) vec4<f32> {
    let lit = shade(in.color.rgb, in.normal, in.world_pos, 1.0);
    return vec4<f32>(finish(lit, in.world_pos), in.color.a);
}
