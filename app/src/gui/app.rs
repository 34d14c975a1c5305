//! `ChoreoApp`: the window, its menus, tabs, start screen and kiosk overlays, and the one place
//! where actions from the UI are carried out (file dialogs, project I/O, edits, undo).

use std::path::{Path, PathBuf};
use std::time::Instant;

use choreo_core::db::ClipId;
use egui::{Key, KeyboardShortcut, Modifiers};
use serde::{Deserialize, Serialize};

use super::autosave::Autosave;
use super::commands::Edit;
use super::jobs::Job;
use super::kiosk::{self, IdleAction, Kiosk, KioskConfig, PinPurpose};
use super::preview;
use super::project::ProjectSession;
use super::project_io;
use super::services::{DbAccess, Services};
use super::start;
use super::tabs::compose::ComposeTab;
use super::tabs::library::LibraryTab;
use super::tabs::{Tab as _, TabContext, TabId};

/// How the app was started.
#[derive(Clone, Debug)]
pub struct LaunchOptions {
    /// The motion database to open.
    pub db_path: PathBuf,
    pub mode: Mode,
    /// Where settings, the autosave file and the kiosk config live.
    pub data_dir: PathBuf,
    /// Kiosk config file; `data_dir/kiosk.json` if not given.
    pub kiosk_config: Option<PathBuf>,
    /// The example project offered on the start screen.
    pub example_project: Option<PathBuf>,
    /// Depth-buffer bits of egui's render pass (eframe's `NativeOptions::depth_buffer`; 0 for
    /// none, as in kittest). With depth the stage draws straight into egui's pass.
    pub egui_depth_bits: u8,
}

/// Desktop app or public installation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    Desktop,
    Kiosk,
}

/// Light or dark look.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Theme {
    #[default]
    Dark,
    Light,
}

/// UI state that survives restarts (stored by eframe), apart from any GPU state.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct UiState {
    pub theme: Theme,
    pub tab: TabId,
    /// Most recent first.
    pub recent_projects: Vec<PathBuf>,
    /// UI scale on top of the display's own scale factor.
    pub zoom: Option<f32>,
    /// Previews hold still instead of playing on their own (accessibility; also makes headless
    /// snapshots independent of timing).
    pub reduce_motion: bool,
    pub library: super::tabs::library::LibraryState,
    pub compose: super::tabs::compose::ComposeSettings,
}

/// At most this many recent projects are remembered.
const RECENT_LIMIT: usize = 8;

/// Something the UI asked for; carried out by [`ChoreoApp::perform`] after the frame's UI.
#[derive(Clone, Debug)]
pub enum AppAction {
    Edit(Edit),
    Undo,
    Redo,
    NewProject,
    OpenExample,
    OpenDialog,
    Open(PathBuf),
    Save,
    SaveAsDialog,
    RecoverAutosave,
    DiscardAutosave,
    /// Pick BVH files or whole folders to import.
    ImportDialog(ImportPick),
    /// Import these BVH files and folders (what the import dialog picked).
    Import(Vec<PathBuf>),
    /// Pick a glTF character file for dancer `dancer`.
    LoadCharacterDialog {
        dancer: usize,
    },
    /// Make the glTF file at `path` dancer `dancer`'s character (what the dialog picked).
    SetCharacterFile {
        dancer: usize,
        path: PathBuf,
    },
    /// Write the composed dance to this file: `.glb` (the lead's character) or else BVH.
    ExportDanceTo(PathBuf),
    /// Export a database clip to BVH (desktop: save dialog; kiosk: the USB folder).
    ExportClip {
        clip_id: ClipId,
    },
    /// Export the composed dance to BVH or glTF (desktop: save dialog; kiosk: the USB folder).
    ExportDance,
    /// Adds a whole database clip at the end of the composition.
    AddToComposition {
        clip: super::project::ClipRef,
    },
    /// Writes the kiosk's operator settings to its config file.
    SaveKioskConfig,
    ShowTab(TabId),
    ShowStart,
    ToggleTheme,
    OperatorPanel,
    Quit,
}

/// What an import dialog picks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImportPick {
    Files,
    Folder,
}

/// A message in the status bar.
#[derive(Clone, Debug)]
struct Notice {
    text: String,
    is_error: bool,
    until_s: f64,
}

