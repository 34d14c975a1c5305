//! The posable on-screen mannequin: front and side views, head, hands and ankles dragged with
//! two-bone IK. Its posture feeds the motion search like a sensor would.

use egui::{Color32, Pos2, Rect, Response, Sense, Stroke, Ui, Vec2};
use glam::Vec3;

use choreo_core::skeleton::{Joint, JointPositions, Skeleton};

/// The joints the user can drag, with their accessibility labels.
pub const HANDLES: [(Joint, &str); 5] = [
    (Joint::Head, "Head handle"),
    (Joint::HandLeft, "Left hand handle"),
    (Joint::HandRight, "Right hand handle"),
    (Joint::AnkleLeft, "Left foot handle"),
    (Joint::AnkleRight, "Right foot handle"),
];

/// Which orthographic view a drag happens in: it decides which world axes the screen moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MannequinView {
    /// Looking at the dancer's front from +Z: screen right is world +X (the dancer's left).
    Front,
    /// Looking at the dancer's right side from −X: screen right is world +Z (where it faces).
    Side,
}

impl MannequinView {
    fn axes(self) -> Vec3 {
        match self {
            Self::Front => Vec3::X,
            Self::Side => Vec3::Z,
        }
    }
}

/// A posture being posed by hand, in model space (root above the origin, feet on y = 0).
#[derive(Clone, Debug, PartialEq)]
pub struct Mannequin {
    pub positions_m: JointPositions,
}

impl Default for Mannequin {
    /// An adult standing relaxed, arms hanging slightly away from the body.
    fn default() -> Self {
        Self::standing(&Skeleton::default())
    }
}

impl Mannequin {
    /// A relaxed standing posture of `skeleton`: legs straight, arms 20° out from the body.
    pub fn standing(skeleton: &Skeleton) -> Self {
        use Joint::*;
        let mut p = skeleton.rest_positions_m();
        let length = |j: Joint| skeleton.bone_lengths_m[j.index()];
        for (side, sign) in [(0_usize, 1.0_f32), (1, -1.0)] {
            let [shoulder, elbow, wrist, hand] = if side == 0 {
                [ShoulderLeft, ElbowLeft, WristLeft, HandLeft]
            } else {
                [ShoulderRight, ElbowRight, WristRight, HandRight]
            };
            let down = Vec3::new(sign * 0.34, -0.94, 0.0).normalize_or_zero();
            p[elbow.index()] = p[shoulder.index()] + down * length(elbow);
            p[wrist.index()] = p[elbow.index()] + down * length(wrist);
            p[hand.index()] = p[wrist.index()] + down * length(hand);
        }
        let lowest = p.iter().map(|v| v.y).fold(f32::INFINITY, f32::min);
        Self {
            positions_m: p.map(|v| v - Vec3::Y * lowest),
        }
    }

    /// Moves `effector` (a joint of [`HANDLES`]) towards `target_m`, keeping every bone length.
    pub fn drag(&mut self, effector: Joint, target_m: Vec3) {
        use Joint::*;
        let p = &mut self.positions_m;
        match effector {
            Head => {
                let base = p[SpineShoulder.index()];
                let neck_m = p[Neck.index()].distance(base);
                let head_m = p[Head.index()].distance(p[Neck.index()]);
                let dir = (target_m - base).try_normalize().unwrap_or(Vec3::Y);
                // The head cannot fold below the shoulders.
                let dir = if dir.y < 0.2 {
                    Vec3::new(dir.x, 0.2, dir.z).normalize_or_zero()
                } else {
                    dir
                };
                p[Neck.index()] = base + dir * neck_m;
                p[Head.index()] = p[Neck.index()] + dir * head_m;
            }
            HandLeft | HandRight => {
                let (shoulder, elbow, wrist) = if effector == HandLeft {
                    (ShoulderLeft, ElbowLeft, WristLeft)
                } else {
                    (ShoulderRight, ElbowRight, WristRight)
                };
                let wrist_ratio = {
                    let a = p[wrist.index()].distance(p[elbow.index()]);
                    let b = p[effector.index()].distance(p[wrist.index()]);
                    if a + b > 0.0 { a / (a + b) } else { 0.5 }
                };
                let (new_elbow, new_hand) = solve_two_bone(
                    p[shoulder.index()],
                    p[elbow.index()],
                    p[effector.index()],
                    target_m,
                    Vec3::NEG_Z,
                );
                p[elbow.index()] = new_elbow;
                p[effector.index()] = new_hand;
                p[wrist.index()] = new_elbow.lerp(new_hand, wrist_ratio);
            }
            AnkleLeft | AnkleRight => {
                let (hip, knee, foot) = if effector == AnkleLeft {
                    (HipLeft, KneeLeft, FootLeft)
                } else {
                    (HipRight, KneeRight, FootRight)
                };
                let foot_offset = p[foot.index()] - p[effector.index()];
                let (new_knee, new_ankle) = solve_two_bone(
                    p[hip.index()],
                    p[knee.index()],
                    p[effector.index()],
                    target_m,
                    Vec3::Z,
                );
                p[knee.index()] = new_knee;
                p[effector.index()] = new_ankle;
                p[foot.index()] = new_ankle + foot_offset;
            }
            _ => {}
        }
    }
}

