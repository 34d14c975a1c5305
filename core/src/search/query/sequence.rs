//! A sequence query: every window bounded below from the box means of its frames, an opened
//! block's windows by shorter boxes and then all their frames in `f32`, then exact scores of the
//! windows reached.
//!
//! # The box bound
//!
//! Cut the window into groups `G` of `L` consecutive frames that are whole boxes of the clip
//! ([`BoxTable`]); `ū`, `v̄` are a group's query and database means and `δu`, `δv` the
//! frames' deviations from them. For any rotation `R` (and shift `s`) the group's cross terms
//! split into means and deviations, and Cauchy–Schwarz bounds the deviations' part:
//!
//! ```text
//! Σ_j∈G [Σ_i 2 w_i u_ij·R v_ij + Σ_k ω_k m_kj·R n_kj] ≤ L [Σ_i 2 w_i ū_i·R v̄_i + Σ_k ω_k m̄_k·R n̄_k] + A_q A_w
//! ```
//!
//! with `A² = Σ_j∈G (Σ_i 2 w_i |δ·_ij|² + Σ_k ω_k |δ·_kj|²)` of the query and of the window (the
//! box's spread). So the group's score `Σ_j∈G f_j` is at least that of one "frame" of weight `L`
//! with the means (the exact energies `Σ_j Σ_i w_i |·|²` kept), less `A_q A_w`, and the window's
//! score at least `Σ_G τ_G (group score)` with `τ_G = min_j∈G τ_j`, aligned on its own: each
//! frame's term is at least 0 (at least `ω (1 − |m| max |n|)` for normals longer than 1, as for
//! the frame bound below), so the weight left over and the frames in no group add at least that.
//! That is the frame kernel run over box means, `N_f / L` boxes a window.
//!
//! Windows starting `r` frames before a box boundary share the query's grouping (`r` in
//! `0..L`), so each phase `r` is one kernel pass over consecutive boxes (over a run of clips at
//! once: most clips of a real archive are a few seconds long). Every window gets the
//! bound of [`COARSE_BOX_FRAMES`]; the windows of an opened block that of [`FINE_BOX_FRAMES`]
//! and, where that does not rule them out, that of all their frames in `f32`.

use std::sync::Arc;

use rayon::prelude::*;

use super::super::SearchError;
use super::super::best_first::{BlockSpan, PruningStats, WindowSource, best_first, push_blocks};
use super::super::bounds::{f32_down, f32_up};
use super::super::boxes::{BOX_CENTROID_X, BOX_CENTROID_Z, BOX_ENERGY, BOX_SPREAD, BoxTable};
pub(super) use super::super::boxes::{COARSE_BOX_FRAMES, FINE_BOX_FRAMES};
use super::super::kernel::{self, FrameExtras, SubsetFrame, SubsetTotals};
use super::super::layout::BLOCK_WINDOWS;
use super::super::score::{Align, PostureTerms, SearchWeights, WindowSums};
use super::super::table::{COLUMN_PAD_FRAMES, ClipColumns, FeatureTable};
use super::super::topk::Candidate;
use super::super::windows::WindowCache;
use super::{SearchOptions, Variant, best_candidate, eligible_clips};
use crate::motion::features::{FEATURE_DIMS, PostureFeatures, VECTOR_COUNT};

/// What bounds the rounding of the `f32` kernels: the table's longest normal and the largest
/// length of a window's five vectors (stacked), and for boxes the largest spread.
#[derive(Clone, Copy, Debug)]
pub(super) struct Norms {
    max_normal: f64,
    vector_max: f64,
    spread_max: f64,
}

impl Norms {
    fn new(table: &FeatureTable, spread_max: f64) -> Self {
        let vector_max = table.ranges()[..3 * VECTOR_COUNT]
            .iter()
            .map(|[lo, hi]| f64::from(lo.abs().max(hi.abs())).powi(2))
            .sum::<f64>()
            .sqrt();
        Self {
            max_normal: f64::from(table.max_normal_norm()),
            vector_max,
            spread_max,
        }
    }
}

