// Background behind the set: a sky gradient with the sun's disc (dark for indoor stages).
#include "common/frame.wgsl"

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) ndc: vec2<f32>,
};

@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> VertexOut {
    // One triangle covering the viewport.
    let uv = vec2<f32>(f32((index << 1u) & 2u), f32(index & 2u));
    var out: VertexOut;
    out.ndc = uv * 2.0 - 1.0;
    out.clip = vec4<f32>(out.ndc, 1.0, 1.0);
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    let far = frame.world_from_clip * vec4<f32>(in.ndc, 1.0, 1.0);
    let ray = normalize(far.xyz / far.w - frame.eye_world.xyz);
    let up = clamp(ray.y, -1.0, 1.0);
    let sky = mix(frame.horizon_color.rgb, frame.sky_color.rgb * 2.0, pow(max(up, 0.0), 0.5));
    let ground = mix(frame.horizon_color.rgb, frame.ground_color.rgb, min(-up * 4.0, 1.0));
    var color = select(sky, ground, up < 0.0);
    let sun = pow(max(dot(ray, frame.sun_direction.xyz), 0.0), 900.0);
    color += frame.sun_color.rgb * sun * frame.sky_params.x;
    return vec4<f32>(color, 1.0);
}
