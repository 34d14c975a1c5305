//! The start screen: new composition, the example project, recent projects, crash recovery.

use std::path::PathBuf;

use crate::gui::model::AppAction;
use crate::gui::tabs::library::LibraryTab;

/// What the start screen offers.
#[derive(Clone, Copy, Debug)]
pub struct StartView<'a> {
    pub recent_projects: &'a [PathBuf],
    /// An autosave from a session that did not end cleanly exists.
    pub recovery: bool,
    /// The example project is installed.
    pub example: bool,
    pub kiosk: bool,
    pub clip_count: usize,
}

/// Draws the start screen.
pub fn start_screen_ui(ui: &mut egui::Ui, view: &StartView<'_>, actions: &mut Vec<AppAction>) {
    ui.vertical_centered(|ui| {
        ui.add_space(ui.available_height() * 0.08);
        ui.label(egui::RichText::new("Choreo").size(48.0).strong());
        ui.label(
            egui::RichText::new("Find dances by posture, draw their path on the stage, compose.")
                .size(18.0),
        );
        ui.add_space(24.0);
        if view.recovery {
            egui::Frame::group(ui.style()).show(ui, |ui| {
                ui.label("Choreo did not close cleanly last time. Your composition was autosaved.");
                ui.horizontal(|ui| {
                    if ui.button("Recover unsaved work").clicked() {
                        actions.push(AppAction::RecoverAutosave);
                    }
                    if ui.button("Discard").clicked() {
                        actions.push(AppAction::DiscardAutosave);
                    }
                });
            });
            ui.add_space(12.0);
        }
        let big = egui::vec2(320.0, 52.0);
        let label = if view.kiosk {
            "Start dancing"
        } else {
            "New composition"
        };
        if ui
            .add_sized(
                big,
                egui::Button::new(egui::RichText::new(label).size(20.0)),
            )
            .clicked()
        {
            actions.push(AppAction::NewProject);
        }
        if view.example
            && ui
                .add_sized(
                    big,
                    egui::Button::new(egui::RichText::new("Open example project").size(20.0)),
                )
                .clicked()
        {
            actions.push(AppAction::OpenExample);
        }
        let browse = format!("Browse the library ({} dances)", view.clip_count);
        if ui
            .add_sized(
                big,
                egui::Button::new(egui::RichText::new(browse).size(20.0)),
            )
            .clicked()
        {
            actions.push(AppAction::ShowTab(LibraryTab::NAME));
        }
        if !view.kiosk {
            if ui
                .add_sized(
                    big,
                    egui::Button::new(egui::RichText::new("Open project…").size(20.0)),
                )
                .clicked()
            {
                actions.push(AppAction::OpenDialog);
            }
            if !view.recent_projects.is_empty() {
                ui.add_space(16.0);
                ui.label(egui::RichText::new("Recent projects").strong());
                for path in view.recent_projects {
                    let name = path.file_name().map_or_else(
                        || path.display().to_string(),
                        |n| n.to_string_lossy().into_owned(),
                    );
                    if ui
                        .link(name)
                        .on_hover_text(path.display().to_string())
                        .clicked()
                    {
                        actions.push(AppAction::Open(path.clone()));
                    }
                }
            }
        }
    });
}