/// The largest value one query posture's term of weight 1 can take (for rounding margins).
fn term_magnitude(p: &PostureFeatures, weights: &SearchWeights, norms: &Norms) -> f64 {
    let vectors: f64 = p
        .vectors
        .iter()
        .zip(weights.vectors)
        .map(|(u, w)| f64::from(w) * (f64::from(u.length()) + norms.vector_max).powi(2))
        .sum();
    let normals: f64 = p
        .normals
        .iter()
        .zip(weights.normals)
        .map(|(m, w)| f64::from(w) * (1.0 + f64::from(m.length()) * norms.max_normal))
        .sum();
    2.0 * (vectors + normals)
}

/// How far below 0 query frame `j`'s term can go: `Σ_k ω_k min(0, 1 − |m_kj| max |n|)`.
fn frame_floor(p: &PostureFeatures, weights: &SearchWeights, norms: &Norms) -> f64 {
    p.normals
        .iter()
        .zip(weights.normals)
        .map(|(m, w)| f64::from(w) * (1.0 - f64::from(m.length()) * norms.max_normal).min(0.0))
        .sum()
}

/// The `f32` kernel's frame of query terms `t` at database offset `offset`.
fn kernel_frame(t: &PostureTerms, offset: usize, taper: f64, spread: f32) -> SubsetFrame {
    SubsetFrame {
        offset,
        slot: std::array::from_fn(|slot| {
            let (x, y, z) = (3 * slot, 3 * slot + 1, 3 * slot + 2);
            [t.cos[x], t.cos[z], t.sin[x], t.sin[z], t.vertical[y]]
        }),
        taper: taper as f32,
        spread,
    }
}

/// A query whose kernel score bounds the window scores below: its frames and its totals, with
/// `constant` its query constant in `f64` before the rounding margin, `magnitude` the size of
/// what the kernel adds up and `roundings` how many roundings of that size it may make.
struct KernelQuery {
    frames: Vec<SubsetFrame>,
    constant: f64,
    centroid_xz: [f64; 2],
    taper_total: f64,
    magnitude: f64,
    roundings: f64,
}

impl KernelQuery {
    fn new() -> Self {
        Self {
            frames: Vec::new(),
            constant: 0.0,
            centroid_xz: [0.0; 2],
            taper_total: 0.0,
            magnitude: 0.0,
            roundings: 64.0,
        }
    }

    /// Adds a kernel frame of terms `t` (weight `taper`).
    fn push(&mut self, t: &PostureTerms, offset: usize, taper: f64, spread: f32) {
        self.frames.push(kernel_frame(t, offset, taper, spread));
        self.constant += t.constant;
        self.centroid_xz[0] += t.centroid_xz[0];
        self.centroid_xz[1] += t.centroid_xz[1];
        self.taper_total += taper;
    }

    /// The kernel's query, its constant lowered by the worst rounding.
    fn finish(self, weights: &SearchWeights) -> SubsetQuery {
        let margin = self.roundings * f64::from(f32::EPSILON) * 0.5 * self.magnitude;
        // With no frame there is nothing to align; the bound is the constant.
        let inv_vector_total = if self.taper_total > 0.0 {
            (1.0 / (self.taper_total * weights.vector_total())) as f32
        } else {
            0.0
        };
        let totals = SubsetTotals {
            constant: f32_down(self.constant - margin),
            centroid: self.centroid_xz.map(|c| c as f32),
            inv_vector_total,
        };
        (self.frames, totals)
    }
}

/// The frame query of a sequence variant: all its frames, so its kernel score is the window's
/// score in `f32`, lowered by the worst rounding (each sum has at most 16 roundings per frame,
/// plus the final steps).
fn frame_bound(
    variant: &Variant,
    taper: &[f64],
    weights: &SearchWeights,
    norms: &Norms,
) -> SubsetQuery {
    let mut query = KernelQuery::new();
    for (j, &tau) in taper.iter().enumerate().filter(|(_, tau)| **tau > 0.0) {
        query.push(&variant.terms[j], j, tau, 0.0);
        query.magnitude += tau * term_magnitude(&variant.postures[j], weights, norms);
        query.roundings += 16.0;
    }
    query.finish(weights)
}

