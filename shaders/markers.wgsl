// Unlit markers among the scene: points as camera-facing squares (one instance per point, six
// corners made here) and one-pixel lines. Depth-tested like the dancers, so a point cloud sits in
// the scene rather than over it. Colours are linear; the target's encoding is applied as in the
// other passes.
#include "common/lighting.wgsl"

struct MarkerIn {
    @location(0) position: vec3<f32>,
    @location(1) color: vec4<f32>,
};

struct VertexOut {
    @builtin(position) position: vec4<f32>,
    @location(0) color: vec3<f32>,
};

// The corners of a point's square, two triangles.
const CORNERS: array<vec2<f32>, 6> = array<vec2<f32>, 6>(
    vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
    vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
);

@vertex
fn vs_point(@builtin(vertex_index) index: u32, point: MarkerIn) -> VertexOut {
    let center = frame.projection_from_world * vec4<f32>(point.position, 1.0);
    // A view-space offset (dx, dy) moves projection-space x and y by the projection's scales,
    // which are the lengths of the first two rows of `projection_from_world` (its view part is
    // a rotation).
    let m = frame.projection_from_world;
    let scale = vec2<f32>(
        length(vec3<f32>(m[0].x, m[1].x, m[2].x)),
        length(vec3<f32>(m[0].y, m[1].y, m[2].y)),
    );
    let half_width_m = frame.markers.x * 0.5;
    var out: VertexOut;
    out.position = center + vec4<f32>(CORNERS[index] * scale * half_width_m, 0.0, 0.0);
    out.color = point.color.rgb;
    return out;
}

@vertex
fn vs_line(line: MarkerIn) -> VertexOut {
    var out: VertexOut;
    out.position = frame.projection_from_world * vec4<f32>(line.position, 1.0);
    out.color = line.color.rgb;
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    return vec4<f32>(encode_for_target(in.color), 1.0);
}
