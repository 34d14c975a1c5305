//! `choreo capture eval`: the accuracy harness over simulated takes of real clips (paper Fig. 10).

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context as _, bail};
use choreo_core::capture::eval::{
    self, PAPER_WITHIN_10CM, REPORTED, Scores, THRESHOLDS_M, Variant, VariantRun,
};
use choreo_core::capture::rig::Rig;
use choreo_core::capture::studio::{Realism, Studio, StudioOptions, Truth};
use choreo_core::capture::take::{TakeMeta, TakeReplay, read_truth};
use choreo_core::capture::track::{PaperSettings, PoseProposals, TrackerSettings};
use choreo_core::capture::unify::{CalibrationSettings, calibrate};
use choreo_core::db::ClipId;
use choreo_core::motion::Category;
use choreo_core::sensors::FrameSource;
use clap::Args;

use super::Cli;
use crate::live_posture::DatabasePrior;

/// Clips scored by default: one of every dance category, none of them used to tune the tracker
/// (tuning used 05_06, 93_04 and 60_01).
pub const DEFAULT_CLIPS: [&str; 4] = ["05_13", "05_18", "60_03", "93_08"];

/// Options of `choreo capture eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// The rig: a preset (hex6, budget4, kinect1) or a rig file.
    #[arg(long, default_value = "hex6")]
    pub rig: String,
    /// Pipelines to score, comma-separated: choreo, front, fused, average, paper (or all). The
    /// paper's tracker is slow (a default evaluation takes a few minutes, with paper about 20),
    /// so it is asked for by name or by all.
    #[arg(long, default_value = "choreo,front,fused,average")]
    pub tracker: String,
    /// Database clips to perform, comma-separated (default: one per category).
    #[arg(long, value_delimiter = ',')]
    pub clips: Vec<String>,
    /// Seconds of each clip scored.
    #[arg(long, default_value_t = 4.0)]
    pub seconds: f64,
    /// Where in each clip the take starts, in seconds.
    #[arg(long, default_value_t = 1.0)]
    pub start: f64,
    /// Sensor realism, as for `capture simulate`.
    #[arg(long, default_value = "full")]
    pub realism: String,
    /// Particles per station of the paper's tracker.
    #[arg(long, default_value_t = PaperSettings::default().particles)]
    pub particles: usize,
    /// Annealing layers per body partition of the paper's tracker.
    #[arg(long, default_value_t = PaperSettings::default().layers)]
    pub layers: usize,
    /// Seed of the sensor noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Give Choreo's one fit the database pose prior: where its fit leaves points unexplained,
    /// it restarts from the database's postures nearest the tracked one (on calibrated takes it
    /// changes little, and the fit takes twice as long). The clip the take performs is left out of
    /// the database, as a capture session's database does not hold the dance being captured.
    #[arg(long)]
    pub prior: bool,
    /// Give Choreo's fits colour cues: what each body part wears is learned in the first moments
    /// after registration, and a point of other colours counts farther from it. Use it with
    /// --calibrate, which aligns the stations' colour cameras with their depth sensors (the
    /// studio then renders colour frames: slower).
    #[arg(long)]
    pub colour: bool,
    /// Calibrate the rig from each take first (ICP unification, as `capture calibrate`) and
    /// track with the calibrated rig: the paper's pipeline, for a rig file that is slightly off.
    #[arg(long)]
    pub calibrate: bool,
    /// Score one recorded simulated take instead (it needs its truth.json).
    #[arg(long, conflicts_with = "clips")]
    pub take: Option<PathBuf>,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Write the report and PNG plots of error over time into this folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// How the trackers run.
struct Settings {
    tracker: TrackerSettings,
    paper: PaperSettings,
    /// The database Choreo's one fit takes its pose prior from (`--prior`).
    prior_db: Option<PathBuf>,
}

impl Settings {
    /// The database pose prior for a take of `clip`, which is left out of it, when asked for.
    fn prior(&self, clip: Option<ClipId>) -> anyhow::Result<Option<Box<dyn PoseProposals>>> {
        let Some(path) = &self.prior_db else {
            return Ok(None);
        };
        Ok(Some(Box::new(DatabasePrior::open_without(path, clip)?)))
    }
}