/// Which screen fills the window.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Screen {
    Start,
    Tabs,
}

/// What a finished file dialog was for.
#[derive(Debug)]
enum DialogPurpose {
    Open,
    SaveAs,
    Import,
    ExportClip(ClipId),
    ExportDance,
    Character(usize),
}

/// The Choreo desktop app.
pub struct ChoreoApp {
    pub state: UiState,
    pub screen: Screen,
    pub services: Services,
    pub library: LibraryTab,
    pub compose: ComposeTab,
    pub project: ProjectSession,
    pub kiosk: Option<Kiosk>,
    options: LaunchOptions,
    autosave: Autosave,
    notices: Vec<Notice>,
    dialog: Option<(DialogPurpose, Job<Option<Vec<PathBuf>>>)>,
    project_job: Option<Job<anyhow::Result<(PathBuf, super::project::ComposeDoc)>>>,
    /// Camera of the kiosk's attract loop.
    attract_view: crate::stage_bridge::StageView,
    started: Instant,
    /// Time from `new` to the end of the first and second frames (the second is the first one
    /// that follows a presented frame).
    pub startup_s: [Option<f64>; 2],
    frames: u64,
}

impl ChoreoApp {
    /// Builds the app; `cc` carries eframe's storage (persisted UI state) and the wgpu state.
    pub fn new(cc: &eframe::CreationContext<'_>, options: LaunchOptions) -> Self {
        let started = Instant::now();
        let mut state: UiState = cc
            .storage
            .and_then(|s| eframe::get_value(s, eframe::APP_KEY))
            .unwrap_or_default();
        let ctx = &cc.egui_ctx;
        let access = match options.mode {
            Mode::Desktop => DbAccess::ReadWrite,
            Mode::Kiosk => DbAccess::ReadOnly,
        };
        let services = Services::open(
            ctx,
            &options.db_path,
            access,
            cc.wgpu_render_state.as_ref(),
            options.egui_depth_bits,
        );
        let kiosk = (options.mode == Mode::Kiosk).then(|| {
            let path = options
                .kiosk_config
                .clone()
                .unwrap_or_else(|| options.data_dir.join("kiosk.json"));
            let config = KioskConfig::load(&path).unwrap_or_default();
            kiosk::apply_touch_style(ctx);
            Kiosk::new(config, path, ctx.input(|i| i.time))
        });
        if kiosk.is_some() {
            // A visitor always starts at the start screen with a fresh session.
            state.tab = TabId::Compose;
        }
        apply_theme(ctx, state.theme);
        if let Some(zoom) = state.zoom {
            ctx.set_zoom_factor(zoom);
        }
        let autosave = Autosave::new(options.data_dir.join("autosave.choreo"));
        let library = LibraryTab::new(state.library.clone());
        let compose = ComposeTab::new(state.compose.clone());
        Self {
            state,
            screen: Screen::Start,
            services,
            library,
            compose,
            project: ProjectSession::default(),
            kiosk,
            options,
            autosave,
            notices: Vec::new(),
            dialog: None,
            project_job: None,
            attract_view: crate::stage_bridge::StageView::default(),
            started,
            startup_s: [None, None],
            frames: 0,
        }
    }

    /// The options the app was launched with.
    pub fn options(&self) -> &LaunchOptions {
        &self.options
    }

    /// Whether an autosave from a previous session that did not end cleanly is waiting.
    pub fn has_recovery(&self) -> bool {
        self.autosave.recovery_available()
    }

    /// Whether the autosave file holds the composition as it is now.
    pub fn is_autosaved(&self) -> bool {
        self.autosave.is_current(&self.project)
    }

    fn notify(&mut self, ctx: &egui::Context, text: impl Into<String>, is_error: bool) {
        let until_s = ctx.input(|i| i.time) + if is_error { 12.0 } else { 6.0 };
        self.notices.push(Notice {
            text: text.into(),
            is_error,
            until_s,
        });
    }

    fn remember_recent(&mut self, path: &Path) {
        self.state.recent_projects.retain(|p| p != path);
        self.state.recent_projects.insert(0, path.to_path_buf());
        self.state.recent_projects.truncate(RECENT_LIMIT);
    }

