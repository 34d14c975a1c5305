//! The desktop app: start screen, Library and Compose tabs, kiosk mode.
//!
//! `_ui` functions draw and report what the user did ([`commands::Edit`]s, [`AppAction`]s); they
//! never touch files or the database. [`app::ChoreoApp::perform`] carries the actions out, and all
//! slow work (queries, bakes, imports, project files) runs on worker threads ([`jobs`]).

pub mod app;
pub mod autosave;
pub mod commands;
mod dbio;
pub mod jobs;
pub mod kiosk;
mod kiosk_ui;
pub mod path_fit;
pub mod preview;
pub mod project;
mod project_io;
pub mod searchio;
pub mod services;
mod start;
pub mod synthio;
pub mod tabs;
pub mod undo;
pub mod widgets;

pub use app::{AppAction, ChoreoApp, LaunchOptions, Mode};

/// Opens the main window and runs until it is closed.
pub fn run(options: LaunchOptions) -> anyhow::Result<()> {
    let kiosk = options.mode == Mode::Kiosk;
    let mut viewport = egui::ViewportBuilder::default()
        .with_title("Choreo")
        .with_app_id("choreo")
        .with_inner_size([1280.0, 800.0])
        .with_min_inner_size([960.0, 600.0]);
    if kiosk {
        viewport = viewport.with_fullscreen(true).with_decorations(false);
    }
    let native = eframe::NativeOptions {
        viewport,
        persistence_path: Some(options.data_dir.join("ui-state.ron")),
        ..eframe::NativeOptions::default()
    };
    eframe::run_native(
        "Choreo",
        native,
        Box::new(move |cc| Ok(Box::new(ChoreoApp::new(cc, options)))),
    )
    .map_err(|e| anyhow::anyhow!("running the window: {e}"))
}
