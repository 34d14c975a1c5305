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

mod box_bound;
mod kernel_query;

use super::super::SearchError;
use super::super::best_first::{BlockSpan, PruningStats, WindowSource, best_first, push_blocks};
use super::super::boxes::{COARSE_BOX_FRAMES, FINE_BOX_FRAMES};
use super::super::kernel::{self, FrameExtras};
use super::super::layout::BLOCK_WINDOWS;
use super::super::score::{PostureTerms, SearchWeights, WindowSums};
use super::super::table::{COLUMN_PAD_FRAMES, ClipColumns, FeatureTable};
use super::super::topk::Candidate;
use super::super::windows::WindowCache;
use super::{SearchOptions, Variant, best_candidate, eligible_clips};
use crate::motion::features::{FEATURE_DIMS, VECTOR_COUNT};
pub(super) use box_bound::BoxQueries;
pub(super) use kernel_query::SubsetQuery;
use kernel_query::{KernelQuery, Norms, term_magnitude};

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
