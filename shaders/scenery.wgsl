// Static set pieces of a virtual stage (walls, curtains, truss, seats), lit per vertex, and the
// studio's mirror glass over the reflection image.
#include "common/lighting.wgsl"

// The mirror's reflection (bind group 1 of the glass), covering the whole view at reduced
// resolution; an sRGB image, so samples come back linear.
@group(1) @binding(0) var reflection: texture_2d<f32>;
@group(1) @binding(1) var reflection_sampler: sampler;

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

struct GlassOut {
    @builtin(position) position: vec4<f32>,
    // The glass's own lit colour before fog and tone mapping, and its opacity.
    @location(0) radiance: vec3<f32>,
    @location(1) opacity: f32,
    @location(2) fog: f32,
    // Clip-space position, for where the pixel lies in the reflection image.
    @location(3) clip: vec4<f32>,
};

// Mirror glass over the reflection: a faint tint and the lights' highlights, mostly clear.
@vertex
fn vs_glass(v: VertexIn) -> GlassOut {
    var glass = v;
    glass.color.a = 0.0;
    let lit = lit_vertex(glass, 1.0);
    var out: GlassOut;
    out.position = lit.position;
    out.radiance = lit.radiance;
    out.opacity = v.color.a;
    out.fog = lit.fog;
    out.clip = lit.position;
    return out;
}

@fragment
fn fs_glass(in: GlassOut) -> @location(0) vec4<f32> {
    let ndc = in.clip.xy / in.clip.w;
    let uv = vec2<f32>(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5);
    let reflected = textureSampleLevel(reflection, reflection_sampler, uv, 0.0).rgb;
    // Blended in linear light, whatever the target's encoding.
    let glass = mix(reflected, tone_map(in.radiance, in.fog), in.opacity);
    return vec4<f32>(encode_for_target(glass), 1.0);
}
