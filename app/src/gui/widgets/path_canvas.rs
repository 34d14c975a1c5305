//! The path canvas: a top view of the stage floor to draw the dancer's path on, with the raw
//! samples, the fitted B-spline and its draggable control points (paper Fig. 8).

use egui::{Align2, Color32, FontId, Pos2, Rect, Sense, Shape, Stroke, Ui, Vec2};
use glam::Vec2 as FloorVec;

use crate::gui::model::{Edit, EditCommand, EditPhase};

/// Half the stage's width (x) and depth (z) in metres: a 10 m × 8 m floor.
pub const STAGE_HALF_EXTENT_M: FloorVec = FloorVec::new(5.0, 4.0);

/// What the canvas shows; floor points are (x, z) in metres.
#[derive(Clone, Copy, Debug)]
pub struct PathView<'a> {
    pub drawn_points_m: &'a [FloorVec],
    /// The fitted spline sampled densely enough to draw as a polyline.
    pub curve_m: &'a [FloorVec],
    pub control_points_m: &'a [FloorVec],
    /// The dancer's root on the floor under the playhead, with its facing.
    pub dancer: Option<(FloorVec, FloorVec)>,
    /// The other dancers of the formation under the playhead, with their colours.
    pub formation_m: &'a [(FloorVec, Color32)],
}

/// Maps floor metres to the canvas: x to the right, +z (towards the audience) down.
#[derive(Clone, Copy, Debug)]
pub struct FloorMapping {
    pub rect: Rect,
    pub px_per_m: f32,
}

impl FloorMapping {
    /// The largest stage view that fits in `available`, centred.
    pub fn fit(available: Rect) -> Self {
        let px_per_m = (available.width() / (2.0 * STAGE_HALF_EXTENT_M.x))
            .min(available.height() / (2.0 * STAGE_HALF_EXTENT_M.y));
        let size = Vec2::new(
            2.0 * STAGE_HALF_EXTENT_M.x * px_per_m,
            2.0 * STAGE_HALF_EXTENT_M.y * px_per_m,
        );
        Self {
            rect: Rect::from_center_size(available.center(), size),
            px_per_m,
        }
    }

    pub fn to_screen(self, floor_m: FloorVec) -> Pos2 {
        self.rect.center() + Vec2::new(floor_m.x, floor_m.y) * self.px_per_m
    }

    pub fn to_floor(self, screen: Pos2) -> FloorVec {
        let d = (screen - self.rect.center()) / self.px_per_m;
        FloorVec::new(d.x, d.y).clamp(-STAGE_HALF_EXTENT_M, STAGE_HALF_EXTENT_M)
    }
}

/// A stroke being drawn or a control point being dragged.
#[derive(Clone, Debug, Default)]
enum Gesture {
    #[default]
    Idle,
    Drawing(Vec<FloorVec>),
    Moving {
        index: usize,
        last_m: FloorVec,
    },
}