    /// Carries out one action. This is where file dialogs, project files and edits happen.
    pub fn perform(&mut self, ctx: &egui::Context, action: AppAction) {
        let kiosk = self.kiosk.is_some();
        match action {
            AppAction::Edit(edit) => self.project.apply(edit),
            AppAction::Undo => {
                self.project.undo();
            }
            AppAction::Redo => {
                self.project.redo();
            }
            AppAction::NewProject => {
                self.project = ProjectSession::default();
                self.compose.reset_view();
                self.screen = Screen::Tabs;
                self.state.tab = TabId::Compose;
            }
            AppAction::OpenExample => match self.options.example_project.clone() {
                Some(path) => self.open_project(ctx, path),
                None => self.notify(ctx, "No example project is installed", true),
            },
            AppAction::Open(path) => self.open_project(ctx, path),
            AppAction::RecoverAutosave => {
                let path = self.autosave.path().to_path_buf();
                self.open_project(ctx, path);
            }
            AppAction::DiscardAutosave => self.autosave.discard(),
            AppAction::Save => match self.project.file.clone() {
                Some(path) if path != self.autosave.path() => self.save_project(ctx, path),
                _ => self.perform(ctx, AppAction::SaveAsDialog),
            },
            AppAction::OpenDialog if !kiosk => {
                self.start_dialog(ctx, DialogPurpose::Open, |d| {
                    d.add_filter("Choreo project", &["choreo"])
                        .pick_file()
                        .map(|p| vec![p])
                });
            }
            AppAction::SaveAsDialog if !kiosk => {
                self.start_dialog(ctx, DialogPurpose::SaveAs, |d| {
                    d.add_filter("Choreo project", &["choreo"])
                        .set_file_name("dance.choreo")
                        .save_file()
                        .map(|p| vec![p])
                });
            }
            AppAction::Import(paths) => {
                let category = self.library.import_category();
                self.services.start_import(ctx, paths, category);
            }
            AppAction::LoadCharacterDialog { dancer } if !kiosk => {
                self.start_dialog(ctx, DialogPurpose::Character(dancer), |d| {
                    d.add_filter("glTF character", &["glb", "gltf"])
                        .pick_file()
                        .map(|p| vec![p])
                });
            }
            AppAction::SetCharacterFile { dancer, path } => {
                if let Some(current) = self.project.doc.dancers.get(dancer) {
                    let changed = super::project::Dancer {
                        character: choreo_core::synth::Character::Gltf { path },
                        ..current.clone()
                    };
                    self.project
                        .apply(Edit::done(super::commands::EditCommand::SetDancer {
                            index: dancer,
                            dancer: changed,
                        }));
                }
            }
            AppAction::ExportDanceTo(path) => {
                self.compose
                    .export_dance(ctx, &self.services, &self.project, path);
            }
            AppAction::ImportDialog(pick) if !kiosk => {
                self.start_dialog(ctx, DialogPurpose::Import, move |d| match pick {
                    ImportPick::Files => d.add_filter("BVH motion", &["bvh"]).pick_files(),
                    ImportPick::Folder => d.pick_folders(),
                });
            }
            AppAction::ExportClip { clip_id } => match self.kiosk_export_dir() {
                Some(dir) => {
                    let path = dir.join(format!("{}.bvh", self.services.clip_name(clip_id)));
                    self.services.export_clip(ctx, clip_id, path);
                }
                None if !kiosk => {
                    let name = format!("{}.bvh", self.services.clip_name(clip_id));
                    self.start_dialog(ctx, DialogPurpose::ExportClip(clip_id), move |d| {
                        d.add_filter("BVH motion", &["bvh"])
                            .set_file_name(name)
                            .save_file()
                            .map(|p| vec![p])
                    });
                }
                None => self.notify(ctx, "Export is switched off on this kiosk", true),
            },
            AppAction::ExportDance => match self.kiosk_export_dir() {
                Some(dir) => {
                    let stamp = chrono_stamp();
                    self.compose.export_dance(
                        ctx,
                        &self.services,
                        &self.project,
                        dir.join(format!("choreo-dance-{stamp}.bvh")),
                    );
                }
                None if !kiosk => {
                    self.start_dialog(ctx, DialogPurpose::ExportDance, |d| {
                        d.add_filter("BVH motion", &["bvh"])
                            .add_filter("glTF binary (animated character)", &["glb"])
                            .set_file_name("dance.bvh")
                            .save_file()
                            .map(|p| vec![p])
                    });
                }
                None => self.notify(ctx, "Export is switched off on this kiosk", true),
            },
            AppAction::AddToComposition { clip } => {
                let start_s = if self.project.doc.clips.is_empty() {
                    0.0
                } else {
                    self.project.doc.duration_s() + 0.5
                };
                let out_s = clip.duration_s;
                self.project
                    .apply(Edit::done(super::commands::EditCommand::AddClip {
                        clip,
                        start_s,
                        in_s: 0.0,
                        out_s,
                    }));
                self.notify(ctx, "Added to the composition", false);
            }
            AppAction::SaveKioskConfig => {
                if let Some(kiosk) = &self.kiosk {
                    let result = kiosk.config.save(&kiosk.config_path);
                    match result {
                        Ok(()) => self.notify(ctx, "Kiosk settings saved", false),
                        Err(err) => self.notify(ctx, format!("{err:#}"), true),
                    }
                }
            }
            AppAction::ShowTab(tab) => {
                self.state.tab = tab;
                self.screen = Screen::Tabs;
            }
            AppAction::ShowStart => self.screen = Screen::Start,
            AppAction::ToggleTheme => {
                self.state.theme = match self.state.theme {
                    Theme::Dark => Theme::Light,
                    Theme::Light => Theme::Dark,
                };
                apply_theme(ctx, self.state.theme);
            }
            AppAction::OperatorPanel => {
                if let Some(kiosk) = &mut self.kiosk {
                    kiosk.ask_pin(PinPurpose::OpenOperatorPanel);
                }
            }
            AppAction::Quit => match &mut self.kiosk {
                Some(kiosk) if !kiosk.quit_allowed => kiosk.ask_pin(PinPurpose::Quit),
                _ => ctx.send_viewport_cmd(egui::ViewportCommand::Close),
            },
            // File dialogs in kiosk mode are refused above by the guards.
            AppAction::OpenDialog
            | AppAction::SaveAsDialog
            | AppAction::ImportDialog(_)
            | AppAction::LoadCharacterDialog { .. } => {
                self.notify(ctx, "File dialogs are not available on this kiosk", true);
            }
        }
    }

