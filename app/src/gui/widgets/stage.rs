//! The stage widget: dancers on the wgpu stage through `stage_bridge`, with a set-picker
//! overlay. Without a wgpu renderer (a GL fallback) a flat oblique view with stick figures stands in.

use egui::{Color32, Pos2, Rect, Sense, Stroke, Vec2};
use glam::Vec3;

use choreo_core::motion::Clip;
use choreo_core::motion::mirror::mirror_joints;
use choreo_core::skeleton::Joint;
use choreo_stage::{CharacterId, DancerPose, Markers, StagePreset};

use super::path_canvas::STAGE_HALF_EXTENT_M;
use crate::gui::workers::services::StageBackend;
use crate::stage_bridge::{self, StageView};

/// Colours given to dancers in order (linear RGB tints).
pub const TINTS: [[f32; 3]; 8] = [
    [1.0, 1.0, 1.0],
    [0.55, 0.75, 1.0],
    [1.0, 0.7, 0.5],
    [0.7, 1.0, 0.6],
    [1.0, 0.6, 0.85],
    [1.0, 0.95, 0.5],
    [0.6, 1.0, 0.95],
    [0.8, 0.7, 1.0],
];

/// One dancer in one frame, as a stage view shows it.
#[derive(Clone, Copy, Debug)]
pub struct StageDancer<'a> {
    pub clip: &'a Clip,
    /// Frame of `clip` (clamped to its last).
    pub frame: usize,
    pub character: CharacterId,
    /// Added to the clip's root after mirroring (world, metres).
    pub offset_m: Vec3,
    /// Dances the mirror image (see `synth::formation`).
    pub mirror: bool,
}

impl<'a> StageDancer<'a> {
    /// The mannequin dancing `clip` where it was recorded.
    pub fn solo(clip: &'a Clip, frame: usize) -> Self {
        Self {
            clip,
            frame,
            character: CharacterId::MANNEQUIN,
            offset_m: Vec3::ZERO,
            mirror: false,
        }
    }

    /// The renderer's pose of this dancer, tinted.
    pub fn pose(&self, tint: [f32; 3]) -> DancerPose {
        let pose = DancerPose::from_clip(self.character, self.clip, self.frame, Vec3::ZERO, tint);
        let mut pose = if self.mirror {
            pose.mirrored_across_x()
        } else {
            pose
        };
        pose.root_m += self.offset_m;
        pose
    }

    /// World joint positions (metres) for the flat view.
    fn joint_positions_m(&self) -> [Vec3; choreo_core::skeleton::JOINT_COUNT] {
        let frame = self.frame.min(self.clip.frame_count().saturating_sub(1));
        let positions = self.clip.joint_positions(frame);
        let positions = if self.mirror {
            mirror_joints(&positions)
        } else {
            positions
        };
        positions.map(|p| p + self.offset_m)
    }
}

/// The key a stage set is saved under in project files (`"theatre"`, `"studio"`, `"open-air"`).
pub fn preset_key(preset: StagePreset) -> String {
    preset.name().to_lowercase().replace(' ', "-")
}

/// The stage set saved under `key` (case and separators ignored); the theatre if unknown.
pub fn parse_preset(key: &str) -> StagePreset {
    let simple = |s: &str| s.to_lowercase().replace([' ', '-', '_'], "");
    StagePreset::ALL
        .into_iter()
        .find(|p| simple(p.name()) == simple(key))
        .unwrap_or_default()
}

/// The stage in `size`, showing `dancers` (tinted in order).
pub fn stage_ui(
    ui: &mut egui::Ui,
    backend: StageBackend,
    view: &mut StageView,
    dancers: &[StageDancer<'_>],
    size: Vec2,
) -> egui::Response {
    let response = match backend {
        StageBackend::Wgpu => {
            let poses = dancers
                .iter()
                .enumerate()
                .map(|(i, dancer)| dancer.pose(TINTS[i % TINTS.len()]))
                .collect();
            stage_bridge::stage_sized_ui(ui, view, poses, Markers::default(), size)
        }
        StageBackend::Flat => flat_stage_ui(ui, dancers, size),
    };
    response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Canvas, true, "Stage"));
    // The set picker sits in the stage's top-right corner.
    let picker = Rect::from_min_size(
        response.rect.right_top() + egui::vec2(-186.0, 6.0),
        egui::vec2(180.0, 24.0),
    );
    // A child Ui placed over the stage: it must not move the parent's cursor.
    let mut picker_ui = ui.new_child(egui::UiBuilder::new().max_rect(picker));
    egui::ComboBox::from_label("Set")
        .width(136.0)
        .selected_text(view.preset.name())
        .show_ui(&mut picker_ui, |ui| {
            for preset in StagePreset::ALL {
                ui.selectable_value(&mut view.preset, preset, preset.name());
            }
        });
    response
}

/// Projects a world point for the flat oblique stage view in `rect`.
fn project(rect: Rect, p: Vec3) -> Pos2 {
    let px_per_m = (rect.width() / (2.0 * STAGE_HALF_EXTENT_M.x + 1.0)).min(rect.height() / 4.2);
    // Looking from the audience (+Z), slightly from above: depth lifts points up the screen.
    Pos2::new(
        rect.center().x + p.x * px_per_m,
        rect.bottom() - rect.height() * 0.3 - (p.y - p.z * 0.35) * px_per_m,
    )
}

fn flat_stage_ui(ui: &mut egui::Ui, dancers: &[StageDancer<'_>], size: Vec2) -> egui::Response {
    let (rect, response) = ui.allocate_exact_size(size, Sense::click_and_drag());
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
        let (a, b) = (
            Vec3::new(x as f32, 0.0, -hz as f32),
            Vec3::new(x as f32, 0.0, hz as f32),
        );
        painter.line_segment([project(rect, a), project(rect, b)], grid);
    }
    for z in -hz..=hz {
        let (a, b) = (
            Vec3::new(-hx as f32, 0.0, z as f32),
            Vec3::new(hx as f32, 0.0, z as f32),
        );
        painter.line_segment([project(rect, a), project(rect, b)], grid);
    }
    for dancer in dancers {
        let positions = dancer.joint_positions_m();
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
