//! Queries and their execution: a single posture (the kiosk) or a posture sequence of `N_f`
//! frames, over all clips or some categories, optionally also mirrored.

use rayon::prelude::*;

use std::borrow::Cow;

use super::best_first::{BlockSpan, PruningStats, WindowSource, best_first, push_blocks};
use super::bounds::{BLOCK_WINDOWS, PostureProbe, f32_down};
use super::kernel::{self, FrameExtras, SubsetFrame, SubsetTotals};
use super::score::{
    Align, Alignment, PostureTerms, QueryTotals, SearchWeights, Taper, WindowSums, facing_yaw_rad,
    mirrored_about_yaw, similarity_pct,
};
use super::table::{COLUMN_PAD_FRAMES, ClipColumns, FeatureTable};
use super::topk::Candidate;
use super::windows::{ENERGY_DIM, FoldedTerms, WINDOW_DIMS, WindowTable, window_count};
use super::{ClipId, SearchError};
use crate::motion::Category;
use crate::motion::features::{FEATURE_DIMS, PostureFeatures, VECTOR_COUNT};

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
/// the quantised window table ([`FeatureTable::window_table`], built on first use), a sequence
/// bounds every window from a few of its frames, and only the windows those bounds cannot rule
/// out are scored exactly (see [`search_with_stats`]).
pub fn search(
    table: &FeatureTable,
    query: &Query,
    options: &SearchOptions,
) -> Result<Vec<SearchHit>, SearchError> {
    search_with_stats(table, query, options).map(|(hits, _)| hits)
}

/// [`search`], also saying how much of the data the bounds let it skip.
pub fn search_with_stats(
    table: &FeatureTable,
    query: &Query,
    options: &SearchOptions,
) -> Result<(Vec<SearchHit>, PruningStats), SearchError> {
    options.validate()?;
    let variants = query_variants(query, options)?;
    let (picks, stats) = match query {
        Query::Posture(_) => search_posture(table, &variants, options)?,
        Query::Sequence(_) => search_sequence(table, &variants, options)?,
    };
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

/// Every block's lower bound of a single-posture query (the smallest over the variants), from
/// the yaw-invariant block summaries.
fn posture_block_bounds(
    windows_table: &WindowTable,
    variants: &[Variant],
    options: &SearchOptions,
) -> Vec<f32> {
    let probes: Vec<PostureProbe> = variants
        .iter()
        .map(|v| {
            PostureProbe::new(
                &v.postures[0],
                &options.weights,
                options.align,
                windows_table.feature_max_abs(),
            )
        })
        .collect();
    windows_table
        .summaries()
        .lower_bounds(&probes, options.align)
}

/// A single posture: block bounds from the yaw-invariant summaries, then the quantised scores of
/// the blocks reached, then exact scores of the windows reached (see [`super::best_first`]).
fn search_posture(
    table: &FeatureTable,
    variants: &[Variant],
    options: &SearchOptions,
) -> Result<(Vec<Candidate>, PruningStats), SearchError> {
    let windows_table = table.window_table(options.posture_taper(), &options.weights)?;
    let folded: Vec<FoldedTerms> = variants
        .iter()
        .map(|v| windows_table.fold(&v.terms[0], &v.totals))
        .collect();
    let quantised_error = variants
        .iter()
        .map(|v| windows_table.score_error_bound(&v.terms[0], &v.totals, options.align))
        .fold(0.0, f64::max);
    let summaries = windows_table.summaries();
    let bounds = posture_block_bounds(&windows_table, variants, options);
    let (blocks, bounds) = if options.categories.is_empty() {
        (Cow::Borrowed(summaries.blocks()), bounds)
    } else {
        let mut blocks = Vec::new();
        let mut kept = Vec::new();
        for (index, _) in eligible_clips(table, options) {
            let range = summaries.clip_blocks(index);
            blocks.extend_from_slice(&summaries.blocks()[range.clone()]);
            kept.extend_from_slice(&bounds[range]);
        }
        (Cow::Owned(blocks), kept)
    };
    let source = PostureSource {
        table,
        windows_table: &windows_table,
        variants,
        folded: &folded,
        quantised_error,
        taper: options
            .posture_taper()
            .weights()
            .into_iter()
            .enumerate()
            .filter(|&(_, w)| w > 0.0)
            .collect(),
        options,
    };
    best_first(
        &source,
        &blocks,
        bounds,
        options.top_k,
        options.min_gap_frames(),
    )
}

/// The windows of a single-posture query.
struct PostureSource<'a> {
    table: &'a FeatureTable,
    windows_table: &'a WindowTable,
    variants: &'a [Variant],
    folded: &'a [FoldedTerms],
    /// Largest quantisation error of a score.
    quantised_error: f64,
    /// The taper's non-zero weights by window frame.
    taper: Vec<(usize, f64)>,
    options: &'a SearchOptions,
}

