// The dance floor: one rectangle at y = 0 with a procedural surface (stage boards, maple strips or
// vinyl) and an anti-aliased metre grid, lit and shadowed like everything else.
#include "common/lighting.wgsl"

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world_pos: vec3<f32>,
};

@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> VertexOut {
    // Two triangles over the floor rectangle.
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(0.0, 0.0), vec2<f32>(0.0, 1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(0.0, 0.0), vec2<f32>(1.0, 1.0), vec2<f32>(1.0, 0.0),
    );
    let c = corners[index];
    let xz = mix(frame.floor_rect.xy, frame.floor_rect.zw, c);
    var out: VertexOut;
    out.world_pos = vec3<f32>(xz.x, 0.0, xz.y);
    out.clip = frame.clip_from_world * vec4<f32>(out.world_pos, 1.0);
    return out;
}

fn hash(n: f32) -> f32 {
    return fract(sin(n * 12.9898) * 43758.5453);
}

fn floor_albedo(p: vec2<f32>) -> vec3<f32> {
    let pattern = u32(frame.floor_a.w);
    let a = frame.floor_a.rgb;
    let b = frame.floor_b.rgb;
    if (pattern == 2u) {
        // Vinyl: nearly uniform with a faint mottle.
        return mix(a, b, 0.5 + 0.5 * sin(p.x * 7.1 + sin(p.y * 5.3)) * 0.3);
    }
    // Boards running along x, staggered ends, a colour per board and a fine grain.
    let width = frame.floor_b.w;
    let row = floor(p.y / width);
    let board_length = select(2.4, 1.2, pattern == 1u);
    let column = floor(p.x / board_length + hash(row) * 3.0);
    let tone = hash(row * 17.0 + column * 3.0);
    let grain = 0.5 + 0.5 * sin(p.x * 40.0 + sin(p.y * 90.0 + p.x * 3.0) * 2.0);
    let seam_y = abs(fract(p.y / width) - 0.5) * 2.0;
    let seam = smoothstep(0.97, 1.0, seam_y);
    return mix(mix(a, b, tone * 0.8 + grain * 0.2), a * 0.35, seam * 0.7);
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    let p = in.world_pos.xz;
    let spacing = frame.grid.x;
    let cell = p / spacing;
    let width = fwidth(cell);
    let to_line = abs(fract(cell - 0.5) - 0.5) / max(width, vec2<f32>(1e-4));
    let line = 1.0 - min(min(to_line.x, to_line.y), 1.0);
    // The centre lines (x = 0, z = 0) are stronger: they mark the stage's axes.
    let to_axis = abs(cell) / max(width, vec2<f32>(1e-4));
    let axis = 1.0 - min(min(to_axis.x, to_axis.y) * 0.5, 1.0);
    let grid = max(line, axis) * frame.grid.y;

    let albedo = mix(floor_albedo(p), vec3<f32>(0.9, 0.9, 0.85), grid);
    let radiance = shade(albedo, vec3<f32>(0.0, 1.0, 0.0), in.world_pos, frame.grid.z);
    return vec4<f32>(finish(radiance, in.world_pos), 1.0);
}
