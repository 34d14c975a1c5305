//! The kiosk's overlays: the idle timer and close guard, the attract loop, an on-screen PIN pad
//! and the operator panel.

use super::kiosk::{self, IdleAction, Kiosk, PinPurpose};
use super::{ChoreoApp, Screen};
use crate::gui::model::{AppAction, ProjectSession};
use crate::gui::widgets::stage::{self, StageDancer};

impl ChoreoApp {
    /// Idle timer, close guard and overlays of kiosk mode.
    pub(super) fn kiosk_frame(&mut self, ctx: &egui::Context, actions: &mut Vec<AppAction>) {
        let visitor = self.tabs.iter().any(|tab| tab.visitor_present());
        let Some(kiosk) = &mut self.kiosk else {
            return;
        };
        // Somebody stepping up to the sensor starts a session, as a touch would.
        if visitor
            && self.screen == Screen::Start
            && kiosk.pin_pad.is_none()
            && !kiosk.operator_panel
        {
            actions.push(AppAction::NewProject);
        }
        if ctx.input(|i| i.viewport().close_requested()) && !kiosk.quit_allowed {
            ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
            kiosk.ask_pin(PinPurpose::Quit);
        }
        let now = ctx.input(|i| i.time);
        let had_input = ctx.input(kiosk::had_user_input) || visitor;
        let (idle, next_s) = kiosk.tick(now, had_input);
        if next_s.is_finite() {
            ctx.request_repaint_after(std::time::Duration::from_secs_f64(next_s.max(0.05)));
        }
        let attract = kiosk.attract;
        if idle == IdleAction::Reset {
            kiosk.pin_pad = None;
            kiosk.operator_panel = false;
            self.replace_project(ProjectSession::default());
            self.screen = Screen::Start;
        }
        if attract {
            self.attract_ui(ctx);
        }
        let Some(kiosk) = &mut self.kiosk else {
            return;
        };
        if let Some(purpose) = pin_pad_ui(ctx, kiosk) {
            match purpose {
                PinPurpose::OpenOperatorPanel => kiosk.operator_panel = true,
                PinPurpose::Quit => {
                    kiosk.quit_allowed = true;
                    actions.push(AppAction::Quit);
                }
            }
        }
        if kiosk.operator_panel {
            operator_panel_ui(ctx, kiosk, actions);
        }
    }

    /// The attract loop: the library's dances play full screen until someone touches it.
    fn attract_ui(&mut self, ctx: &egui::Context) {
        let time_s = ctx.input(|i| i.time) as f32;
        egui::Area::new(egui::Id::unique("attract"))
            .order(egui::Order::Foreground)
            .fixed_pos(egui::Pos2::ZERO)
            .show(ctx, |ui| {
                let rect = ctx.content_rect();
                ui.painter().rect_filled(rect, 0.0, ui.visuals().panel_fill);
                ui.allocate_rect(rect, egui::Sense::click());
                let clips = self.services.clips();
                if !clips.is_empty() {
                    // A new dance every 8 s.
                    let pick = (time_s / 8.0) as usize % clips.len();
                    let clip_id = clips[pick].clip_id;
                    if let Some(clip) = self.services.clip(clip_id) {
                        let frame = ((time_s * clip.fps) as usize) % clip.frame_count().max(1);
                        let stage =
                            rect.shrink2(egui::vec2(rect.width() * 0.1, rect.height() * 0.15));
                        let mut stage_ui = ui.new_child(egui::UiBuilder::new().max_rect(stage));
                        let backend = self.services.stage_backend();
                        stage::stage_ui(
                            &mut stage_ui,
                            backend,
                            &mut self.attract_view,
                            &[StageDancer::solo(clip.as_ref(), frame)],
                            stage.size(),
                        );
                    }
                }
                // With a sensor the visitor only has to step up; without one, touch.
                let prompt = if self.options.sensor.is_some() {
                    "Step in front of the screen, strike a pose and find your dance"
                } else {
                    "Strike a pose and find your dance — touch to start"
                };
                ui.painter().text(
                    rect.center_bottom() - egui::vec2(0.0, rect.height() * 0.07),
                    egui::Align2::CENTER_CENTER,
                    prompt,
                    egui::FontId::proportional(36.0),
                    ui.visuals().strong_text_color(),
                );
            });
        ctx.request_repaint_after(std::time::Duration::from_millis(33));
    }
}

