//! The desktop app: start screen, Library and Compose tabs, kiosk mode.
//!
//! `_ui` functions draw and report what the user did ([`commands::Edit`]s, [`AppAction`]s); they
//! never touch files or the database. [`app::ChoreoApp::perform`] carries the actions out, and all
//! slow work (queries, bakes, imports, project files) runs on worker threads ([`jobs`]).

pub mod app;
pub mod autosave;
pub mod characters;
pub mod commands;
mod dbio;
pub mod jobs;
pub mod kiosk;
mod kiosk_ui;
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

/// Whether a window can be opened (an X11 or Wayland display on Linux; always elsewhere).
pub fn display_available() -> bool {
    if cfg!(target_os = "linux") {
        ["DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET"]
            .iter()
            .any(|name| std::env::var_os(name).is_some_and(|v| !v.is_empty()))
    } else {
        true
    }
}

/// Opens the app as the command line asked (`choreo [--db PATH] [--kiosk]`).
pub fn run_from_cli(cli: &crate::cli::Cli) -> anyhow::Result<()> {
    let db_path = cli.db_path()?;
    // A database that cannot be opened is reported on the terminal, before any window.
    crate::cli::open_read_only(&db_path)?;
    // The example project ships beside the sample database.
    let example_project = db_path
        .parent()
        .map(|dir| dir.join("example.choreo"))
        .filter(|p| p.is_file())
        .or_else(|| {
            crate::user_data::bundled_sample_db_path()
                .and_then(|p| p.parent().map(|dir| dir.join("example.choreo")))
                .filter(|p| p.is_file())
        });
    let data_dir = crate::user_data::data_dir();
    run(LaunchOptions {
        db_path,
        mode: if cli.kiosk {
            Mode::Kiosk
        } else {
            Mode::Desktop
        },
        data_dir,
        kiosk_config: cli.kiosk_config.clone(),
        example_project,
        egui_depth_bits: 0,
    })
}

/// Opens the main window and runs until it is closed. The window gets a depth buffer, so the
/// stage draws straight into egui's pass (no offscreen image and copy).
pub fn run(mut options: LaunchOptions) -> anyhow::Result<()> {
    let kiosk = options.mode == Mode::Kiosk;
    let mut viewport = egui::ViewportBuilder::default()
        .with_title("Choreo")
        .with_app_id("choreo")
        .with_inner_size([1280.0, 800.0])
        .with_min_inner_size([960.0, 600.0]);
    if kiosk {
        viewport = viewport.with_fullscreen(true).with_decorations(false);
    }
    let mut native = eframe::NativeOptions {
        viewport,
        persistence_path: Some(options.data_dir.join("ui-state.ron")),
        ..eframe::NativeOptions::default()
    };
    crate::stage_bridge::configure_native_options(&mut native);
    options.egui_depth_bits = native.depth_buffer;
    eframe::run_native(
        "Choreo",
        native,
        Box::new(move |cc| Ok(Box::new(ChoreoApp::new(cc, options)))),
    )
    .map_err(|e| anyhow::anyhow!("running the window: {e}"))
}