    fn kiosk_export_dir(&self) -> Option<PathBuf> {
        self.kiosk
            .as_ref()
            .and_then(|k| k.config.export_dir().map(Path::to_path_buf))
    }

    fn start_dialog(
        &mut self,
        ctx: &egui::Context,
        purpose: DialogPurpose,
        show: impl FnOnce(rfd::FileDialog) -> Option<Vec<PathBuf>> + Send + 'static,
    ) {
        if self.dialog.is_some() {
            return;
        }
        // rfd's dialogs block; on a worker thread the window keeps drawing meanwhile.
        let job = Job::spawn("file-dialog", ctx, move || show(rfd::FileDialog::new()));
        self.dialog = Some((purpose, job));
    }

    fn open_project(&mut self, ctx: &egui::Context, path: PathBuf) {
        let services = self.services.catalog();
        self.project_job = Some(Job::spawn("open-project", ctx, move || {
            let doc = project_io::load(&path, &services)?;
            Ok((path, doc))
        }));
    }

    fn save_project(&mut self, ctx: &egui::Context, path: PathBuf) {
        match project_io::save(&path, &self.project.doc, &self.services.catalog()) {
            Ok(()) => {
                self.project.file = Some(path.clone());
                self.project.saved_revision = self.project.revision;
                self.autosave.discard();
                self.remember_recent(&path);
                self.notify(ctx, format!("Saved {}", path.display()), false);
            }
            Err(err) => self.notify(ctx, format!("{err:#}"), true),
        }
    }