impl WindowSource for PostureSource<'_> {
    type Scratch = (Vec<f32>, Vec<f32>);

    fn open(
        &self,
        block: &BlockSpan,
        (quantised, _): &mut Self::Scratch,
        out: &mut Vec<f32>,
    ) -> Result<(), SearchError> {
        self.windows_table
            .score_block(block, self.folded, self.options.align, quantised);
        out.clear();
        out.extend(
            quantised
                .iter()
                .map(|&q| f32_down(f64::from(q) - self.quantised_error)),
        );
        Ok(())
    }

    fn exact(
        &self,
        block: &BlockSpan,
        offsets: &[u32],
        (_, frames): &mut Self::Scratch,
        out: &mut Vec<Candidate>,
    ) -> Result<(), SearchError> {
        let clip = &self.table.clips()[block.clip_index as usize];
        let first = block.first_window as usize;
        let span = first..first + block.windows as usize - 1 + self.options.window_frames as usize;
        let columns = self
            .table
            .frame_columns(block.clip_index as usize, span, frames)?;
        let weights = &self.options.weights;
        for &offset in offsets {
            let values = exact_window_values(&columns, offset as usize, &self.taper, weights);
            out.push(best_candidate(
                self.variants,
                clip.clip_id,
                block.first_window + offset,
                self.variants.iter().map(|v| {
                    posture_window_sums(&values, &v.terms[0], weights)
                        .score(&v.totals, self.options.align)
                }),
            ));
        }
        Ok(())
    }
}

/// The exact (`f64`) window features of window `t`: taper-weighted means of the 21 features and
/// of `Σ w_i |v_i|²`.
fn exact_window_values(
    columns: &ClipColumns<'_>,
    t: usize,
    taper: &[(usize, f64)],
    weights: &SearchWeights,
) -> [f64; WINDOW_DIMS] {
    let mut values = [0.0; WINDOW_DIMS];
    for &(j, w) in taper {
        let f = t + j;
        let mut energy = 0.0;
        for d in 0..FEATURE_DIMS {
            let x = f64::from(columns[d][f]);
            values[d] += w * x;
            if d < 3 * VECTOR_COUNT {
                energy += f64::from(weights.vectors[d / 3]) * x * x;
            }
        }
        values[ENERGY_DIM] += w * energy;
    }
    values
}

/// The window sums of a window for a single-posture query from its exact features.
fn posture_window_sums(
    values: &[f64; WINDOW_DIMS],
    terms: &PostureTerms,
    weights: &SearchWeights,
) -> WindowSums {
    let mut sums = WindowSums {
        kappa: values[ENERGY_DIM],
        ..WindowSums::default()
    };
    for (d, &x) in values.iter().enumerate().take(FEATURE_DIMS) {
        sums.a += f64::from(terms.cos[d]) * x;
        sums.b += f64::from(terms.sin[d]) * x;
        sums.kappa -= f64::from(terms.vertical[d]) * x;
    }
    for i in 0..VECTOR_COUNT {
        let w = f64::from(weights.vectors[i]);
        sums.centroid_xz[0] += w * values[3 * i];
        sums.centroid_xz[1] += w * values[3 * i + 2];
    }
    sums
}