/// One scored take.
struct TakeResult {
    clip: String,
    category: Category,
    runs: Vec<VariantRun>,
}

/// Runs `choreo capture eval`.
pub fn run(cli: &Cli, args: &EvalArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let variants = parse_variants(&args.tracker)?;
    let settings = Settings {
        tracker: TrackerSettings {
            colour_cues: args.colour,
            ..TrackerSettings::default()
        },
        paper: PaperSettings {
            particles: args.particles,
            layers: args.layers,
            ..PaperSettings::default()
        },
        prior_db: if args.prior {
            Some(cli.db_path()?)
        } else {
            None
        },
    };
    let (rig, results) = match &args.take {
        Some(take) => {
            let (rig, result) = eval_take(cli, take, args.calibrate, &variants, &settings)?;
            (rig, vec![result])
        }
        None => eval_clips(cli, args, &variants, &settings)?,
    };
    let realism = match &args.take {
        Some(take) => TakeMeta::load(take)?.source.realism,
        None => args.realism.clone(),
    };
    let report = Report {
        rig: rig.name.clone(),
        realism,
        paper: variants
            .contains(&Variant::Paper)
            .then_some((settings.paper.particles, settings.paper.layers)),
        results,
    };
    let text = report.table(&variants);
    if args.json {
        writeln!(
            out,
            "{}",
            serde_json::to_string_pretty(&report.json(&variants))?
        )?;
    } else {
        write!(out, "{text}")?;
    }
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        std::fs::write(dir.join("report.txt"), &text)?;
        std::fs::write(
            dir.join("report.json"),
            serde_json::to_string_pretty(&report.json(&variants))?,
        )?;
        for result in &report.results {
            for run in &result.runs {
                let path = dir.join(format!("{}-{}.png", result.clip, run.variant.name()));
                super::capture_plot::error_plot(&path, &result.clip, run)
                    .with_context(|| format!("writing {}", path.display()))?;
            }
        }
        writeln!(out, "Wrote the report and plots to {}", dir.display())?;
    }
    Ok(())
}

fn parse_variants(list: &str) -> anyhow::Result<Vec<Variant>> {
    if list == "all" {
        return Ok(Variant::ALL.to_vec());
    }
    list.split(',')
        .map(|name| {
            Variant::from_name(name.trim()).with_context(|| {
                let names: Vec<&str> = Variant::ALL.iter().map(|v| v.name()).collect();
                format!("--tracker {name:?}: expected {} or all", names.join(", "))
            })
        })
        .collect()
}

fn eval_clips(
    cli: &Cli,
    args: &EvalArgs,
    variants: &[Variant],
    settings: &Settings,
) -> anyhow::Result<(Rig, Vec<TakeResult>)> {
    let rig = super::capture::load_rig(&args.rig)?;
    let realism = Realism::parse(&args.realism).map_err(|e| anyhow::anyhow!("--realism {e}"))?;
    let db_path = cli.db_path()?;
    let db = super::open_read_only(&db_path)?;
    let names: Vec<String> = if args.clips.is_empty() {
        DEFAULT_CLIPS.iter().map(|s| (*s).to_owned()).collect()
    } else {
        args.clips.clone()
    };
    let mut results = Vec::new();
    for name in &names {
        let summary = db
            .find_clip(name)
            .with_context(|| format!("no clip {name:?} in {}", db_path.display()))?;
        let clip = db.load_clip(summary.clip_id)?;
        let start_s = args
            .start
            .min(f64::from(clip.duration_s()) - args.seconds)
            .max(0.0);
        let options = StudioOptions {
            realism,
            seed: args.seed,
            clip_start_s: start_s,
            duration_s: args.seconds,
            registration_s: 1.0,
            ..StudioOptions::default()
        };
        let studio = Studio::new(&rig, &clip, options)
            .with_context(|| format!("simulating {name} on {}", rig.name))?;
        let tracked_rig = if args.calibrate {
            calibrated_rig(
                &mut eval::studio_frames(&studio, &rig, variants, &settings.tracker),
                &rig,
                name,
            )?
        } else {
            rig.clone()
        };
        let mut source = eval::studio_frames(&studio, &rig, variants, &settings.tracker);
        let runs = score(
            &mut source,
            &tracked_rig,
            studio.truth(),
            variants,
            settings,
            settings.prior(Some(summary.clip_id))?,
            name,
        )?;
        results.push(TakeResult {
            clip: name.clone(),
            category: summary.category.clone(),
            runs,
        });
    }
    Ok((rig, results))
}