/// The box query of a sequence variant for windows whose first whole box starts `phase` frames
/// in (see the module docs): kernel frame `g` is the group of query frames
/// `phase + g L .. phase + (g + 1) L`, compared with the window's `g`-th whole box.
fn box_bound(
    variant: &Variant,
    taper: &[f64],
    weights: &SearchWeights,
    norms: &Norms,
    box_frames: usize,
    phase: usize,
) -> SubsetQuery {
    let mut query = KernelQuery::new();
    let mut covered = vec![0.0; taper.len()];
    let groups = (taper.len().saturating_sub(phase)) / box_frames;
    for g in 0..groups {
        let frames = phase + g * box_frames..phase + (g + 1) * box_frames;
        let tau = taper[frames.clone()]
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        if tau <= 0.0 {
            continue;
        }
        let postures = &variant.postures[frames.clone()];
        let mut mean = [0.0f64; FEATURE_DIMS];
        for p in postures {
            for (m, x) in mean.iter_mut().zip(p.to_array()) {
                *m += f64::from(x);
            }
        }
        mean = mean.map(|m| m / box_frames as f64);
        // The query's deviations: `Σ_j Σ_i w_i |δu_ij|²` and the spread `A_q`.
        let (mut vector_deviation, mut spread) = (0.0, 0.0);
        for p in postures {
            for (d, (x, m)) in p.to_array().into_iter().zip(mean).enumerate() {
                let delta = f64::from(x) - m;
                let slot = d / 3;
                if slot < VECTOR_COUNT {
                    let w = f64::from(weights.vectors[slot]);
                    vector_deviation += w * delta * delta;
                    spread += 2.0 * w * delta * delta;
                } else {
                    spread += f64::from(weights.normals[slot - VECTOR_COUNT]) * delta * delta;
                }
            }
        }
        let mean_posture = PostureFeatures::from_array(&mean.map(|m| m as f32));
        let weight = tau * box_frames as f64;
        let terms = PostureTerms::new(&mean_posture, weights, weight);
        let spread = f64::from(f32_up(spread.sqrt()));
        query.push(&terms, g, weight, f32_down(-tau * spread));
        query.constant += tau * vector_deviation;
        query.magnitude += weight * term_magnitude(&mean_posture, weights, norms)
            + 2.0 * tau * spread * norms.spread_max;
        // The means are rounded to `f32` too, and the database boxes were.
        query.roundings += 20.0;
        for c in &mut covered[frames] {
            *c = tau;
        }
    }
    for (j, &tau) in taper.iter().enumerate() {
        query.constant += (tau - covered[j]) * frame_floor(&variant.postures[j], weights, norms);
    }
    query.finish(weights)
}