/// Two-bone IK on positions: moves `mid` and `end` so that `end` reaches `target` as closely as
/// the bone lengths allow, keeping the limb in its current bending plane (or bending towards
/// `pole_hint` when the limb is straight). Returns the new (mid, end).
pub fn solve_two_bone(
    root: Vec3,
    mid: Vec3,
    end: Vec3,
    target: Vec3,
    pole_hint: Vec3,
) -> (Vec3, Vec3) {
    let upper_m = root.distance(mid);
    let lower_m = mid.distance(end);
    let to_target = target - root;
    let min_m = (upper_m - lower_m).abs() + 1e-4;
    let max_m = (upper_m + lower_m - 1e-4).max(min_m);
    let reach_m = to_target.length().clamp(min_m, max_m);
    let Some(dir) = to_target
        .try_normalize()
        .or_else(|| (end - root).try_normalize())
    else {
        return (mid, end);
    };
    let bend = mid - root;
    let off_axis = bend - dir * bend.dot(dir);
    let pole = off_axis
        .try_normalize()
        .or_else(|| (pole_hint - dir * pole_hint.dot(dir)).try_normalize())
        .unwrap_or_else(|| dir.any_orthonormal_vector());
    // Law of cosines: how far along the root→target line the middle joint projects.
    let along_m = (upper_m * upper_m - lower_m * lower_m + reach_m * reach_m) / (2.0 * reach_m);
    let height_m = (upper_m * upper_m - along_m * along_m).max(0.0).sqrt();
    (root + dir * along_m + pole * height_m, root + dir * reach_m)
}

/// Maps model space to one view's screen rectangle.
struct ViewMapping {
    view: MannequinView,
    rect: Rect,
    px_per_m: f32,
}

impl ViewMapping {
    fn new(view: MannequinView, rect: Rect) -> Self {
        // 2.2 m of height fills the view, so raised hands stay visible.
        Self {
            view,
            rect,
            px_per_m: rect.height() / 2.2,
        }
    }

    fn to_screen(&self, p: Vec3) -> Pos2 {
        let horizontal = p.dot(self.view.axes());
        Pos2::new(
            self.rect.center().x + horizontal * self.px_per_m,
            self.rect.bottom() - 0.05 * self.rect.height() - p.y * self.px_per_m,
        )
    }

    /// The world point under `screen`, keeping `keep`'s coordinate along the view's depth axis.
    fn to_world(&self, screen: Pos2, keep: Vec3) -> Vec3 {
        let horizontal = (screen.x - self.rect.center().x) / self.px_per_m;
        let y = (self.rect.bottom() - 0.05 * self.rect.height() - screen.y) / self.px_per_m;
        match self.view {
            MannequinView::Front => Vec3::new(horizontal, y, keep.z),
            MannequinView::Side => Vec3::new(keep.x, y, horizontal),
        }
    }
}

