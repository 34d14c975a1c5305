//! `choreo`: the desktop app and its command line.

use std::process::ExitCode;

use clap::Parser as _;

fn main() -> ExitCode {
    let cli = choreo_app::cli::Cli::parse();
    let mut stdout = std::io::stdout().lock();
    match choreo_app::cli::run(&cli, &mut stdout) {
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
