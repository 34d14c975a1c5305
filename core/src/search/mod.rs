//! Online motion search by posture (paper "Online motion search", eq. 11).
//!
//! A person strikes a pose (or moves for `N_f` frames) and the search finds the windows of `N_f`
//! frames in the database's clips that hold it:
//!
//! - [`FeatureTable`]: every frame's 21 search floats ([`PostureFeatures`]: five end-effector
//!   vectors from SpineBase in standing heights and two torso normals), one `f32` column per
//!   dimension over all clips on one frame axis.
//! - [`score`]: the eq. 11 score `S = D_v + D_n` summed over the window with a triangular taper,
//!   after the closed-form alignment `T(θ, x̄, z̄)`; [`SearchWeights`], [`Align`], the 0–100 %
//!   similarity.
//! - [`WindowTable`]: the query-independent window sums, quantised to 16 bits and stored in
//!   blocks of consecutive windows, with yaw-invariant summaries per block (`bounds`) that bound
//!   a single-posture score below; built once per table and kept in a [`WindowCache`] that the
//!   searcher holds beside the table. `layout` holds the sizes these modules share.
//! - [`search`]: top-k windows that do not overlap each other by more than a set fraction, ties
//!   broken by (clip id, start frame), optionally by category and also mirrored. It evaluates
//!   windows best-first under lower bounds (`best_first`: block summaries, then quantised scores,
//!   for a posture; box means of the window's frames (`boxes`), then all its frames in `f32`, for
//!   a sequence) and scores exactly only what the bounds cannot rule out, with the same result as
//!   scoring every window.
//! - [`search_doubting`]: the same for a posture one of whose end effectors may be wrong (a hand
//!   tracked from one view), each window judged with its worst-matching doubted effector
//!   counting less ([`Doubt`]).
//! - [`pose_json`]: the pose file format (21 joint positions in metres).
//!
//! [`PostureFeatures`]: crate::motion::features::PostureFeatures

mod best_first;
mod bounds;
mod boxes;
mod doubt;
mod frontier;
mod huge_pages;
mod kernel;
mod layout;
pub mod pose_json;
mod query;
pub mod score;
mod table;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_real;
mod topk;
mod windows;

use std::path::PathBuf;

pub use crate::db::ClipId;

pub use best_first::PruningStats;
pub use doubt::{Doubt, search_doubting};
pub use layout::WINDOW_DIMS;
pub use query::{Mirror, Query, SearchHit, SearchOptions, search, search_with_stats};
pub use score::{Align, Alignment, SearchWeights};
pub use table::{COLUMN_PAD_FRAMES, ClipRange, FeatureTable, FeatureTableBuilder};
pub use windows::{WindowCache, WindowTable, window_count};

/// Why a search or a table could not be made.
#[derive(Debug, thiserror::Error)]
pub enum SearchError {
    #[error("no clip {0} in the search table")]
    NoSuchClip(ClipId),
    #[error("clip {clip_id} has {frame_count} frames; frame {frame} is out of range")]
    FrameOutOfRange {
        clip_id: ClipId,
        frame: u32,
        frame_count: u32,
    },
    #[error("clip {clip_id}: expected a positive multiple of 21 feature values, got {actual}")]
    FeatureCount { clip_id: ClipId, actual: usize },
    #[error("clip {clip_id}, frame {frame}: non-finite feature value")]
    NonFiniteFeatureAt { clip_id: ClipId, frame: u32 },
    #[error("clip {clip_id}: non-finite feature value")]
    NonFiniteFeature { clip_id: ClipId },
    #[error("clip {clip_id} should start at table frame {expected_first_frame} and not be empty")]
    BadClipRange {
        clip_id: ClipId,
        expected_first_frame: u64,
    },
    #[error("{0} frames do not fit a search table (at most 2^32 − 1)")]
    TooManyFrames(u64),
    #[error("{path:?}: expected {expected_bytes} bytes of feature columns, found {actual_bytes}")]
    ColumnFileSize {
        path: PathBuf,
        expected_bytes: u64,
        actual_bytes: u64,
    },
    #[error("{path:?}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("a sequence query needs {expected} postures (the window length), got {actual}")]
    SequenceLength { expected: usize, actual: usize },
    #[error("query posture {frame} has a non-finite feature value")]
    NonFiniteQuery { frame: usize },
    #[error("{0}")]
    BadOption(String),
}
