//! `choreo db …`: import, list, show, export, check and build the sample database.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::{Mutex, PoisonError};
use std::time::Instant;

use anyhow::{Context as _, bail};
use choreo_core::db::sample::{self, SAMPLE_CREATED_UNIX_S};
use choreo_core::db::{ClipSummary, ImportFileError, MotionDb, OpenMode};
use choreo_core::io::bvh::{self, ImportOptions, ImportPreset, Units};
use choreo_core::motion::{Category, Clip};
use choreo_core::skeleton::Joint;
use choreo_core::skeleton::map_file;
use choreo_core::skeleton::retarget::{RetargetMap, SourcePoint};
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use super::Cli;

/// `choreo db` subcommands.
#[derive(Debug, Subcommand)]
pub enum DbCommand {
    /// Import BVH files, or folders of them, into the database (created if missing).
    Import(ImportArgs),
    /// Show how a BVH file's joints map onto the canonical skeleton (with each joint's confidence
    /// and retarget residual), and optionally write it as an editable map file.
    Map(MapArgs),
    /// List the clips in a table.
    List {
        /// Only clips of this category (ballet, modern, kpop, latin, korean-traditional, other,
        /// or a user category).
        #[arg(long)]
        category: Option<String>,
    },
    /// Show one clip's metadata and notes.
    Show {
        /// Clip id or name.
        clip: String,
    },
    /// Export a clip as BVH (metres, Y up, facing +Z).
    Export {
        /// Clip id or name.
        clip: String,
        /// The BVH file to write.
        out: PathBuf,
    },
    /// Move a clip to another category (a new name makes a user category).
    SetCategory {
        /// Clip id or name.
        clip: String,
        /// The new category.
        category: String,
    },
    /// Delete a clip with its frames and features.
    Delete {
        /// Clip id or name.
        clip: String,
    },
    /// Check the database: SQLite integrity, blob sizes, content hashes, features.
    Check,
    /// Build the sample database from every clip in the shared mocap folders.
    BuildSample {
        /// Where to write it.
        #[arg(long, default_value = crate::user_data::SAMPLE_DB_RELATIVE)]
        out: PathBuf,
    },
}

/// Options of `choreo db import`.
#[derive(Debug, Args)]
pub struct ImportArgs {
    /// BVH files and folders (every .bvh under a folder is imported).
    #[arg(required = true)]
    pub paths: Vec<PathBuf>,
    /// Category of the imported clips (built-in or a new user category).
    #[arg(long)]
    pub category: String,
    #[command(flatten)]
    pub conversion: ConversionArgs,
    /// Terms of use to record with the clips.
    #[arg(long, default_value = "")]
    pub licence: String,
}

/// Options of `choreo db map`.
#[derive(Debug, Args)]
pub struct MapArgs {
    /// The BVH file to map.
    pub file: PathBuf,
    /// Write the mapping as a map file (docs/retarget-maps.md) for `choreo db import --map`.
    #[arg(long, value_name = "MAP.toml")]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub conversion: ConversionArgs,
}

/// How BVH files become clips: shared by `db import` and `db map`.
#[derive(Debug, Args)]
pub struct ConversionArgs {
    /// The true frame rate, when the file's Frame Time is wrong.
    #[arg(long, value_name = "FPS")]
    pub fps: Option<f32>,
    /// Rescale each dancer to this standing height, in metres.
    #[arg(long, value_name = "METRES")]
    pub height_m: Option<f32>,
    /// Drop this many leading frames (e.g. 1 for a prepended T-pose).
    #[arg(long, value_name = "N")]
    pub skip_frames: Option<u32>,
    /// Length units of the file: auto, m, cm, mm, in, or metres per unit as a number.
    #[arg(long, value_name = "UNITS", value_parser = parse_units)]
    pub units: Option<Units>,
    /// Start from this import preset, then apply the options above: standard (units and up axis
    /// detected; the default), cmu-asf-units (skip frame 0, CMU ASF units) or cmu-60fps (60 fps,
    /// rescaled to 1.70 m). See docs/import-presets.md.
    #[arg(long, value_name = "NAME", conflicts_with = "shared_presets")]
    pub preset: Option<ImportPreset>,
    /// Start from the preset the sample database gives each file's shared-data folder
    /// (`mocap/cmu-modern`, `mocap/cmu-salsa`, …), then apply the options above.
    #[arg(long)]
    pub shared_presets: bool,
    /// Map the joints as this map file says (written by `choreo db map --out`; see
    /// docs/retarget-maps.md) instead of a preset or the automatic mapping.
    #[arg(long, value_name = "MAP.toml")]
    pub map: Option<PathBuf>,
}