fn eval_take(
    cli: &Cli,
    take: &Path,
    calibrated: bool,
    variants: &[Variant],
    settings: &Settings,
) -> anyhow::Result<(Rig, TakeResult)> {
    let mut replay = TakeReplay::open(take)
        .with_context(|| format!("opening the take {}", take.display()))?
        .only_channels(&eval::channels(variants, &settings.tracker));
    let truth = read_truth(take).with_context(|| {
        format!(
            "{} has no ground truth: only simulated takes can be scored",
            take.display()
        )
    })?;
    let rig = if calibrated {
        let name = take.display().to_string();
        // The channels the tracking reads: colour cameras are aligned only when colour is read.
        let channels = eval::channels(variants, &settings.tracker);
        let mut calibration_replay = TakeReplay::open(take)?.only_channels(&channels);
        calibrated_rig(&mut calibration_replay, replay.rig(), &name)?
    } else {
        replay.rig().clone()
    };
    // The category from the database when the clip is there.
    let summary = cli
        .db_path()
        .ok()
        .and_then(|path| super::open_read_only(&path).ok())
        .and_then(|db| db.find_clip(&truth.clip).ok());
    let prior = settings.prior(summary.as_ref().map(|c| c.clip_id))?;
    let category = summary.map_or_else(|| Category::parse("other"), |c| c.category);
    let runs = score(
        &mut replay,
        &rig,
        &truth,
        variants,
        settings,
        prior,
        &truth.clip,
    )?;
    Ok((
        rig,
        TakeResult {
            clip: truth.clip.clone(),
            category,
            runs,
        },
    ))
}

/// `rig` calibrated from the frames of `source` (a separate pass over the take), as
/// `capture calibrate` does.
fn calibrated_rig(source: &mut dyn FrameSource, rig: &Rig, name: &str) -> anyhow::Result<Rig> {
    Ok(
        calibrate(source, rig, &CalibrationSettings::default(), &mut |_| {})
            .with_context(|| format!("calibrating {} from {name}", rig.name))?
            .corrected_rig(rig),
    )
}

