//! The rig panel: a preset or a rig file, and each sensor's place on the stage (floor x–z and
//! height, aimed at the dancer), editable; rig files are opened and saved through the app.

use choreo_core::capture::rig::{AIM_M, PRESETS, Rig, RigidTransform};

use super::CaptureTab;
use crate::gui::model::AppAction;
use crate::gui::tabs::TabContext;

impl CaptureTab {
    pub(super) fn rig_ui(&mut self, ui: &mut egui::Ui, ctx: &mut TabContext<'_>) {
        ui.heading("Rig");
        ui.horizontal(|ui| {
            egui::ComboBox::from_label("preset")
                .selected_text(self.rig.name.clone())
                .show_ui(ui, |ui| {
                    for (name, about) in PRESETS {
                        let response = ui
                            .selectable_label(self.rig.name == name, name)
                            .on_hover_text(about);
                        if response.clicked()
                            && let Some(rig) = Rig::preset(name)
                        {
                            self.rig = rig;
                            self.settings.rig_preset = name.to_owned();
                        }
                    }
                });
            if !ctx.kiosk {
                if ui.button("Open rig…").clicked() {
                    ctx.actions.push(AppAction::OpenRigDialog);
                }
                if ui.button("Save rig…").clicked() {
                    ctx.actions.push(AppAction::SaveRigDialog {
                        rig: Box::new(self.rig.clone()),
                    });
                }
            }
        });
        let front = self.rig.front;
        egui::Grid::new("rig sensors")
            .num_columns(5)
            .striped(true)
            .show(ui, |ui| {
                for header in ["sensor", "kind", "x m", "z m", "height m"] {
                    ui.strong(header);
                }
                ui.end_row();
                for (index, sensor) in self.rig.sensors.iter_mut().enumerate() {
                    let label = if index == front {
                        format!("{} (front)", sensor.name)
                    } else {
                        sensor.name.clone()
                    };
                    ui.label(label);
                    ui.label(sensor.kind.name());
                    let mut at_m = sensor.world_from_sensor.translation_m;
                    let mut changed = false;
                    for (value, what) in [(&mut at_m.x, "x"), (&mut at_m.z, "z")] {
                        changed |= ui
                            .add(
                                egui::DragValue::new(value)
                                    .speed(0.02)
                                    .range(-8.0..=8.0)
                                    .max_decimals(2)
                                    .suffix(" m"),
                            )
                            .on_hover_text(format!("{} {what} position", sensor.name))
                            .changed();
                    }
                    changed |= ui
                        .add(
                            egui::DragValue::new(&mut at_m.y)
                                .speed(0.02)
                                .range(0.1..=4.0)
                                .max_decimals(2)
                                .suffix(" m"),
                        )
                        .on_hover_text(format!("{} height", sensor.name))
                        .changed();
                    // A moved sensor keeps aiming at the dancer.
                    if changed && let Some(moved) = RigidTransform::looking_at(at_m, AIM_M) {
                        sensor.world_from_sensor = moved;
                    }
                    ui.end_row();
                }
            });
    }
}
