//! Atomic import: one transaction per clip, folders imported file by file.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use rayon::prelude::*;
use rusqlite::OptionalExtension as _;

use super::DbError;
use super::codec;
use super::store::{ClipId, MotionDb, category_id};
use crate::io::bvh::{self, BvhImportError, ImportOptions};
use crate::motion::{Category, Clip, ClipMeta};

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

/// Progress of a multi-file import, reported after each file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ImportProgress {
    /// Files finished so far (imported, duplicate or skipped).
    pub done: usize,
    /// Files to import in all (after expanding folders).
    pub total: usize,
    /// The file just finished.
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

/// A clip ready to store: validated, encoded, hashed, with its search features. Preparing is pure
/// computation, so files can be prepared on worker threads while one thread writes.
struct PreparedClip {
    clip: Clip,
    frame_count: u32,
    frames: Vec<u8>,
    hash: [u8; 32],
    /// Little-endian f32 feature columns, computed lazily so duplicates cost no FK.
    features: Option<Vec<u8>>,
}

impl PreparedClip {
    /// Validates and encodes a clip (cheap); features wait for [`PreparedClip::with_features`].
    fn new(clip: Clip) -> Result<Self, DbError> {
        clip.validate()?;
        let frame_count =
            u32::try_from(clip.frame_count()).map_err(|_too_many| DbError::TooManyFrames {
                frame_count: clip.frame_count(),
            })?;
        let frames = codec::encode_frames(&clip);
        let hash = codec::content_hash(
            clip.fps,
            &clip.skeleton.bone_lengths_m,
            clip.frame_count(),
            &frames,
        );
        Ok(Self {
            clip,
            frame_count,
            frames,
            hash,
            features: None,
        })
    }

    /// Computes the search features from the frames as stored, so they match what
    /// [`MotionDb::load_clip`] returns.
    fn with_features(mut self) -> Result<Self, DbError> {
        if self.features.is_none() {
            let (root_positions_m, local_rotations) =
                codec::decode_frames(&self.frames, self.clip.frame_count())?;
            let stored = Clip {
                meta: ClipMeta::default(),
                fps: self.clip.fps,
                skeleton: self.clip.skeleton.clone(),
                root_positions_m,
                local_rotations,
            };
            self.features = Some(codec::f32s_to_bytes(&codec::feature_columns(&stored)));
        }
        Ok(self)
    }
}

impl MotionDb {
    /// Stores a clip with its frames and search features in one transaction: on any failure the
    /// database is exactly as before. A clip whose motion is already stored is not stored again.
    pub fn import_clip(&mut self, clip: &Clip) -> Result<ImportOutcome, DbError> {
        self.require_writable("import clips")?;
        let prepared = PreparedClip::new(clip.clone())?;
        if let Some(existing) = self.clip_with_hash(&prepared.hash)? {
            return Ok(ImportOutcome::Duplicate(existing));
        }
        self.store_prepared(prepared.with_features()?)
    }

    fn clip_with_hash(&self, hash: &[u8; 32]) -> Result<Option<ClipId>, DbError> {
        Ok(self
            .conn
            .query_row(
                "SELECT clip_id FROM clips WHERE content_hash = ?1",
                [hash.as_slice()],
                |r| r.get(0).map(ClipId),
            )
            .optional()?)
    }

    /// Writes a prepared clip in one transaction (checking for a duplicate inside it, as another
    /// process may have stored the same motion since).
    fn store_prepared(&mut self, prepared: PreparedClip) -> Result<ImportOutcome, DbError> {
        let prepared = prepared.with_features()?;
        let PreparedClip {
            clip,
            frame_count,
            frames,
            hash,
            features,
        } = prepared;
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
                codec::f32s_to_bytes(&clip.skeleton.bone_lengths_m),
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
                features.unwrap_or_default()
            ],
        )?;
        #[cfg(test)]
        hit_fail_point(&mut self.fail_hook, super::store::FailPoint::BeforeCommit)?;
        tx.commit()?;
        Ok(ImportOutcome::Inserted(ClipId(clip_id)))
    }

    /// Imports BVH files and folders (every `.bvh` under a folder, sorted) with the same options;
    /// see [`MotionDb::import_files_with`].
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
            &|path| Ok(bvh::import_file(path, options)?.0),
            progress,
            cancel,
        )
    }

    /// Imports files and folders (every `.bvh` under a folder, sorted), each clip in its own
    /// transaction and put in `category`. A file that fails is listed in the report and the import
    /// goes on with the next; `cancel` stops it between files (files already stored stay).
    ///
    /// `load` reads one file into a clip (the BVH importer with the user's options). Files are read
    /// and prepared on rayon's threads a few at a time, and stored in order on this one;
    /// `progress` is told after each file is stored.
    pub fn import_files_with(
        &mut self,
        paths: &[PathBuf],
        category: &Category,
        load: &(dyn Fn(&Path) -> Result<Clip, ImportFileError> + Sync),
        progress: &mut dyn FnMut(ImportProgress),
        cancel: &AtomicBool,
    ) -> Result<ImportReport, DbError> {
        self.require_writable("import clips")?;
        let mut report = ImportReport::default();
        let files = expand_folders(paths, &mut report.skipped);
        // Enough files in flight to keep every thread busy, few enough to bound memory.
        let window = 2 * rayon::current_num_threads().max(1);
        let mut done = 0;
        'windows: for batch in files.chunks(window) {
            let prepared: Vec<Option<Result<PreparedClip, ImportFileError>>> = batch
                .par_iter()
                .map(|path| {
                    if cancel.load(Ordering::Relaxed) {
                        return None;
                    }
                    Some(load(path).and_then(|mut clip| {
                        clip.meta.category = category.clone();
                        Ok(PreparedClip::new(clip)?.with_features()?)
                    }))
                })
                .collect();
            for (path, prepared) in batch.iter().zip(prepared) {
                let Some(prepared) = prepared.filter(|_| !cancel.load(Ordering::Relaxed)) else {
                    report.cancelled = true;
                    break 'windows;
                };
                let outcome = prepared.and_then(|p| Ok(self.store_prepared(p)?));
                let path = path.clone();
                match outcome {
                    Ok(ImportOutcome::Inserted(clip_id)) => {
                        report.imported.push(ImportedFile {
                            path: path.clone(),
                            clip_id,
                        });
                    }
                    Ok(ImportOutcome::Duplicate(clip_id)) => {
                        report.duplicates.push(ImportedFile {
                            path: path.clone(),
                            clip_id,
                        });
                    }
                    Err(error) => report.skipped.push(SkippedFile {
                        path: path.clone(),
                        error,
                    }),
                }
                done += 1;
                progress(ImportProgress {
                    done,
                    total: files.len(),
                    path,
                });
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
            match crate::io::bvh::files_under(path) {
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
