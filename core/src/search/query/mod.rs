//! Queries and their execution: a single posture (the kiosk) or a posture sequence of `N_f`
//! frames, over all clips or some categories, optionally also mirrored.
//!
//! - [`posture`]: a single posture, bounded by blocks of the quantised window table.
//! - [`sequence`]: a sequence, bounded per window by the box means of its frames.

mod posture;
mod sequence;

use super::best_first::PruningStats;
use super::score::{
    Align, Alignment, PostureTerms, QueryTotals, SearchWeights, Taper, facing_yaw_rad,
    mirrored_about_yaw, similarity_pct,
};
use super::table::FeatureTable;
use super::topk::Candidate;
use super::windows::{WindowCache, window_count};
use super::{ClipId, SearchError};
use crate::motion::Category;
use crate::motion::features::PostureFeatures;

use posture::search_posture;
use sequence::search_sequence;

/// What to look for.
#[derive(Clone, Debug, PartialEq)]
pub enum Query {
    /// One posture (a person striking a pose); it is compared with every frame of a window.
    Posture(PostureFeatures),
    /// `N_f` postures of a person moving, frame `j` compared with window frame `j`.
    Sequence(Vec<PostureFeatures>),
}

/// Whether to also search for the left/right-swapped query.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Mirror {
    /// The query as given.
    #[default]
    Off,
    /// The query and its mirror image (about the body's own sagittal plane); each window keeps
    /// the better of the two and says which.
    Both,
}

/// How to search.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SearchOptions {
    /// `N_f`: frames per window (default 60, two seconds at 30 fps).
    pub window_frames: u32,
    /// A single posture is compared with the central this many frames of each window, weighted
    /// by a triangle ([`Taper`]; default 3: weights 1, 2, 1 on the centre frame and its
    /// neighbours), so the clip returned holds the posture at its centre. A longer taper favours
    /// windows where the pose is held and finds the source of a posture less often (on the shared
    /// clips with 3.5 cm sensor noise, top-5 falls from 94 % at 3 frames to about 80 % at 9 and
    /// 70 % at 15). Sequences use the whole window.
    pub posture_taper_frames: u32,
    /// How many windows to return (default 10).
    pub top_k: usize,
    /// Two returned windows of one clip share at most this fraction of their frames (default
    /// 0.25: windows start at least 45 frames apart at `N_f = 60`).
    pub max_overlap_ratio: f32,
    /// Only clips of these categories; empty for all.
    pub categories: Vec<Category>,
    pub mirror: Mirror,
    pub align: Align,
    pub weights: SearchWeights,
}

impl Default for SearchOptions {
    fn default() -> Self {
        Self {
            window_frames: 60,
            posture_taper_frames: 3,
            top_k: 10,
            max_overlap_ratio: 0.25,
            categories: Vec::new(),
            mirror: Mirror::Off,
            align: Align::Yaw,
            weights: SearchWeights::default(),
        }
    }
}

impl SearchOptions {
    /// The taper of single-posture queries.
    pub fn posture_taper(&self) -> Taper {
        Taper::new(self.window_frames, self.posture_taper_frames)
    }

    /// The taper of sequence queries: the whole window.
    pub fn sequence_taper(&self) -> Taper {
        Taper::new(self.window_frames, self.window_frames)
    }

    /// Windows of one clip whose starts are closer than this overlap too much.
    pub fn min_gap_frames(&self) -> usize {
        let allowed = f64::from(self.window_frames) * (1.0 - f64::from(self.max_overlap_ratio));
        (allowed.ceil() as usize).max(1)
    }

    fn validate(&self) -> Result<(), SearchError> {
        if self.window_frames == 0 {
            return Err(SearchError::BadOption(
                "window length must be at least 1 frame".to_owned(),
            ));
        }
        if !(0.0..=1.0).contains(&self.max_overlap_ratio) {
            return Err(SearchError::BadOption(format!(
                "max overlap ratio {} must lie in [0, 1]",
                self.max_overlap_ratio
            )));
        }
        self.weights.validate().map_err(SearchError::BadOption)
    }
}

