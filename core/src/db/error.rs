//! Errors of the motion database.

use std::path::PathBuf;

use super::ClipId;
use super::codec::CodecError;

/// Why a database operation failed. Errors about the file itself name it.
#[derive(Debug, thiserror::Error)]
pub enum DbError {
    // The OS error is part of the message, not a `source`: an error chain printed whole
    // (`{:#}`) would otherwise say it twice.
    #[error("{path}: {io}", path = path.display())]
    Io { path: PathBuf, io: std::io::Error },
    #[error("{path}: already exists; not overwriting it", path = path.display())]
    AlreadyExists { path: PathBuf },
    #[error("{path}: not a SQLite database ({reason}); the file was left unchanged", path = path.display())]
    NotSqlite { path: PathBuf, reason: String },
    #[error(
        "{path}: a SQLite database but not a Choreo motion database (application id {application_id:#010x}); the file was left unchanged",
        path = path.display()
    )]
    ForeignDatabase { path: PathBuf, application_id: i32 },
    #[error(
        "{path}: written by a newer Choreo (schema version {found}; this build reads versions up to {supported}); the file was left unchanged",
        path = path.display()
    )]
    NewerVersion {
        path: PathBuf,
        found: i32,
        supported: i32,
    },
    #[error(
        "{path}: schema version {found} predates version {supported}; open it read-write once to upgrade it",
        path = path.display()
    )]
    NeedsUpgrade {
        path: PathBuf,
        found: i32,
        supported: i32,
    },
    #[error("{path}: the database is damaged: {detail}; the file was left unchanged", path = path.display())]
    Corrupt { path: PathBuf, detail: String },
    #[error("{path}: opened read-only; cannot {action}", path = path.display())]
    ReadOnly { path: PathBuf, action: &'static str },
    #[error("SQLite: {0}")]
    Sqlite(#[from] rusqlite::Error),
    #[error("SQLite value: {0}")]
    SqlValue(#[from] rusqlite::types::FromSqlError),
    #[error("no clip with id {0}")]
    NoSuchClip(ClipId),
    #[error("no clip named or numbered {0:?}")]
    NoClipNamed(String),
    #[error("{count} clips are named {name:?} (ids {ids}); give an id instead", count = clip_ids.len(), ids = join_ids(clip_ids))]
    AmbiguousName { name: String, clip_ids: Vec<ClipId> },
    #[error("clip {clip_id}: {source}")]
    BadStoredClip {
        clip_id: ClipId,
        source: StoredClipError,
    },
    #[error("encoding frames: {0}")]
    Codec(#[from] CodecError),
    #[error("clip to import is invalid: {0}")]
    InvalidClip(#[from] crate::motion::ClipError),
    #[error("clip has {frame_count} frames, more than the database stores per clip")]
    TooManyFrames { frame_count: usize },
    #[cfg(test)]
    #[error("injected failure at {0:?}")]
    Injected(super::store::FailPoint),
}

fn join_ids(clip_ids: &[ClipId]) -> String {
    clip_ids
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join(", ")
}

/// Why a stored clip's blobs do not make a valid clip.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum StoredClipError {
    #[error("stored data: {0}")]
    Codec(#[from] CodecError),
    #[error(transparent)]
    Clip(#[from] crate::motion::ClipError),
    #[error("unknown frame encoding {0}")]
    UnknownEncoding(i64),
    #[error("features have {0} dimensions, expected {FEATURE_DIMS}", FEATURE_DIMS = crate::motion::features::FEATURE_DIMS)]
    FeatureDims(i64),
    #[error("stored features differ from features recomputed from the frames by up to {worst}")]
    FeaturesDiffer { worst: f32 },
}
