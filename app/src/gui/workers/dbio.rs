//! The bridge to `choreo_core::db`: list, load, import and export, on the calling worker thread.

use std::path::{Path, PathBuf};

use anyhow::Context as _;

use choreo_core::db::{ClipId, ClipSummary, ImportFileError, MotionDb, OpenMode};
use choreo_core::io::bvh;
use choreo_core::motion::{Category, Clip};

use super::jobs::Progress;

/// Whether the database may be written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DbAccess {
    ReadWrite,
    /// Kiosk mode: the database is opened read-only; importing is refused.
    ReadOnly,
}

/// A snapshot of the database's clip list, shared with worker threads.
#[derive(Clone, Debug, Default)]
pub struct Catalog {
    pub db_path: PathBuf,
    pub clips: Vec<ClipSummary>,
}

impl Catalog {
    /// The clip with this id.
    pub fn clip(&self, clip_id: ClipId) -> Option<&ClipSummary> {
        self.clips.iter().find(|c| c.clip_id == clip_id)
    }
}

/// What happened to one imported file: a one-line summary, or the error.
#[derive(Clone, Debug)]
pub struct FileOutcome {
    pub path: PathBuf,
    pub result: Result<String, String>,
}

fn open_mode(access: DbAccess) -> OpenMode {
    match access {
        DbAccess::ReadWrite => OpenMode::ReadWrite,
        DbAccess::ReadOnly => OpenMode::ReadOnly,
    }
}

/// Opens the database; a missing file is created when writable (a fresh library).
pub fn open(path: &Path, access: DbAccess) -> anyhow::Result<MotionDb> {
    let db = match access {
        DbAccess::ReadWrite if !path.exists() => MotionDb::open_or_create(path),
        _ => MotionDb::open(path, open_mode(access)),
    };
    db.with_context(|| format!("opening the motion database {}", path.display()))
}

/// The clips of the database at `path`.
pub fn list_clips(path: &Path, access: DbAccess) -> anyhow::Result<Vec<ClipSummary>> {
    let db = open(path, access)?;
    db.clips()
        .with_context(|| format!("listing the clips of {}", path.display()))
}

/// Loads one clip, opening the connection in `db` on first use.
pub fn load_clip(
    db: &mut Option<MotionDb>,
    path: &Path,
    access: DbAccess,
    clip_id: ClipId,
) -> anyhow::Result<Clip> {
    let db = match db {
        Some(db) => db,
        None => db.insert(open(path, access)?),
    };
    db.load_clip(clip_id)
        .with_context(|| format!("loading clip {clip_id} from {}", path.display()))
}

/// Imports files and folders, reporting progress per file and stopping when cancelled. Every
/// file gets an outcome; a database that cannot be opened fails every file with that reason.
pub fn import(
    db_path: &Path,
    paths: &[PathBuf],
    category: &Category,
    progress: &Progress,
) -> Vec<FileOutcome> {
    let fail_all = |reason: String| {
        paths
            .iter()
            .map(|path| FileOutcome {
                path: path.clone(),
                result: Err(reason.clone()),
            })
            .collect()
    };
    let mut db = match open(db_path, DbAccess::ReadWrite) {
        Ok(db) => db,
        Err(err) => return fail_all(format!("{err:#}")),
    };
    let load = |path: &Path| {
        bvh::import_file(path, &bvh::ImportPreset::Standard.options())
            .map(|(clip, _)| clip)
            .map_err(|e| ImportFileError::Read(Box::new(e)))
    };
    let mut report_progress = |p: choreo_core::db::ImportProgress| progress.set(p.done, p.total);
    let report = match db.import_files_with(
        paths,
        category,
        &load,
        &mut report_progress,
        progress.cancel_flag(),
    ) {
        Ok(report) => report,
        Err(err) => return fail_all(format!("{err}")),
    };
    let mut outcomes: Vec<FileOutcome> = report
        .imported
        .iter()
        .map(|f| FileOutcome {
            path: f.path.clone(),
            result: Ok(format!("imported as clip {}", f.clip_id)),
        })
        .chain(report.duplicates.iter().map(|f| FileOutcome {
            path: f.path.clone(),
            result: Ok(format!("already in the library as clip {}", f.clip_id)),
        }))
        .chain(report.skipped.iter().map(|f| FileOutcome {
            path: f.path.clone(),
            result: Err(f.error.to_string()),
        }))
        .collect();
    outcomes.sort_by(|a, b| a.path.cmp(&b.path));
    let total = outcomes.len();
    progress.set(total, total);
    outcomes
}

/// Writes one clip as BVH.
pub fn export_clip(
    db_path: &Path,
    access: DbAccess,
    clip_id: ClipId,
    out: &Path,
) -> anyhow::Result<()> {
    let clip = load_clip(&mut None, db_path, access, clip_id)?;
    bvh::write_file(out, &clip).with_context(|| format!("writing {}", out.display()))
}
