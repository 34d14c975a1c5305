//! `choreo bench synth`: how long recomposing a 10-clip, 2-minute dance takes after each kind of
//! edit, as a ratio to a full recomposition (fresh caches: clip analyses and every frame) measured
//! in the same run, with the output frames each recomputed (the median; the rest are reused).
//! Targets: full ≤ 5 ms, moving one clip or one control point ≤ 1 ms.

use std::io::Write;
use std::sync::Arc;
use std::time::Instant;

use anyhow::Context as _;
use choreo_core::db::MotionDb;
use choreo_core::synth::{Baker, ClipRef, Composition, FloorPath, PathParams, PlacedClip, Trim};
use clap::Args;
use glam::Vec2;

use super::{Cli, load_average, median, threads_and_load};

/// Options of `choreo bench synth`.
#[derive(Debug, Args)]
pub struct SynthArgs {
    /// Timed repetitions of each measurement (the median is reported).
    #[arg(long, default_value_t = 60)]
    pub repeats: usize,
    /// Only time the edits whose name contains this text (the full recompositions, the baseline
    /// of the ratios, always run).
    #[arg(long)]
    pub only: Option<String>,
}

/// The dance: (clip name, trim in, trim out) from the sample database, about 2 minutes in all.
const CLIPS: [(&str, f32, Option<f32>); 10] = [
    ("60_02", 2.0, Some(18.0)),
    ("05_06", 0.0, None),
    ("60_07", 0.0, Some(18.0)),
    ("93_04", 0.0, None),
    ("05_18", 0.0, None),
    ("19_15", 0.0, None),
    ("61_03", 0.0, Some(16.0)),
    ("05_16", 0.0, None),
    ("60_10", 0.0, Some(18.0)),
    ("05_09", 0.0, None),
];

/// An edit of the dance; the sign alternates so repeated edits stay near the original.
type Edit = Box<dyn Fn(&mut Composition, f32) -> anyhow::Result<()>>;

/// Runs the benchmark.
pub fn run(cli: &Cli, args: &SynthArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let db_path = cli.db_path()?;
    let db = super::super::open_read_only(&db_path)?;
    let composition = dance(&db)?;
    let repeats = args.repeats.max(3);
    writeln!(
        out,
        "dance: {} clips, {:.1} s ({} frames at 30 fps), path {:.1} m with {} control points",
        composition.clips().len(),
        composition.duration_s(),
        (composition.duration_s() * 30.0).round(),
        composition.path().length_m(),
        composition.path().control_points_m().len()
    )?;
    writeln!(out, "{}", threads_and_load())?;

    // Warm up caches and the thread pool.
    for _ in 0..3 {
        Baker::new().bake(&composition)?;
    }
    let full_s = time(repeats, || Baker::new().bake(&composition).map(|_| ()))?;
    let mut baker = Baker::new();
    baker.bake(&composition)?;
    let rebake_s = time(repeats, || {
        baker.forget_bake();
        baker.bake(&composition).map(|_| ())
    })?;

    let middle = composition.clips().len() / 2;
    let last = composition.clips().len() - 1;
    let controls = composition.path().control_points_m().len();
    let edits: Vec<(&str, Edit)> = vec![
        (
            "move the middle clip 0.1 s",
            Box::new(move |c, sign| shift_clip(c, middle, 0.1 * sign)),
        ),
        (
            "move the first clip 0.1 s",
            Box::new(|c, sign| shift_clip(c, 0, 0.1 * sign)),
        ),
        (
            "move the last clip 0.1 s",
            Box::new(move |c, sign| shift_clip(c, last, 0.1 * sign)),
        ),
        (
            "trim the middle clip's end 0.2 s",
            // Shorter first: a clip played to its end cannot play on.
            Box::new(move |c, sign| {
                let placed = &c.clips()[middle];
                let out_s = placed.trim.out_s.unwrap_or(placed.clip.duration_s()) - 0.2 * sign;
                let trim = Trim {
                    in_s: placed.trim.in_s,
                    out_s: Some(out_s),
                };
                c.set_trim(middle, trim)?;
                Ok(())
            }),
        ),
        (
            "move a middle control point 10 cm",
            Box::new(move |c, sign| nudge_control_point(c, controls / 2, sign)),
        ),
        (
            "move the first control point 10 cm",
            Box::new(|c, sign| nudge_control_point(c, 0, sign)),
        ),
        (
            "move the last control point 10 cm",
            Box::new(move |c, sign| nudge_control_point(c, controls - 1, sign)),
        ),
    ];

    writeln!(out)?;
    writeln!(
        out,
        "{:<36} {:>10} {:>8} {:>10} {:>8} {:>8}",
        "recomposition", "median ms", "× full", "best ms", "frames", "target"
    )?;
    let row = |out: &mut dyn Write,
               name: &str,
               (median_s, best_s): (f64, f64),
               frames: usize,
               target: &str|
     -> anyhow::Result<()> {
        writeln!(
            out,
            "{:<36} {:>10.3} {:>8.3} {:>10.3} {:>8} {:>8}",
            name,
            median_s * 1e3,
            median_s / full_s.0,
            best_s * 1e3,
            frames,
            target
        )?;
        Ok(())
    };
    let all_frames = baker.recomposed_frames().len();
    row(out, "full (fresh caches)", full_s, all_frames, "≤ 5 ms")?;
    row(
        out,
        "every frame (clip analyses cached)",
        rebake_s,
        all_frames,
        "",
    )?;
    let selected = edits
        .iter()
        .filter(|(name, _)| args.only.as_deref().is_none_or(|only| name.contains(only)));
    for (name, edit) in selected {
        let mut edited = composition.clone();
        let mut baker = Baker::new();
        baker.bake(&edited)?;
        let mut samples = Vec::with_capacity(repeats);
        let mut frames = Vec::with_capacity(repeats);
        for k in 0..repeats {
            let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
            edit(&mut edited, sign)?;
            let started = Instant::now();
            baker.bake(&edited)?;
            samples.push(started.elapsed().as_secs_f64());
            frames.push(baker.recomposed_frames().len());
        }
        frames.sort_unstable();
        let median_frames = frames[frames.len() / 2];
        row(
            out,
            name,
            median_and_best(&mut samples),
            median_frames,
            "≤ 1 ms",
        )?;
    }
    writeln!(
        out,
        "load average after: {}",
        load_average().unwrap_or_else(|| String::from("unknown"))
    )?;
    Ok(())
}

