//! `choreo`: the desktop app and its command line.

use std::process::ExitCode;

use anyhow::Context as _;
use clap::Parser as _;

use choreo_app::cli::Cli;
use choreo_app::gui::{self, LaunchOptions, Mode};
use choreo_app::user_data;

fn main() -> ExitCode {
    let cli = Cli::parse();
    // Without a subcommand the app opens; on a terminal with no display the session summary
    // (what the database holds and the commands) is printed instead.
    let result = if cli.command.is_none() && gui::display_available() {
        open_app(&cli)
    } else {
        choreo_app::cli::run(&cli, &mut std::io::stdout().lock())
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        // The reader went away (`choreo db list | head`): nothing is wrong.
        Err(error) if is_broken_pipe(&error) => ExitCode::SUCCESS,
        Err(error) => {
            // `{:#}` prints the whole context chain on one line.
            eprintln!("error: {error:#}");
            ExitCode::FAILURE
        }
    }
}

/// Opens the app as the command line asked (`choreo [--db PATH] [--kiosk]`).
fn open_app(cli: &Cli) -> anyhow::Result<()> {
    let data_dir = user_data::data_dir();
    let db_path = user_data::db_path(cli.db.as_deref())?;
    // A database that cannot be opened is reported on the terminal, before any window.
    user_data::open_read_only(&db_path)?;
    // Without them the app still works: the start screen offers no example, dancers no robot.
    let installed = |what: &str, path: anyhow::Result<std::path::PathBuf>| {
        path.with_context(|| format!("installing the {what}"))
            .inspect_err(|error| eprintln!("warning: {error:#}"))
            .ok()
    };
    gui::run(LaunchOptions {
        db_path,
        mode: if cli.kiosk {
            Mode::Kiosk
        } else {
            Mode::Desktop
        },
        example_project: installed("example project", user_data::example_project(&data_dir)),
        robot_character: installed("robot character", user_data::robot_character(&data_dir)),
        data_dir,
        kiosk_config: cli.kiosk_config.clone(),
        egui_depth_bits: 0,
        sensor: cli.sensor.clone(),
    })
}

fn is_broken_pipe(error: &anyhow::Error) -> bool {
    error.chain().any(|cause| {
        cause
            .downcast_ref::<std::io::Error>()
            .is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe)
    })
}