/// A sequence: a bound for every window from the coarse box means, then exact scores of the
/// windows reached (see [`super::best_first`]).
pub(super) fn search_sequence(
    table: &FeatureTable,
    windows: &WindowCache,
    variants: &[Variant],
    options: &SearchOptions,
) -> Result<(Vec<Candidate>, PruningStats), SearchError> {
    let taper = options.sequence_taper().weights();
    let clips = eligible_clips(table, options);
    let coarse = BoxQueries::new(
        table,
        windows.box_table(table, &options.weights, COARSE_BOX_FRAMES)?,
        variants,
        options,
    );
    let clip_bounds = coarse.clip_bounds(&clips, options.align);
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
    let source = SequenceWindows {
        table,
        window_bounds,
        fine: BoxQueries::new(
            table,
            windows.box_table(table, &options.weights, FINE_BOX_FRAMES)?,
            variants,
            options,
        ),
        whole_subsets: frame_queries(table, variants, options),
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

/// The box queries of every variant and phase over one box table.
pub(super) struct BoxQueries {
    boxes: Arc<BoxTable>,
    /// Per variant, per phase.
    phases: Vec<Vec<SubsetQuery>>,
}

impl BoxQueries {
    pub(super) fn new(
        table: &FeatureTable,
        boxes: Arc<BoxTable>,
        variants: &[Variant],
        options: &SearchOptions,
    ) -> Self {
        let taper = options.sequence_taper().weights();
        let norms = Norms::new(table, boxes.spread_max());
        let box_frames = boxes.box_frames();
        let phases = variants
            .iter()
            .map(|v| {
                (0..box_frames)
                    .map(|phase| box_bound(v, &taper, &options.weights, &norms, box_frames, phase))
                    .collect()
            })
            .collect();
        Self { boxes, phases }
    }

    /// The box bounds of clip `index`'s windows `windows` (the smallest over the variants).
    pub(super) fn bounds(
        &self,
        index: usize,
        windows: std::ops::Range<usize>,
        align: Align,
        scores: &mut Vec<f32>,
    ) -> Vec<f32> {
        let box_frames = self.boxes.box_frames();
        let mut bounds = vec![f32::INFINITY; windows.len()];
        for variant in &self.phases {
            for (phase, (frames, totals)) in variant.iter().enumerate() {
                // Windows `t = b L − phase` from the first at or after `windows.start`.
                let first_box = (windows.start + phase).div_ceil(box_frames);
                let first_window = first_box * box_frames - phase;
                if first_window >= windows.end {
                    continue;
                }
                let count = (windows.end - 1 - first_window) / box_frames + 1;
                let columns = self.boxes.clip_columns(index, first_box);
                let extras = FrameExtras {
                    energy: columns[BOX_ENERGY],
                    centroid: [columns[BOX_CENTROID_X], columns[BOX_CENTROID_Z]],
                    spread: Some(columns[BOX_SPREAD]),
                };
                let features: [&[f32]; FEATURE_DIMS] = std::array::from_fn(|d| columns[d]);
                kernel::subset_scores(&features, &extras, count, frames, totals, align, scores);
                for (i, &s) in scores.iter().enumerate() {
                    let t = first_window + i * box_frames - windows.start;
                    bounds[t] = bounds[t].min(s);
                }
            }
        }
        bounds
    }

    /// The box bounds of every window of each of `clips` (`(index, windows)`, in table order),
    /// the smallest over the variants.
    pub(super) fn clip_bounds(&self, clips: &[(usize, usize)], align: Align) -> Vec<Vec<f32>> {
        box_runs(clips, &self.boxes)
            .par_iter()
            .map_init(Vec::new, |scores, run| self.run_bounds(run, align, scores))
            .collect::<Vec<_>>()
            .into_iter()
            .flatten()
            .collect()
    }

    /// The box bounds of every window of a run of clips that follow one another in the box table
    /// (`(index, windows)`, see [`box_runs`]), the smallest over the variants: one kernel pass per
    /// variant and phase over all the run's boxes, since most clips of a real archive are a few
    /// seconds long and alone would fill a fraction of one lane block per pass.
    fn run_bounds(
        &self,
        run: &[(usize, usize)],
        align: Align,
        scores: &mut Vec<f32>,
    ) -> Vec<Vec<f32>> {
        let box_frames = self.boxes.box_frames();
        let (first_clip, last_clip) = (run[0].0, run[run.len() - 1].0);
        let start = self.boxes.clip_first_box(first_clip);
        let boxes = self.boxes.clip_first_box(last_clip + 1) - start;
        let columns = self.boxes.clip_columns(first_clip, 0);
        let extras = FrameExtras {
            energy: columns[BOX_ENERGY],
            centroid: [columns[BOX_CENTROID_X], columns[BOX_CENTROID_Z]],
            spread: Some(columns[BOX_SPREAD]),
        };
        let features: [&[f32]; FEATURE_DIMS] = std::array::from_fn(|d| columns[d]);
        let mut bounds: Vec<Vec<f32>> = run
            .iter()
            .map(|&(_, windows)| vec![f32::INFINITY; windows])
            .collect();
        for variant in &self.phases {
            for (phase, (frames, totals)) in variant.iter().enumerate() {
                // Windows `t = b L − phase`, from the first with `b L ≥ phase`; score `p` is of
                // the windows whose first whole box is the run's box `p`.
                let first_box = phase.div_ceil(box_frames);
                let first_window = first_box * box_frames - phase;
                let positions = |index: usize, windows: usize| {
                    let first = self.boxes.clip_first_box(index) - start + first_box;
                    first..first + windows.saturating_sub(first_window).div_ceil(box_frames)
                };
                let count = run
                    .iter()
                    .map(|&(index, windows)| positions(index, windows).end)
                    .max()
                    .unwrap_or(0);
                // A window's boxes lie in its clip, so the kernel reads inside the run (a query
                // too short for a whole box reads nothing, and its windows may start in a
                // clip's tail past the last box).
                debug_assert!(
                    frames.is_empty()
                        || count + frames.iter().map(|f| f.offset).max().unwrap_or(0) <= boxes
                );
                kernel::subset_scores(&features, &extras, count, frames, totals, align, scores);
                for (&(index, windows), bounds) in run.iter().zip(&mut bounds) {
                    let positions = positions(index, windows);
                    for (t, &s) in (first_window..windows)
                        .step_by(box_frames)
                        .zip(&scores[positions])
                    {
                        bounds[t] = bounds[t].min(s);
                    }
                }
            }
        }
        bounds
    }
}

/// Boxes of one coarse kernel pass, about: a few thousand windows keep the lanes full and the
/// pass's columns in the core's cache.
const RUN_BOXES: usize = 2048;

/// The clips (`(index, windows)`, in table order) cut into runs of clips that follow one another
/// in the box table, each up to about [`RUN_BOXES`] boxes.
fn box_runs<'a>(clips: &'a [(usize, usize)], boxes: &BoxTable) -> Vec<&'a [(usize, usize)]> {
    let mut runs = Vec::new();
    let mut start = 0;
    for i in 1..=clips.len() {
        let ends = i == clips.len()
            || clips[i].0 != clips[i - 1].0 + 1
            || boxes.clip_first_box(clips[i].0) - boxes.clip_first_box(clips[start].0) >= RUN_BOXES;
        if ends {
            runs.push(&clips[start..i]);
            start = i;
        }
    }
    runs
}