impl ConversionArgs {
    /// The map file, read once for all files.
    fn retarget_map(&self) -> anyhow::Result<Option<RetargetMap>> {
        let Some(path) = &self.map else {
            return Ok(None);
        };
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading the map file {}", path.display()))?;
        let name = path
            .file_stem()
            .map_or_else(|| "map".to_owned(), |s| s.to_string_lossy().into_owned());
        let map = map_file::parse_map_file(&text, &name)
            .with_context(|| format!("reading the map file {}", path.display()))?;
        Ok(Some(map))
    }

    /// The BVH import options for one file, with the map file's map (if any).
    fn options_for(&self, path: &Path, map: Option<&RetargetMap>) -> ImportOptions {
        let preset = if self.shared_presets {
            sample::shared_file_preset(path)
        } else {
            self.preset.unwrap_or_default()
        };
        let mut options = preset.options();
        if let Some(fps) = self.fps {
            options.fps_override = Some(fps);
        }
        if let Some(height_m) = self.height_m {
            options.target_height_m = Some(height_m);
        }
        if let Some(frames) = self.skip_frames {
            options.skip_leading_frames = frames;
        }
        if let Some(units) = self.units {
            options.units = units;
        }
        if let Some(map) = map {
            options.retarget = Some(map.clone());
        }
        options
    }
}

fn parse_units(text: &str) -> Result<Units, String> {
    match text.to_lowercase().as_str() {
        "auto" => Ok(Units::Auto),
        "m" | "metres" | "meters" => Ok(Units::Metres),
        "cm" | "centimetres" | "centimeters" => Ok(Units::Centimetres),
        "mm" | "millimetres" | "millimeters" => Ok(Units::Millimetres),
        "in" | "inches" => Ok(Units::Inches),
        other => match other.parse::<f32>() {
            Ok(factor) if factor.is_finite() && factor > 0.0 => Ok(Units::Factor(factor)),
            _ => Err(format!(
                "expected auto, m, cm, mm, in or a positive number of metres per unit, got {text:?}"
            )),
        },
    }
}

/// Runs a `choreo db` subcommand.
pub fn run(cli: &Cli, command: &DbCommand, out: &mut dyn Write) -> anyhow::Result<()> {
    match command {
        DbCommand::Import(args) => import(&cli.db_path()?, args, out),
        DbCommand::Map(args) => map(args, out),
        DbCommand::List { category } => list(&cli.db_path()?, category.as_deref(), out),
        DbCommand::Show { clip } => show(&cli.db_path()?, clip, out),
        DbCommand::Export {
            clip,
            out: bvh_path,
        } => export(&cli.db_path()?, clip, bvh_path, out),
        DbCommand::SetCategory { clip, category } => {
            set_category(&cli.db_path()?, clip, &Category::parse(category), out)
        }
        DbCommand::Delete { clip } => delete(&cli.db_path()?, clip, out),
        DbCommand::Check => check(&cli.db_path()?, out),
        DbCommand::BuildSample { out: sample_path } => build_sample(sample_path, out),
    }
}

