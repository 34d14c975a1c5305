//! The render passes of one view: the sun's shadow pass, the mirror's reflection (inside the
//! glass's screen box, at reduced resolution), the 3D pass into the offscreen target, and the
//! scene that and egui's pass share. Drawing order and scissors live here; what is drawn comes
//! prepared.

use glam::{Mat4, Vec2, Vec3};

use super::StageRenderer;
use super::meshes::{GpuCharacter, GpuScenery};
use super::uniforms::floor_cells;
use super::view::{MarkerBuffers, OffscreenTarget, ViewResources};
use crate::gpu_types::GpuMarker;
use crate::pipelines::{Pipelines, ScenePipelines};

/// Whether the scene first resets depth inside its viewport (in egui's shared pass).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum DepthReset {
    Yes,
    No,
}

impl StageRenderer {
    /// The sun's shadow map of `view`: dancers only (the set receives but doesn't cast).
    pub(super) fn record_shadow_pass(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        view: &ViewResources,
    ) {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("stage shadows"),
            color_attachments: &[],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &view.shadow_map,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            ..wgpu::RenderPassDescriptor::default()
        });
        pass.set_pipeline(&self.pipelines.shadow);
        pass.set_bind_group(0, &view.shadow_frame_group, &[]);
        draw_dancers(&mut pass, &self.characters, view);
    }

    /// The set and the dancers seen in the mirror, into `view`'s reflection image inside the
    /// glass's box (`mirror_box_px`).
    pub(super) fn record_reflection_pass(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        view: &ViewResources,
        scenery: &GpuScenery,
        mirror_box_px: [u32; 4],
    ) {
        let reflection = &view.reflection;
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("stage reflection"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &reflection.color,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &reflection.depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            ..wgpu::RenderPassDescriptor::default()
        });
        let [x, y, width, height] = reflection.scissor_px(mirror_box_px);
        pass.set_scissor_rect(x, y, width, height);
        let pipelines = &self.pipelines.reflected;
        pass.set_bind_group(0, &view.mirror_frame_group, &[]);
        pass.set_pipeline(&pipelines.skinned);
        draw_dancers(&mut pass, &self.characters, view);
        draw_set(&mut pass, pipelines, scenery);
    }

    /// The whole scene of `view` into its offscreen `target`, filling the view.
    pub(super) fn record_offscreen_pass(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        view: &ViewResources,
        target: &OffscreenTarget,
    ) {
        let (color_view, resolve_target) = match &target.msaa_color {
            Some(msaa) => (msaa, Some(&target.color)),
            None => (&target.color, None),
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("stage"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: color_view,
                depth_slice: None,
                resolve_target,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &target.depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            ..wgpu::RenderPassDescriptor::default()
        });
        self.record_scene(&mut pass, view, DepthReset::No);
    }

    /// The 3D scene of one view, front to back so hidden pixels fail the depth test before
    /// shading: dancers, markers, floor, set, (the mirror glass over the reflection,) sky.
    pub(super) fn record_scene(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        view: &ViewResources,
        reset: DepthReset,
    ) {
        let Some(scenery) = self.sceneries.get(&view.preset) else {
            return;
        };
        let pipelines = &self.pipelines;
        pass.set_bind_group(0, &view.frame_group, &[]);
        if reset == DepthReset::Yes {
            pass.set_pipeline(&pipelines.depth_reset);
            pass.draw(0..3, 0..1);
        }
        pass.set_pipeline(&pipelines.direct.skinned);
        draw_dancers(pass, &self.characters, view);
        draw_markers(pass, pipelines, &view.markers);
        draw_set(pass, &pipelines.direct, scenery);
        if view.mirror_box_px.is_some()
            && let Some(glass) = &scenery.glass
        {
            pass.set_pipeline(&pipelines.glass);
            pass.set_bind_group(1, &view.reflection.glass_group, &[]);
            glass.draw(pass, 0..1);
        }
        pass.set_pipeline(&pipelines.sky);
        pass.draw(0..3, 0..1);
    }
}

/// The floor, then the set behind it.
fn draw_set(pass: &mut wgpu::RenderPass<'_>, pipelines: &ScenePipelines, scenery: &GpuScenery) {
    let [cells_x, cells_z] = floor_cells(&scenery.look);
    pass.set_pipeline(&pipelines.floor);
    pass.draw(0..6 * cells_x * cells_z, 0..1);
    pass.set_pipeline(&pipelines.scenery);
    scenery.opaque.draw(pass, 0..1);
}

