// The dance floor at y = 0: a grid of cells (lit per vertex) with a procedural surface (stage
// boards, maple strips or vinyl), an anti-aliased metre grid and the dancers' shadows per pixel.
#include "common/lighting.wgsl"

struct VertexOut {
    @builtin(position) position: vec4<f32>,
    @location(0) world_pos: vec3<f32>,
    @location(1) unshadowed: vec3<f32>,
    @location(2) sun: vec3<f32>,
    @location(3) specular: vec3<f32>,
    @location(4) fog: f32,
    @location(5) sun_ndc: vec3<f32>,
};

@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> VertexOut {
    // Cell `index / 6` of a cells_x × cells_z grid over the floor rectangle, two triangles each.
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(0.0, 0.0), vec2<f32>(0.0, 1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(0.0, 0.0), vec2<f32>(1.0, 1.0), vec2<f32>(1.0, 0.0),
    );
    let cells = max(vec2<u32>(frame.params.zw), vec2<u32>(1u));
    let cell = index / 6u;
    let corner = corners[index % 6u];
    let uv = (vec2<f32>(f32(cell % cells.x), f32(cell / cells.x)) + corner) / vec2<f32>(cells);
    let xz = mix(frame.floor_rect.xy, frame.floor_rect.zw, uv);
    var out: VertexOut;
    out.world_pos = vec3<f32>(xz.x, 0.0, xz.y);
    out.position = frame.projection_from_world * vec4<f32>(out.world_pos, 1.0);
    let light = irradiance(vec3<f32>(0.0, 1.0, 0.0), out.world_pos, frame.grid.z);
    out.unshadowed = light.unshadowed;
    out.sun = light.sun;
    out.specular = light.specular;
    out.fog = fog_amount(out.world_pos);
    out.sun_ndc = sun_ndc(out.world_pos, vec3<f32>(0.0, 1.0, 0.0));
    return out;
}

// A pseudo-random value in [0, 1) per integer-valued `n` (no transcendental functions).
fn hash(n: f32) -> f32 {
    var x = fract(n * 0.1031);
    x *= x + 33.33;
    x *= x + x;
    return fract(x);
}

fn floor_albedo(p: vec2<f32>) -> vec3<f32> {
    let pattern = u32(frame.floor_a.w);
    let a = frame.floor_a.rgb;
    let b = frame.floor_b.rgb;
    if (pattern == 2u) {
        // Vinyl: uniform but for a faint mottle.
        return mix(a, b, 0.4 + 0.2 * hash(floor(p.x * 3.0) + floor(p.y * 3.0) * 57.0));
    }
    // Boards running along x, staggered ends, a tone per board and a fine grain.
    let width = frame.floor_b.w;
    let row = floor(p.y / width);
    let board_length = select(2.4, 1.2, pattern == 1u);
    let column = floor(p.x / board_length + fract(row * 0.618) * 3.0);
    let tone = hash(row * 17.0 + column * 3.0);
    let grain = fract(p.x * 5.0 + tone * 7.0 + fract(p.y / width) * 0.7);
    let seam = smoothstep(0.94, 1.0, abs(fract(p.y / width) - 0.5) * 2.0);
    return mix(mix(a, b, tone * 0.8 + grain * 0.2), a * 0.35, seam * 0.7);
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    let p = in.world_pos.xz;
    let cell = p / frame.grid.x;
    let width = max(fwidth(cell), vec2<f32>(1e-4));
    let to_line = abs(fract(cell - 0.5) - 0.5) / width;
    let line = 1.0 - min(min(to_line.x, to_line.y), 1.0);
    // The centre lines (x = 0, z = 0) are stronger: they mark the stage's axes.
    let to_axis = abs(cell) / width;
    let axis = 1.0 - min(min(to_axis.x, to_axis.y) * 0.5, 1.0);
    let grid = max(line, axis) * frame.grid.y;

    let albedo = mix(floor_albedo(p), vec3<f32>(0.9, 0.9, 0.85), grid);
    var light: Irradiance;
    light.unshadowed = in.unshadowed;
    light.sun = in.sun;
    light.specular = in.specular;
    let visibility = sun_visibility(in.sun_ndc);
    return vec4<f32>(finish(radiance(albedo, light, visibility), in.fog), 1.0);
}
