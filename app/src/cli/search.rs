//! `choreo search`: find the dance windows that hold a posture (or a short motion).

use std::collections::HashMap;
use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context as _, bail};
use choreo_core::db::{ClipId, ClipSummary, MotionDb};
use choreo_core::motion::Category;
use choreo_core::search::pose_json::PoseFile;
use choreo_core::search::{
    Align, FeatureTable, Mirror, Query, SearchHit, SearchOptions, WindowCache, search,
};
use clap::{Args, ValueEnum};

use super::Cli;

/// Options of `choreo search`.
#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("query").required(true).args(["pose", "from"])))]
pub struct SearchArgs {
    /// The posture to look for: a pose JSON file (see docs/pose-json.md).
    #[arg(long, value_name = "POSE.json")]
    pub pose: Option<PathBuf>,
    /// The posture of a database clip's frame: `<clip name or id>:<frame>` (30 fps frames).
    #[arg(long, value_name = "CLIP:FRAME")]
    pub from: Option<String>,
    /// Search for the N-frame motion starting at `--from` instead of one posture (the window is
    /// then N frames).
    #[arg(long, value_name = "N", requires = "from")]
    pub sequence: Option<u32>,
    /// Only clips of this category (repeatable).
    #[arg(long = "category", value_name = "C")]
    pub categories: Vec<String>,
    /// How many windows to return.
    #[arg(long, default_value_t = 10, value_name = "K")]
    pub top: usize,
    /// Frames per window (N_f; ignored with --sequence, whose N is the window).
    #[arg(long, default_value_t = 60, value_name = "FRAMES")]
    pub window: u32,
    /// Two results of one clip share at most this fraction of their frames.
    #[arg(long, default_value_t = 0.25, value_name = "RATIO")]
    pub max_overlap: f32,
    /// Also search for the left/right-swapped posture.
    #[arg(long)]
    pub mirror: bool,
    /// Compare without aligning the facing (same as --align off).
    #[arg(long, conflicts_with = "align")]
    pub no_align: bool,
    /// Alignment of each window to the query.
    #[arg(long, value_enum, default_value_t = AlignArg::Yaw)]
    pub align: AlignArg,
    /// Print the results as JSON.
    #[arg(long)]
    pub json: bool,
    /// Write the `--from` frame's posture to this pose JSON file instead of searching.
    #[arg(long, value_name = "OUT.json", requires = "from")]
    pub write_pose: Option<PathBuf>,
}

/// `--align` values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum AlignArg {
    /// Rotate each window about the vertical axis to face like the query.
    Yaw,
    /// Rotate and shift on the floor (the paper's full T(θ, x̄, z̄)).
    Shift,
    /// No alignment: facing counts.
    Off,
}

/// One result as printed with `--json`.
#[derive(Debug, serde::Serialize)]
struct HitJson<'a> {
    rank: usize,
    clip_id: i64,
    clip: &'a str,
    category: &'a str,
    start_frame: u32,
    window_frames: u32,
    start_s: f32,
    score: f64,
    similarity_pct: f32,
    mirrored: bool,
    yaw_deg: f32,
}