/// The frame query of each variant (all its frames).
pub(super) fn frame_queries(
    table: &FeatureTable,
    variants: &[Variant],
    options: &SearchOptions,
) -> Vec<SubsetQuery> {
    let taper = options.sequence_taper().weights();
    let norms = Norms::new(table, 0.0);
    variants
        .iter()
        .map(|v| frame_bound(v, &taper, &options.weights, &norms))
        .collect()
}

/// The frame bounds of every window of each of `clips` (index, windows), in that order.
#[cfg(test)]
pub(super) fn frame_bounds(
    table: &FeatureTable,
    clips: &[(usize, usize)],
    subsets: &[SubsetQuery],
    options: &SearchOptions,
) -> Result<Vec<Vec<f32>>, SearchError> {
    clips
        .iter()
        .map(|&(index, windows)| {
            let mut scratch = SequenceScratch::default();
            sequence_window_bounds(table, index, 0, windows, subsets, options, &mut scratch)
        })
        .collect()
}

/// Buffers of one worker of the frame bound pass.
#[derive(Default)]
struct SequenceScratch {
    frames: Vec<f32>,
    extras: [Vec<f32>; 3],
    scores: Vec<f32>,
}

/// A sequence variant's kernel query: its frames and totals.
pub(super) type SubsetQuery = (Vec<SubsetFrame>, SubsetTotals);

/// The frame bounds of `windows` windows of clip `index` from window `first` (the smallest over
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
    let extras = FrameExtras {
        energy,
        centroid: [centroid_x, centroid_z],
        spread: None,
    };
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
struct SequenceWindows<'a> {
    table: &'a FeatureTable,
    /// The fine box bounds of an opened block's windows.
    fine: BoxQueries,
    /// Per clip index: the subset bound of each window (empty for clips not searched).
    window_bounds: Vec<Vec<f32>>,
    /// The subset queries of all frames: the bound of an opened block's windows.
    whole_subsets: Vec<SubsetQuery>,
    variants: &'a [Variant],
    taper: &'a [f64],
    options: &'a SearchOptions,
}

