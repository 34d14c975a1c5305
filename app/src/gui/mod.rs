//! The desktop app: start screen, Library and Compose tabs, kiosk mode.
//!
//! Layers, each using only those before it:
//! [`model`] (the project session, edits, actions) → [`workers`] (database, search, bake,
//! project files and characters on threads) → [`widgets`] → [`tabs`] → [`app`] (the window).
//! `_ui` functions draw and report what the user did ([`model::Edit`]s, [`AppAction`]s); they
//! never touch files or the database. [`ChoreoApp::perform`] carries the actions out, and all
//! slow work runs on worker threads.

pub mod app;
pub mod model;
pub mod tabs;
pub mod widgets;
pub mod workers;

pub use app::{ChoreoApp, LaunchOptions, Mode, Screen};
pub use model::AppAction;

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
