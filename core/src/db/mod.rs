//! The motion database (SQLite): clips with metadata and categories, compactly encoded frames, and
//! per-frame search features stored column-wise so search scans them without decoding clips.
//!
//! - [`schema`]: SQL tables, `PRAGMA user_version` migrations, the read-only probe that refuses
//!   foreign, damaged or newer files before anything writes to them.
//! - [`codec`]: the frame encoding (lossless root positions, 48-bit rotations, error bound
//!   [`codec::ROTATION_ERROR_BOUND_RAD`]) and the dimension-major feature blobs.
//! - [`MotionDb`] (store): open, list, load, delete, check.
//! - import: one transaction per clip; folders import file by file into an [`ImportReport`].
//! - [`sample`]: the bundled sample database, built from the shared motion capture.

pub mod codec;
mod error;
mod import;
pub mod sample;
pub mod schema;
mod store;
#[cfg(test)]
mod tests;

pub use error::{DbError, StoredClipError};
pub use import::{
    ImportFileError, ImportOutcome, ImportProgress, ImportReport, ImportedFile, SkippedFile,
};
pub use store::{
    CategorySummary, CheckReport, ClipId, ClipSummary, DbStats, FEATURE_TOLERANCE, MotionDb,
    OpenMode, StoredFeatures,
};
