//! `choreo capture kiosk-eval`: the kiosk's posture tracking on simulated visitors.
//!
//! Each visitor is a database clip's frame: the simulated visitor steps up in a T-pose facing the
//! one Kinect (`kinect1`), moves through the second before that frame and holds it
//! ([`Studio::visitor`]). The kiosk's
//! tracker ([`LiveTracker`]) registers, tracks and gives the held posture; the harness scores its
//! joints against the simulator's truth and searches the database with it, counting how often
//! the visitor's source clip is among the top 5 — the number that matters at the kiosk. The same
//! search with the true posture is the bound the search itself sets.

use std::io::Write;
use std::time::Instant;

use anyhow::Context as _;
use choreo_core::capture::eval::{REPORTED, THRESHOLDS_M};
use choreo_core::capture::live::{LiveSettings, LiveTracker};
use choreo_core::capture::studio::{Realism, Studio, StudioFrames, StudioOptions};
use choreo_core::db::ClipId;
use choreo_core::search::SearchHit;
use choreo_core::sensors::{Channel, FrameSource};
use choreo_core::skeleton::{JOINT_COUNT, JointPositions};
use clap::Args;
use rand::rngs::StdRng;
use rand::{Rng as _, SeedableRng as _};

use super::Cli;
use crate::live_posture::{PostureFinder, depth_stream, kiosk_depth_frame};

/// Options of `choreo capture kiosk-eval`.
#[derive(Debug, Args)]
pub struct KioskEvalArgs {
    /// The rig; its front sensor is the kiosk's.
    #[arg(long, default_value = "kinect1")]
    pub rig: String,
    /// Database clips the visitors take poses from, comma-separated (default: every clip).
    #[arg(long, value_delimiter = ',')]
    pub clips: Vec<String>,
    /// Visitors as CLIP:FRAME, comma-separated, instead of frames drawn at random.
    #[arg(long = "visitor", value_delimiter = ',')]
    pub explicit: Vec<String>,
    /// Poses per clip (frames drawn at random, at least a second from either end).
    #[arg(long, default_value_t = 1)]
    pub poses: usize,
    /// Sensor realism, as for `capture simulate`.
    #[arg(long, default_value = "full")]
    pub realism: String,
    /// Seed of the pose draw and the sensor noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Also list every visitor: the pose, the worst wrist, ankle and head errors, and where the
    /// source clip ranked.
    #[arg(long)]
    pub visitors: bool,
}

/// Results searched when ranking a visitor's source clip (the kiosk shows the first 5).
const RANKED: usize = 20;

/// One simulated visitor's outcome.
#[derive(Clone, Debug, serde::Serialize)]
struct Visitor {
    clip: String,
    frame: usize,
    /// Worst error of each reported group (metres), of the refined posture.
    worst_m: Option<[f32; 3]>,
    /// Where the source clip ranked (1 = first) with the held and the refined posture, within
    /// the first [`RANKED`].
    held_rank: Option<usize>,
    refined_rank: Option<usize>,
    kiosk_rank: Option<usize>,
}

/// Seconds a visitor holds their pose (the kiosk needs [`LiveSettings::hold_s`] of stillness,
/// after the fit has settled).
const HOLD_S: f64 = 3.0;

/// Scores of one way of getting the posture.
#[derive(Clone, Debug, Default, serde::Serialize)]
struct Row {
    label: &'static str,
    /// Per reported group: poses within 10 cm (both sides pooled), and joints scored.
    within: [u32; 3],
    scored: [u32; 3],
    error_sum_m: f64,
    postures: u32,
    /// Postures the tracker gave (the rest count as misses).
    tracked: u32,
    top5: u32,
}

impl Row {
    fn new(label: &'static str) -> Self {
        Self {
            label,
            ..Self::default()
        }
    }

    fn add(&mut self, posture: Option<&JointPositions>, truth: &JointPositions, top5: bool) {
        self.postures += 1;
        self.top5 += u32::from(top5);
        for (g, (_, joints)) in REPORTED.iter().enumerate() {
            for joint in *joints {
                self.scored[g] += 1;
                let close = posture.is_some_and(|p| {
                    p[joint.index()].distance(truth[joint.index()]) <= THRESHOLDS_M[1]
                });
                self.within[g] += u32::from(close);
            }
        }
        if let Some(p) = posture {
            self.tracked += 1;
            let sum: f32 = (0..JOINT_COUNT).map(|j| p[j].distance(truth[j])).sum();
            self.error_sum_m += f64::from(sum / JOINT_COUNT as f32);
        }
    }

