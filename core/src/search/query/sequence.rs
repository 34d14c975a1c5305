//! A sequence query: every window bounded below by the score of a few of its heaviest frames, an
//! opened block's windows by all their frames in `f32`, then exact scores of the windows reached.

use rayon::prelude::*;

use super::super::SearchError;
use super::super::best_first::{BlockSpan, PruningStats, WindowSource, best_first, push_blocks};
use super::super::bounds::f32_down;
use super::super::kernel::{self, FrameExtras, SubsetFrame, SubsetTotals};
use super::super::layout::BLOCK_WINDOWS;
use super::super::score::{PostureTerms, SearchWeights, WindowSums};
use super::super::table::{COLUMN_PAD_FRAMES, ClipColumns, FeatureTable};
use super::super::topk::Candidate;
use super::{SearchOptions, Variant, best_candidate, eligible_clips};
use crate::motion::features::{FEATURE_DIMS, VECTOR_COUNT};

/// Query frames whose partial score bounds a sequence window's score: the largest taper weights.
/// More frames bound tighter and cost more per window (all windows get this bound). Windows of an
/// opened block then get the bound of all the frames, in `f32`: on real dance, without
/// near-copies of the query in the table, the first bound alone leaves most windows in reach of
/// the k-th score.
pub(super) const SEQUENCE_BOUND_FRAMES: usize = 10;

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
pub(super) fn search_sequence(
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
    let source = SequenceWindows {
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
pub(super) fn sequence_bounds(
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
pub(super) fn subset_queries(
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

/// Buffers of one worker of the sequence bound pass.
#[derive(Default)]
struct SequenceScratch {
    frames: Vec<f32>,
    extras: [Vec<f32>; 3],
    scores: Vec<f32>,
}

/// A sequence variant's subset query: its frames and totals.
pub(super) type SubsetQuery = (Vec<SubsetFrame>, SubsetTotals);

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
struct SequenceWindows<'a> {
    table: &'a FeatureTable,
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