/// One result: a window of a clip.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SearchHit {
    pub clip_id: ClipId,
    /// First frame of the window in the clip.
    pub start_frame: u32,
    /// Frames in the window (`N_f`); the query posture is best matched around
    /// `start_frame + window_frames / 2`.
    pub window_frames: u32,
    /// The eq. 11 window score (0 = identical; see [`super::score`]).
    pub score: f64,
    /// 0–100 % (see [`similarity_pct`]).
    pub similarity_pct: f32,
    /// Whether the mirrored query matched (with [`Mirror::Both`]).
    pub mirrored: bool,
    /// The alignment applied to the database window.
    pub alignment: Alignment,
}

/// Runs a query: the `top_k` best windows, best first, ties broken by (clip id, start frame).
///
/// The result is that of scoring every window exactly and selecting greedily, but most windows
/// are never scored: a single posture bounds blocks of windows from yaw-invariant summaries of
/// the quantised window table (from `windows`, built on first use), a sequence
/// bounds every window from a few of its frames, and only the windows those bounds cannot rule
/// out are scored exactly (see [`search_with_stats`]).
pub fn search(
    table: &FeatureTable,
    windows: &WindowCache,
    query: &Query,
    options: &SearchOptions,
) -> Result<Vec<SearchHit>, SearchError> {
    search_with_stats(table, windows, query, options).map(|(hits, _)| hits)
}

/// [`search`], also saying how much of the data the bounds let it skip.
pub fn search_with_stats(
    table: &FeatureTable,
    windows: &WindowCache,
    query: &Query,
    options: &SearchOptions,
) -> Result<(Vec<SearchHit>, PruningStats), SearchError> {
    options.validate()?;
    let variants = query_variants(query, options)?;
    // The query runs on one of the pool's workers: its rounds hand work to the pool a dozen
    // times, and from a thread outside it every hand-off waits on a wake-up of a sleeping worker
    // and another of this thread (tens of microseconds each on a loaded machine).
    let (picks, stats) = rayon::scope(|_| match query {
        Query::Posture(_) => search_posture(table, windows, &variants, options),
        Query::Sequence(_) => search_sequence(table, windows, &variants, options),
    })?;
    let hits = picks
        .into_iter()
        .map(|c| SearchHit {
            clip_id: c.clip_id,
            start_frame: c.start_frame,
            window_frames: options.window_frames,
            score: c.score,
            similarity_pct: similarity_pct(c.score, &options.weights),
            mirrored: c.mirrored,
            alignment: c.alignment,
        })
        .collect();
    Ok((hits, stats))
}

/// The query (and its mirror) as per-frame terms.
struct Variant {
    postures: Vec<PostureFeatures>,
    terms: Vec<PostureTerms>,
    totals: QueryTotals,
    mirrored: bool,
}

fn query_variants(query: &Query, options: &SearchOptions) -> Result<Vec<Variant>, SearchError> {
    let weights = &options.weights;
    let postures: Vec<PostureFeatures> = match query {
        Query::Posture(p) => vec![*p],
        Query::Sequence(frames) => {
            if frames.len() != options.window_frames as usize {
                return Err(SearchError::SequenceLength {
                    expected: options.window_frames as usize,
                    actual: frames.len(),
                });
            }
            frames.clone()
        }
    };
    if let Some(frame) = postures
        .iter()
        .position(|p| !p.to_array().iter().all(|v| v.is_finite()))
    {
        return Err(SearchError::NonFiniteQuery { frame });
    }
    let taper = match query {
        Query::Posture(_) => vec![1.0],
        Query::Sequence(_) => options.sequence_taper().weights(),
    };
    let make = |postures: &[PostureFeatures], mirrored| {
        let terms: Vec<PostureTerms> = postures
            .iter()
            .zip(&taper)
            .map(|(p, &t)| PostureTerms::new(p, weights, t))
            .collect();
        let totals = QueryTotals::from_terms(&terms, weights);
        Variant {
            postures: postures.to_vec(),
            terms,
            totals,
            mirrored,
        }
    };
    let mut variants = vec![make(&postures, false)];
    if options.mirror == Mirror::Both {
        // One mirror plane for the whole sequence: the facing at its middle frame.
        let yaw_rad = facing_yaw_rad(&postures[postures.len() / 2]);
        let mirrored: Vec<_> = postures
            .iter()
            .map(|p| mirrored_about_yaw(p, yaw_rad))
            .collect();
        variants.push(make(&mirrored, true));
    }
    Ok(variants)
}