impl WindowSource for SequenceWindows<'_> {
    type Scratch = SequenceScratch;
    const MIN_BLOCKS_PER_WORKER: usize = 4;

    fn open(
        &self,
        block: &BlockSpan,
        threshold: f64,
        scratch: &mut Self::Scratch,
        out: &mut Vec<f32>,
    ) -> Result<(), SearchError> {
        let index = block.clip_index as usize;
        let first = block.first_window as usize;
        let windows = block.windows as usize;
        let fine = self.fine.bounds(
            index,
            first..first + windows,
            self.options.align,
            &mut scratch.scores,
        );
        let coarse = &self.window_bounds[index][first..first + windows];
        out.clear();
        out.extend(coarse.iter().zip(&fine).map(|(&c, &f)| c.max(f)));
        // All the frames (ten times the fine boxes' work) only where the boxes leave the window
        // in reach of the k-th score.
        let reached = |o: &usize| f64::from(out[*o]) <= threshold;
        let (Some(lo), Some(hi)) = ((0..windows).find(reached), (0..windows).rfind(reached)) else {
            return Ok(());
        };
        let whole = sequence_window_bounds(
            self.table,
            index,
            first + lo,
            hi - lo + 1,
            &self.whole_subsets,
            self.options,
            scratch,
        )?;
        for (bound, &w) in out[lo..=hi].iter_mut().zip(&whole) {
            *bound = bound.max(w);
        }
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
        // The sums of each run of windows asked for in one pass (offsets rise): a pass has lanes
        // over windows, so a few windows not asked for inside a run cost less than a new pass,
        // while the windows between scattered ones (most of a block) are not worth scoring.
        let mut rest = offsets;
        while let Some(&lo) = rest.first() {
            let run = rest
                .windows(2)
                .position(|w| w[1] - w[0] > EXACT_RUN_GAP)
                .map_or(rest.len(), |p| p + 1);
            let (taken, left) = rest.split_at(run);
            rest = left;
            let (lo, count) = (lo as usize, (taken[run - 1] as usize) - lo as usize + 1);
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
            for &offset in taken {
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
        }
        Ok(())
    }
}

/// The largest step between two windows scored exactly in one pass.
const EXACT_RUN_GAP: u32 = 4;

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

#[cfg(test)]
mod tests {
    use rand::SeedableRng as _;
    use rand::rngs::StdRng;

    use super::super::super::tests::random_database;
    use super::super::{Mirror, Query, query_variants};
    use super::*;
    use crate::motion::Category;

    /// The coarse pass scores runs of clips in one kernel pass each; every window's bound must be
    /// the one its clip gets alone, whatever the runs (gaps where a category is left out, runs cut
    /// at [`RUN_BOXES`]).
    #[test]
    fn bounds_over_runs_of_clips_equal_each_clips_own() {
        let mut rng = StdRng::seed_from_u64(7);
        let db = random_database(&mut rng, 300);
        let mut runs_seen = 0;
        for (round, align) in [Align::Off, Align::Yaw, Align::YawShift]
            .into_iter()
            .enumerate()
        {
            let options = SearchOptions {
                mirror: Mirror::Both,
                align,
                categories: if round == 1 {
                    vec![Category::Ballet, Category::Modern]
                } else {
                    Vec::new()
                },
                ..SearchOptions::default()
            };
            let n = options.window_frames as usize;
            let stretch = db.clips.iter().find(|c| c.frames.len() >= n + 5).unwrap();
            let query = Query::Sequence(stretch.frames[5..5 + n].to_vec());
            let variants = query_variants(&query, &options).unwrap();
            let clips = eligible_clips(&db.table, &options);
            for box_frames in [COARSE_BOX_FRAMES, FINE_BOX_FRAMES] {
                let boxes = db
                    .windows
                    .box_table(&db.table, &options.weights, box_frames)
                    .unwrap();
                runs_seen += box_runs(&clips, &boxes).len();
                let queries = BoxQueries::new(&db.table, boxes, &variants, &options);
                let together = queries.clip_bounds(&clips, align);
                assert_eq!(together.len(), clips.len());
                let mut scores = Vec::new();
                for (&(index, windows), together) in clips.iter().zip(&together) {
                    let alone = queries.bounds(index, 0..windows, align, &mut scores);
                    assert!(alone.iter().all(|b| b.is_finite()));
                    assert_eq!(
                        together.iter().map(|b| b.to_bits()).collect::<Vec<_>>(),
                        alone.iter().map(|b| b.to_bits()).collect::<Vec<_>>(),
                        "clip {index}, {box_frames}-frame boxes, {align:?}"
                    );
                }
            }
        }
        // Several runs per pass: cut by length and, with a category left out, by gaps.
        assert!(runs_seen > 12, "{runs_seen} runs");
    }
}