/// Median and best seconds of `repeats` runs of `work`.
fn time(
    repeats: usize,
    mut work: impl FnMut() -> Result<(), choreo_core::synth::ComposeError>,
) -> anyhow::Result<(f64, f64)> {
    let mut samples = Vec::with_capacity(repeats);
    for _ in 0..repeats {
        let started = Instant::now();
        work()?;
        samples.push(started.elapsed().as_secs_f64());
    }
    Ok(median_and_best(&mut samples))
}

/// The median (the figure reported against targets) and the best run (the least disturbed by
/// other load on a shared machine).
fn median_and_best(samples: &mut [f64]) -> (f64, f64) {
    let best = samples.iter().copied().fold(f64::INFINITY, f64::min);
    (median(samples), best)
}

fn shift_clip(composition: &mut Composition, index: usize, by_s: f32) -> anyhow::Result<()> {
    let start_s = composition.clips()[index].start_s + by_s;
    composition.set_start(index, start_s)?;
    Ok(())
}

fn nudge_control_point(
    composition: &mut Composition,
    index: usize,
    sign: f32,
) -> anyhow::Result<()> {
    let point = composition.path().control_points_m()[index] + Vec2::new(0.1 * sign, 0.0);
    composition.set_control_point(index, point)?;
    Ok(())
}

/// The benchmark dance: ten clips of four styles along a 40 m winding path, blends of 0.5 s
/// (gaps), 0.3 s (overlaps) and cuts in turn.
fn dance(db: &MotionDb) -> anyhow::Result<Composition> {
    let drawn: Vec<Vec2> = (0..400)
        .map(|k| {
            let t = k as f32 / 399.0;
            Vec2::new(4.0 * (3.0 * std::f32::consts::TAU * t).sin(), 30.0 * t)
        })
        .collect();
    let path = FloorPath::fit(&drawn, &PathParams::default())?;
    let mut composition = Composition::new("benchmark", path);
    let mut start_s = 0.0;
    for (k, (name, in_s, out_s)) in CLIPS.into_iter().enumerate() {
        let summary = db
            .find_clip(name)
            .with_context(|| format!("clip {name} in the sample database"))?;
        let clip = db.load_clip(summary.clip_id)?;
        let mut placed = PlacedClip::new(
            ClipRef {
                clip_id: summary.clip_id,
                content_hash: summary.content_hash_hex(),
            },
            Arc::new(clip),
            start_s,
        );
        placed.trim = Trim { in_s, out_s };
        start_s = placed.end_s()
            + match k % 3 {
                0 => 0.5,
                1 => -0.3,
                _ => 0.0,
            };
        composition.add_clip(placed);
    }
    composition.validate()?;
    Ok(composition)
}
