// Copies the stage's offscreen image into egui's render pass (inside the paint callback's viewport);
// the image has the pass's format, encoded as the pass wants it.

@group(0) @binding(0) var stage_image: texture_2d<f32>;
@group(0) @binding(1) var stage_sampler: sampler;

struct VertexOut {
    @builtin(position) position: vec4<f32>,
    @location(0) uv: vec2<f32>,
};

@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> VertexOut {
    let uv = vec2<f32>(f32((index << 1u) & 2u), f32(index & 2u));
    var out: VertexOut;
    out.uv = vec2<f32>(uv.x, 1.0 - uv.y);
    out.position = vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    return vec4<f32>(textureSample(stage_image, stage_sampler, in.uv).rgb, 1.0);
}
