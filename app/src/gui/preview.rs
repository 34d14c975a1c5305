//! Showing dancers on the stage. Until a frame is drawn by the 3D stage this paints a fixed
//! oblique view of the floor with stick figures, which is also what headless previews use.

use egui::{Color32, Pos2, Rect, Sense, Stroke, Vec2};
use glam::Vec3;

use choreo_core::motion::Clip;
use choreo_core::skeleton::{Joint, JointPositions};

use super::services::Services;
use super::widgets::path_canvas::STAGE_HALF_EXTENT_M;

/// Projects a world point for the oblique stage view in `rect`.
fn project(rect: Rect, p: Vec3) -> Pos2 {
    let px_per_m = (rect.width() / (2.0 * STAGE_HALF_EXTENT_M.x + 1.0)).min(rect.height() / 4.2);
    // Looking from the audience (+Z), slightly from above: depth lifts points up the screen.
    Pos2::new(
        rect.center().x + p.x * px_per_m,
        rect.bottom() - rect.height() * 0.3 - (p.y + (-p.z) * 0.35) * px_per_m,
    )
}

/// The stage with `dancers` on it.
pub fn stage_view_ui(
    ui: &mut egui::Ui,
    _services: &mut Services,
    dancers: &[JointPositions],
    size: Vec2,
) -> egui::Response {
    let (rect, response) = ui.allocate_exact_size(size, Sense::hover());
    response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Canvas, true, "Stage"));
    let painter = ui.painter().with_clip_rect(rect);
    painter.rect_filled(rect, 6.0, Color32::from_rgb(24, 26, 34));
    let grid = Stroke::new(1.0, Color32::from_rgba_unmultiplied(200, 200, 220, 40));
    let (hx, hz) = (STAGE_HALF_EXTENT_M.x as i32, STAGE_HALF_EXTENT_M.y as i32);
    let floor: Vec<Pos2> = [(-hx, -hz), (hx, -hz), (hx, hz), (-hx, hz)]
        .iter()
        .map(|&(x, z)| project(rect, Vec3::new(x as f32, 0.0, z as f32)))
        .collect();
    painter.add(egui::Shape::convex_polygon(
        floor,
        Color32::from_rgb(60, 50, 44),
        Stroke::NONE,
    ));
    for x in -hx..=hx {
        painter.line_segment(
            [
                project(rect, Vec3::new(x as f32, 0.0, -hz as f32)),
                project(rect, Vec3::new(x as f32, 0.0, hz as f32)),
            ],
            grid,
        );
    }
    for z in -hz..=hz {
        painter.line_segment(
            [
                project(rect, Vec3::new(-hx as f32, 0.0, z as f32)),
                project(rect, Vec3::new(hx as f32, 0.0, z as f32)),
            ],
            grid,
        );
    }
    for positions in dancers {
        let root = positions[Joint::SpineBase.index()];
        let shadow = project(rect, Vec3::new(root.x, 0.0, root.z));
        painter.add(egui::Shape::ellipse_filled(
            shadow,
            Vec2::new(18.0, 6.0),
            Color32::from_black_alpha(110),
        ));
        let points = positions.map(|p| project(rect, p));
        for joint in Joint::ALL {
            if let Some(parent) = joint.parent() {
                let colour = match joint.name() {
                    n if n.ends_with("Left") => Color32::from_rgb(80, 160, 255),
                    n if n.ends_with("Right") => Color32::from_rgb(255, 140, 60),
                    _ => Color32::from_gray(230),
                };
                painter.line_segment(
                    [points[parent.index()], points[joint.index()]],
                    Stroke::new(3.0, colour),
                );
            }
        }
        painter.circle_filled(points[Joint::Head.index()], 6.0, Color32::from_gray(230));
    }
    response
}

/// One clip frame on the stage.
pub fn clip_stage_ui(
    ui: &mut egui::Ui,
    services: &mut Services,
    clip: &Clip,
    frame: usize,
    size: Vec2,
) -> egui::Response {
    let frame = frame.min(clip.frame_count().saturating_sub(1));
    stage_view_ui(ui, services, &[clip.joint_positions(frame)], size)
}
