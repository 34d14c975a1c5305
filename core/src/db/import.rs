//! Atomic import: one transaction per clip, folders imported file by file.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use rusqlite::OptionalExtension as _;

use super::DbError;
use super::codec;
use super::store::{ClipId, MotionDb, category_id};
use crate::io::bvh::{self, BvhImportError, ImportOptions};
use crate::motion::{Category, Clip};

/// What importing one clip did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImportOutcome {
    /// The clip was stored under this new id.
    Inserted(ClipId),
    /// A clip with the same motion (content hash) was already stored under this id; nothing changed.
    Duplicate(ClipId),
}

impl ImportOutcome {
    /// The id of the stored clip, new or existing.
    pub fn clip_id(self) -> ClipId {
        match self {
            Self::Inserted(clip_id) | Self::Duplicate(clip_id) => clip_id,
        }
    }
}

/// Progress of a multi-file import, reported before each file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ImportProgress {
    /// Files finished so far.
    pub done: usize,
    /// Files to import in all (after expanding folders).
    pub total: usize,
    /// The file about to be imported.
    pub path: PathBuf,
}

/// One imported file and the clip it gave.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ImportedFile {
    pub path: PathBuf,
    pub clip_id: ClipId,
}

/// Why one file of a multi-file import was skipped.
#[derive(Debug, thiserror::Error)]
pub enum ImportFileError {
    #[error(transparent)]
    Bvh(#[from] BvhImportError),
    /// A reader other than the BVH importer failed.
    #[error("{0}")]
    Read(Box<dyn std::error::Error + Send + Sync>),
    #[error("listing the folder: {0}")]
    Folder(std::io::Error),
    #[error("{0}")]
    Store(#[from] DbError),
}

/// A file that was not imported, and why.
#[derive(Debug)]
pub struct SkippedFile {
    pub path: PathBuf,
    pub error: ImportFileError,
}

/// What a multi-file import did. Every file is in exactly one list, except those not reached
/// because the import was cancelled.
#[derive(Debug, Default)]
pub struct ImportReport {
    pub imported: Vec<ImportedFile>,
    /// Files whose motion was already stored (the existing clip's id).
    pub duplicates: Vec<ImportedFile>,
    pub skipped: Vec<SkippedFile>,
    /// Whether the import stopped early because the cancel flag was set.
    pub cancelled: bool,
}

impl MotionDb {
    /// Stores a clip with its frames and search features in one transaction: on any failure the
    /// database is exactly as before. A clip whose motion is already stored is not stored again.
    pub fn import_clip(&mut self, clip: &Clip) -> Result<ImportOutcome, DbError> {
        self.require_writable("import clips")?;
        clip.validate()?;
        let frame_count =
            u32::try_from(clip.frame_count()).map_err(|_too_many| DbError::TooManyFrames {
                frame_count: clip.frame_count(),
            })?;
        let frames = codec::encode_frames(clip);
        let bone_lengths_m = clip.skeleton.bone_lengths_m;
        let hash = codec::content_hash(clip.fps, &bone_lengths_m, clip.frame_count(), &frames);
        // Features come from the frames as stored, so they match what `load_clip` returns.
        let (root_positions_m, local_rotations) =
            codec::decode_frames(&frames, clip.frame_count())?;
        let stored = Clip {
            meta: clip.meta.clone(),
            fps: clip.fps,
            skeleton: clip.skeleton.clone(),
            root_positions_m,
            local_rotations,
        };
        let features = codec::f32s_to_bytes(&codec::feature_columns(&stored));
        let created_unix_s = self.fixed_created_unix_s.unwrap_or_else(unix_now_s);

        let tx = self
            .conn
            .transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)?;
        if let Some(existing) = tx
            .query_row(
                "SELECT clip_id FROM clips WHERE content_hash = ?1",
                [hash.as_slice()],
                |r| r.get(0),
            )
            .optional()?
        {
            return Ok(ImportOutcome::Duplicate(ClipId(existing)));
        }
        let category_id = category_id(&tx, &clip.meta.category)?;
        tx.execute(
            "INSERT INTO clips (name, category_id, source, licence, notes, fps, frame_count,
                 bone_lengths_m, standing_height_m, content_hash, created_unix_s)
             VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11)",
            rusqlite::params![
                clip.meta.name,
                category_id,
                clip.meta.source,
                clip.meta.licence,
                clip.meta.notes,
                clip.fps,
                frame_count,
                codec::f32s_to_bytes(&bone_lengths_m),
                clip.skeleton.standing_height_m(),
                hash.as_slice(),
                created_unix_s,
            ],
        )?;
        let clip_id = tx.last_insert_rowid();
        #[cfg(test)]
        hit_fail_point(&mut self.fail_hook, super::store::FailPoint::AfterClipRow)?;
        tx.execute(
            "INSERT INTO clip_frames (clip_id, encoding, frames) VALUES (?1, ?2, ?3)",
            rusqlite::params![clip_id, codec::FRAMES_ENCODING, frames],
        )?;
        #[cfg(test)]
        hit_fail_point(&mut self.fail_hook, super::store::FailPoint::AfterFrames)?;
        tx.execute(
            "INSERT INTO clip_features (clip_id, dims, columns) VALUES (?1, ?2, ?3)",
            rusqlite::params![
                clip_id,
                crate::motion::features::FEATURE_DIMS as i64,
                features
            ],
        )?;
        #[cfg(test)]
        hit_fail_point(&mut self.fail_hook, super::store::FailPoint::BeforeCommit)?;
        tx.commit()?;
        Ok(ImportOutcome::Inserted(ClipId(clip_id)))
    }

    /// Imports BVH files and folders (every `.bvh` under a folder, sorted) with the same options,
    /// each clip in its own transaction and put in `category`. A file that fails is listed in the
    /// report and the import goes on with the next; `cancel` stops it between files.
    pub fn import_paths(
        &mut self,
        paths: &[PathBuf],
        category: &Category,
        options: &ImportOptions,
        progress: &mut dyn FnMut(ImportProgress),
        cancel: &AtomicBool,
    ) -> Result<ImportReport, DbError> {
        self.import_files_with(
            paths,
            category,
            &mut |path| Ok(bvh::import_file(path, options)?.0),
            progress,
            cancel,
        )
    }

    /// Imports files and folders (every `.bvh` under a folder, sorted), each clip in its own
    /// transaction and put in `category`. A file that fails is listed in the report and the import
    /// goes on with the next; `cancel` stops it between files.
    ///
    /// `load` reads one file into a clip (the BVH importer, with the user's options).
    pub fn import_files_with(
        &mut self,
        paths: &[PathBuf],
        category: &Category,
        load: &mut dyn FnMut(&Path) -> Result<Clip, ImportFileError>,
        progress: &mut dyn FnMut(ImportProgress),
        cancel: &AtomicBool,
    ) -> Result<ImportReport, DbError> {
        self.require_writable("import clips")?;
        let mut report = ImportReport::default();
        let files = expand_folders(paths, &mut report.skipped);
        for (done, path) in files.iter().enumerate() {
            if cancel.load(Ordering::Relaxed) {
                report.cancelled = true;
                break;
            }
            progress(ImportProgress {
                done,
                total: files.len(),
                path: path.clone(),
            });
            let outcome = load(path).and_then(|mut clip| {
                clip.meta.category = category.clone();
                Ok(self.import_clip(&clip)?)
            });
            let path = path.clone();
            match outcome {
                Ok(ImportOutcome::Inserted(clip_id)) => {
                    report.imported.push(ImportedFile { path, clip_id });
                }
                Ok(ImportOutcome::Duplicate(clip_id)) => {
                    report.duplicates.push(ImportedFile { path, clip_id });
                }
                Err(error) => report.skipped.push(SkippedFile { path, error }),
            }
        }
        Ok(report)
    }
}

#[cfg(test)]
fn hit_fail_point(
    hook: &mut Option<super::store::FailHook>,
    point: super::store::FailPoint,
) -> Result<(), DbError> {
    match hook.as_mut() {
        Some(hook) => hook(point),
        None => Ok(()),
    }
}

/// Files to import: files as given, folders replaced by the `.bvh` files under them. Folders that
/// cannot be listed go to `skipped`.
fn expand_folders(paths: &[PathBuf], skipped: &mut Vec<SkippedFile>) -> Vec<PathBuf> {
    let mut files = Vec::new();
    for path in paths {
        if path.is_dir() {
            match crate::shared_data::bvh_files_under(path) {
                Ok(found) => files.extend(found),
                Err(error) => skipped.push(SkippedFile {
                    path: path.clone(),
                    error: ImportFileError::Folder(error),
                }),
            }
        } else {
            files.push(path.clone());
        }
    }
    files
}

fn unix_now_s() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs() as i64)
}