/// The clips a query looks at, with their window counts (clips shorter than a window have none).
fn eligible_clips(table: &FeatureTable, options: &SearchOptions) -> Vec<(usize, usize)> {
    table
        .clips()
        .iter()
        .enumerate()
        .filter(|(_, c)| options.categories.is_empty() || options.categories.contains(&c.category))
        .filter_map(|(i, c)| {
            let windows = window_count(c.frame_count, options.window_frames) as usize;
            (windows > 0).then_some((i, windows))
        })
        .collect()
}

/// The candidate of a window, from the `(score, alignment)` of each variant: the lowest score wins.
fn best_candidate(
    variants: &[Variant],
    clip_id: ClipId,
    start_frame: u32,
    scores: impl Iterator<Item = (f64, Alignment)>,
) -> Candidate {
    let (variant, score, alignment) = scores
        .enumerate()
        .map(|(i, (score, alignment))| (i, score, alignment))
        .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
        .filter(|(i, _, _)| *i < variants.len())
        .unwrap_or((0, f64::INFINITY, Alignment::default()));
    Candidate {
        score,
        clip_id,
        start_frame,
        mirrored: variants.get(variant).is_some_and(|v| v.mirrored),
        alignment,
    }
}

/// The lower bound the search uses for every window of every clip it looks at: (clip index,
/// bound per window). A single posture's windows get their block's bound.
#[cfg(test)]
pub(super) fn window_lower_bounds(
    table: &FeatureTable,
    windows: &WindowCache,
    query: &Query,
    options: &SearchOptions,
) -> Result<Vec<(usize, Vec<f32>)>, SearchError> {
    let variants = query_variants(query, options)?;
    let clips = eligible_clips(table, options);
    match query {
        Query::Sequence(_) => {
            // An opened block's windows get the largest of the coarse and fine box bounds and the
            // frame bound.
            let mut bounds: Vec<Vec<f32>> = Vec::new();
            for box_frames in [
                super::boxes::COARSE_BOX_FRAMES,
                super::boxes::FINE_BOX_FRAMES,
            ] {
                let boxes = windows.box_table(table, &options.weights, box_frames)?;
                let queries = sequence::BoxQueries::new(table, boxes, &variants, options);
                for (i, b) in queries
                    .clip_bounds(&clips, options.align)
                    .into_iter()
                    .enumerate()
                {
                    match bounds.get_mut(i) {
                        Some(kept) => kept.iter_mut().zip(b).for_each(|(k, b)| *k = k.max(b)),
                        None => bounds.push(b),
                    }
                }
            }
            let frames = sequence::frame_queries(table, &variants, options);
            let whole = sequence::frame_bounds(table, &clips, &frames, options)?;
            for (kept, whole) in bounds.iter_mut().zip(whole) {
                kept.iter_mut().zip(whole).for_each(|(k, w)| *k = k.max(w));
            }
            Ok(clips.iter().map(|c| c.0).zip(bounds).collect())
        }
        Query::Posture(_) => {
            let windows_table =
                windows.window_table(table, options.posture_taper(), &options.weights)?;
            let summaries = windows_table.summaries();
            let bounds = posture::posture_block_bounds(&windows_table, &variants, options);
            Ok(clips
                .iter()
                .map(|&(index, windows)| {
                    let mut per_window = Vec::with_capacity(windows);
                    for b in summaries.clip_blocks(index) {
                        let block = summaries.blocks()[b];
                        per_window.extend(std::iter::repeat_n(bounds[b], block.windows as usize));
                    }
                    (index, per_window)
                })
                .collect())
        }
    }
}
