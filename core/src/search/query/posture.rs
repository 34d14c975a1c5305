//! A single-posture query: block bounds from the yaw-invariant summaries of the window table, then
//! the quantised scores of the blocks reached, then exact scores of the windows reached.

use std::borrow::Cow;

use super::super::SearchError;
use super::super::best_first::{BlockSpan, PruningStats, WindowSource, best_first};
use super::super::bounds::{PostureProbe, f32_down};
use super::super::kernel::FoldedTerms;
use super::super::layout::{ENERGY_DIM, WINDOW_DIMS};
use super::super::score::{PostureTerms, SearchWeights, WindowSums};
use super::super::table::{ClipColumns, FeatureTable};
use super::super::topk::Candidate;
use super::super::windows::{WindowCache, WindowTable};
use super::{SearchOptions, Variant, best_candidate, eligible_clips};
use crate::motion::features::{FEATURE_DIMS, VECTOR_COUNT};

/// Every block's lower bound of a single-posture query (the smallest over the variants), from
/// the yaw-invariant block summaries.
pub(super) fn posture_block_bounds(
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
pub(super) fn search_posture(
    table: &FeatureTable,
    windows: &WindowCache,
    variants: &[Variant],
    options: &SearchOptions,
) -> Result<(Vec<Candidate>, PruningStats), SearchError> {
    let windows_table = windows.window_table(table, options.posture_taper(), &options.weights)?;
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
    let source = PostureWindows {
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
struct PostureWindows<'a> {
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

impl WindowSource for PostureWindows<'_> {
    type Scratch = (Vec<f32>, Vec<f32>);
    const MIN_BLOCKS_PER_WORKER: usize = 256;

    fn open(
        &self,
        block: &BlockSpan,
        _: f64,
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

    /// A quantised score lies within the quantisation error of the exact one, and the bound is
    /// that error below the quantised score.
    fn bound_width(&self) -> Option<f64> {
        Some(2.0 * self.quantised_error)
    }

    fn exact(
        &self,
        block: &BlockSpan,
        offsets: &[u32],
        (_, frames): &mut Self::Scratch,
        out: &mut Vec<Candidate>,
    ) -> Result<(), SearchError> {
        let clip = &self.table.clips()[block.clip_index as usize];
        let (Some(&first_offset), Some(&last_offset)) = (offsets.first(), offsets.last()) else {
            return Ok(());
        };
        // Only the frames of the windows asked for (offsets rise): the rest of a large table's
        // block would be read from its column file for nothing.
        let first = (block.first_window + first_offset) as usize;
        let span = first
            ..(block.first_window + last_offset) as usize + self.options.window_frames as usize;
        let columns = self
            .table
            .frame_columns(block.clip_index as usize, span, frames)?;
        let weights = &self.options.weights;
        for &offset in offsets {
            let t = (offset - first_offset) as usize;
            let values = exact_window_values(&columns, t, &self.taper, weights);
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
