//! `choreo bench <name>`: benchmarks that print ratios against a baseline measured in the same run.

pub mod capture;
pub mod gui;
pub mod icp;
pub mod search;
pub mod stage;
pub mod synth;

use std::io::Write;

use anyhow::Context as _;
use clap::Subcommand;

use super::Cli;

/// The benchmarks.
#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// The tracking pipeline from decoded depth of six sensors, per stage, against the sensors'
    /// 30 fps.
    Capture(capture::CaptureBenchArgs),
    /// The app's frame with the Compose tab playing the example, against an empty egui window,
    /// offscreen; and what each part of the tab costs.
    Gui(gui::GuiArgs),
    /// Choreo's ICP against Open3D's point-to-point ICP on the same clouds of a simulated take:
    /// time and error against the true sensor poses, as ratios.
    Icp(icp::IcpBenchArgs),
    /// Posture search at the paper's scale and at 100×, against the memory read bound and faiss.
    Search(search::SearchBenchArgs),
    /// Stage frame time with skinned dancers against an empty egui window, offscreen.
    Stage(stage::StageArgs),
    /// Recomposition after edits of a 10-clip, 2-minute dance, against a full recomposition.
    Synth(synth::SynthArgs),
}

/// Runs one benchmark, writing its report to `out`.
pub fn run(cli: &Cli, command: &BenchCommand, out: &mut dyn Write) -> anyhow::Result<()> {
    match command {
        BenchCommand::Capture(args) => capture::run(cli, args, out),
        BenchCommand::Gui(args) => gui::run(args, out),
        BenchCommand::Icp(args) => icp::run(cli, args, out),
        BenchCommand::Search(args) => search::run(cli, args, out),
        BenchCommand::Stage(args) => stage::run(args, out),
        BenchCommand::Synth(args) => synth::run(cli, args, out),
    }
}

/// Runs an outside reference: writes `script` as `name` into `dir` and runs it with `python`
/// and `args`; its stdout, or an error with the last line it printed to stderr.
pub fn run_python(
    python: &str,
    dir: &std::path::Path,
    name: &str,
    script: &str,
    args: &[&std::ffi::OsStr],
) -> anyhow::Result<String> {
    let path = dir.join(name);
    std::fs::write(&path, script).with_context(|| format!("writing {}", path.display()))?;
    let output = std::process::Command::new(python)
        .arg(&path)
        .args(args)
        .output()
        .with_context(|| format!("running {python}"))?;
    if !output.status.success() {
        let stderr = String::from_utf8_lossy(&output.stderr);
        anyhow::bail!(
            "{python} failed ({}): {}",
            output.status,
            stderr.lines().last().unwrap_or("")
        );
    }
    Ok(String::from_utf8_lossy(&output.stdout).into_owned())
}

/// The median of `values` (which it sorts); 0 for none.
pub fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    match values.len() {
        0 => 0.0,
        n if n % 2 == 1 => values[n / 2],
        n => 0.5 * (values[n / 2 - 1] + values[n / 2]),
    }
}

/// "rayon threads: N; load average before: …", the machine line of the CPU-bound benches.
pub fn threads_and_load() -> String {
    format!(
        "rayon threads: {}; load average before: {}",
        rayon::current_num_threads(),
        load_average().unwrap_or_else(|| String::from("unknown"))
    )
}

/// The 1-, 5- and 15-minute load averages (Linux), to judge how busy the machine was.
pub fn load_average() -> Option<String> {
    let text = std::fs::read_to_string("/proc/loadavg").ok()?;
    Some(
        text.split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" "),
    )
}