/// Runs `choreo search`.
pub fn run(cli: &Cli, args: &SearchArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let path = cli.db_path()?;
    let db = super::open_read_only(&path)?;
    let summaries: HashMap<ClipId, ClipSummary> = db
        .clips()
        .context("listing the database's clips")?
        .into_iter()
        .map(|c| (c.clip_id, c))
        .collect();

    if let Some(pose_path) = &args.write_pose {
        let (clip, frame) = clip_frame(&db, args.from.as_deref().unwrap_or_default())?;
        let loaded = db
            .load_clip(clip.clip_id)
            .with_context(|| format!("loading clip {}", clip.name))?;
        let pose = PoseFile::from_clip_frame(&loaded, frame as usize);
        std::fs::write(pose_path, pose.to_json_string())
            .with_context(|| format!("writing {}", pose_path.display()))?;
        writeln!(
            out,
            "wrote the posture of {} frame {frame} to {}",
            clip.name,
            pose_path.display()
        )?;
        return Ok(());
    }

    let started = Instant::now();
    let table = FeatureTable::from_stored(
        db.feature_columns()
            .context("reading the search features")?,
    )
    .context("building the search table")?;
    let load_s = started.elapsed().as_secs_f64();

    let (query, window_frames) = match (&args.pose, &args.from) {
        (Some(pose_path), _) => {
            let pose = PoseFile::read(pose_path)
                .with_context(|| format!("reading the pose file {}", pose_path.display()))?;
            (Query::Posture(pose.features()), args.window)
        }
        (None, Some(from)) => {
            let (clip, frame) = clip_frame(&db, from)?;
            match args.sequence {
                None => (
                    Query::Posture(table.frame_features(clip.clip_id, frame)?),
                    args.window,
                ),
                Some(n) => {
                    if n == 0 || frame + n > clip.frame_count {
                        bail!(
                            "--sequence {n} from frame {frame} runs past the end of {} ({} frames)",
                            clip.name,
                            clip.frame_count
                        );
                    }
                    let frames = (frame..frame + n)
                        .map(|f| table.frame_features(clip.clip_id, f))
                        .collect::<Result<Vec<_>, _>>()?;
                    (Query::Sequence(frames), n)
                }
            }
        }
        (None, None) => bail!("give --pose FILE or --from CLIP:FRAME"),
    };
    let options = SearchOptions {
        window_frames,
        top_k: args.top,
        max_overlap_ratio: args.max_overlap,
        categories: args.categories.iter().map(|c| Category::parse(c)).collect(),
        mirror: if args.mirror {
            Mirror::Both
        } else {
            Mirror::Off
        },
        align: match (args.no_align, args.align) {
            (true, _) | (false, AlignArg::Off) => Align::Off,
            (false, AlignArg::Yaw) => Align::Yaw,
            (false, AlignArg::Shift) => Align::YawShift,
        },
        ..SearchOptions::default()
    };
    let windows = WindowCache::default();
    let searched = Instant::now();
    // A first posture query builds the window table; a second timed query shows the steady state.
    let hits = search(&table, &windows, &query, &options).context("searching")?;
    let first_s = searched.elapsed().as_secs_f64();
    let again = Instant::now();
    search(&table, &windows, &query, &options).context("searching")?;
    let query_s = again.elapsed().as_secs_f64();

    if args.json {
        let rows: Vec<HitJson<'_>> = hits
            .iter()
            .enumerate()
            .map(|(i, hit)| hit_json(i, hit, &summaries))
            .collect();
        serde_json::to_writer_pretty(&mut *out, &rows)?;
        writeln!(out)?;
        return Ok(());
    }
    write_table(out, &hits, &summaries)?;
    writeln!(
        out,
        "\n{} clips, {} frames; table {:.0} ms, first query {:.1} ms, again {:.2} ms",
        table.clips().len(),
        table.frame_count(),
        load_s * 1e3,
        first_s * 1e3,
        query_s * 1e3
    )?;
    Ok(())
}

/// Parses `<clip>:<frame>` and checks the frame.
fn clip_frame(db: &MotionDb, text: &str) -> anyhow::Result<(ClipSummary, u32)> {
    let Some((clip, frame)) = text.rsplit_once(':') else {
        bail!("expected <clip>:<frame>, got {text:?}");
    };
    let frame: u32 = frame
        .trim()
        .parse()
        .with_context(|| format!("frame {frame:?} in {text:?} is not a frame number"))?;
    let summary = db
        .find_clip(clip)
        .with_context(|| format!("finding clip {clip:?}"))?;
    if frame >= summary.frame_count {
        bail!(
            "clip {} has {} frames; frame {frame} is out of range",
            summary.name,
            summary.frame_count
        );
    }
    Ok((summary, frame))
}

fn hit_json<'a>(
    index: usize,
    hit: &SearchHit,
    summaries: &'a HashMap<ClipId, ClipSummary>,
) -> HitJson<'a> {
    let summary = summaries.get(&hit.clip_id);
    let fps = summary.map_or(30.0, |s| s.fps);
    HitJson {
        rank: index + 1,
        clip_id: hit.clip_id.0,
        clip: summary.map_or("?", |s| s.name.as_str()),
        category: summary.map_or("?", |s| s.category.as_str()),
        start_frame: hit.start_frame,
        window_frames: hit.window_frames,
        start_s: hit.start_frame as f32 / fps,
        score: hit.score,
        similarity_pct: hit.similarity_pct,
        mirrored: hit.mirrored,
        yaw_deg: hit.alignment.yaw_rad.to_degrees(),
    }
}

fn write_table(
    out: &mut dyn Write,
    hits: &[SearchHit],
    summaries: &HashMap<ClipId, ClipSummary>,
) -> anyhow::Result<()> {
    if hits.is_empty() {
        writeln!(
            out,
            "no windows found (are the clips shorter than the window?)"
        )?;
        return Ok(());
    }
    writeln!(
        out,
        "{:>4}  {:>6}  {:>8}  {:>5}  {:<16} {:<12} {:>7}  {:>15}  {:>6}",
        "rank", "match", "score", "id", "clip", "category", "frames", "time", "turn"
    )?;
    for (i, hit) in hits.iter().enumerate() {
        let row = hit_json(i, hit, summaries);
        let fps = summaries.get(&hit.clip_id).map_or(30.0, |s| s.fps);
        let time = format!(
            "{:.2}–{:.2} s",
            row.start_s,
            (hit.start_frame + hit.window_frames) as f32 / fps
        );
        writeln!(
            out,
            "{:>4}  {:>5.1}%  {:>8.4}  {:>5}  {:<16} {:<12} {:>7}  {:>15}  {:>5.0}°{}",
            row.rank,
            row.similarity_pct,
            row.score,
            row.clip_id,
            row.clip,
            row.category,
            row.start_frame,
            time,
            row.yaw_deg,
            if row.mirrored { "  mirrored" } else { "" }
        )?;
    }
    Ok(())
}
