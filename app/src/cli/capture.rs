//! `choreo capture …`: the capture rig and the synthetic studio (simulated takes).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context as _, bail};
use choreo_core::capture::rig::{self, Rig};
use choreo_core::capture::studio::{Costume, Realism, Studio, StudioOptions};
use choreo_core::capture::take::{RecordStats, record_simulated_take};
use choreo_core::io::bvh::{ImportPreset, import_file};
use choreo_core::motion::Clip;
use clap::{Args, Subcommand};

use super::Cli;

/// `choreo capture` subcommands.
#[derive(Debug, Subcommand)]
pub enum CaptureCommand {
    /// Simulate a take: render what every sensor of a rig sees of a dancer performing a clip.
    Simulate(SimulateArgs),
    /// Show a rig (a preset or a rig file), or write it to a rig file to edit.
    Rig(RigArgs),
    /// Score trackers against the simulator's ground truth on takes of real clips (or one
    /// recorded simulated take): wrists, ankles and head within 5/10/15 cm, mean error, speed.
    Eval(super::capture_eval::EvalArgs),
    /// Track a take with Choreo's tracker into a 30 fps clip: a BVH file, the motion database
    /// (--archive, by --category), or both.
    Track(super::capture_track::TrackArgs),
    /// Estimate every depth sensor's pose in the front sensor's frame from a take (ICP, paper
    /// eqs. 4–7): print each correction against the take's rig file; `--out` writes the rig.
    Calibrate(super::capture_calibrate::CalibrateArgs),
    /// Score the kiosk's posture tracking on simulated visitors holding poses of database clips
    /// (one Kinect): joints within 10 cm, and how often the search finds the source clip in its
    /// top 5.
    KioskEval(super::capture_kiosk::KioskEvalArgs),
}

/// Options of `choreo capture simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// The clip the dancer performs: a database clip name or id, or a BVH file.
    #[arg(long)]
    pub clip: String,
    /// For a BVH file: the import preset (docs/import-presets.md).
    #[arg(long, value_name = "NAME", default_value = "standard")]
    pub preset: ImportPreset,
    /// The rig: a preset (hex6, budget4, kinect1) or a rig file.
    #[arg(long, default_value = "hex6")]
    pub rig: String,
    /// How long the take runs, in seconds (cut to the clip's length).
    #[arg(long, default_value_t = 5.0)]
    pub seconds: f64,
    /// Where in the clip the take starts, in seconds.
    #[arg(long, default_value_t = 0.0)]
    pub start: f64,
    /// Seconds the dancer first holds a T-pose facing the front sensor, the tracker's
    /// registration pose (then 0.6 s to move into the clip); 0 for none.
    #[arg(long, default_value_t = 1.0)]
    pub registration: f64,
    /// Sensor realism: `ideal`, `full`, or either with switches after commas (`full,-low_light`,
    /// `ideal,depth_noise`); switches: depth_noise, flying_pixels, missing_returns, interference,
    /// low_light, colour_noise, motion_blur, timing, miscalibration.
    #[arg(long, default_value = "full")]
    pub realism: String,
    /// A costume over the clothes: none, or skirt (a long skirt hiding the legs).
    #[arg(long, default_value = "none")]
    pub costume: String,
    /// Seed of the sensor noise (the same seed gives the same take).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// A kiosk visitor instead of a dance: the clip's second before this frame, then the frame
    /// held for --seconds, facing the front sensor (a recorded visitor for `choreo --sensor`).
    #[arg(long, value_name = "FRAME", conflicts_with = "start")]
    pub hold_frame: Option<usize>,
    /// The take folder to write (must not exist, or be empty).
    #[arg(long)]
    pub out: PathBuf,
}

