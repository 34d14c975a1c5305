//! Posture search when one end effector may be wrong.
//!
//! A posture tracked from one depth sensor can place a hidden or ambiguous hand anywhere (behind
//! the back, in front of the chest), and one hand 30 cm off pushes the right clip far down the
//! list. [`search_doubting`] scores every window with whichever doubted end effector matches it
//! worst counted at [`Doubt::weight`]: the minimum over the searches that doubt each effector in
//! turn, since down-weighting effector `i` lowers a window's score by `(1 − w) d_i` and the worst
//! match has the largest `d_i`.

use super::topk::{Candidate, greedy_top_k};
use super::{SearchError, SearchHit, SearchOptions, WindowCache, search};
use crate::motion::features::{PostureFeatures, VECTOR_COUNT};
use crate::search::{FeatureTable, Query};

/// Which end effectors may be wrong (indices into the search's vectors, SpineBase → HandRight,
/// HandLeft, AnkleRight, AnkleLeft, Head), and the weight the worst-matching one keeps.
#[derive(Clone, Debug, PartialEq)]
pub struct Doubt {
    pub effectors: Vec<usize>,
    pub weight: f32,
}

impl Doubt {
    /// One view's doubt: either hand may be wrong, and the worse-matching one counts a tenth.
    pub fn one_hand() -> Self {
        Self {
            effectors: vec![0, 1],
            weight: 0.1,
        }
    }
}

/// The `options.top_k` windows best matching `posture` when one of `doubt.effectors` may be
/// wrong: the searches doubting each in turn, their hits merged by score under the search's own
/// overlap rule (each window keeps its best score, the one that doubted its worst match).
pub fn search_doubting(
    table: &FeatureTable,
    windows: &WindowCache,
    posture: &PostureFeatures,
    options: &SearchOptions,
    doubt: &Doubt,
) -> Result<Vec<SearchHit>, SearchError> {
    if let Some(&bad) = doubt.effectors.iter().find(|&&e| e >= VECTOR_COUNT) {
        return Err(SearchError::BadOption(format!(
            "doubted end effector {bad} is not one of the {VECTOR_COUNT}"
        )));
    }
    if doubt.effectors.is_empty() {
        return search(table, windows, &Query::Posture(*posture), options);
    }
    let mut hits = Vec::new();
    for &effector in &doubt.effectors {
        let mut doubting = options.clone();
        doubting.weights.vectors[effector] *= doubt.weight;
        hits.extend(search(
            table,
            windows,
            &Query::Posture(*posture),
            &doubting,
        )?);
    }
    let mut candidates: Vec<Candidate> = hits
        .iter()
        .map(|h| Candidate {
            score: h.score,
            clip_id: h.clip_id,
            start_frame: h.start_frame,
            mirrored: h.mirrored,
            alignment: h.alignment,
        })
        .collect();
    let picks = greedy_top_k(&mut candidates, options.top_k, options.min_gap_frames());
    Ok(picks
        .iter()
        .filter_map(|c| {
            hits.iter().copied().find(|h| {
                h.clip_id == c.clip_id && h.start_frame == c.start_frame && h.score == c.score
            })
        })
        .collect())
}
