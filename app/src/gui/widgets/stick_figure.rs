//! A 2D stick figure of one posture: the small animated previews of search results and clips.

use egui::{Color32, Pos2, Rect, Response, Sense, Stroke, Ui, Vec2};
use glam::Vec3;

use choreo_core::skeleton::{Joint, JointPositions};

/// How a posture is projected onto the screen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FigureView {
    /// Camera yaw about the vertical axis in radians; 0 looks at the dancer's front (from +Z).
    pub yaw_rad: f32,
    /// World height in metres that fills the widget's height.
    pub visible_height_m: f32,
}

impl Default for FigureView {
    fn default() -> Self {
        Self {
            yaw_rad: -0.5,
            visible_height_m: 2.1,
        }
    }
}

/// Which side of the body a bone belongs to, for colouring.
fn side_colour(joint: Joint, dark_mode: bool) -> Color32 {
    let name = joint.name();
    match (name.ends_with("Left"), name.ends_with("Right"), dark_mode) {
        (true, _, _) => Color32::from_rgb(80, 160, 255),
        (_, true, _) => Color32::from_rgb(255, 140, 60),
        (_, _, true) => Color32::from_gray(220),
        (_, _, false) => Color32::from_gray(50),
    }
}

/// Projects world positions into `rect`: orthographic, yawed, the root centred horizontally and
/// the floor (y = 0) on the bottom edge.
pub fn project(positions_m: &JointPositions, rect: Rect, view: FigureView) -> [Pos2; 21] {
    let root = positions_m[Joint::SpineBase.index()];
    let px_per_m = rect.height() / view.visible_height_m.max(0.1);
    let (sin, cos) = view.yaw_rad.sin_cos();
    // Camera right axis after yawing the front view (+X) about Y.
    let right = Vec3::new(cos, 0.0, sin);
    let floor_y = rect.bottom() - 0.04 * rect.height();
    positions_m.map(|p| {
        let rel = p - Vec3::new(root.x, 0.0, root.z);
        Pos2::new(
            rect.center().x + rel.dot(right) * px_per_m,
            floor_y - rel.y * px_per_m,
        )
    })
}

/// Paints a posture into `rect` (no interaction).
pub fn paint_stick_figure(
    painter: &egui::Painter,
    rect: Rect,
    positions_m: &JointPositions,
    view: FigureView,
) {
    let dark_mode = painter.ctx().global_style().visuals.dark_mode;
    let points = project(positions_m, rect, view);
    let width = (rect.height() / 60.0).clamp(1.5, 4.0);
    let floor_y = rect.bottom() - 0.04 * rect.height();
    painter.line_segment(
        [
            Pos2::new(rect.left() + 4.0, floor_y),
            Pos2::new(rect.right() - 4.0, floor_y),
        ],
        Stroke::new(1.0, painter.ctx().global_style().visuals.weak_text_color()),
    );
    for joint in Joint::ALL {
        if let Some(parent) = joint.parent() {
            painter.line_segment(
                [points[parent.index()], points[joint.index()]],
                Stroke::new(width, side_colour(joint, dark_mode)),
            );
        }
    }
    painter.circle_filled(
        points[Joint::Head.index()],
        width * 2.5,
        side_colour(Joint::Head, dark_mode),
    );
}

/// A stick figure of `size` points, labelled for screen readers.
pub fn stick_figure_ui(
    ui: &mut Ui,
    positions_m: &JointPositions,
    view: FigureView,
    size: Vec2,
    label: &str,
) -> Response {
    let (rect, response) = ui.allocate_exact_size(size, Sense::click());
    response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Image, true, label));
    if ui.is_rect_visible(rect) {
        ui.painter()
            .rect_filled(rect, 4.0, ui.visuals().extreme_bg_color.gamma_multiply(0.8));
        paint_stick_figure(&ui.painter().with_clip_rect(rect), rect, positions_m, view);
    }
    response
}
