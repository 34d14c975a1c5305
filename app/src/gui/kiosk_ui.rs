//! The kiosk's operator dialogs: an on-screen PIN pad and the operator panel.

use super::AppAction;
use super::kiosk::{Kiosk, PinPurpose};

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
