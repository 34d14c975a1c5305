//! The command line: `choreo [--db PATH] <group> <command>`, one subcommand group per file;
//! without a subcommand `choreo [--db PATH] [--kiosk]` opens the desktop app.

pub mod bench;
pub mod capture;
pub mod capture_calibrate;
pub mod capture_eval;
pub mod capture_kiosk;
mod capture_plot;
pub mod capture_track;
pub mod compose;
pub mod db;
pub mod search;
pub mod sensors;
pub mod take;

use std::io::Write;
use std::path::PathBuf;

use clap::{CommandFactory as _, Parser, Subcommand};

pub use crate::user_data::open_read_only;

/// Choreo: marker-free dance motion capture and dance composition.
#[derive(Debug, Parser)]
#[command(name = "choreo", version, about)]
pub struct Cli {
    /// The motion database [default: your library, library.sqlite in the data folder
    /// (CHOREO_DATA_DIR, else ~/.local/share/choreo), which starts as a copy of the bundled
    /// sample database]
    #[arg(long, global = true, env = "CHOREO_DB", value_name = "PATH")]
    pub db: Option<PathBuf>,

    /// Open the app as a public kiosk: fullscreen, touch-sized, the database read-only, no file
    /// dialogs, quitting only with the operator PIN
    #[arg(long)]
    pub kiosk: bool,

    /// The kiosk's operator settings (JSON) [default: kiosk.json in the app's data folder]
    #[arg(long, value_name = "PATH", requires = "kiosk")]
    pub kiosk_config: Option<PathBuf>,

    /// The depth sensor that tracks the visitor's posture in the Compose tab: kinect2,
    /// kinect2:SERIAL, or a take folder (a recorded visitor, replayed in a loop)
    #[arg(long, value_name = "SENSOR")]
    pub sensor: Option<crate::live_posture::SensorSpec>,

    #[command(subcommand)]
    pub command: Option<Command>,
}

/// The subcommand groups.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// The motion database: import, list, show, export, check, build the sample database.
    #[command(subcommand)]
    Db(db::DbCommand),
    /// Compose a dance: bake a project to .bvh or .glb, or build one from a path and clips.
    Compose(compose::ComposeArgs),
    /// Find the dance windows that hold a posture (a pose file or a clip's frame) or a motion.
    Search(search::SearchArgs),
    /// The capture rig and the synthetic studio: simulate a take of a clip on a rig.
    #[command(subcommand)]
    Capture(capture::CaptureCommand),
    /// Recorded takes: what they hold, check and repair.
    #[command(subcommand)]
    Take(take::TakeCommand),
    /// Benchmarks (build with --release): each prints ratios against a baseline of the same run.
    #[command(subcommand)]
    Bench(bench::BenchCommand),
    /// Depth sensors: list the Kinect v2s connected (needs --features kinect2).
    #[command(subcommand)]
    Sensors(sensors::SensorsCommand),
}

impl Cli {
    /// The database this invocation works on: `--db`/`CHOREO_DB`, else the user's library.
    pub fn db_path(&self) -> anyhow::Result<PathBuf> {
        crate::user_data::db_path(self.db.as_deref())
    }
}

/// Runs a parsed command line, writing its report to `out`.
pub fn run(cli: &Cli, out: &mut dyn Write) -> anyhow::Result<()> {
    match &cli.command {
        Some(Command::Db(command)) => db::run(cli, command, out),
        Some(Command::Compose(args)) => compose::run(cli, args, out),
        Some(Command::Search(args)) => search::run(cli, args, out),
        Some(Command::Capture(command)) => capture::run(cli, command, out),
        Some(Command::Take(command)) => take::run(command, out),
        Some(Command::Bench(command)) => bench::run(cli, command, out),
        Some(Command::Sensors(command)) => sensors::run(cli, command, out),
        None => session_summary(cli, out),
    }
}

/// Without a subcommand: what the database holds and what can be done with it.
fn session_summary(cli: &Cli, out: &mut dyn Write) -> anyhow::Result<()> {
    let path = cli.db_path()?;
    let db = open_read_only(&path)?;
    let stats = db.stats()?;
    writeln!(out, "Choreo motion database {}", path.display())?;
    writeln!(
        out,
        "  {} clips, {} frames, {} of motion, {}",
        stats.clip_count,
        stats.frame_count,
        db::format_duration(stats.duration_s),
        db::format_bytes(stats.file_bytes)
    )?;
    let categories: Vec<String> = db
        .categories()?
        .into_iter()
        .filter(|c| c.clip_count > 0)
        .map(|c| format!("{} {}", c.category.label(), c.clip_count))
        .collect();
    if !categories.is_empty() {
        writeln!(out, "  by category: {}", categories.join(", "))?;
    }
    writeln!(out)?;
    writeln!(out, "Commands:")?;
    let command = Cli::command();
    for group in command.get_subcommands() {
        for sub in group.get_subcommands() {
            let about = sub.get_about().map(ToString::to_string).unwrap_or_default();
            let name = format!("choreo {} {}", group.get_name(), sub.get_name());
            writeln!(out, "  {name:<28} {about}")?;
        }
    }
    writeln!(out)?;
    writeln!(out, "Run `choreo <command> --help` for options.")?;
    Ok(())
}