fn import(db_path: &Path, args: &ImportArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    // Before the database is created, so a bad map file leaves nothing behind.
    let retarget = args.conversion.retarget_map()?;
    let mut db = MotionDb::open_or_create(db_path)
        .with_context(|| format!("opening the motion database {}", db_path.display()))?;
    let category = Category::parse(&args.category);
    let bar = ProgressBar::new(0).with_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} {elapsed} {wide_msg}")
            .context("progress bar template")?,
    );
    let start = Instant::now();
    let warnings: Mutex<Vec<(PathBuf, String)>> = Mutex::new(Vec::new());
    let load = |path: &Path| -> Result<Clip, ImportFileError> {
        let options = args.conversion.options_for(path, retarget.as_ref());
        let (mut clip, report) = bvh::import_file(path, &options)?;
        clip.meta.licence.clone_from(&args.licence);
        if !report.warnings.is_empty() {
            let mut warnings = warnings.lock().unwrap_or_else(PoisonError::into_inner);
            warnings.extend(report.warnings.into_iter().map(|w| (path.to_path_buf(), w)));
        }
        Ok(clip)
    };
    let report = db
        .import_files_with(
            &args.paths,
            &category,
            &load,
            &mut |progress| {
                bar.set_length(progress.total as u64);
                bar.set_position(progress.done as u64);
                bar.set_message(progress.path.display().to_string());
            },
            &AtomicBool::new(false),
        )
        .with_context(|| format!("importing into {}", db_path.display()))?;
    bar.finish_and_clear();
    let elapsed_s = start.elapsed().as_secs_f64();
    for file in &report.imported {
        let clip = db.clip_summary(file.clip_id)?;
        writeln!(
            out,
            "imported  {:>5}  {:<24} {:>6} frames  {}",
            file.clip_id,
            clip.name,
            clip.frame_count,
            file.path.display()
        )?;
    }
    for file in &report.duplicates {
        let clip = db.clip_summary(file.clip_id)?;
        writeln!(
            out,
            "duplicate {:>5}  {:<24} already stored   {}",
            file.clip_id,
            clip.name,
            file.path.display()
        )?;
    }
    let mut warnings = warnings
        .into_inner()
        .unwrap_or_else(PoisonError::into_inner);
    warnings.sort();
    for (path, warning) in &warnings {
        writeln!(out, "warning   {}: {warning}", path.display())?;
    }
    for skipped in &report.skipped {
        writeln!(
            out,
            "failed    {}: {}",
            skipped.path.display(),
            error_chain(&skipped.error)
        )?;
    }
    writeln!(
        out,
        "{} imported, {} duplicates, {} failed into {} ({} as {}) in {elapsed_s:.1} s",
        report.imported.len(),
        report.duplicates.len(),
        report.skipped.len(),
        db_path.display(),
        plural(report.imported.len(), "clip"),
        category.label(),
    )?;
    if !report.skipped.is_empty() {
        bail!(
            "{} could not be imported",
            plural(report.skipped.len(), "file")
        );
    }
    Ok(())
}