    /// Polls background work: file dialogs, project loads, services.
    fn poll_jobs(&mut self, ctx: &egui::Context) {
        for message in self.services.poll(ctx) {
            self.notify(ctx, message.text, message.is_error);
        }
        if let Some((_, job)) = &mut self.dialog
            && let Some(picked) = job.poll()
        {
            let purpose = self.dialog.take().map(|(p, _)| p);
            if let (Some(purpose), Some(paths)) = (purpose, picked) {
                self.dialog_finished(ctx, purpose, paths);
            }
        }
        if let Some(job) = &mut self.project_job
            && let Some(result) = job.poll()
        {
            self.project_job = None;
            match result {
                Ok((path, doc)) => {
                    let recovered = path == self.autosave.path();
                    self.project =
                        ProjectSession::from_doc(doc, (!recovered).then(|| path.clone()));
                    if recovered {
                        // Recovered work is unsaved until the user saves it somewhere.
                        self.project.saved_revision = 0;
                        self.notify(ctx, "Recovered the unsaved composition", false);
                    } else {
                        self.remember_recent(&path);
                    }
                    self.compose.reset_view();
                    self.screen = Screen::Tabs;
                    self.state.tab = TabId::Compose;
                }
                Err(err) => self.notify(ctx, format!("{err:#}"), true),
            }
        }
    }

    fn dialog_finished(
        &mut self,
        ctx: &egui::Context,
        purpose: DialogPurpose,
        paths: Vec<PathBuf>,
    ) {
        let Some(first) = paths.first().cloned() else {
            return;
        };
        // A picked path becomes the same action a test or a drop would perform.
        let action = match purpose {
            DialogPurpose::Open => AppAction::Open(first),
            DialogPurpose::SaveAs => {
                self.save_project(ctx, first.with_extension("choreo"));
                return;
            }
            DialogPurpose::Import => AppAction::Import(paths),
            DialogPurpose::ExportClip(clip_id) => {
                self.services.export_clip(ctx, clip_id, first);
                return;
            }
            DialogPurpose::ExportDance => AppAction::ExportDanceTo(first),
            DialogPurpose::Character(dancer) => AppAction::SetCharacterFile {
                dancer,
                path: first,
            },
        };
        self.perform(ctx, action);
    }

    fn shortcuts(&self, ctx: &egui::Context, actions: &mut Vec<AppAction>) {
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
            (
                shortcut(Modifiers::COMMAND, Key::Num1),
                AppAction::ShowTab(TabId::Library),
            ),
            (
                shortcut(Modifiers::COMMAND, Key::Num2),
                AppAction::ShowTab(TabId::Compose),
            ),
            (shortcut(Modifiers::COMMAND, Key::Q), AppAction::Quit),
        ];
        let kiosk = self.kiosk.is_some();
        for (keys, action) in table {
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

    fn menu_bar_ui(&mut self, ui: &mut egui::Ui, actions: &mut Vec<AppAction>) {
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
                if ui.button("Export dance as BVH…").clicked() {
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
        for tab in TabId::ALL {
            let selected = self.screen == Screen::Tabs && self.state.tab == tab;
            if ui.selectable_label(selected, tab.name()).clicked() {
                actions.push(AppAction::ShowTab(tab));
            }
        }
    }

    fn kiosk_bar_ui(&self, ui: &mut egui::Ui, actions: &mut Vec<AppAction>) {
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

    fn status_bar_ui(&mut self, ui: &mut egui::Ui) {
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

    /// Idle timer, close guard and overlays of kiosk mode.
    fn kiosk_frame(&mut self, ctx: &egui::Context, actions: &mut Vec<AppAction>) {
        let Some(kiosk) = &mut self.kiosk else {
            return;
        };
        if ctx.input(|i| i.viewport().close_requested()) && !kiosk.quit_allowed {
            ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
            kiosk.ask_pin(PinPurpose::Quit);
        }
        let now = ctx.input(|i| i.time);
        let had_input = ctx.input(kiosk::had_user_input);
        let (idle, next_s) = kiosk.tick(now, had_input);
        if next_s.is_finite() {
            ctx.request_repaint_after(std::time::Duration::from_secs_f64(next_s.max(0.05)));
        }
        match idle {
            IdleAction::Reset => {
                self.project = ProjectSession::default();
                self.compose.reset_view();
                self.screen = Screen::Start;
                kiosk.pin_pad = None;
                kiosk.operator_panel = false;
            }
            IdleAction::StartAttract | IdleAction::None => {}
        }
        if kiosk.attract {
            self.attract_ui(ctx);
        }
        let Some(kiosk) = &mut self.kiosk else {
            return;
        };
        if let Some(purpose) = super::kiosk_ui::pin_pad_ui(ctx, kiosk) {
            match purpose {
                PinPurpose::OpenOperatorPanel => kiosk.operator_panel = true,
                PinPurpose::Quit => {
                    kiosk.quit_allowed = true;
                    actions.push(AppAction::Quit);
                }
            }
        }
        if kiosk.operator_panel {
            super::kiosk_ui::operator_panel_ui(ctx, kiosk, actions);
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
                        preview::stage_ui(
                            &mut stage_ui,
                            backend,
                            &mut self.attract_view,
                            &[preview::StageDancer::solo(clip.as_ref(), frame)],
                            stage.size(),
                        );
                    }
                }
                ui.painter().text(
                    rect.center_bottom() - egui::vec2(0.0, rect.height() * 0.07),
                    egui::Align2::CENTER_CENTER,
                    "Strike a pose and find your dance — touch to start",
                    egui::FontId::proportional(36.0),
                    ui.visuals().strong_text_color(),
                );
            });
        ctx.request_repaint_after(std::time::Duration::from_millis(33));
    }
}

/// A filesystem-safe timestamp for export file names (seconds since the Unix epoch).
fn chrono_stamp() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

fn apply_theme(ctx: &egui::Context, theme: Theme) {
    ctx.set_theme(match theme {
        Theme::Dark => egui::ThemePreference::Dark,
        Theme::Light => egui::ThemePreference::Light,
    });
}

impl eframe::App for ChoreoApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        self.poll_jobs(&ctx);
        let mut actions = Vec::new();
        self.shortcuts(&ctx, &mut actions);
        self.kiosk_frame(&ctx, &mut actions);