/// Query frames whose partial score bounds a sequence window's score: the largest taper weights.
/// More frames bound tighter and cost more per window (all windows get this bound). Windows of an
/// opened block then get the bound of all the frames, in `f32`: on real dance, without
/// near-copies of the query in the table, the first bound alone leaves most windows in reach of
/// the k-th score.
const SEQUENCE_BOUND_FRAMES: usize = 10;

/// The subset query of a sequence variant that bounds its window scores below.
///
/// Every frame's term of the score is at least 0 for any alignment (a squared distance, and
/// `ω (1 − m · R n) ≥ ω (1 − |m| |n|)` with unit normals), so the score of the window's frames
/// `J` alone, aligned on their own, is at most the window's score: the frames left out add at
/// least 0, and the window's own alignment is one the subset could have chosen. Normals longer
/// than 1 could make a left-out term negative; the table's longest normal bounds by how much,
/// and that is subtracted. So is the worst rounding of the `f32` kernel.
fn subset_bound(
    variant: &Variant,
    taper: &[f64],
    weights: &SearchWeights,
    [max_normal_norm, vector_max_norm]: [f64; 2],
    frame_count: usize,
) -> (Vec<SubsetFrame>, SubsetTotals) {
    let mut order: Vec<usize> = (0..taper.len()).filter(|&j| taper[j] > 0.0).collect();
    order.sort_by(|&a, &b| taper[b].total_cmp(&taper[a]).then(a.cmp(&b)));
    let chosen = &order[..frame_count.min(order.len())];
    let mut frames = Vec::with_capacity(chosen.len());
    let (mut constant, mut hx, mut hz, mut taper_sum, mut magnitude) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for &j in chosen {
        let t = &variant.terms[j];
        frames.push(SubsetFrame {
            offset: j,
            slot: std::array::from_fn(|slot| {
                let (x, y, z) = (3 * slot, 3 * slot + 1, 3 * slot + 2);
                [t.cos[x], t.cos[z], t.sin[x], t.sin[z], t.vertical[y]]
            }),
            taper: taper[j] as f32,
        });
        constant += t.constant;
        hx += t.centroid_xz[0];
        hz += t.centroid_xz[1];
        taper_sum += taper[j];
        let p = &variant.postures[j];
        let vectors: f64 = p
            .vectors
            .iter()
            .zip(weights.vectors)
            .map(|(u, w)| f64::from(w) * (f64::from(u.length()) + vector_max_norm).powi(2))
            .sum();
        let normals: f64 = p
            .normals
            .iter()
            .zip(weights.normals)
            .map(|(m, w)| f64::from(w) * (1.0 + f64::from(m.length()) * max_normal_norm))
            .sum();
        magnitude += taper[j] * 2.0 * (vectors + normals);
    }
    // The left-out frames' normal terms are at least ω (1 − |m| max |n|).
    let mut left_out = 0.0;
    for j in (0..taper.len()).filter(|j| taper[*j] > 0.0 && !chosen.contains(j)) {
        for (m, w) in variant.postures[j].normals.iter().zip(weights.normals) {
            left_out +=
                taper[j] * f64::from(w) * (1.0 - f64::from(m.length()) * max_normal_norm).min(0.0);
        }
    }
    // Each sum has at most 16 roundings of 2^-24 per subset frame, plus the final steps.
    let roundings = 16.0 * chosen.len() as f64 + 64.0;
    let margin = roundings * f64::from(f32::EPSILON) * 0.5 * magnitude;
    let totals = SubsetTotals {
        constant: f32_down(constant + left_out - margin),
        centroid: [hx as f32, hz as f32],
        inv_vector_total: (1.0 / (taper_sum * weights.vector_total())) as f32,
    };
    (frames, totals)
}