fn score(
    source: &mut dyn FrameSource,
    rig: &Rig,
    truth: &Truth,
    variants: &[Variant],
    settings: &Settings,
    prior: Option<Box<dyn PoseProposals>>,
    name: &str,
) -> anyhow::Result<Vec<VariantRun>> {
    let end_s =
        truth.lead_in_s + truth.joint_positions_m.len() as f64 / f64::from(truth.clip_fps.max(1.0));
    let bar = indicatif::ProgressBar::new((end_s * 10.0) as u64).with_style(
        indicatif::ProgressStyle::with_template(&format!("{name} {{bar:40}} {{elapsed}}<{{eta}}"))
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let tracker_settings = (&settings.tracker, &settings.paper);
    let mut progress = |t: f64| {
        if t.is_finite() {
            bar.set_position((t * 10.0) as u64);
        }
    };
    let runs = eval::evaluate_with(
        source,
        rig,
        truth,
        variants,
        tracker_settings,
        prior,
        &mut progress,
    )
    .with_context(|| format!("scoring {name}"))?;
    bar.finish_and_clear();
    if runs.iter().all(|r| r.scores.joints[0].frames == 0) {
        bail!("{name}: no frame of the take could be scored (is it shorter than its T-pose?)");
    }
    Ok(runs)
}

/// The whole evaluation, for printing.
struct Report {
    rig: String,
    realism: String,
    /// The paper's tracker's particles per station and annealing layers, when it ran.
    paper: Option<(usize, usize)>,
    results: Vec<TakeResult>,
}

impl Report {
    /// Scores per category (in first-seen order) and overall, per variant.
    fn rows(&self, variant: Variant) -> Vec<(String, Scores)> {
        let mut rows: Vec<(String, Scores)> = Vec::new();
        let mut overall = Scores::default();
        for result in &self.results {
            let Some(run) = result.runs.iter().find(|r| r.variant == variant) else {
                continue;
            };
            overall.merge(&run.scores);
            let label = result.category.label().to_owned();
            match rows.iter_mut().find(|(l, _)| *l == label) {
                Some((_, scores)) => scores.merge(&run.scores),
                None => rows.push((label, run.scores.clone())),
            }
        }
        rows.push(("overall".to_owned(), overall));
        rows
    }

    fn table(&self, variants: &[Variant]) -> String {
        let clips: Vec<String> = self
            .results
            .iter()
            .map(|r| format!("{} ({})", r.clip, r.category.label()))
            .collect();
        let mut text = format!(
            "Accuracy on {}, realism {}, clips {}\n\
             Share of frames within {} cm of the truth (wrists and ankles: both sides), mean \
             per-joint error over all 21 joints, tracker frames per second on this machine.\n",
            self.rig,
            self.realism,
            clips.join(", "),
            THRESHOLDS_M.map(|t| format!("{:.0}", t * 100.0)).join("/"),
        );
        if let Some((particles, layers)) = self.paper {
            text += &format!(
                "The paper's tracker: {particles} particles × {layers} annealing layers per body \
                 partition and station, one step per colour frame.\n"
            );
        }
        text += "\n";
        text += &format!(
            "{:<9} {:<32} {:>16} {:>16} {:>16} {:>8} {:>6}\n",
            "category", "tracker", "wrist %", "ankle %", "head %", "MPJPE", "fps"
        );
        for &variant in variants {
            for (category, scores) in self.rows(variant) {
                let groups: Vec<String> = REPORTED
                    .iter()
                    .map(|(_, joints)| {
                        let g = scores.group(joints);
                        format!(
                            "{:.0}/{:.1}/{:.0}",
                            g.within_pct(0),
                            g.within_pct(1),
                            g.within_pct(2)
                        )
                    })
                    .collect();
                text += &format!(
                    "{:<9} {:<32} {:>16} {:>16} {:>16} {:>6.1}cm {:>6.1}\n",
                    category,
                    variant.label(),
                    groups[0],
                    groups[1],
                    groups[2],
                    scores.mpjpe_m() * 100.0,
                    scores.fps()
                );
            }
        }
        for (label, [wrist, ankle, head]) in PAPER_WITHIN_10CM {
            text += &format!(
                "{:<9} {:<32} {:>16} {:>16} {:>16}\n",
                "",
                label,
                format!("–/{wrist:.1}/–"),
                format!("–/{ankle:.1}/–"),
                format!("–/{head:.1}/–"),
            );
        }
        text
    }

    fn json(&self, variants: &[Variant]) -> serde_json::Value {
        let rows: Vec<serde_json::Value> = variants
            .iter()
            .flat_map(|&variant| {
                self.rows(variant)
                    .into_iter()
                    .map(move |(category, scores)| {
                        let joints: serde_json::Map<String, serde_json::Value> = REPORTED
                            .iter()
                            .map(|(label, joints)| {
                                let g = scores.group(joints);
                                (
                                    (*label).to_owned(),
                                    serde_json::json!({
                                        "within_5cm_pct": g.within_pct(0),
                                        "within_10cm_pct": g.within_pct(1),
                                        "within_15cm_pct": g.within_pct(2),
                                        "frames": g.frames,
                                    }),
                                )
                            })
                            .collect();
                        serde_json::json!({
                            "category": category,
                            "tracker": variant.name(),
                            "joints": joints,
                            "mpjpe_m": scores.mpjpe_m(),
                            "fps": scores.fps(),
                        })
                    })
            })
            .collect();
        serde_json::json!({
            "rig": self.rig,
            "realism": self.realism,
            "paper_particles_layers": self.paper,
            "clips": self.results.iter().map(|r| &r.clip).collect::<Vec<_>>(),
            "rows": rows,
            "paper_within_10cm": PAPER_WITHIN_10CM
                .iter()
                .map(|(label, v)| serde_json::json!({"label": label, "wrist": v[0], "ankle": v[1], "head": v[2]}))
                .collect::<Vec<_>>(),
        })
    }
}