/// `choreo db map`: the mapping import would use, per joint with its confidence and residual.
fn map(args: &MapArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let stated = args.conversion.retarget_map()?;
    let options = args.conversion.options_for(&args.file, stated.as_ref());
    let (_, report) = bvh::import_file(&args.file, &options)
        .with_context(|| format!("mapping {}", args.file.display()))?;
    let how = match &report.auto_map {
        Some(auto) => {
            let (weakest, confidence) = auto.weakest();
            let verdict = if auto.is_confident() {
                "confident"
            } else {
                "not confident: check it, edit the map file and import with --map"
            };
            format!("automatic, confidence {confidence:.1} (least sure: {weakest}); {verdict}")
        }
        None => format!("map {}", report.retarget_map),
    };
    writeln!(out, "{}: {how}", args.file.display())?;
    writeln!(
        out,
        "  {:<14} {:<36} {:>10}  {:>9}  {:>8}",
        "JOINT", "SOURCE POINT", "CONFIDENCE", "MEAN (mm)", "MAX (mm)"
    )?;
    let residual = &report.retarget_residual;
    for joint in Joint::ALL {
        let confidence = report
            .auto_map
            .as_ref()
            .map_or(1.0, |auto| auto.confidence_ratio[joint.index()]);
        writeln!(
            out,
            "  {:<14} {:<36} {:>10.1}  {:>9.1}  {:>8.1}",
            joint.name(),
            report.mapped_points[joint.index()],
            confidence,
            residual.per_joint_mean_m[joint.index()] * 1e3,
            residual.per_joint_max_m[joint.index()] * 1e3
        )?;
    }
    writeln!(out, "retarget residual: {}", residual.summary())?;
    writeln!(
        out,
        "standing height: {:.2} m",
        report.standing_height_after_m
    )?;
    if let Some(stretch) = &report.bone_stretch {
        writeln!(out, "bones stretch over time: most {}", stretch.summary())?;
    }
    for warning in &report.warnings {
        writeln!(out, "warning: {warning}")?;
    }
    if let Some(path) = &args.out {
        let name = path.file_stem().map_or_else(
            || report.retarget_map.clone(),
            |s| s.to_string_lossy().into_owned(),
        );
        let map = RetargetMap {
            name,
            points: report.mapped_points.clone().map(|p| SourcePoint::parse(&p)),
        };
        let header = format!(
            "Choreo retarget map for {}: canonical joint = source point\n\
             (\"Joint\", \"Joint/end\" or \"A+B\"; docs/retarget-maps.md).\n\
             Use it with: choreo db import --map {} …",
            args.file.display(),
            path.display()
        );
        let confidence = report.auto_map.as_ref().map(|auto| &auto.confidence_ratio);
        let text = map_file::write_map_file(&map, &header, confidence);
        crate::user_data::install(path, text.as_bytes(), |_| Ok(()))
            .with_context(|| format!("writing the map file {}", path.display()))?;
        writeln!(out, "wrote {}", path.display())?;
    }
    Ok(())
}

fn list(db_path: &Path, category: Option<&str>, out: &mut dyn Write) -> anyhow::Result<()> {
    let db = super::open_read_only(db_path)?;
    let wanted = category.map(Category::parse);
    let clips: Vec<ClipSummary> = db
        .clips()?
        .into_iter()
        .filter(|c| {
            wanted
                .as_ref()
                .is_none_or(|w| c.category.as_str().eq_ignore_ascii_case(w.as_str()))
        })
        .collect();
    let name_width = clips
        .iter()
        .map(|c| c.name.chars().count())
        .max()
        .unwrap_or(0)
        .max(4);
    let category_width = clips
        .iter()
        .map(|c| c.category.label().chars().count())
        .max()
        .unwrap_or(0)
        .max(8);
    writeln!(
        out,
        "{:>4}  {:<name_width$}  {:<category_width$}  {:>6}  {:>8}  {:>4}  {:>6}",
        "ID", "NAME", "CATEGORY", "FRAMES", "DURATION", "FPS", "HEIGHT"
    )?;
    for clip in &clips {
        writeln!(
            out,
            "{:>4}  {:<name_width$}  {:<category_width$}  {:>6}  {:>8}  {:>4}  {:>5.2}m",
            clip.clip_id.0,
            clip.name,
            clip.category.label(),
            clip.frame_count,
            format_duration(f64::from(clip.duration_s())),
            clip.fps,
            clip.standing_height_m
        )?;
    }
    let frames: u64 = clips.iter().map(|c| u64::from(c.frame_count)).sum();
    let duration_s: f64 = clips.iter().map(|c| f64::from(c.duration_s())).sum();
    writeln!(
        out,
        "{}, {frames} frames, {}",
        plural(clips.len(), "clip"),
        format_duration(duration_s)
    )?;
    Ok(())
}

fn show(db_path: &Path, clip: &str, out: &mut dyn Write) -> anyhow::Result<()> {
    let db = super::open_read_only(db_path)?;
    let clip = db
        .find_clip(clip)
        .with_context(|| format!("finding clip {clip:?} in {}", db_path.display()))?;
    writeln!(out, "clip {}: {}", clip.clip_id, clip.name)?;
    writeln!(out, "  category  {}", clip.category.label())?;
    writeln!(out, "  source    {}", clip.source)?;
    writeln!(out, "  licence   {}", clip.licence)?;
    writeln!(
        out,
        "  frames    {} at {} fps ({:.2} s)",
        clip.frame_count,
        clip.fps,
        clip.duration_s()
    )?;
    writeln!(
        out,
        "  height    {:.2} m (standing, estimated from the skeleton)",
        clip.standing_height_m
    )?;
    writeln!(out, "  imported  {}", format_unix_time(clip.created_unix_s))?;
    writeln!(out, "  hash      {}", clip.content_hash_hex())?;
    writeln!(out, "  notes")?;
    for line in clip.notes.lines() {
        writeln!(out, "    {line}")?;
    }
    Ok(())
}

