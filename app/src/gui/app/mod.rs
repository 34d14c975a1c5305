//! `ChoreoApp`: the window and its screens — the top layer of the GUI. This file holds the app's
//! state and its frame; [`perform`] carries out the actions the UI asked for (the one place where
//! file dialogs, project files, edits and undo happen), [`chrome`] draws menus, tab bar and
//! status bar, [`kiosk_ui`] the kiosk's overlays and attract loop, [`start`] the start screen.

mod chrome;
pub mod kiosk;
mod kiosk_ui;
mod perform;
mod start;

use std::path::{Path, PathBuf};
use std::time::Instant;

use choreo_core::db::ClipId;
use serde::{Deserialize, Serialize};

use crate::gui::model::{AppAction, ImportSettings, ProjectSession};
use crate::gui::tabs::compose::ComposeTab;
use crate::gui::tabs::{self, Tab, TabContext};
use crate::gui::widgets::map_dialog::{MapDialogView, map_dialog_ui};
use crate::gui::widgets::panels;
use crate::gui::workers::autosave::Autosave;
use crate::gui::workers::dbio::DbAccess;
use crate::gui::workers::jobs::Job;
use crate::gui::workers::services::Services;
use crate::live_posture::SensorSpec;
use kiosk::{Kiosk, KioskConfig};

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
    /// The robot character offered to dancers (installed with the app).
    pub robot_character: Option<PathBuf>,
    /// Depth-buffer bits of egui's render pass (eframe's `NativeOptions::depth_buffer`; 0 for
    /// none, as in kittest). With depth the stage draws straight into egui's pass.
    pub egui_depth_bits: u8,
    /// The depth sensor the Compose tab's posture panel tracks visitors with (`--sensor`).
    pub sensor: Option<SensorSpec>,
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
    /// The name of the tab showing.
    pub tab: String,
    /// Most recent first.
    pub recent_projects: Vec<PathBuf>,
    /// UI scale on top of the display's own scale factor.
    pub zoom: Option<f32>,
    /// Previews hold still instead of playing on their own (accessibility; also makes headless
    /// snapshots independent of timing).
    pub reduce_motion: bool,
    pub import: ImportSettings,
}

/// At most this many recent projects are remembered.
const RECENT_LIMIT: usize = 8;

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
    OpenRig,
    SaveRig(Box<choreo_core::capture::rig::Rig>),
    SaveMap,
}

