//! `choreo`: the desktop app and its command line.

use std::process::ExitCode;

use clap::Parser as _;

fn main() -> ExitCode {
    let cli = choreo_app::cli::Cli::parse();
    // Without a subcommand the app opens; on a terminal with no display the session summary
    // (what the database holds and the commands) is printed instead.
    let result = if cli.command.is_none() && choreo_app::gui::display_available() {
        choreo_app::gui::run_from_cli(&cli)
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

fn is_broken_pipe(error: &anyhow::Error) -> bool {
    error.chain().any(|cause| {
        cause
            .downcast_ref::<std::io::Error>()
            .is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe)
    })
}
