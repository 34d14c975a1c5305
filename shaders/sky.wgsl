// Background behind the set: a sky gradient with the sun's disc (dark for indoor stages). Drawn
// last at the far plane, so only pixels no geometry covered pay for it.
#include "common/lighting.wgsl"

struct VertexOut {
    @builtin(position) position: vec4<f32>,
    // The far-plane point under this pixel in homogeneous world coordinates; all three vertices
    // have w = 1 in projection space, so it interpolates exactly.
    @location(0) far_world: vec4<f32>,
};

@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> VertexOut {
    // One triangle covering the viewport.
    let uv = vec2<f32>(f32((index << 1u) & 2u), f32(index & 2u));
    let ndc = uv * 2.0 - 1.0;
    var out: VertexOut;
    out.position = vec4<f32>(ndc, 1.0, 1.0);
    out.far_world = frame.world_from_projection * vec4<f32>(ndc, 1.0, 1.0);
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    let ray = normalize(in.far_world.xyz / in.far_world.w - frame.eye_world.xyz);
    let up = ray.y;
    var color: vec3<f32>;
    if (up >= 0.0) {
        color = mix(frame.horizon_color.rgb, frame.sky_color.rgb * 2.0, sqrt(up));
    } else {
        color = mix(frame.horizon_color.rgb, frame.ground_color.rgb, min(-up * 4.0, 1.0));
    }
    if (frame.params.x > 0.0) {
        color += frame.sun_color.rgb * (pow(max(dot(ray, frame.sun_direction.xyz), 0.0), 900.0) * frame.params.x);
    }
    return vec4<f32>(encode_for_target(color), 1.0);
}

// Resets depth to the far plane inside the viewport (colour writes are masked off), so a stage
// drawn into egui's own pass never tests against depth left by other content.
@fragment
fn fs_depth_reset() -> @location(0) vec4<f32> {
    return vec4<f32>(0.0);
}