/// The Choreo desktop app.
pub struct ChoreoApp {
    pub state: UiState,
    pub screen: Screen,
    pub services: Services,
    /// Every tab, in display order ([`tabs::all_tabs`]).
    pub tabs: Vec<Box<dyn Tab>>,
    pub project: ProjectSession,
    pub kiosk: Option<Kiosk>,
    options: LaunchOptions,
    autosave: Autosave,
    notices: Vec<Notice>,
    dialog: Option<(DialogPurpose, Job<Option<Vec<PathBuf>>>)>,
    project_job: Option<Job<anyhow::Result<(PathBuf, choreo_core::synth::Project)>>>,
    /// Camera of the kiosk's attract loop.
    attract_view: crate::stage_bridge::StageView,
    /// Camera of the joint-mapping dialog's preview.
    map_view: crate::stage_bridge::StageView,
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
            options.robot_character.clone(),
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
            state.tab = ComposeTab::NAME.to_owned();
        }
        apply_theme(ctx, state.theme);
        if let Some(zoom) = state.zoom {
            ctx.set_zoom_factor(zoom);
        }
        let autosave = Autosave::new(options.data_dir.join("autosave.choreo"));
        let mut tabs = tabs::all_tabs(cc.storage);
        if let Some(compose) = tabs
            .iter_mut()
            .find_map(|tab| tab.downcast_mut::<ComposeTab>())
        {
            compose.set_sensor(options.sensor.clone(), kiosk.is_some());
        }
        Self {
            state,
            screen: Screen::Start,
            services,
            tabs,
            project: ProjectSession::default(),
            kiosk,
            options,
            autosave,
            notices: Vec::new(),
            dialog: None,
            project_job: None,
            attract_view: crate::stage_bridge::StageView::default(),
            map_view: crate::gui::widgets::map_dialog::preview_view(),
            started,
            startup_s: [None, None],
            frames: 0,
        }
    }

    /// The tab of type `T`.
    pub fn tab<T: Tab>(&self) -> Option<&T> {
        self.tabs.iter().find_map(|tab| tab.downcast_ref())
    }

    /// The tab of type `T`, mutably.
    pub fn tab_mut<T: Tab>(&mut self) -> Option<&mut T> {
        self.tabs.iter_mut().find_map(|tab| tab.downcast_mut())
    }

    /// The tabs this window offers: all of them, or on a kiosk those meant for visitors.
    pub fn shown_tabs(&self) -> impl Iterator<Item = &dyn Tab> {
        let kiosk = self.kiosk.is_some();
        self.tabs
            .iter()
            .map(AsRef::as_ref)
            .filter(move |tab| !kiosk || tab.for_kiosk())
    }

    /// Whether a tab still waits for work it started for the open project.
    pub fn tabs_busy(&self) -> bool {
        self.tabs.iter().any(|tab| tab.busy(&self.project))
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

    /// The joint-mapping dialog, while an import waits for the user to map a file's joints. It
    /// is modal: the import waits on it, and closing it by a click outside would lose choices.
    fn map_dialog(&mut self, ctx: &egui::Context, actions: &mut Vec<AppAction>) {
        let Some(review) = self.services.map_review() else {
            return;
        };
        let view = MapDialogView {
            draft: review.draft(),
            remaining: review.remaining(),
            backend: self.services.stage_backend(),
        };
        let map_view = &mut self.map_view;
        let asked = egui::Modal::new(egui::Id::unique("joint map"))
            .show(ctx, |ui| map_dialog_ui(ui, &view, map_view))
            .inner;
        actions.extend(asked.into_iter().map(AppAction::Mapping));
    }

    fn remember_recent(&mut self, path: &Path) {
        self.state.recent_projects.retain(|p| p != path);
        self.state.recent_projects.insert(0, path.to_path_buf());
        self.state.recent_projects.truncate(RECENT_LIMIT);
    }
}

fn apply_theme(ctx: &egui::Context, theme: Theme) {
    ctx.set_theme(match theme {
        Theme::Dark => egui::ThemePreference::Dark,
        Theme::Light => egui::ThemePreference::Light,
    });
}

impl eframe::App for ChoreoApp {
    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        panels::clear_color(visuals)
    }

    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        self.poll_jobs(&ctx);
        let mut actions = Vec::new();
        self.shortcuts(&ctx, &mut actions);
        self.kiosk_frame(&ctx, &mut actions);

        egui::Panel::top("menu")
            .frame(panels::side_panel_frame(ui.style()))
            .show(ui, |ui| {
                if self.kiosk.is_some() {
                    self.kiosk_bar_ui(ui, &mut actions);
                } else {
                    self.menu_bar_ui(ui, &mut actions);
                }
            });
        egui::Panel::bottom("status")
            .frame(panels::side_panel_frame(ui.style()))
            .show(ui, |ui| self.status_bar_ui(ui));
        egui::CentralPanel::default()
            .frame(panels::central_panel_frame(ui.style()))
            .show(ui, |ui| {
                panels::over_clear_color_ui(ui, |ui| match self.screen {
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
                            import: &mut self.state.import,
                            data_dir: &self.options.data_dir,
                            kiosk: self.kiosk.is_some(),
                            export_allowed: self
                                .kiosk
                                .as_ref()
                                .is_some_and(|k| k.config.export_dir().is_some()),
                            reduce_motion: self.state.reduce_motion,
                        };
                        let showing = self
                            .tabs
                            .iter_mut()
                            .find(|tab| tab.name() == self.state.tab);
                        if let Some(tab) = showing {
                            tab.ui(ui, &mut tab_ctx);
                        }
                    }
                })
            });

        self.map_dialog(&ctx, &mut actions);

        for action in actions {
            self.perform(&ctx, action);
        }
        // A drag that ended without a final event (the pointer left the window) closes here.
        if self.project.undo.gesture_open() && !ctx.input(|i| i.pointer.any_down()) {
            self.project.undo.end_gesture(&self.project.doc);
        }
        for tab in &mut self.tabs {
            tab.after_frame(&ctx, &self.services, &self.project);
        }
        self.autosave.tick(&ctx, &self.project);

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
        for tab in &self.tabs {
            tab.save(storage);
        }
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