/// Shows the mannequin in front and side views and lets the user drag its handles. The response
/// reports `changed()` while the posture moves.
pub fn mannequin_ui(ui: &mut Ui, mannequin: &mut Mannequin, size: Vec2) -> Response {
    let (rect, mut response) = ui.allocate_exact_size(size, Sense::hover());
    let gap = 8.0;
    let front_rect = Rect::from_min_size(
        rect.min,
        Vec2::new((rect.width() - gap) * 0.5, rect.height()),
    );
    let side_rect = Rect::from_min_size(
        Pos2::new(front_rect.right() + gap, rect.top()),
        front_rect.size(),
    );
    let handle_radius = (ui.spacing().interact_size.y * 0.45).max(8.0);
    let mut changed = false;
    for (view, view_rect, title) in [
        (MannequinView::Front, front_rect, "Front"),
        (MannequinView::Side, side_rect, "Side"),
    ] {
        let mapping = ViewMapping::new(view, view_rect);
        let painter = ui.painter().with_clip_rect(view_rect);
        painter.rect_filled(view_rect, 6.0, ui.visuals().extreme_bg_color);
        painter.text(
            view_rect.left_top() + Vec2::splat(6.0),
            egui::Align2::LEFT_TOP,
            title,
            egui::FontId::proportional(12.0),
            ui.visuals().weak_text_color(),
        );
        let floor_y = mapping.to_screen(Vec3::ZERO).y;
        painter.hline(
            view_rect.x_range().shrink(8.0),
            floor_y,
            Stroke::new(1.0, ui.visuals().weak_text_color()),
        );
        for (joint, label) in HANDLES {
            let id = ui.scope_id().with(("mannequin", title, joint.index()));
            let centre = mapping.to_screen(mannequin.positions_m[joint.index()]);
            let handle_rect = Rect::from_center_size(centre, Vec2::splat(2.0 * handle_radius));
            let handle = ui.interact(handle_rect, id, Sense::drag());
            let label = format!("{title} {}", label.to_lowercase());
            handle.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Button, true, &label));
            if handle.dragged()
                && let Some(pointer) = handle.interact_pointer_pos()
            {
                let keep = mannequin.positions_m[joint.index()];
                mannequin.drag(joint, mapping.to_world(pointer, keep));
                changed = true;
            }
            let hot = handle.hovered() || handle.dragged();
            painter.circle(
                centre,
                if hot {
                    handle_radius
                } else {
                    handle_radius * 0.75
                },
                Color32::from_rgba_unmultiplied(255, 210, 0, if hot { 140 } else { 70 }),
                Stroke::new(1.5, Color32::from_rgb(255, 200, 0)),
            );
        }
        let points = mannequin.positions_m.map(|p| mapping.to_screen(p));
        for joint in Joint::ALL {
            if let Some(parent) = joint.parent() {
                let colour = match joint.name() {
                    n if n.ends_with("Left") => Color32::from_rgb(80, 160, 255),
                    n if n.ends_with("Right") => Color32::from_rgb(255, 140, 60),
                    _ => ui.visuals().strong_text_color(),
                };
                painter.line_segment(
                    [points[parent.index()], points[joint.index()]],
                    Stroke::new(4.0, colour),
                );
            }
        }
        painter.circle_filled(
            points[Joint::Head.index()],
            10.0,
            ui.visuals().strong_text_color(),
        );
    }
    if changed {
        response.mark_changed();
    }
    response
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lengths(p: &JointPositions) -> Vec<f32> {
        Skeleton::measure(p).bone_lengths_m.to_vec()
    }

    #[test]
    fn dragging_keeps_bone_lengths_and_reaches_targets() {
        let mut mannequin = Mannequin::default();
        let before = lengths(&mannequin.positions_m);
        let target = Vec3::new(0.3, 2.0, 0.2);
        mannequin.drag(Joint::HandLeft, target);
        let reached = mannequin.positions_m[Joint::HandLeft.index()];
        // The arm cannot reach 2 m up from a 1.45 m shoulder, so it points there fully stretched.
        let shoulder = mannequin.positions_m[Joint::ShoulderLeft.index()];
        let dir = (target - shoulder).normalize_or_zero();
        assert!((reached - shoulder).normalize_or_zero().dot(dir) > 0.999);
        let near = shoulder + Vec3::new(0.2, 0.1, 0.3);
        mannequin.drag(Joint::HandLeft, near);
        assert!(mannequin.positions_m[Joint::HandLeft.index()].distance(near) < 1e-3);
        mannequin.drag(Joint::AnkleRight, Vec3::new(-0.3, 0.5, 0.4));
        mannequin.drag(Joint::Head, Vec3::new(0.0, 1.6, 0.5));
        let after = lengths(&mannequin.positions_m);
        for (joint, (a, b)) in Joint::ALL.iter().zip(before.iter().zip(&after)) {
            // The wrist is re-placed on the straight elbow→hand line, which shortens nothing
            // beyond the bend it already had.
            assert!((a - b).abs() < 0.02, "{joint}: {a} vs {b}");
        }
    }

    #[test]
    fn straight_limb_bends_towards_the_pole_hint() {
        let (mid, end) = solve_two_bone(
            Vec3::ZERO,
            Vec3::new(0.0, -0.4, 0.0),
            Vec3::new(0.0, -0.8, 0.0),
            Vec3::new(0.0, -0.5, 0.0),
            Vec3::Z,
        );
        assert!(mid.z > 0.1, "knee goes forward: {mid}");
        assert!(end.distance(Vec3::new(0.0, -0.5, 0.0)) < 1e-4);
    }
}