    fn pct(count: u32, of: u32) -> f64 {
        100.0 * f64::from(count) / f64::from(of.max(1))
    }
}

/// Runs `choreo capture kiosk-eval`.
pub fn run(cli: &Cli, args: &KioskEvalArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let rig = super::capture::load_rig(&args.rig)?;
    let realism = Realism::parse(&args.realism).map_err(|e| anyhow::anyhow!("--realism {e}"))?;
    let db_path = cli.db_path()?;
    let db = super::open_read_only(&db_path)?;
    let mut finder = PostureFinder::open(&db_path)?;
    let explicit = args
        .explicit
        .iter()
        .map(|v| {
            v.rsplit_once(':')
                .and_then(|(clip, frame)| Some((clip.to_owned(), frame.parse::<usize>().ok()?)))
                .with_context(|| format!("--visitor {v:?} is not CLIP:FRAME"))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let mut names = args.clips.clone();
    for (clip, _) in &explicit {
        if !names.contains(clip) {
            names.push(clip.clone());
        }
    }
    let clips: Vec<(ClipId, String)> = if names.is_empty() {
        db.clips()?
            .into_iter()
            .map(|c| (c.clip_id, c.name))
            .collect()
    } else {
        names
            .iter()
            .map(|name| {
                let c = db
                    .find_clip(name)
                    .with_context(|| format!("no clip {name:?} in {}", db_path.display()))?;
                Ok((c.clip_id, c.name))
            })
            .collect::<anyhow::Result<_>>()?
    };
    let front = rig.sensors[rig.front].name.clone();
    let mut rng = StdRng::seed_from_u64(args.seed);
    let mut truth_row = Row::new("true posture (the search's bound)");
    let mut held_row = Row::new("tracked, averaged over the hold");
    let mut refined_row = Row::new("tracked + database pose proposals");
    let mut tracked_row = Row::new("… searched doubting one hand (kiosk)");
    let (mut track_s, mut frames) = (0.0, 0u32);
    let mut visitors = Vec::new();
    let visitor_count = if explicit.is_empty() {
        clips.len() * args.poses
    } else {
        explicit.len()
    };
    let progress = indicatif::ProgressBar::new(visitor_count as u64).with_style(
        indicatif::ProgressStyle::with_template("visitors {bar:40} {pos}/{len} {elapsed}<{eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    for (clip_id, name) in &clips {
        let clip = db.load_clip(*clip_id)?;
        let margin = clip.fps as usize;
        // The visitors' frames: those asked for, or `--poses` drawn (None) as each comes.
        let draws: Vec<Option<usize>> = if explicit.is_empty() {
            vec![None; args.poses]
        } else {
            explicit
                .iter()
                .filter(|(c, _)| c == name)
                .map(|(_, frame)| Some(*frame))
                .collect()
        };
        for chosen in draws {
            progress.inc(1);
            let frame = match chosen {
                Some(frame) => frame,
                None if clip.frame_count() > 2 * margin + 1 => {
                    rng.random_range(margin..clip.frame_count() - margin)
                }
                None => continue,
            };
            let options = StudioOptions {
                realism,
                seed: rng.random(),
                registration_s: 1.0,
                ..StudioOptions::default()
            };
            let studio = Studio::visitor(&rig, &clip, frame, HOLD_S, options)
                .with_context(|| format!("simulating a visitor holding {name} frame {frame}"))?;
            let truth = *studio
                .truth()
                .joint_positions_m
                .last()
                .context("a truth with frames")?;
            let mut source = StudioFrames::new(&studio, &[Channel::Depth]);
            let stream = depth_stream(source.streams(), &front)
                .with_context(|| format!("the rig's front sensor {front:?} has no depth"))?;
            let mut live = LiveTracker::new(rig.clone(), LiveSettings::default());
            let mut held = None;
            while let Some(sensor_frame) = source.next_frame()? {
                let Some(depth) = kiosk_depth_frame(sensor_frame, stream, rig.front) else {
                    continue;
                };
                let time_s = depth.host_time_ns as f64 * 1e-9;
                let started = Instant::now();
                let update = live.push(depth, time_s);
                track_s += started.elapsed().as_secs_f64();
                frames += 1;
                if update.held.is_some() {
                    held = update.held;
                    break;
                }
            }
            let refined = match &held {
                Some(h) => Some(finder.refine(&mut live, h)?),
                None => None,
            };
            let source_rank = |hits: Vec<SearchHit>| {
                hits.iter()
                    .position(|h| h.clip_id == *clip_id)
                    .map(|i| i + 1)
            };
            let rank = |posture: Option<&JointPositions>| -> anyhow::Result<Option<usize>> {
                Ok(match posture {
                    Some(p) => source_rank(finder.search(p, RANKED)?),
                    None => None,
                })
            };
            let in_top5 = |rank: Option<usize>| rank.is_some_and(|r| r <= 5);
            let (held_rank, refined_rank) = (rank(held.as_ref())?, rank(refined.as_ref())?);
            let kiosk_rank = match &refined {
                Some(joints_m) => source_rank(finder.search_tracked(joints_m, RANKED)?),
                None => None,
            };
            truth_row.add(Some(&truth), &truth, in_top5(rank(Some(&truth))?));
            held_row.add(held.as_ref(), &truth, in_top5(held_rank));
            refined_row.add(refined.as_ref(), &truth, in_top5(refined_rank));
            tracked_row.add(refined.as_ref(), &truth, in_top5(kiosk_rank));
            visitors.push(Visitor {
                clip: name.clone(),
                frame,
                worst_m: refined.map(|p| worst_errors_m(&p, &truth)),
                held_rank,
                refined_rank,
                kiosk_rank,
            });
        }
    }
    progress.finish_and_clear();
    let rows = [truth_row, held_row, refined_row, tracked_row];
    let ms_per_frame = 1e3 * track_s / f64::from(frames.max(1));
    if args.json {
        let json = serde_json::json!({
            "rig": rig.name,
            "realism": args.realism,
            "seed": args.seed,
            "rows": rows,
            "visitors": visitors,
            "tracking_ms_per_frame": ms_per_frame,
        });
        writeln!(out, "{}", serde_json::to_string_pretty(&json)?)?;
        return Ok(());
    }
    writeln!(
        out,
        "Kiosk posture on {} simulated visitors ({} clips × {} poses), rig {}, {} realism, seed {}",
        rows[0].postures,
        clips.len(),
        args.poses,
        rig.name,
        args.realism,
        args.seed
    )?;
    writeln!(
        out,
        "{:<36} {:>7} {:>7} {:>7} {:>8} {:>7}",
        "within 10 cm", "wrist", "ankle", "head", "MPJPE", "top-5"
    )?;
    for row in &rows {
        let [w, a, h] = std::array::from_fn(|g| Row::pct(row.within[g], row.scored[g]));
        let tracked = row.tracked.max(1);
        writeln!(
            out,
            "{:<36} {w:>6.1}% {a:>6.1}% {h:>6.1}% {:>6.1}cm {:>6.1}%",
            row.label,
            100.0 * row.error_sum_m / f64::from(tracked),
            Row::pct(row.top5, row.postures),
        )?;
    }
    if args.visitors {
        writeln!(out)?;
        writeln!(
            out,
            "{:<24} {:>6} {:>7} {:>7} {:>7} {:>5} {:>7} {:>5}",
            "visitor", "frame", "wrist", "ankle", "head", "held", "refined", "kiosk"
        )?;
        let rank = |r: Option<usize>| r.map_or("-".to_owned(), |r| r.to_string());
        for v in &visitors {
            let errors = v.worst_m.map_or("not tracked".to_owned(), |[w, a, h]| {
                format!(
                    "{:>5.1}cm {:>5.1}cm {:>5.1}cm",
                    100.0 * w,
                    100.0 * a,
                    100.0 * h
                )
            });
            writeln!(
                out,
                "{:<24} {:>6} {errors:>23} {:>5} {:>7} {:>5}",
                v.clip,
                v.frame,
                rank(v.held_rank),
                rank(v.refined_rank),
                rank(v.kiosk_rank)
            )?;
        }
    }
    writeln!(
        out,
        "tracking: {ms_per_frame:.1} ms a frame = {:.0} fps = {:.2}× the sensor's 30 fps",
        1e3 / ms_per_frame.max(1e-9),
        1e3 / ms_per_frame.max(1e-9) / 30.0
    )?;
    Ok(())
}

/// The worst error in each reported group (both sides).
fn worst_errors_m(posture: &JointPositions, truth: &JointPositions) -> [f32; 3] {
    std::array::from_fn(|g| {
        REPORTED[g]
            .1
            .iter()
            .map(|j| posture[j.index()].distance(truth[j.index()]))
            .fold(0.0, f32::max)
    })
}