        egui::Panel::top("menu").show(ui, |ui| {
            if self.kiosk.is_some() {
                self.kiosk_bar_ui(ui, &mut actions);
            } else {
                self.menu_bar_ui(ui, &mut actions);
            }
        });
        egui::Panel::bottom("status").show(ui, |ui| self.status_bar_ui(ui));
        egui::CentralPanel::default().show(ui, |ui| match self.screen {
            Screen::Start => {
                let view = start::StartView {
                    recent_projects: &self.state.recent_projects,
                    recovery: self.autosave.recovery_available(),
                    example: self.options.example_project.is_some(),
                    kiosk: self.kiosk.is_some(),
                    clip_count: self.services.clips().len(),
                };
                start::start_screen_ui(ui, &view, &mut actions);
            }
            Screen::Tabs => {
                let mut tab_ctx = TabContext {
                    services: &mut self.services,
                    project: &self.project,
                    actions: &mut actions,
                    kiosk: self.kiosk.is_some(),
                    export_allowed: self
                        .kiosk
                        .as_ref()
                        .is_some_and(|k| k.config.export_dir().is_some()),
                    reduce_motion: self.state.reduce_motion,
                };
                match self.state.tab {
                    TabId::Library => self.library.ui(ui, &mut tab_ctx),
                    TabId::Compose => self.compose.ui(ui, &mut tab_ctx),
                }
            }
        });

        for action in actions {
            self.perform(&ctx, action);
        }
        // A drag that ended without a final event (the pointer left the window) closes here.
        if self.project.undo.gesture_open() && !ctx.input(|i| i.pointer.any_down()) {
            self.project.undo.end_gesture(&self.project.doc);
        }
        self.compose
            .after_frame(&ctx, &self.services, &self.project);
        self.autosave
            .tick(&ctx, &self.project, &self.services.catalog());

        self.frames += 1;
        if self.frames <= 2 {
            self.startup_s[(self.frames - 1) as usize] = Some(self.started.elapsed().as_secs_f64());
            if self.frames == 2 && std::env::var_os("CHOREO_STARTUP_TIMING").is_some() {
                eprintln!(
                    "startup: first frame {:.3} s, second frame {:.3} s after ChoreoApp::new",
                    self.startup_s[0].unwrap_or_default(),
                    self.startup_s[1].unwrap_or_default()
                );
            }
        }
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        self.state.library = self.library.state().clone();
        self.state.compose = self.compose.settings().clone();
        eframe::set_value(storage, eframe::APP_KEY, &self.state);
    }

    fn on_exit(&mut self) {
        // A clean exit leaves no recovery file behind; unsaved work is lost only if the user
        // chose to quit (the autosave exists for crashes).
        if !self.project.is_dirty() {
            self.autosave.discard();
        }
    }
}
