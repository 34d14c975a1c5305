//! The bridge to `choreo_core::db`: list, load, import and export, on the calling worker thread.

use std::path::{Path, PathBuf};

use anyhow::Context as _;

use choreo_core::db::{ClipId, ClipSummary, ImportFileError, MotionDb, OpenMode};
use choreo_core::io::bvh::{self, BvhFile, BvhImportError, ImportOptions};
use choreo_core::motion::{Category, Clip};
use choreo_core::skeleton::retarget::RetargetMap;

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

/// Which retarget map an import uses.
#[derive(Clone, Debug, PartialEq)]
pub enum MapChoice {
    /// The first preset that fits, else the automatic map; a file the automatic map is unsure
    /// of (or cannot map) waits for the user's map.
    Automatic,
    /// This map; a file it does not fit waits for the user's map.
    Use(Box<RetargetMap>),
}

/// A file waiting for the user to map its joints, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct PausedFile {
    pub path: PathBuf,
    pub reason: String,
}

/// What an import did: an outcome for each file done, and the files waiting for a map.
#[derive(Clone, Debug, Default)]
pub struct ImportResult {
    pub outcomes: Vec<FileOutcome>,
    pub paused: Vec<PausedFile>,
}

/// Why a file waits for a map: carried out of the database's import as the file's error.
#[derive(Debug)]
struct NeedsMap(String);

impl std::fmt::Display for NeedsMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for NeedsMap {}

/// The options the app imports with: the standard preset and `map`.
pub fn import_options(map: &MapChoice) -> ImportOptions {
    ImportOptions {
        retarget: match map {
            MapChoice::Automatic => None,
            MapChoice::Use(map) => Some(map.as_ref().clone()),
        },
        ..bvh::ImportPreset::Standard.options()
    }
}

/// Imports one parsed file, or says why it waits for the user's map: the automatic map is not
/// confident (the rule by which import warns), or the map does not fit.
fn load_or_pause(
    path: &Path,
    file: &BvhFile,
    options: &ImportOptions,
) -> Result<Clip, ImportFileError> {
    let pause = |reason: String| ImportFileError::Read(Box::new(NeedsMap(reason)));
    if let Ok((_, Some(auto))) = bvh::propose_map(file, options)
        && !auto.is_confident()
    {
        let (weakest, confidence) = auto.weakest();
        return Err(pause(format!(
            "the automatic joint mapping is not confident ({confidence:.1}; least sure: {weakest})"
        )));
    }
    match bvh::import_parsed(path, file, options) {
        Ok((clip, _)) => Ok(clip),
        Err(BvhImportError::Convert { error, .. }) if error.is_map_misfit() => {
            Err(pause(error.to_string()))
        }
        Err(error) => Err(error.into()),
    }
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

/// Imports files and folders with `map`, reporting progress per file and stopping when
/// cancelled. Every file gets an outcome or waits for a map; a database that cannot be opened
/// fails every file with that reason.
pub fn import(
    db_path: &Path,
    paths: &[PathBuf],
    category: &Category,
    map: &MapChoice,
    progress: &Progress,
) -> ImportResult {
    let fail_all = |reason: String| ImportResult {
        outcomes: paths
            .iter()
            .map(|path| FileOutcome {
                path: path.clone(),
                result: Err(reason.clone()),
            })
            .collect(),
        paused: Vec::new(),
    };
    let mut db = match open(db_path, DbAccess::ReadWrite) {
        Ok(db) => db,
        Err(err) => return fail_all(format!("{err:#}")),
    };
    let options = import_options(map);
    let load = |path: &Path| load_or_pause(path, &bvh::read_file(path)?, &options);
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
    let mut result = ImportResult::default();
    for file in report.skipped {
        match &file.error {
            ImportFileError::Read(error) if error.is::<NeedsMap>() => {
                result.paused.push(PausedFile {
                    path: file.path,
                    reason: error.to_string(),
                });
            }
            error => result.outcomes.push(FileOutcome {
                path: file.path.clone(),
                result: Err(error.to_string()),
            }),
        }
    }
    result
        .outcomes
        .extend(report.imported.iter().map(|f| FileOutcome {
            path: f.path.clone(),
            result: Ok(format!("imported as clip {}", f.clip_id)),
        }));
    result
        .outcomes
        .extend(report.duplicates.iter().map(|f| FileOutcome {
            path: f.path.clone(),
            result: Ok(format!("already in the library as clip {}", f.clip_id)),
        }));
    result.outcomes.sort_by(|a, b| a.path.cmp(&b.path));
    result.paused.sort_by(|a, b| a.path.cmp(&b.path));
    let total = result.outcomes.len() + result.paused.len();
    progress.set(total, total);
    result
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
