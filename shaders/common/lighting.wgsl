// Lighting shared by the floor, the scenery and the dancers: a shadowed sun, hemisphere ambient,
// up to four spot lights, distance fog and a filmic tone curve.
#include "common/frame.wgsl"

// Fraction of sunlight reaching `world_pos` (1 = lit), from the sun's shadow map.
fn sun_visibility(world_pos: vec3<f32>, normal: vec3<f32>) -> f32 {
    // Offsetting along the normal keeps surfaces from shadowing themselves (acne).
    let clip = frame.light_clip_from_world * vec4<f32>(world_pos + normal * 0.03, 1.0);
    let ndc = clip.xyz / clip.w;
    let uv = vec2<f32>(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5);
    if (any(uv < vec2<f32>(0.0)) || any(uv > vec2<f32>(1.0)) || ndc.z > 1.0) {
        return 1.0;
    }
    // Four bilinear comparison taps: a 4×4 texel soft edge.
    let texel = 1.0 / vec2<f32>(textureDimensions(shadow_map));
    let depth = ndc.z - 0.0015;
    var lit = 0.0;
    lit += textureSampleCompareLevel(shadow_map, shadow_sampler, uv + vec2<f32>(-1.0, -1.0) * texel, depth);
    lit += textureSampleCompareLevel(shadow_map, shadow_sampler, uv + vec2<f32>(1.0, -1.0) * texel, depth);
    lit += textureSampleCompareLevel(shadow_map, shadow_sampler, uv + vec2<f32>(-1.0, 1.0) * texel, depth);
    lit += textureSampleCompareLevel(shadow_map, shadow_sampler, uv + vec2<f32>(1.0, 1.0) * texel, depth);
    return lit * 0.25;
}

// Linear radiance of a surface with `albedo` (linear RGB) lit by the frame's lights.
// `gloss` in [0, 1] scales a Blinn-Phong highlight.
fn shade(albedo: vec3<f32>, normal_in: vec3<f32>, world_pos: vec3<f32>, gloss: f32) -> vec3<f32> {
    let n = normalize(normal_in);
    let to_eye = normalize(frame.eye_world.xyz - world_pos);
    let sun = frame.sun_direction.xyz;
    let shadow = mix(1.0, sun_visibility(world_pos, n), frame.sun_direction.w);

    let ambient = mix(frame.ground_color.rgb, frame.sky_color.rgb, n.y * 0.5 + 0.5);
    let sun_diffuse = max(dot(n, sun), 0.0) * shadow;
    let half_sun = normalize(sun + to_eye);
    let sun_specular = pow(max(dot(n, half_sun), 0.0), 48.0) * gloss * shadow;
    var light = ambient + frame.sun_color.rgb * sun_diffuse;
    var specular = frame.sun_color.rgb * sun_specular;

    let spot_count = u32(frame.grid.w);
    for (var i = 0u; i < spot_count; i = i + 1u) {
        let spot = frame.spots[i];
        let offset = spot.position_range.xyz - world_pos;
        let distance = length(offset);
        let l = offset / max(distance, 1e-4);
        let cone = smoothstep(spot.direction_cos_outer.w, spot.color_cos_inner.w, dot(-l, spot.direction_cos_outer.xyz));
        let falloff = clamp(1.0 - distance / spot.position_range.w, 0.0, 1.0);
        let strength = cone * falloff * falloff;
        light += spot.color_cos_inner.rgb * (max(dot(n, l), 0.0) * strength);
        specular += spot.color_cos_inner.rgb * (pow(max(dot(n, normalize(l + to_eye)), 0.0), 48.0) * gloss * strength);
    }
    return albedo * light + specular;
}

// Fog towards the horizon colour, exposure and tone mapping: linear radiance → display-linear.
fn finish(radiance: vec3<f32>, world_pos: vec3<f32>) -> vec3<f32> {
    let distance = length(world_pos - frame.eye_world.xyz);
    let fog = 1.0 - exp(-frame.horizon_color.w * distance);
    let fogged = mix(radiance, frame.horizon_color.rgb, fog);
    let x = fogged * frame.sun_color.w;
    // Narkowicz's ACES fit.
    return clamp((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), vec3<f32>(0.0), vec3<f32>(1.0));
}