fn export(db_path: &Path, clip: &str, bvh_path: &Path, out: &mut dyn Write) -> anyhow::Result<()> {
    let db = super::open_read_only(db_path)?;
    let summary = db
        .find_clip(clip)
        .with_context(|| format!("finding clip {clip:?} in {}", db_path.display()))?;
    let clip = db.load_clip(summary.clip_id).with_context(|| {
        format!(
            "loading clip {} from {}",
            summary.clip_id,
            db_path.display()
        )
    })?;
    bvh::write_file(bvh_path, &clip).with_context(|| format!("writing {}", bvh_path.display()))?;
    writeln!(
        out,
        "wrote {}: clip {} {}, {} frames at {} fps",
        bvh_path.display(),
        summary.clip_id,
        summary.name,
        clip.frame_count(),
        clip.fps
    )?;
    Ok(())
}

fn open_writable(db_path: &Path) -> anyhow::Result<MotionDb> {
    MotionDb::open(db_path, OpenMode::ReadWrite)
        .with_context(|| format!("opening the motion database {}", db_path.display()))
}

fn set_category(
    db_path: &Path,
    clip: &str,
    category: &Category,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    let mut db = open_writable(db_path)?;
    let summary = db
        .find_clip(clip)
        .with_context(|| format!("finding clip {clip:?} in {}", db_path.display()))?;
    db.set_category(summary.clip_id, category)
        .with_context(|| format!("changing the category of clip {}", summary.clip_id))?;
    writeln!(
        out,
        "clip {} {}: {} → {}",
        summary.clip_id,
        summary.name,
        summary.category.label(),
        category.label()
    )?;
    Ok(())
}

fn delete(db_path: &Path, clip: &str, out: &mut dyn Write) -> anyhow::Result<()> {
    let mut db = open_writable(db_path)?;
    let summary = db
        .find_clip(clip)
        .with_context(|| format!("finding clip {clip:?} in {}", db_path.display()))?;
    db.delete_clip(summary.clip_id)
        .with_context(|| format!("deleting clip {}", summary.clip_id))?;
    writeln!(out, "deleted clip {} {}", summary.clip_id, summary.name)?;
    Ok(())
}

fn check(db_path: &Path, out: &mut dyn Write) -> anyhow::Result<()> {
    let db = super::open_read_only(db_path)?;
    let report = db
        .check()
        .with_context(|| format!("checking {}", db_path.display()))?;
    for problem in &report.problems {
        writeln!(out, "problem: {problem}")?;
    }
    if !report.is_ok() {
        bail!(
            "{}: {} found in {}",
            db_path.display(),
            plural(report.problems.len(), "problem"),
            plural(report.clips_checked as usize, "clip")
        );
    }
    writeln!(
        out,
        "{}: ok ({}, {} frames checked)",
        db_path.display(),
        plural(report.clips_checked as usize, "clip"),
        report.frames_checked
    )?;
    Ok(())
}