/// Shows the PIN pad if one is open; returns the purpose once the right PIN was entered.
pub fn pin_pad_ui(ctx: &egui::Context, kiosk: &mut Kiosk) -> Option<PinPurpose> {
    let pad = kiosk.pin_pad.as_mut()?;
    let mut submit = false;
    let mut cancel = false;
    egui::Modal::new(egui::Id::unique("pin pad")).show(ctx, |ui| {
        ui.heading(match pad.purpose {
            PinPurpose::OpenOperatorPanel => "Operator PIN",
            PinPurpose::Quit => "Operator PIN to quit",
        });
        let shown: String = "*".repeat(pad.digits.len());
        ui.label(
            egui::RichText::new(if shown.is_empty() {
                " ".to_owned()
            } else {
                shown
            })
            .size(32.0),
        );
        if pad.wrong {
            ui.colored_label(ui.visuals().error_fg_color, "Wrong PIN");
        }
        let key = egui::vec2(72.0, 60.0);
        egui::Grid::new("pin keys")
            .spacing([10.0, 10.0])
            .show(ui, |ui| {
                for row in [["1", "2", "3"], ["4", "5", "6"], ["7", "8", "9"]] {
                    for digit in row {
                        if ui.add_sized(key, egui::Button::new(digit)).clicked()
                            && pad.digits.len() < 12
                        {
                            pad.digits.push_str(digit);
                        }
                    }
                    ui.end_row();
                }
                if ui.add_sized(key, egui::Button::new("Cancel")).clicked() {
                    cancel = true;
                }
                if ui.add_sized(key, egui::Button::new("0")).clicked() && pad.digits.len() < 12 {
                    pad.digits.push('0');
                }
                if ui.add_sized(key, egui::Button::new("OK")).clicked() {
                    submit = true;
                }
                ui.end_row();
            });
    });
    if cancel {
        kiosk.pin_pad = None;
        return None;
    }
    if submit { kiosk.submit_pin() } else { None }
}

/// The operator panel: export permission, USB folder, timers, saving the config, quitting.
pub fn operator_panel_ui(ctx: &egui::Context, kiosk: &mut Kiosk, actions: &mut Vec<AppAction>) {
    let mut close = false;
    egui::Modal::new(egui::Id::unique("operator panel")).show(ctx, |ui| {
        ui.heading("Operator");
        ui.checkbox(
            &mut kiosk.config.export_allowed,
            "Allow visitors to export to USB",
        );
        ui.horizontal(|ui| {
            let label = ui.label("USB folder");
            let mut text = kiosk
                .config
                .usb_export_dir
                .as_ref()
                .map(|p| p.display().to_string())
                .unwrap_or_default();
            if ui
                .text_edit_singleline(&mut text)
                .labelled_by(label.id)
                .changed()
            {
                kiosk.config.usb_export_dir = (!text.trim().is_empty()).then(|| text.trim().into());
            }
        });
        if kiosk.config.export_allowed && kiosk.config.export_dir().is_none() {
            ui.colored_label(
                ui.visuals().warn_fg_color,
                "That folder does not exist (is the stick mounted?)",
            );
        }
        ui.add(
            egui::Slider::new(&mut kiosk.config.attract_after_s, 10.0..=600.0)
                .text("s idle until the attract loop"),
        );
        ui.add(
            egui::Slider::new(&mut kiosk.config.reset_after_s, 20.0..=1800.0)
                .text("s idle until reset"),
        );
        ui.horizontal(|ui| {
            if ui.button("Save settings").clicked() {
                actions.push(AppAction::SaveKioskConfig);
            }
            if ui.button("Close").clicked() {
                close = true;
            }
            if ui.button("Quit Choreo").clicked() {
                kiosk.quit_allowed = true;
                actions.push(AppAction::Quit);
            }
        });
    });
    if close {
        kiosk.operator_panel = false;
    }
}
