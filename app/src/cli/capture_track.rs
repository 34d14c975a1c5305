//! `choreo capture track`: a take through Choreo's tracker into a 30 fps clip (BVH), optionally
//! archived in the motion database by dance category.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context as _, bail};
use choreo_core::capture::archive::{SensorFits, to_clip, track_source};
use choreo_core::capture::take::TakeReplay;
use choreo_core::capture::track::{PoseProposals, TrackerSettings};
use choreo_core::db::{ImportOutcome, MotionDb};
use choreo_core::io::bvh;
use choreo_core::motion::{Category, ClipMeta};
use clap::Args;

use super::Cli;
use crate::live_posture::DatabasePrior;

/// Options of `choreo capture track`.
#[derive(Debug, Args)]
pub struct TrackArgs {
    /// The take folder.
    pub take: PathBuf,
    /// The BVH file to write.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The tracker: choreo (the paper's particle filter is not built yet).
    #[arg(long, default_value = "choreo")]
    pub tracker: String,
    /// Also store the clip in the motion database.
    #[arg(long)]
    pub archive: bool,
    /// The dance category of an archived clip.
    #[arg(long, default_value = "other")]
    pub category: String,
    /// The clip's name (default: the take folder's name).
    #[arg(long)]
    pub name: Option<String>,
    /// Give the tracker the pose prior of the motion database (--db): where its fit leaves the
    /// dancer's points unexplained, it restarts from the database's nearest postures. A
    /// simulated take's own clip is left out of the prior.
    #[arg(long)]
    pub prior: bool,
}

/// Runs `choreo capture track`.
pub fn run(cli: &Cli, args: &TrackArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    if args.tracker != "choreo" {
        bail!(
            "--tracker {:?}: only choreo tracks takes so far",
            args.tracker
        );
    }
    if args.out.is_none() && !args.archive {
        bail!("say where the clip goes: --out CLIP.bvh, --archive, or both");
    }
    let settings = TrackerSettings::default();
    // Only what the tracker reads is decoded.
    let mut replay = TakeReplay::open(&args.take)
        .map(|replay| replay.only_channels(&settings.moment_channels().channels()))
        .with_context(|| format!("opening the take {}", args.take.display()))?;
    let rig = replay.rig().clone();
    let source = replay.meta().source.clone();
    let prior = if args.prior {
        let db_path = cli.db_path()?;
        let prior = DatabasePrior::for_take(&db_path, &source)
            .with_context(|| format!("the pose prior of {}", db_path.display()))?;
        Some(Box::new(prior) as Box<dyn PoseProposals>)
    } else {
        None
    };
    let bar = indicatif::ProgressBar::new((source.duration_s.max(0.1) * 10.0) as u64).with_style(
        indicatif::ProgressStyle::with_template("tracking {bar:40} {elapsed}<{eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let fits = SensorFits::OneFit;
    let tracked = track_source(&mut replay, &rig, &settings, fits, prior, &mut |t| {
        bar.set_position((t * 10.0) as u64);
    })
    .with_context(|| format!("tracking {}", args.take.display()))?;
    bar.finish_and_clear();
    writeln!(
        out,
        "Tracked {} of {} moments of {} on {} ({:.1} moments/s)",
        tracked.tracked(),
        tracked.moments.len(),
        args.take.display(),
        rig.name,
        tracked.moments.len() as f64 / tracked.tracker_s.max(1e-9)
    )?;
    // A take says how long its registration pose lasts; the clip starts after it.
    let start_s = source.lead_in_s();
    let name = args.name.clone().unwrap_or_else(|| folder_name(&args.take));
    let meta = ClipMeta {
        name: name.clone(),
        category: Category::parse(&args.category),
        source: format!("capture take {}", args.take.display()),
        licence: String::new(),
        notes: format!(
            "tracked by Choreo's tracker{} on rig {} ({} sensors); from {start_s:.1} s of the take",
            if args.prior {
                " with the database pose prior"
            } else {
                ""
            },
            rig.name,
            rig.sensors.len()
        ),
    };
    let (clip, residual) = to_clip(&tracked, meta, start_s)
        .with_context(|| format!("turning {} into a clip", args.take.display()))?;
    writeln!(
        out,
        "Clip {name}: {} frames at {} fps ({:.1} s), dancer {:.2} m; positions → rotations: {}",
        clip.frame_count(),
        clip.fps,
        clip.duration_s(),
        clip.skeleton.standing_height_m(),
        residual.summary()
    )?;
    if let Some(path) = &args.out {
        bvh::write_file(path, &clip).with_context(|| format!("writing {}", path.display()))?;
        writeln!(out, "Wrote {}", path.display())?;
    }
    if args.archive {
        let db_path = cli.db_path()?;
        let mut db = MotionDb::open_or_create(&db_path)
            .with_context(|| format!("opening the motion database {}", db_path.display()))?;
        let outcome = db
            .import_clip(&clip)
            .with_context(|| format!("archiving {name} in {}", db_path.display()))?;
        match outcome {
            ImportOutcome::Duplicate(id) => writeln!(out, "Already archived as clip {}", id.0)?,
            ImportOutcome::Inserted(id) => writeln!(
                out,
                "Archived as clip {} ({}) in {}",
                id.0,
                clip.meta.category.label(),
                db_path.display()
            )?,
        }
    }
    Ok(())
}

fn folder_name(path: &Path) -> String {
    path.file_name()
        .map_or_else(|| "take".to_owned(), |n| n.to_string_lossy().into_owned())
}