fn build_sample(sample_path: &Path, out: &mut dyn Write) -> anyhow::Result<()> {
    let shared = choreo_core::shared_data::locate().context(
        "the shared data folder (../shared/data beside the repository, or $CHOREO_SHARED_DATA) \
         was not found",
    )?;
    let created_unix_s = match std::env::var("SOURCE_DATE_EPOCH") {
        Ok(text) => text
            .parse()
            .with_context(|| format!("SOURCE_DATE_EPOCH={text:?} is not a number of seconds"))?,
        Err(_) => SAMPLE_CREATED_UNIX_S,
    };
    if let Some(parent) = sample_path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("creating {}", parent.display()))?;
    }
    let bar = ProgressBar::new(0).with_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} {elapsed} {wide_msg}")
            .context("progress bar template")?,
    );
    let start = Instant::now();
    let clips = sample::build_sample(
        &shared,
        sample_path,
        created_unix_s,
        &mut |done, total, path| {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
            bar.set_message(path.display().to_string());
        },
    )
    .with_context(|| format!("building the sample database {}", sample_path.display()))?;
    bar.finish_and_clear();
    let elapsed_s = start.elapsed().as_secs_f64();
    let frames: usize = clips.iter().map(|c| c.frame_count).sum();
    let bytes = std::fs::metadata(sample_path)
        .with_context(|| format!("reading {}", sample_path.display()))?
        .len();
    for clip in &clips {
        writeln!(
            out,
            "{:<8} {:<10} {:>5} frames at {} fps  {}",
            clip.name,
            clip.category.label(),
            clip.frame_count,
            clip.fps,
            clip.source
        )?;
    }
    writeln!(
        out,
        "built {} from {}: {}, {frames} frames, {} ({:.0} bytes per frame) in {elapsed_s:.1} s",
        sample_path.display(),
        shared.display(),
        plural(clips.len(), "clip"),
        format_bytes(bytes),
        bytes as f64 / frames.max(1) as f64
    )?;
    Ok(())
}

/// An error and its sources on one line.
fn error_chain(error: &dyn std::error::Error) -> String {
    let mut text = error.to_string();
    let mut source = error.source();
    while let Some(cause) = source {
        let cause_text = cause.to_string();
        if !text.contains(&cause_text) {
            text.push_str(": ");
            text.push_str(&cause_text);
        }
        source = cause.source();
    }
    text
}

fn plural(count: usize, noun: &str) -> String {
    if count == 1 {
        format!("1 {noun}")
    } else {
        format!("{count} {noun}s")
    }
}

/// `m:ss.s` (or `h:mm:ss` from an hour up).
pub fn format_duration(duration_s: f64) -> String {
    let total_s = duration_s.max(0.0);
    if total_s >= 3600.0 {
        let whole = total_s.round() as u64;
        format!("{}:{:02}:{:02}", whole / 3600, whole / 60 % 60, whole % 60)
    } else {
        let minutes = (total_s / 60.0).floor();
        format!("{}:{:04.1}", minutes as u64, total_s - 60.0 * minutes)
    }
}

/// Bytes with a binary-prefixed unit.
pub fn format_bytes(bytes: u64) -> String {
    match bytes {
        0..1024 => format!("{bytes} B"),
        1024..1_048_576 => format!("{:.1} KiB", bytes as f64 / 1024.0),
        _ => format!("{:.2} MiB", bytes as f64 / 1_048_576.0),
    }
}

/// A Unix time as `YYYY-MM-DD HH:MM:SS UTC` (proleptic Gregorian calendar).
fn format_unix_time(unix_s: i64) -> String {
    let days = unix_s.div_euclid(86_400);
    let seconds = unix_s.rem_euclid(86_400);
    // Howard Hinnant's civil-from-days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02} {:02}:{:02}:{:02} UTC",
        seconds / 3600,
        seconds / 60 % 60,
        seconds % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_times_sizes_and_durations() {
        assert_eq!(format_unix_time(0), "1970-01-01 00:00:00 UTC");
        assert_eq!(
            format_unix_time(SAMPLE_CREATED_UNIX_S),
            "2026-12-14 00:00:00 UTC"
        );
        assert_eq!(format_unix_time(951_782_400), "2000-02-29 00:00:00 UTC");
        assert_eq!(format_duration(9.37), "0:09.4");
        assert_eq!(format_duration(125.0), "2:05.0");
        assert_eq!(format_duration(3725.0), "1:02:05");
        assert_eq!(format_bytes(512), "512 B");
        assert_eq!(format_bytes(5 * 1_048_576), "5.00 MiB");
        assert_eq!(parse_units("cm"), Ok(Units::Centimetres));
        assert_eq!(parse_units("0.056444"), Ok(Units::Factor(0.056444)));
        assert!(parse_units("-1").is_err());
    }
}