/// A sequence: a bound for every window from the subset query, then exact scores of the windows
/// reached (see [`super::best_first`]).
fn search_sequence(
    table: &FeatureTable,
    variants: &[Variant],
    options: &SearchOptions,
) -> Result<(Vec<Candidate>, PruningStats), SearchError> {
    let taper = options.sequence_taper().weights();
    let clips = eligible_clips(table, options);
    let first_subsets = subset_queries(table, variants, options, SEQUENCE_BOUND_FRAMES);
    let clip_bounds = sequence_bounds(table, &clips, &first_subsets, options)?;
    let mut window_bounds = vec![Vec::new(); table.clips().len()];
    let mut blocks = Vec::new();
    let mut block_bounds = Vec::new();
    for (&(index, windows), bounds) in clips.iter().zip(clip_bounds) {
        let first_block = blocks.len();
        push_blocks(index, windows, BLOCK_WINDOWS, &mut blocks);
        for block in &blocks[first_block..] {
            let first = block.first_window as usize;
            let slice = &bounds[first..first + block.windows as usize];
            block_bounds.push(slice.iter().copied().fold(f32::INFINITY, f32::min));
        }
        window_bounds[index] = bounds;
    }
    let source = SequenceSource {
        table,
        window_bounds,
        whole_subsets: subset_queries(table, variants, options, taper.len()),
        variants,
        taper: &taper,
        options,
    };
    best_first(
        &source,
        &blocks,
        block_bounds,
        options.top_k,
        options.min_gap_frames(),
    )
}

/// The subset bounds of every window of each of `clips` (index, windows), in that order.
fn sequence_bounds(
    table: &FeatureTable,
    clips: &[(usize, usize)],
    subsets: &[SubsetQuery],
    options: &SearchOptions,
) -> Result<Vec<Vec<f32>>, SearchError> {
    clips
        .par_iter()
        .map_init(SequenceScratch::default, |scratch, &(index, windows)| {
            sequence_window_bounds(table, index, 0, windows, subsets, options, scratch)
        })
        .collect()
}

/// The subset query of each variant with the `frame_count` heaviest frames.
fn subset_queries(
    table: &FeatureTable,
    variants: &[Variant],
    options: &SearchOptions,
    frame_count: usize,
) -> Vec<SubsetQuery> {
    let taper = options.sequence_taper().weights();
    let vector_max_norm = table.ranges()[..3 * VECTOR_COUNT]
        .iter()
        .map(|[lo, hi]| f64::from(lo.abs().max(hi.abs())).powi(2))
        .sum::<f64>()
        .sqrt();
    let norms = [f64::from(table.max_normal_norm()), vector_max_norm];
    variants
        .iter()
        .map(|v| subset_bound(v, &taper, &options.weights, norms, frame_count))
        .collect()
}

