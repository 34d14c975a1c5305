//! The window's chrome: keyboard shortcuts, the menu bar (or the kiosk's bar), the tab bar and
//! the status bar.

use egui::{Key, KeyboardShortcut, Modifiers};

use super::{ChoreoApp, Screen, Theme};
use crate::gui::model::{AppAction, ImportPick};

impl ChoreoApp {
    pub(super) fn shortcuts(&self, ctx: &egui::Context, actions: &mut Vec<AppAction>) {
        let shortcut = |m: Modifiers, k: Key| KeyboardShortcut::new(m, k);
        let table = [
            // Shift variants first, so Ctrl+Shift+Z is not taken for Ctrl+Z.
            (
                shortcut(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z),
                AppAction::Redo,
            ),
            (
                shortcut(Modifiers::COMMAND | Modifiers::SHIFT, Key::S),
                AppAction::SaveAsDialog,
            ),
            (shortcut(Modifiers::COMMAND, Key::Z), AppAction::Undo),
            (shortcut(Modifiers::COMMAND, Key::Y), AppAction::Redo),
            (shortcut(Modifiers::COMMAND, Key::S), AppAction::Save),
            (shortcut(Modifiers::COMMAND, Key::O), AppAction::OpenDialog),
            (shortcut(Modifiers::COMMAND, Key::N), AppAction::NewProject),
            (
                shortcut(Modifiers::COMMAND, Key::I),
                AppAction::ImportDialog(ImportPick::Files),
            ),
            (shortcut(Modifiers::COMMAND, Key::Q), AppAction::Quit),
        ];
        // Ctrl+1, Ctrl+2, … show the tabs in order.
        const NUMBER_KEYS: [Key; 9] = [
            Key::Num1,
            Key::Num2,
            Key::Num3,
            Key::Num4,
            Key::Num5,
            Key::Num6,
            Key::Num7,
            Key::Num8,
            Key::Num9,
        ];
        let tab_keys = self.shown_tabs().zip(NUMBER_KEYS).map(|(tab, key)| {
            (
                shortcut(Modifiers::COMMAND, key),
                AppAction::ShowTab(tab.name()),
            )
        });
        let kiosk = self.kiosk.is_some();
        for (keys, action) in table.into_iter().chain(tab_keys) {
            let file_action = matches!(
                action,
                AppAction::SaveAsDialog
                    | AppAction::Save
                    | AppAction::OpenDialog
                    | AppAction::ImportDialog(_)
            );
            if kiosk && file_action {
                continue;
            }
            if ctx.input_mut(|i| i.consume_shortcut(&keys)) {
                actions.push(action);
            }
        }
    }

    pub(super) fn menu_bar_ui(&mut self, ui: &mut egui::Ui, actions: &mut Vec<AppAction>) {
        egui::MenuBar::new().ui(ui, |ui| {
            ui.menu_button("File", |ui| {
                if ui.button("New composition").clicked() {
                    actions.push(AppAction::NewProject);
                }
                if ui.button("Open…").clicked() {
                    actions.push(AppAction::OpenDialog);
                }
                if ui.button("Open example project").clicked() {
                    actions.push(AppAction::OpenExample);
                }
                ui.menu_button("Open recent", |ui| {
                    if self.state.recent_projects.is_empty() {
                        ui.weak("No recent projects");
                    }
                    for path in &self.state.recent_projects {
                        if ui.button(path.display().to_string()).clicked() {
                            actions.push(AppAction::Open(path.clone()));
                        }
                    }
                });
                ui.separator();
                if ui.button("Save").clicked() {
                    actions.push(AppAction::Save);
                }
                if ui.button("Save as…").clicked() {
                    actions.push(AppAction::SaveAsDialog);
                }
                ui.separator();
                if ui.button("Import BVH files…").clicked() {
                    actions.push(AppAction::ImportDialog(ImportPick::Files));
                }
                if ui.button("Import BVH folder…").clicked() {
                    actions.push(AppAction::ImportDialog(ImportPick::Folder));
                }
                if ui.button("Export dance…").clicked() {
                    actions.push(AppAction::ExportDance);
                }
                ui.separator();
                if ui.button("Quit").clicked() {
                    actions.push(AppAction::Quit);
                }
            });
            ui.menu_button("Edit", |ui| {
                if ui
                    .add_enabled(
                        self.project.undo.can_undo(),
                        egui::Button::new("Undo").shortcut_text("Ctrl+Z"),
                    )
                    .clicked()
                {
                    actions.push(AppAction::Undo);
                }
                if ui
                    .add_enabled(
                        self.project.undo.can_redo(),
                        egui::Button::new("Redo").shortcut_text("Ctrl+Shift+Z"),
                    )
                    .clicked()
                {
                    actions.push(AppAction::Redo);
                }
            });
            ui.menu_button("View", |ui| {
                let label = match self.state.theme {
                    Theme::Dark => "Light theme",
                    Theme::Light => "Dark theme",
                };
                if ui.button(label).clicked() {
                    actions.push(AppAction::ToggleTheme);
                }
                ui.checkbox(&mut self.state.reduce_motion, "Reduce motion");
                ui.horizontal(|ui| {
                    ui.label("UI scale");
                    let mut zoom = ui.ctx().zoom_factor();
                    if ui
                        .add(egui::Slider::new(&mut zoom, 0.75..=2.0).step_by(0.05))
                        .changed()
                    {
                        self.state.zoom = Some(zoom);
                        ui.ctx().set_zoom_factor(zoom);
                    }
                });
            });
            ui.separator();
            self.tab_bar_ui(ui, actions);
        });
    }

    fn tab_bar_ui(&self, ui: &mut egui::Ui, actions: &mut Vec<AppAction>) {
        if ui
            .selectable_label(self.screen == Screen::Start, "Start")
            .clicked()
        {
            actions.push(AppAction::ShowStart);
        }
        for tab in self.shown_tabs() {
            let selected = self.screen == Screen::Tabs && self.state.tab == tab.name();
            if ui.selectable_label(selected, tab.name()).clicked() {
                actions.push(AppAction::ShowTab(tab.name()));
            }
        }
    }

    pub(super) fn kiosk_bar_ui(&self, ui: &mut egui::Ui, actions: &mut Vec<AppAction>) {
        ui.horizontal(|ui| {
            ui.heading("Choreo");
            ui.separator();
            self.tab_bar_ui(ui, actions);
            ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                if ui.button("Operator").clicked() {
                    actions.push(AppAction::OperatorPanel);
                }
                if ui.button("Start over").clicked() {
                    actions.push(AppAction::NewProject);
                    actions.push(AppAction::ShowStart);
                }
            });
        });
    }

    pub(super) fn status_bar_ui(&mut self, ui: &mut egui::Ui) {
        let now = ui.input(|i| i.time);
        self.notices.retain(|n| n.until_s > now);
        if let Some(next) = self
            .notices
            .iter()
            .map(|n| n.until_s - now)
            .reduce(f64::min)
        {
            ui.ctx()
                .request_repaint_after(std::time::Duration::from_secs_f64(next.max(0.05)));
        }
        ui.horizontal(|ui| {
            ui.weak(self.services.status_line());
            if self.project.is_dirty() {
                ui.weak("· unsaved changes");
            }
            for notice in &self.notices {
                ui.separator();
                if notice.is_error {
                    ui.colored_label(ui.visuals().error_fg_color, &notice.text);
                } else {
                    ui.label(&notice.text);
                }
            }
        });
    }
}