/// Draws the floor and path; pushes `SetPath` when a stroke ends and `MoveControlPoint` while a
/// control point is dragged.
pub fn path_canvas_ui(
    ui: &mut Ui,
    view: &PathView<'_>,
    size: Vec2,
    edits: &mut Vec<Edit>,
) -> egui::Response {
    let (rect, response) = ui.allocate_exact_size(size, Sense::click_and_drag());
    response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Canvas, true, "Path canvas"));
    let mapping = FloorMapping::fit(rect.shrink(4.0));
    let id = response.id;
    let mut gesture: Gesture = ui.data(|d| d.get_temp(id)).unwrap_or_default();
    let grab_radius_px = (ui.spacing().interact_size.y * 0.5).max(9.0);

    if response.drag_started()
        && let Some(press) = ui.input(|i| i.pointer.press_origin())
    {
        let nearest = view
            .control_points_m
            .iter()
            .enumerate()
            .map(|(i, p)| (i, mapping.to_screen(*p).distance(press)))
            .filter(|(_, d)| *d <= grab_radius_px)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        gesture = match nearest {
            Some((index, _)) => Gesture::Moving {
                index,
                last_m: view.control_points_m[index],
            },
            None => Gesture::Drawing(vec![mapping.to_floor(press)]),
        };
    }
    if let Some(pointer) = response
        .interact_pointer_pos()
        .filter(|_| response.dragged())
    {
        let at_m = mapping.to_floor(pointer);
        match &mut gesture {
            Gesture::Drawing(points) => {
                if points
                    .last()
                    .is_none_or(|last| last.distance(at_m) * mapping.px_per_m >= 2.0)
                {
                    points.push(at_m);
                }
            }
            Gesture::Moving { index, last_m } => {
                *last_m = at_m;
                edits.push(Edit {
                    command: EditCommand::MoveControlPoint {
                        index: *index,
                        to_m: at_m,
                    },
                    phase: EditPhase::Ongoing,
                });
            }
            Gesture::Idle => {}
        }
    }
    if response.drag_stopped() {
        match std::mem::take(&mut gesture) {
            Gesture::Drawing(points) => edits.push(Edit::done(EditCommand::SetPath {
                drawn_points_m: points,
            })),
            Gesture::Moving { index, last_m } => {
                edits.push(Edit::done(EditCommand::MoveControlPoint {
                    index,
                    to_m: last_m,
                }))
            }
            Gesture::Idle => {}
        }
    }

    paint_floor(ui, &mapping);
    let painter = ui.painter().with_clip_rect(rect);
    let raw_colour = ui.visuals().weak_text_color();
    let drawing = match &gesture {
        Gesture::Drawing(points) => Some(points.as_slice()),
        _ => None,
    };
    // The raw samples as one mesh of small squares: hundreds of anti-aliased circles cost a
    // software rasteriser far more for the same dots.
    let mut dots = egui::Mesh::default();
    for p in drawing.unwrap_or(view.drawn_points_m) {
        dots.add_colored_rect(
            Rect::from_center_size(mapping.to_screen(*p), Vec2::splat(3.2)),
            raw_colour,
        );
    }
    painter.add(Shape::mesh(dots));
    if drawing.is_none() {
        let polygon: Vec<Pos2> = view
            .control_points_m
            .iter()
            .map(|p| mapping.to_screen(*p))
            .collect();
        painter.extend(Shape::dashed_line(
            &polygon,
            Stroke::new(1.0, Color32::from_rgb(200, 120, 255)),
            6.0,
            4.0,
        ));
        let curve: Vec<Pos2> = view.curve_m.iter().map(|p| mapping.to_screen(*p)).collect();
        painter.add(Shape::line(
            curve,
            Stroke::new(3.0, Color32::from_rgb(60, 200, 255)),
        ));
        for p in view.control_points_m {
            painter.rect(
                Rect::from_center_size(mapping.to_screen(*p), Vec2::splat(grab_radius_px * 0.9)),
                2.0,
                Color32::from_rgb(200, 120, 255),
                Stroke::new(1.0, Color32::BLACK),
                egui::StrokeKind::Middle,
            );
        }
        for (at_m, colour) in view.formation_m {
            let centre = mapping.to_screen(*at_m);
            painter.circle(centre, 5.0, *colour, Stroke::new(1.0, Color32::BLACK));
        }
        if let Some((at_m, facing)) = view.dancer {
            let centre = mapping.to_screen(at_m);
            painter.circle_filled(centre, 7.0, Color32::from_rgb(255, 70, 70));
            let tip = centre + Vec2::new(facing.x, facing.y) * 16.0;
            painter.arrow(
                centre,
                tip - centre,
                Stroke::new(2.0, Color32::from_rgb(255, 70, 70)),
            );
        }
    }
    ui.data_mut(|d| d.insert_temp(id, gesture));
    response
}

/// The stage floor: boards, a metre grid, centre marks and where the audience sits.
fn paint_floor(ui: &Ui, mapping: &FloorMapping) {
    let painter = ui.painter();
    let dark = ui.visuals().dark_mode;
    let boards = if dark {
        Color32::from_rgb(52, 44, 38)
    } else {
        Color32::from_rgb(222, 206, 186)
    };
    painter.rect_filled(mapping.rect, 4.0, boards);
    let grid = Stroke::new(1.0, Color32::from_white_alpha(if dark { 18 } else { 60 }));
    for x in -(STAGE_HALF_EXTENT_M.x as i32)..=(STAGE_HALF_EXTENT_M.x as i32) {
        let sx = mapping.to_screen(FloorVec::new(x as f32, 0.0)).x;
        painter.vline(sx, mapping.rect.y_range(), grid);
    }
    for z in -(STAGE_HALF_EXTENT_M.y as i32)..=(STAGE_HALF_EXTENT_M.y as i32) {
        let sy = mapping.to_screen(FloorVec::new(0.0, z as f32)).y;
        painter.hline(mapping.rect.x_range(), sy, grid);
    }
    let centre = mapping.to_screen(FloorVec::ZERO);
    let mark = Stroke::new(1.5, Color32::from_rgba_unmultiplied(255, 255, 255, 90));
    painter.line_segment([centre - Vec2::X * 8.0, centre + Vec2::X * 8.0], mark);
    painter.line_segment([centre - Vec2::Y * 8.0, centre + Vec2::Y * 8.0], mark);
    painter.text(
        mapping.rect.center_bottom() - Vec2::Y * 4.0,
        Align2::CENTER_BOTTOM,
        "audience",
        FontId::proportional(12.0),
        ui.visuals().weak_text_color(),
    );
    painter.text(
        mapping.rect.left_top() + Vec2::splat(6.0),
        Align2::LEFT_TOP,
        "Stage floor, 1 m grid — draw the path",
        FontId::proportional(12.0),
        ui.visuals().weak_text_color(),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mapping_round_trips_and_clamps_to_the_stage() {
        let mapping = FloorMapping::fit(Rect::from_min_size(Pos2::ZERO, Vec2::new(500.0, 300.0)));
        let p = FloorVec::new(1.5, -2.0);
        assert!((mapping.to_floor(mapping.to_screen(p)) - p).length() < 1e-4);
        assert_eq!(
            mapping.to_floor(Pos2::new(-1000.0, 1000.0)),
            FloorVec::new(-5.0, 4.0)
        );
    }
}