/// Marker points (six corners each, instanced), then lines.
fn draw_markers(pass: &mut wgpu::RenderPass<'_>, pipelines: &Pipelines, markers: &MarkerBuffers) {
    let Some(buffer) = markers.vertices.buffer() else {
        return;
    };
    if markers.points > 0 {
        pass.set_pipeline(&pipelines.marker_points);
        pass.set_vertex_buffer(0, buffer.slice(..));
        pass.draw(0..6, 0..markers.points);
    }
    if markers.line_vertices > 0 {
        let stride = size_of::<GpuMarker>() as u64;
        pass.set_pipeline(&pipelines.marker_lines);
        pass.set_vertex_buffer(0, buffer.slice(u64::from(markers.points) * stride..));
        pass.draw(0..markers.line_vertices, 0..1);
    }
}

/// Each dancer of `view`: its character's triangles over its posed vertices.
fn draw_dancers(
    pass: &mut wgpu::RenderPass<'_>,
    characters: &[GpuCharacter],
    view: &ViewResources,
) {
    let Some(vertices) = view.dancer_vertices.buffer() else {
        return;
    };
    pass.set_vertex_buffer(0, vertices.slice(..));
    for draw in &view.dancer_draws {
        let character = &characters[draw.character];
        let index_count = character.character.mesh.indices.len() as u32;
        pass.set_index_buffer(character.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..index_count, draw.first_vertex as i32, 0..1);
    }
}

/// The pixel box (x, y, width, height) of a viewport `size_px` covering `points_m` as seen
/// through `projection_from_world`; the whole viewport if a point is behind the eye, `None` if
/// the box is empty or off screen.
pub(super) fn screen_box_px(
    points_m: &[Vec3],
    projection_from_world: Mat4,
    size_px: [u32; 2],
) -> Option<[u32; 4]> {
    let (mut min, mut max) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
    for &point in points_m {
        let projected = projection_from_world * point.extend(1.0);
        if projected.w <= 1e-4 {
            return Some([0, 0, size_px[0], size_px[1]]);
        }
        let ndc = Vec2::new(projected.x, projected.y) / projected.w;
        min = min.min(ndc);
        max = max.max(ndc);
    }
    // NDC y points up, pixel rows down; one pixel of margin for rasterisation rounding.
    let size = Vec2::new(size_px[0] as f32, size_px[1] as f32);
    let to_px = |x: f32, y: f32| Vec2::new((x * 0.5 + 0.5) * size.x, (0.5 - y * 0.5) * size.y);
    let top_left = (to_px(min.x, max.y) - 1.0).max(Vec2::ZERO).floor();
    let bottom_right = (to_px(max.x, min.y) + 1.0).min(size).ceil();
    let extent = bottom_right - top_left;
    (extent.x >= 1.0 && extent.y >= 1.0).then_some([
        top_left.x as u32,
        top_left.y as u32,
        extent.x as u32,
        extent.y as u32,
    ])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::OrbitCamera;

    #[test]
    fn mirror_box_covers_the_glass_on_screen() {
        let camera = OrbitCamera::default();
        let size_px = [800, 500];
        let projection_from_world = camera.projection_from_world(1.6);
        // A glass pane on the back wall: on screen, narrower and lower than the whole view.
        let glass = [
            Vec3::new(-2.0, 0.2, -5.0),
            Vec3::new(2.0, 0.2, -5.0),
            Vec3::new(2.0, 2.5, -5.0),
            Vec3::new(-2.0, 2.5, -5.0),
        ];
        let [x, y, w, h] = screen_box_px(&glass, projection_from_world, size_px).unwrap();
        assert!(
            x > 0 && y > 0 && x + w < 800 && y + h < 500,
            "{x} {y} {w} {h}"
        );
        // Behind the camera: off screen.
        let behind = glass.map(|p| Vec3::new(p.x, p.y, 30.0));
        assert_eq!(
            screen_box_px(&behind, projection_from_world, size_px),
            Some([0, 0, 800, 500])
        );
        let beside = glass.map(|p| p + Vec3::new(40.0, 0.0, 0.0));
        assert_eq!(screen_box_px(&beside, projection_from_world, size_px), None);
    }
}
