//! The joint-mapping dialog's contents, for a file an import paused: the 21 canonical joints,
//! each a choice among the file's joints and End Sites (optionally halfway to a second one, the
//! map syntax's `A+B`), pre-filled by the automatic map with its confidence; the mapped pose on
//! the stage with the retarget residual; buttons to import, save the map or skip the file.
//! Reports what the user did as [`MapAction`]s; the choices live in the review worker.

use egui::{Color32, RichText, Vec2};
use glam::Vec3;

use choreo_core::io::bvh::CONFIDENT_RATIO;
use choreo_core::skeleton::Joint;
use choreo_core::skeleton::retarget::SourcePoint;
use choreo_stage::OrbitCamera;

use super::stage::{self, StageDancer};
use crate::gui::model::{MapAction, PointPart};
use crate::gui::workers::mapping::{MapDraft, TrialState};
use crate::gui::workers::services::StageBackend;
use crate::stage_bridge::StageView;

/// What the dialog shows.
pub struct MapDialogView<'a> {
    /// The file shown and the choices; `None` while the next file is read.
    pub draft: Option<&'a MapDraft>,
    /// Files waiting after this one.
    pub remaining: usize,
    pub backend: StageBackend,
}

/// The preview's camera: near enough to see the dancer's joints.
pub fn preview_view() -> StageView {
    StageView {
        camera: OrbitCamera {
            target_m: Vec3::new(0.0, 0.95, 0.0),
            yaw_rad: -0.4,
            pitch_rad: 0.15,
            distance_m: 2.4,
            ..OrbitCamera::default()
        },
        ..StageView::default()
    }
}

/// Size of the stage preview, in points.
const STAGE_SIZE: Vec2 = Vec2::new(330.0, 360.0);

fn point_label(point: Option<&SourcePoint>) -> String {
    point.map_or_else(|| "—".to_owned(), ToString::to_string)
}

/// One part of one joint's point: a combo box among the file's points (`None` offered for the
/// second part only).
fn part_ui(
    ui: &mut egui::Ui,
    draft: &MapDraft,
    joint: Joint,
    part: PointPart,
    actions: &mut Vec<MapAction>,
) {
    let index = match part {
        PointPart::Point => 0,
        PointPart::HalfwayTo => 1,
    };
    let current = draft.parts[joint.index()][index].clone();
    let mut chosen = current.clone();
    let response = egui::ComboBox::from_id_salt(("joint map", joint.index(), index))
        .width(130.0)
        .height(320.0)
        .selected_text(point_label(current.as_ref()))
        .show_ui(ui, |ui| {
            if part == PointPart::HalfwayTo {
                ui.selectable_value(&mut chosen, None, "—");
            }
            for point in &draft.subject.choices {
                ui.selectable_value(&mut chosen, Some(point.clone()), point.to_string());
            }
        })
        .response;
    let label = match part {
        PointPart::Point => format!("{joint} point"),
        PointPart::HalfwayTo => format!("{joint} halfway to"),
    };
    let value = point_label(current.as_ref());
    response.widget_info(|| {
        let mut info = egui::WidgetInfo::labeled(egui::Role::ComboBox, true, &label);
        info.current_text_value = Some(value.clone());
        info
    });
    if chosen != current {
        actions.push(MapAction::Choose {
            joint,
            part,
            point: chosen,
        });
    }
}

fn joints_ui(ui: &mut egui::Ui, draft: &MapDraft, actions: &mut Vec<MapAction>) {
    let proposal = &draft.subject.proposal;
    let residual = match &draft.trial {
        TrialState::Done(trial) => Some(&trial.residual),
        _ => None,
    };
    egui::Grid::new("joint map grid")
        .num_columns(5)
        .striped(true)
        .spacing([8.0, 3.0])
        .show(ui, |ui| {
            ui.strong("Joint");
            ui.strong("Point");
            ui.strong("Halfway to");
            ui.strong("Auto").on_hover_text(
                "How sure the automatic mapping was of its point (1 = the name and the shape \
                 agree); \"you\" where you changed it",
            );
            ui.strong("Error").on_hover_text(
                "Mean distance of the canonical joint from its point over the tried frames",
            );
            ui.end_row();
            for joint in Joint::ALL {
                ui.label(joint.name());
                part_ui(ui, draft, joint, PointPart::Point, actions);
                part_ui(ui, draft, joint, PointPart::HalfwayTo, actions);
                if draft.is_changed(joint) {
                    ui.label("you");
                } else {
                    let confidence = proposal.confidence_ratio[joint.index()];
                    let text = RichText::new(format!("{confidence:.1}"));
                    if confidence < CONFIDENT_RATIO {
                        ui.label(text.color(ui.visuals().warn_fg_color));
                    } else {
                        ui.label(text);
                    }
                }
                match residual {
                    Some(residual) => ui.label(format!(
                        "{:.0} mm",
                        residual.per_joint_mean_m[joint.index()] * 1e3
                    )),
                    None => ui.weak("…"),
                };
                ui.end_row();
            }
        });
}