/// The lower bound the search uses for every window of every clip it looks at: (clip index,
/// bound per window). A single posture's windows get their block's bound.
#[cfg(test)]
pub(super) fn window_lower_bounds(
    table: &FeatureTable,
    query: &Query,
    options: &SearchOptions,
) -> Result<Vec<(usize, Vec<f32>)>, SearchError> {
    let variants = query_variants(query, options)?;
    let clips = eligible_clips(table, options);
    match query {
        Query::Sequence(_) => {
            // An opened block's windows get the larger of the two subset bounds.
            let frame_counts = [SEQUENCE_BOUND_FRAMES, options.window_frames as usize];
            let [coarse, whole] = frame_counts.map(|frames| {
                let subsets = subset_queries(table, &variants, options, frames);
                sequence_bounds(table, &clips, &subsets, options)
            });
            let bounds = coarse?.into_iter().zip(whole?).map(|(coarse, whole)| {
                coarse.iter().zip(&whole).map(|(&c, &w)| c.max(w)).collect()
            });
            Ok(clips.iter().map(|c| c.0).zip(bounds).collect())
        }
        Query::Posture(_) => {
            let windows_table = table.window_table(options.posture_taper(), &options.weights)?;
            let summaries = windows_table.summaries();
            let bounds = posture_block_bounds(&windows_table, &variants, options);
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

/// Buffers of one worker of the sequence bound pass.
#[derive(Default)]
struct SequenceScratch {
    frames: Vec<f32>,
    extras: [Vec<f32>; 3],
    scores: Vec<f32>,
}

/// A sequence variant's subset query: its frames and totals.
type SubsetQuery = (Vec<SubsetFrame>, SubsetTotals);

/// The subset bounds of `windows` windows of clip `index` from window `first` (the smallest over
/// the variants).
fn sequence_window_bounds(
    table: &FeatureTable,
    index: usize,
    first: usize,
    windows: usize,
    subsets: &[SubsetQuery],
    options: &SearchOptions,
    scratch: &mut SequenceScratch,
) -> Result<Vec<f32>, SearchError> {
    let SequenceScratch {
        frames,
        extras,
        scores,
    } = scratch;
    let clip_frames = table.clips()[index].frame_count as usize;
    // The kernel reads whole blocks of windows, each the window's length.
    let end = (first + windows.div_ceil(kernel::SEQUENCE_BLOCK) * kernel::SEQUENCE_BLOCK)
        + options.window_frames as usize;
    let end = end.min(clip_frames + COLUMN_PAD_FRAMES);
    let columns = table.frame_columns(index, first..end, frames)?;
    kernel::frame_extras(
        &columns,
        clip_frames.saturating_sub(first).min(end - first),
        &options.weights.vectors,
        extras,
    );
    let [energy, centroid_x, centroid_z] = &*extras;
    let extras: FrameExtras<'_> = [energy, centroid_x, centroid_z];
    let mut bounds = vec![f32::INFINITY; windows];
    for (frames, totals) in subsets {
        kernel::subset_scores(
            &columns,
            &extras,
            windows,
            frames,
            totals,
            options.align,
            scores,
        );
        for (bound, &s) in bounds.iter_mut().zip(scores.iter()) {
            *bound = bound.min(s);
        }
    }
    Ok(bounds)
}

/// The windows of a sequence query.
struct SequenceSource<'a> {
    table: &'a FeatureTable,
    /// Per clip index: the subset bound of each window (empty for clips not searched).
    window_bounds: Vec<Vec<f32>>,
    /// The subset queries of all frames: the bound of an opened block's windows.
    whole_subsets: Vec<SubsetQuery>,
    variants: &'a [Variant],
    taper: &'a [f64],
    options: &'a SearchOptions,
}

impl WindowSource for SequenceSource<'_> {
    type Scratch = SequenceScratch;

    fn open(
        &self,
        block: &BlockSpan,
        scratch: &mut Self::Scratch,
        out: &mut Vec<f32>,
    ) -> Result<(), SearchError> {
        let first = block.first_window as usize;
        let windows = block.windows as usize;
        let whole = sequence_window_bounds(
            self.table,
            block.clip_index as usize,
            first,
            windows,
            &self.whole_subsets,
            self.options,
            scratch,
        )?;
        let coarse = &self.window_bounds[block.clip_index as usize][first..first + windows];
        out.clear();
        out.extend(coarse.iter().zip(&whole).map(|(&c, &w)| c.max(w)));
        Ok(())
    }

    fn exact(
        &self,
        block: &BlockSpan,
        offsets: &[u32],
        scratch: &mut Self::Scratch,
        out: &mut Vec<Candidate>,
    ) -> Result<(), SearchError> {
        let clip = &self.table.clips()[block.clip_index as usize];
        let first = block.first_window as usize;
        let span = first..first + block.windows as usize - 1 + self.options.window_frames as usize;
        let columns =
            self.table
                .frame_columns(block.clip_index as usize, span, &mut scratch.frames)?;
        // The sums of every window from the first to the last one asked for, in one pass.
        let (Some(&lo), Some(&hi)) = (offsets.iter().min(), offsets.iter().max()) else {
            return Ok(());
        };
        let (lo, count) = (lo as usize, (hi - lo) as usize + 1);
        let sums: Vec<Vec<WindowSums>> = self
            .variants
            .iter()
            .map(|v| {
                exact_sequence_sums(
                    &columns,
                    lo,
                    count,
                    &v.terms,
                    self.taper,
                    &self.options.weights,
                )
            })
            .collect();
        for &offset in offsets {
            let i = offset as usize - lo;
            out.push(best_candidate(
                self.variants,
                clip.clip_id,
                block.first_window + offset,
                self.variants
                    .iter()
                    .zip(&sums)
                    .map(|(v, s)| s[i].score(&v.totals, self.options.align)),
            ));
        }
        Ok(())
    }
}

/// The exact (`f64`) sums of a sequence query against the `count` windows from window `first` of
/// `columns`. Lanes run over windows, so the inner loops vectorise.
fn exact_sequence_sums(
    columns: &ClipColumns<'_>,
    first: usize,
    count: usize,
    terms: &[PostureTerms],
    taper: &[f64],
    weights: &SearchWeights,
) -> Vec<WindowSums> {
    let mut scan = ExactSequenceScan {
        columns,
        first,
        terms,
        taper,
        vector_weights: weights.vectors.map(f64::from),
        lanes: std::array::from_fn(|_| vec![0.0; count]),
    };
    pulp::Arch::new().dispatch(&mut scan);
    let [a, b, kappa, energy, gx, gz] = &scan.lanes;
    (0..count)
        .map(|i| WindowSums {
            kappa: kappa[i] + energy[i],
            a: a[i],
            b: b[i],
            centroid_xz: [gx[i], gz[i]],
        })
        .collect()
}

/// [`exact_sequence_sums`] as a `pulp` operation (see `kernel::QuantisedScan` for why not a
/// closure).
struct ExactSequenceScan<'a> {
    columns: &'a ClipColumns<'a>,
    first: usize,
    terms: &'a [PostureTerms],
    taper: &'a [f64],
    vector_weights: [f64; VECTOR_COUNT],
    /// Per window: a, b, the θ-free part without the energy, the energy, centroid x and z.
    lanes: [Vec<f64>; 6],
}

