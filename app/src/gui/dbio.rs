//! The bridge to `choreo_core::db`: list, load, import and export on the calling (worker) thread.

use std::path::{Path, PathBuf};

use choreo_core::motion::{Category, Clip};

use super::jobs::Progress;
use super::services::{ClipInfo, DbAccess};

/// What happened to one imported file: a one-line summary, or the error.
#[derive(Clone, Debug)]
pub struct FileOutcome {
    pub path: PathBuf,
    pub result: Result<String, String>,
}

/// The clips of the database at `path`.
pub fn list_clips(path: &Path, _access: DbAccess) -> anyhow::Result<Vec<ClipInfo>> {
    anyhow::bail!("opening {path:?}: the motion database is not on main yet")
}

/// Loads one clip, opening the connection in `db` on first use.
pub fn load_clip(
    _db: &mut Option<()>,
    path: &Path,
    _access: DbAccess,
    clip_id: i64,
) -> anyhow::Result<Clip> {
    anyhow::bail!("loading clip {clip_id} from {path:?}: the motion database is not on main yet")
}

/// Imports files and folders, reporting progress per file and stopping when cancelled.
pub fn import(
    db_path: &Path,
    paths: &[PathBuf],
    _category: &Category,
    _progress: &Progress,
) -> Vec<FileOutcome> {
    paths
        .iter()
        .map(|path| FileOutcome {
            path: path.clone(),
            result: Err(format!(
                "{db_path:?}: the motion database is not on main yet"
            )),
        })
        .collect()
}

/// Writes one clip as BVH.
pub fn export_clip(
    db_path: &Path,
    _access: DbAccess,
    clip_id: i64,
    out: &Path,
) -> anyhow::Result<()> {
    anyhow::bail!("exporting clip {clip_id} of {db_path:?} to {out:?}: not on main yet")
}
