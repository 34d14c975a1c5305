// Static set pieces of a virtual stage (walls, curtains, truss, seats), lit per vertex, and the
// studio's mirror glass.
#include "common/lighting.wgsl"

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    // rgb: linear albedo; a: emission (0 = lit surface, 1 = light source), or the glass opacity.
    @location(2) color: vec4<f32>,
};

struct VertexOut {
    @builtin(position) position: vec4<f32>,
    @location(0) color: vec4<f32>,
    // Lit colour before fog and tone mapping.
    @location(1) radiance: vec3<f32>,
    @location(2) fog: f32,
};

fn lit_vertex(v: VertexIn, gloss: f32) -> VertexOut {
    var out: VertexOut;
    out.position = frame.projection_from_world * vec4<f32>(v.position, 1.0);
    out.color = v.color;
    // The set receives no dancer shadows: they fall on the floor.
    let lit = radiance(v.color.rgb, irradiance(v.normal, v.position, gloss), 1.0);
    out.radiance = mix(lit, v.color.rgb * 4.0, v.color.a);
    out.fog = fog_amount(v.position);
    return out;
}

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    return lit_vertex(v, 0.1);
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    return vec4<f32>(finish(in.radiance, in.fog), 1.0);
}

// Mirror glass over the reflected scene: a faint tint and the lights' highlights, mostly clear.
@vertex
fn vs_glass(v: VertexIn) -> VertexOut {
    var glass = v;
    glass.color.a = 0.0;
    var out = lit_vertex(glass, 1.0);
    out.color = v.color;
    return out;
}

@fragment
fn fs_glass(in: VertexOut) -> @location(0) vec4<f32> {
    return vec4<f32>(finish(in.radiance, in.fog), in.color.a);
}
