// Lighting shared by the floor, the set and the dancers: a shadowed sun, hemisphere ambient, up
// to four spot lights, distance fog and a filmic tone curve. The floor and the set evaluate
// `irradiance` per vertex (software rasterisers pay per pixel); dancers per pixel.
#include "common/frame.wgsl"
#include "common/srgb.wgsl"

// Light arriving at a surface, split so the sun's share can be shadowed per pixel.
struct Irradiance {
    // Ambient plus spot lights, linear RGB.
    unshadowed: vec3<f32>,
    // The sun's diffuse share before shadowing.
    sun: vec3<f32>,
    // Highlights of the sun and the spots, added on top of the albedo.
    specular: vec3<f32>,
};

// Light at `world_pos` on a surface facing `normal_in`; `gloss` in [0, 1] scales highlights.
fn irradiance(normal_in: vec3<f32>, world_pos: vec3<f32>, gloss: f32) -> Irradiance {
    let n = normalize(normal_in);
    let to_eye = normalize(frame.eye_world.xyz - world_pos);
    let sun = frame.sun_direction.xyz;
    var out: Irradiance;
    out.unshadowed = mix(frame.ground_color.rgb, frame.sky_color.rgb, n.y * 0.5 + 0.5);
    out.sun = frame.sun_color.rgb * max(dot(n, sun), 0.0);
    out.specular = frame.sun_color.rgb * (pow(max(dot(n, normalize(sun + to_eye)), 0.0), 48.0) * gloss);

    let spot_count = u32(frame.grid.w);
    for (var i = 0u; i < spot_count; i = i + 1u) {
        let spot = frame.spots[i];
        let offset = spot.position_range.xyz - world_pos;
        let distance = length(offset);
        let l = offset / max(distance, 1e-4);
        let cone = smoothstep(spot.direction_cos_outer.w, spot.color_cos_inner.w, dot(-l, spot.direction_cos_outer.xyz));
        let falloff = clamp(1.0 - distance / spot.position_range.w, 0.0, 1.0);
        let strength = cone * falloff * falloff;
        out.unshadowed += spot.color_cos_inner.rgb * (max(dot(n, l), 0.0) * strength);
        out.specular += spot.color_cos_inner.rgb * (pow(max(dot(n, normalize(l + to_eye)), 0.0), 48.0) * gloss * strength);
    }
    return out;
}

// Position in the sun's normalised device coordinates (NDC; orthographic, so it interpolates
// linearly across triangles).
// Offsetting along the normal keeps surfaces from shadowing themselves (acne).
fn sun_ndc(world_pos: vec3<f32>, normal: vec3<f32>) -> vec3<f32> {
    return (frame.light_projection_from_world * vec4<f32>(world_pos + normal * 0.03, 1.0)).xyz;
}

// Fraction of sunlight reaching a point at `ndc` in the sun's NDC (1 = lit), from one bilinear
// (2×2 PCF) tap of the shadow map, weighted by the frame's shadow strength.
fn sun_visibility(ndc: vec3<f32>) -> f32 {
    let uv = vec2<f32>(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5);
    if (any(uv < vec2<f32>(0.0)) || any(uv > vec2<f32>(1.0)) || ndc.z > 1.0) {
        return 1.0;
    }
    let lit = textureSampleCompareLevel(shadow_map, shadow_sampler, uv, ndc.z - 0.0015);
    return mix(1.0, lit, frame.sun_direction.w);
}

// Linear radiance of a surface with `albedo` under `light`, the sun `visibility` in [0, 1].
fn radiance(albedo: vec3<f32>, light: Irradiance, visibility: f32) -> vec3<f32> {
    return albedo * (light.unshadowed + light.sun * visibility) + light.specular * (0.25 + 0.75 * visibility);
}

// How much of the horizon colour the air between the eye and `world_pos` adds, in [0, 1].
fn fog_amount(world_pos: vec3<f32>) -> f32 {
    let density = frame.horizon_color.w;
    if (density <= 0.0) {
        return 0.0;
    }
    return 1.0 - exp(-density * length(world_pos - frame.eye_world.xyz));
}

// Fog, exposure and tone mapping: linear radiance → the colour written to the target.
fn finish(radiance: vec3<f32>, fog: f32) -> vec3<f32> {
    return encode_for_target(tone_map(radiance, fog));
}

// Fog, exposure and tone mapping: linear radiance → linear display colour in [0, 1].
fn tone_map(radiance: vec3<f32>, fog: f32) -> vec3<f32> {
    let x = mix(radiance, frame.horizon_color.rgb, fog) * frame.sun_color.w;
    // Narkowicz's ACES fit.
    return clamp((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), vec3<f32>(0.0), vec3<f32>(1.0));
}

// sRGB-encodes for a non-sRGB target (egui's preference); an sRGB target encodes in hardware.
fn encode_for_target(c: vec3<f32>) -> vec3<f32> {
    if (frame.params.y < 0.5) {
        return c;
    }
    return srgb_encode(c);
}