fn preview_ui(ui: &mut egui::Ui, draft: &MapDraft, backend: StageBackend, view: &mut StageView) {
    match &draft.trial {
        TrialState::Done(trial) => {
            // The first kept frame, stood at the stage's centre.
            let root = trial
                .clip
                .root_positions_m
                .first()
                .copied()
                .unwrap_or_default();
            let dancer = StageDancer {
                offset_m: Vec3::new(-root.x, 0.0, -root.z),
                ..StageDancer::solo(&trial.clip, 0)
            };
            stage::stage_ui(ui, backend, view, &[dancer], STAGE_SIZE);
            ui.label(format!("Standing height {:.2} m", trial.standing_height_m));
            ui.label(format!("Retarget residual: {}", trial.residual.summary()));
            for warning in &trial.warnings {
                ui.colored_label(ui.visuals().warn_fg_color, warning);
            }
        }
        other => {
            let (rect, _) = ui.allocate_exact_size(STAGE_SIZE, egui::Sense::hover());
            ui.painter()
                .rect_filled(rect, 6.0, Color32::from_rgb(24, 26, 34));
            match other {
                TrialState::Running => {
                    ui.horizontal(|ui| {
                        ui.spinner();
                        ui.label("Trying the map…");
                    });
                }
                TrialState::Incomplete(missing) => {
                    let names: Vec<&str> = missing.iter().map(|j| j.name()).collect();
                    ui.colored_label(
                        ui.visuals().warn_fg_color,
                        format!("Choose a point for {}", names.join(", ")),
                    );
                }
                TrialState::Failed(err) => {
                    ui.colored_label(ui.visuals().error_fg_color, err);
                }
                TrialState::Done(_) => {}
            }
        }
    }
}

/// The dialog's contents; what the user asked for is returned.
pub fn map_dialog_ui(
    ui: &mut egui::Ui,
    view: &MapDialogView<'_>,
    stage_view: &mut StageView,
) -> Vec<MapAction> {
    let mut actions = Vec::new();
    let Some(draft) = view.draft else {
        ui.horizontal(|ui| {
            ui.spinner();
            ui.label("Reading the next file…");
        });
        return actions;
    };
    ui.heading(format!("Map the joints of {}", draft.subject.file_name()));
    ui.label(format!(
        "Import paused this file: {}.",
        draft.subject.reason
    ));
    ui.weak(
        "Each canonical joint follows a point of the file's skeleton: a joint, its End Site, or \
         halfway between two. The automatic mapping filled them in.",
    );
    ui.add_space(4.0);
    ui.horizontal_top(|ui| {
        ui.vertical(|ui| {
            egui::ScrollArea::vertical()
                .id_salt("joint map rows")
                .max_height(510.0)
                .show(ui, |ui| joints_ui(ui, draft, &mut actions));
        });
        ui.add_space(12.0);
        ui.vertical(|ui| {
            // Room for the text below the stage, so the dialog keeps its size while trying.
            ui.set_min_size(STAGE_SIZE + Vec2::new(0.0, 110.0));
            ui.set_max_width(STAGE_SIZE.x);
            preview_ui(ui, draft, view.backend, stage_view);
        });
    });
    ui.separator();
    let tried = matches!(draft.trial, TrialState::Done(_));
    let complete = draft.map().is_ok();
    ui.horizontal(|ui| {
        if ui
            .add_enabled(tried, egui::Button::new("Import with this map"))
            .clicked()
        {
            actions.push(MapAction::Import);
        }
        if ui
            .add_enabled(
                tried && view.remaining > 0,
                egui::Button::new("Use for the remaining files"),
            )
            .on_hover_text("Import this file and every file still waiting with this map")
            .clicked()
        {
            actions.push(MapAction::UseForRemaining);
        }
        if ui
            .add_enabled(complete, egui::Button::new("Save map…"))
            .clicked()
        {
            actions.push(MapAction::SaveDialog);
        }
        if ui.button("Skip file").clicked() {
            actions.push(MapAction::Skip);
        }
        if view.remaining > 0 {
            ui.weak(format!("{} more file(s) waiting", view.remaining));
        }
    });
    actions
}