impl pulp::WithSimd for &mut ExactSequenceScan<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let [a, b, kappa, energy, gx, gz] = &mut self.lanes;
        let count = a.len();
        for (j, (terms, &tau)) in self.terms.iter().zip(self.taper).enumerate() {
            if tau == 0.0 {
                continue;
            }
            for d in 0..FEATURE_DIMS {
                let x = &self.columns[d][self.first + j..self.first + j + count];
                let (c, s, v) = (
                    f64::from(terms.cos[d]),
                    f64::from(terms.sin[d]),
                    f64::from(terms.vertical[d]),
                );
                for i in 0..count {
                    let x = f64::from(x[i]);
                    a[i] += c * x;
                    b[i] += s * x;
                    kappa[i] -= v * x;
                }
                if d < 3 * VECTOR_COUNT {
                    let w = tau * self.vector_weights[d / 3];
                    for i in 0..count {
                        let x = f64::from(x[i]);
                        energy[i] += w * x * x;
                    }
                    let centroid = match d % 3 {
                        0 => Some(&mut *gx),
                        2 => Some(&mut *gz),
                        _ => None,
                    };
                    if let Some(centroid) = centroid {
                        for i in 0..count {
                            centroid[i] += w * f64::from(x[i]);
                        }
                    }
                }
            }
        }
    }
}