/// Options of `choreo capture rig`.
#[derive(Debug, Args)]
pub struct RigArgs {
    /// A preset (hex6, budget4, kinect1) or a rig file.
    #[arg(default_value = "hex6")]
    pub rig: String,
    /// Write the rig to this file (TOML, docs/rig-format.md).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Runs `choreo capture …`.
pub fn run(cli: &Cli, command: &CaptureCommand, out: &mut dyn Write) -> anyhow::Result<()> {
    match command {
        CaptureCommand::Simulate(args) => simulate(cli, args, out),
        CaptureCommand::Rig(args) => show_rig(args, out),
        CaptureCommand::Eval(args) => super::capture_eval::run(cli, args, out),
        CaptureCommand::Track(args) => super::capture_track::run(cli, args, out),
        CaptureCommand::Calibrate(args) => super::capture_calibrate::run(args, out),
        CaptureCommand::KioskEval(args) => super::capture_kiosk::run(cli, args, out),
    }
}

/// A rig preset or file, with the error naming both possibilities.
pub fn load_rig(name_or_path: &str) -> anyhow::Result<Rig> {
    if Rig::preset(name_or_path).is_none() && !Path::new(name_or_path).exists() {
        let presets: Vec<&str> = rig::PRESETS.iter().map(|(name, _)| *name).collect();
        bail!(
            "{name_or_path:?} is neither a rig preset ({}) nor a rig file",
            presets.join(", ")
        );
    }
    Ok(Rig::preset_or_file(name_or_path)?)
}

/// "NAME: N sensors, front reference SENSOR".
pub fn describe_rig(rig: &Rig) -> String {
    format!(
        "{}: {} sensors, front reference {}",
        rig.name,
        rig.sensors.len(),
        rig.sensors.get(rig.front).map_or("?", |s| s.name.as_str())
    )
}

/// The clip named on the command line: a BVH file, else a database clip.
fn load_clip(cli: &Cli, args: &SimulateArgs) -> anyhow::Result<Clip> {
    let path = Path::new(&args.clip);
    if path.is_file() {
        let (clip, _report) = import_file(path, &args.preset.options())
            .with_context(|| format!("importing {}", path.display()))?;
        return Ok(clip);
    }
    let db_path = cli.db_path()?;
    let db = super::open_read_only(&db_path)?;
    let summary = db.find_clip(&args.clip).with_context(|| {
        format!(
            "{:?} is not a file, nor a clip in {}",
            args.clip,
            db_path.display()
        )
    })?;
    Ok(db.load_clip(summary.clip_id)?)
}

fn simulate(cli: &Cli, args: &SimulateArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let realism = Realism::parse(&args.realism).map_err(|e| anyhow::anyhow!("--realism {e}"))?;
    let Some(costume) = Costume::from_name(&args.costume) else {
        bail!("--costume {:?}: expected none or skirt", args.costume);
    };
    let rig = load_rig(&args.rig)?;
    let mut clip = load_clip(cli, args)?;
    let mut duration_s = args.seconds;
    if let Some(frame) = args.hold_frame {
        let approach = (super::capture_kiosk::APPROACH_S * clip.fps) as usize;
        let hold = (args.seconds * f64::from(clip.fps)) as usize;
        clip = clip.held_pose(frame, approach, hold).with_context(|| {
            format!(
                "--hold-frame {frame}: {} has {} frames",
                clip.meta.name,
                clip.frame_count()
            )
        })?;
        duration_s = f64::from(clip.duration_s());
    }
    let options = StudioOptions {
        realism,
        seed: args.seed,
        costume,
        clip_start_s: args.start,
        duration_s,
        registration_s: args.registration,
    };
    let studio = Studio::new(&rig, &clip, options)
        .with_context(|| format!("simulating {} on {}", clip.meta.name, rig.name))?;
    let jobs = studio.jobs().len();
    writeln!(
        out,
        "Simulating {} ({:.1} s from {:.1} s, after a {:.1} s T-pose) on {} ({} sensors, {} streams), realism {}, costume {}, seed {}",
        clip.meta.name,
        studio.options().duration_s,
        studio.options().clip_start_s,
        studio.options().registration_s,
        rig.name,
        rig.sensors.len(),
        studio.streams().len(),
        realism.label(),
        costume.name(),
        args.seed,
    )?;
    out.flush()?;
    let bar = indicatif::ProgressBar::new(jobs as u64).with_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} frames {elapsed}<{eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let started = Instant::now();
    let stats = record_simulated_take(&studio, &rig, &args.out, &mut |done, _| {
        bar.set_position(done as u64);
    })
    .with_context(|| format!("recording the take {}", args.out.display()))?;
    bar.finish_and_clear();
    let wall_s = started.elapsed().as_secs_f64();
    report_speed(&studio, &stats, wall_s, out)?;
    writeln!(
        out,
        "Wrote {} ({} frames); the truth for `choreo capture eval` is in its truth.json.",
        args.out.display(),
        stats.frames.iter().sum::<u64>()
    )?;
    Ok(())
}

/// Simulation speed: frames per second per sensor stream, by stream type, on this machine.
fn report_speed(
    studio: &Studio,
    stats: &RecordStats,
    wall_s: f64,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    // Streams of the same size and channel render alike: one line per kind.
    let mut kinds: Vec<(String, u64, f64, usize)> = Vec::new();
    for (index, info) in studio.streams().iter().enumerate() {
        let label = format!(
            "{} {}×{}",
            info.channel.name(),
            info.width_px,
            info.height_px
        );
        let frames = stats.frames.get(index).copied().unwrap_or(0);
        let cpu_s = stats.render_s.get(index).copied().unwrap_or(0.0);
        match kinds.iter_mut().find(|k| k.0 == label) {
            Some(kind) => {
                kind.1 += frames;
                kind.2 += cpu_s;
                kind.3 += 1;
            }
            None => kinds.push((label, frames, cpu_s, 1)),
        }
    }
    let threads = rayon::current_num_threads();
    writeln!(
        out,
        "Speed ({threads} threads{}): {:.1} s of take in {wall_s:.1} s ({:.2}× real time)",
        super::bench::load_average()
            .map(|l| format!(", load {l}"))
            .unwrap_or_default(),
        studio.take_duration_s(),
        studio.take_duration_s() / wall_s.max(1e-9),
    )?;
    for (label, frames, cpu_s, streams) in kinds {
        writeln!(
            out,
            "  {label:<18} {streams:>2} streams, {frames:>6} frames, {:>7.1} frames/s per core (render + encode)",
            frames as f64 / cpu_s.max(1e-9),
        )?;
    }
    Ok(())
}

fn show_rig(args: &RigArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let rig = load_rig(&args.rig)?;
    writeln!(out, "Rig {}", describe_rig(&rig))?;
    for sensor in &rig.sensors {
        let p = sensor.world_from_sensor.translation_m;
        let channels: Vec<String> = sensor
            .channels()
            .map(|(channel, i)| format!("{} {}×{}", channel.name(), i.width_px, i.height_px))
            .collect();
        writeln!(
            out,
            "  {:<8} {:<9} at ({:5.2}, {:4.2}, {:5.2}) m, {:>5.1} Hz, {}",
            sensor.name,
            sensor.kind.name(),
            p.x,
            p.y,
            p.z,
            sensor.rate_hz,
            channels.join(" + ")
        )?;
    }
    if let Some(path) = &args.out {
        rig.save(path)?;
        writeln!(out, "Wrote {}", path.display())?;
    } else if Rig::preset(&args.rig).is_some() {
        writeln!(out, "Presets:")?;
        for (name, about) in rig::PRESETS {
            writeln!(out, "  {name:<8} {about}")?;
        }
    }
    Ok(())
}
