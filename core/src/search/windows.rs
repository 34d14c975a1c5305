//! Taper-weighted window features and their 16-bit quantised table.
//!
//! For a single-posture query the query is the same at every frame of a window, so every linear
//! part of the window's score is the query's coefficients times the taper-weighted mean of the
//! window's features, `F̄_t = Σ_j τ_j f_{t+j}`, and the only non-linear database term,
//! `Σ_j τ_j Σ_i w_i |v_i|²`, is a per-window number too. These [`WINDOW_DIMS`] values per window
//! do not depend on the query, so [`WindowTable`] computes them once per window length and vector
//! weights, and a query is one pass of dot products over them: no per-query windowing at all.
//!
//! The table stores them as `u16` over each dimension's range (about 2·10⁻⁵ body heights a step),
//! half the bytes of `f32`. Quantisation moves a score by at most a bound computed per query
//! ([`WindowTable::score_error_bound`]); the query re-ranks the clips that could hold a top-k
//! window with exact `f64` features, so the result is exactly that of the unquantised scores.

use std::sync::Arc;

use parking_lot::Mutex;

use super::SearchError;
use super::best_first::BlockSpan;
use super::bounds::{BlockSummaries, summarise_clip};
use super::boxes::BoxTable;
use super::huge_pages::HugeBuffer;
use super::kernel::{self, FoldedTerms};
use super::layout::{BLOCK_WINDOWS, ENERGY_DIM, WINDOW_DIMS};
use super::score::{Align, PostureTerms, QueryTotals, SearchWeights, Taper};
use super::table::{ClipColumns, FeatureTable};
use crate::motion::features::{FEATURE_DIMS, VECTOR_COUNT};

/// Codes per block.
const BLOCK_CODES: usize = WINDOW_DIMS * BLOCK_WINDOWS;

/// The number of windows of `window_frames` in a clip of `frame_count` frames (0 if shorter).
pub fn window_count(frame_count: u32, window_frames: u32) -> u32 {
    (frame_count + 1).saturating_sub(window_frames)
}

/// Exact (`f64`) window features of one clip, dimension-major: `out[d * windows + t]`, with the
/// taper's weights.
///
/// The taper is the convolution of two boxes, so each window sum is two differences of running
/// sums (all dimensions advance together, which keeps the additions independent).
pub(crate) fn window_features(
    columns: &ClipColumns<'_>,
    frame_count: usize,
    taper: Taper,
    weights: &SearchWeights,
    scratch: &mut Vec<[f64; WINDOW_DIMS]>,
    out: &mut Vec<f64>,
) {
    let windows = window_count(frame_count as u32, taper.window_frames) as usize;
    out.clear();
    out.resize(WINDOW_DIMS * windows, 0.0);
    if windows == 0 {
        return;
    }
    let (first_box, second_box) = taper.boxes();
    let offset = taper.offset();
    let norm = 1.0 / (first_box * second_box) as f64;
    // prefix[i] = Σ_{f < i} x_f; then box[u] = prefix[u + a] − prefix[u] and the window sum is
    // Σ_{p < b} box[t + p], again a difference of running sums of `box`.
    scratch.clear();
    scratch.resize(frame_count + 1, [0.0; WINDOW_DIMS]);
    let mut running = [0.0f64; WINDOW_DIMS];
    let vector_weights = weights.vectors.map(f64::from);
    for f in 0..frame_count {
        let mut energy = 0.0;
        for d in 0..FEATURE_DIMS {
            let x = f64::from(columns[d][f]);
            running[d] += x;
            if d < 3 * VECTOR_COUNT {
                energy += vector_weights[d / 3] * x * x;
            }
        }
        running[ENERGY_DIM] += energy;
        scratch[f + 1] = running;
    }
    let boxes = frame_count + 1 - first_box;
    // In place: scratch[u] becomes the running sum of box values before u.
    let mut box_running = [0.0f64; WINDOW_DIMS];
    let mut previous = scratch[0];
    for u in 0..boxes {
        let ahead = scratch[u + first_box];
        let start = previous;
        previous = scratch[u + 1];
        scratch[u] = box_running;
        for d in 0..WINDOW_DIMS {
            box_running[d] += ahead[d] - start[d];
        }
    }
    scratch[boxes] = box_running;
    for t in 0..windows {
        let (hi, lo) = (scratch[t + offset + second_box], scratch[t + offset]);
        for d in 0..WINDOW_DIMS {
            out[d * windows + t] = (hi[d] - lo[d]) * norm;
        }
    }
}

/// The quantised per-window features of a [`FeatureTable`] for one window length and vector
/// weights.
pub struct WindowTable {
    taper: Taper,
    vector_weights: [f32; VECTOR_COUNT],
    window_count: usize,
    /// Block-major, as the search reads them: block `b`'s codes of dimension `d` for its
    /// windows `w < BLOCK_WINDOWS` at `codes[b * BLOCK_CODES + d * BLOCK_WINDOWS + w]` (zero past
    /// a short last block).
    codes: HugeBuffer<u16>,
    offset: [f64; WINDOW_DIMS],
    step: [f64; WINDOW_DIMS],
    /// Largest |value| of each dimension.
    max_abs: [f64; WINDOW_DIMS],
    /// Yaw-invariant bounds per block of windows ([`super::bounds`]).
    summaries: BlockSummaries,
}

impl std::fmt::Debug for WindowTable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WindowTable")
            .field("taper", &self.taper)
            .field("window_count", &self.window_count)
            .finish_non_exhaustive()
    }
}

/// Clips processed per parallel batch while building (bounds the memory held at once).
const BUILD_BATCH_CLIPS: usize = 256;

impl WindowTable {
    /// Computes and quantises the window features of every clip.
    pub(crate) fn build(
        table: &FeatureTable,
        taper: Taper,
        weights: &SearchWeights,
    ) -> Result<Self, SearchError> {
        use rayon::prelude::*;
        let window_frames = taper.window_frames;
        if window_frames == 0 {
            return Err(SearchError::BadOption(
                "window length must be at least 1 frame".to_owned(),
            ));
        }
        let clips = table.clips();
        let clip_windows: Vec<usize> = clips
            .iter()
            .map(|c| window_count(c.frame_count, window_frames) as usize)
            .collect();
        let window_total = clip_windows.iter().sum();
        // Block numbers of each clip's first block.
        let mut clip_first_block = Vec::with_capacity(clips.len());
        let mut block_total = 0usize;
        for &windows in &clip_windows {
            clip_first_block.push(block_total);
            block_total += windows.div_ceil(BLOCK_WINDOWS);
        }
        // Window means are convex combinations of frames, so each frame range holds them; the
        // energy lies between 0 and Σ w_i max |v_i|².
        let mut offset = [0.0; WINDOW_DIMS];
        let mut step = [0.0; WINDOW_DIMS];
        let mut max_abs = [0.0; WINDOW_DIMS];
        let mut energy_max = 0.0;
        for (d, &[lo, hi]) in table.ranges().iter().enumerate() {
            let (lo, hi) = (f64::from(lo), f64::from(hi));
            offset[d] = lo;
            step[d] = (hi - lo) / f64::from(u16::MAX);
            max_abs[d] = lo.abs().max(hi.abs());
            if d < 3 * VECTOR_COUNT {
                energy_max += f64::from(weights.vectors[d / 3]) * max_abs[d] * max_abs[d];
            }
        }
        offset[ENERGY_DIM] = 0.0;
        step[ENERGY_DIM] = energy_max / f64::from(u16::MAX);
        max_abs[ENERGY_DIM] = energy_max;

        let mut codes = HugeBuffer::zeroed(block_total * BLOCK_CODES);
        let mut summaries = Vec::with_capacity(clips.len());
        let mut batch_start = 0;
        while batch_start < clips.len() {
            let batch_end = (batch_start + BUILD_BATCH_CLIPS).min(clips.len());
            let blocks: Vec<(Vec<u16>, _)> = (batch_start..batch_end)
                .into_par_iter()
                .map_init(
                    || (Vec::new(), Vec::new(), Vec::new()),
                    |(frames, prefix, features), index| {
                        let columns = table.clip_columns(index, frames)?;
                        let n = clips[index].frame_count as usize;
                        window_features(&columns, n, taper, weights, prefix, features);
                        let windows = features.len() / WINDOW_DIMS;
                        Ok((
                            quantise(features, &offset, &step),
                            summarise_clip(features, windows, weights),
                        ))
                    },
                )
                .collect::<Result<_, SearchError>>()?;
            for (index, (clip_codes, summary)) in (batch_start..batch_end).zip(blocks) {
                summaries.push(summary);
                let windows = clip_windows[index];
                for (j, first) in (0..windows).step_by(BLOCK_WINDOWS).enumerate() {
                    let n = (windows - first).min(BLOCK_WINDOWS);
                    let block = &mut codes[(clip_first_block[index] + j) * BLOCK_CODES..];
                    for d in 0..WINDOW_DIMS {
                        block[d * BLOCK_WINDOWS..d * BLOCK_WINDOWS + n].copy_from_slice(
                            &clip_codes[d * windows + first..d * windows + first + n],
                        );
                    }
                }
            }
            batch_start = batch_end;
        }
        let summaries = BlockSummaries::from_clips(&summaries, &clip_windows);
        Ok(Self {
            summaries,
            taper,
            vector_weights: weights.vectors,
            window_count: window_total,
            codes,
            offset,
            step,
            max_abs,
        })
    }

    /// Whether this table serves queries with this taper and weights.
    pub(crate) fn matches(&self, taper: Taper, weights: &SearchWeights) -> bool {
        self.taper == taper
            && self
                .vector_weights
                .iter()
                .zip(weights.vectors)
                .all(|(a, b)| a.to_bits() == b.to_bits())
    }

    /// The window length and taper.
    pub fn taper(&self) -> Taper {
        self.taper
    }

    /// Windows over all clips.
    pub fn window_count(&self) -> usize {
        self.window_count
    }

    /// Bytes of quantised features a full scan reads.
    pub fn scan_bytes(&self) -> usize {
        self.codes.len() * std::mem::size_of::<u16>()
    }

    /// The quantised codes, dimension-major (for bandwidth baselines).
    pub fn codes(&self) -> &[u16] {
        &self.codes
    }

    /// Bytes of the block summaries a query reads first.
    pub fn summary_bytes(&self) -> usize {
        self.summaries.bytes()
    }

    /// The block summaries.
    pub(crate) fn summaries(&self) -> &BlockSummaries {
        &self.summaries
    }

    /// Largest |value| of any of the 21 mean feature dimensions.
    pub(crate) fn feature_max_abs(&self) -> f64 {
        self.max_abs[..FEATURE_DIMS]
            .iter()
            .copied()
            .fold(0.0, f64::max)
    }

    /// The codes of a block's windows, one slice of [`BLOCK_WINDOWS`] per dimension.
    pub(crate) fn block_codes(&self, block: &BlockSpan) -> [&[u16]; WINDOW_DIMS] {
        let b = self.summaries.block_number(block);
        let codes = &self.codes[b * BLOCK_CODES..(b + 1) * BLOCK_CODES];
        std::array::from_fn(|d| &codes[d * BLOCK_WINDOWS..(d + 1) * BLOCK_WINDOWS])
    }

    /// Folds a posture query's terms with the offsets and steps.
    pub(crate) fn fold(&self, terms: &PostureTerms, totals: &QueryTotals) -> FoldedTerms {
        let mut folded = FoldedTerms::default();
        let mut constant = [0.0f64; 5];
        constant[0] = totals.constant + self.offset[ENERGY_DIM];
        for slot in 0..7 {
            let (x, y, z) = (3 * slot, 3 * slot + 1, 3 * slot + 2);
            let coefficients = [
                (f64::from(terms.cos[x]), x, 1),
                (f64::from(terms.cos[z]), z, 1),
                (f64::from(terms.sin[x]), x, 2),
                (f64::from(terms.sin[z]), z, 2),
                (-f64::from(terms.vertical[y]), y, 0),
            ];
            for (k, (c, d, part)) in coefficients.into_iter().enumerate() {
                folded.slot[slot][k] = (c * self.step[d]) as f32;
                constant[part] += c * self.offset[d];
            }
            if slot < VECTOR_COUNT {
                let w = f64::from(self.vector_weights[slot]);
                folded.centroid[slot] = [(w * self.step[x]) as f32, (w * self.step[z]) as f32];
                constant[3] += w * self.offset[x];
                constant[4] += w * self.offset[z];
            }
        }
        folded.energy = self.step[ENERGY_DIM] as f32;
        folded.constant = constant.map(|c| c as f32);
        folded.query_centroid = totals.centroid_xz.map(|c| c as f32);
        folded.inv_vector_total = totals.inv_vector_total as f32;
        folded
    }

    /// The largest amount by which quantisation (and the kernel's `f32` arithmetic) can move a
    /// window's score for this query, given its terms.
    pub(crate) fn score_error_bound(
        &self,
        terms: &PostureTerms,
        totals: &QueryTotals,
        align: Align,
    ) -> f64 {
        let half = self.step.map(|s| 0.5 * s);
        let mut e_a = 0.0;
        let mut e_b = 0.0;
        let mut e_kappa = half[ENERGY_DIM];
        let mut magnitude = totals.constant.abs() + self.max_abs[ENERGY_DIM];
        for (d, &h) in half.iter().enumerate().take(FEATURE_DIMS) {
            let (c, s, v) = (
                f64::from(terms.cos[d]).abs(),
                f64::from(terms.sin[d]).abs(),
                f64::from(terms.vertical[d]).abs(),
            );
            e_a += c * h;
            e_b += s * h;
            e_kappa += v * h;
            magnitude += (c + s + v) * self.max_abs[d];
        }
        let error = match align {
            Align::Off => e_kappa + e_a,
            Align::Yaw => e_kappa + e_a.hypot(e_b),
            Align::YawShift => {
                let inv_w = totals.inv_vector_total;
                let [hx, hz] = totals.centroid_xz.map(f64::abs);
                let (mut e_gx, mut e_gz, mut gx_max, mut gz_max) = (0.0, 0.0, 0.0, 0.0);
                for i in 0..VECTOR_COUNT {
                    let w = f64::from(self.vector_weights[i]);
                    e_gx += w * half[3 * i];
                    e_gz += w * half[3 * i + 2];
                    gx_max += w * self.max_abs[3 * i];
                    gz_max += w * self.max_abs[3 * i + 2];
                }
                let e_g2 = inv_w * ((2.0 * gx_max + e_gx) * e_gx + (2.0 * gz_max + e_gz) * e_gz);
                let e_a2 = e_a + 2.0 * inv_w * (hx * e_gx + hz * e_gz);
                let e_b2 = e_b + 2.0 * inv_w * (hx * e_gz + hz * e_gx);
                magnitude += inv_w * (hx * hx + hz * hz + gx_max * gx_max + gz_max * gz_max)
                    + 2.0 * inv_w * (hx + hz) * (gx_max + gz_max);
                e_kappa + e_g2 + e_a2.hypot(e_b2)
            }
        };
        // f32 rounding in the kernel: a few dozen operations on values of this magnitude.
        error * 1.001 + 1e-5 * (1.0 + magnitude)
    }

    /// Scores the windows of a block with the quantised features (see
    /// [`kernel::score_quantised`]), keeping each window's best term set.
    pub(crate) fn score_block(
        &self,
        block: &BlockSpan,
        terms: &[FoldedTerms],
        align: Align,
        out: &mut Vec<f32>,
    ) {
        let codes = self.block_codes(block);
        kernel::score_quantised(&codes, block.windows as usize, terms, align, out);
    }
}

/// Quantises dimension-major window features to codes, same layout.
fn quantise(features: &[f64], offset: &[f64; WINDOW_DIMS], step: &[f64; WINDOW_DIMS]) -> Vec<u16> {
    let windows = features.len() / WINDOW_DIMS;
    let mut codes = vec![0u16; features.len()];
    for d in 0..WINDOW_DIMS {
        let inv = if step[d] > 0.0 { 1.0 / step[d] } else { 0.0 };
        for (code, &x) in codes[d * windows..(d + 1) * windows]
            .iter_mut()
            .zip(&features[d * windows..(d + 1) * windows])
        {
            *code = ((x - offset[d]) * inv)
                .round()
                .clamp(0.0, f64::from(u16::MAX)) as u16;
        }
    }
    codes
}

/// The window tables of one [`FeatureTable`] built so far, one per (window length, vector
/// weights), so that later queries reuse them. Whoever searches a table keeps one cache beside it
/// (a table with another cache only builds its tables again; a cache must not serve two tables).
#[derive(Debug, Default)]
pub struct WindowCache {
    tables: Mutex<Vec<Arc<WindowTable>>>,
    /// The box means of the sequence search, one per box length and set of weights.
    boxes: Mutex<Vec<Arc<BoxTable>>>,
}

impl WindowCache {
    /// The quantised window table of `table` for this taper and these vector weights, built on
    /// first use and kept for later queries.
    pub fn window_table(
        &self,
        table: &FeatureTable,
        taper: Taper,
        weights: &SearchWeights,
    ) -> Result<Arc<WindowTable>, SearchError> {
        if let Some(built) = self
            .tables
            .lock()
            .iter()
            .find(|t| t.matches(taper, weights))
        {
            return Ok(Arc::clone(built));
        }
        // Built outside the lock: a second thread asking for the same table builds its own copy
        // rather than waiting; only one is kept.
        let built = Arc::new(WindowTable::build(table, taper, weights)?);
        let mut tables = self.tables.lock();
        if let Some(existing) = tables.iter().find(|t| t.matches(taper, weights)) {
            return Ok(Arc::clone(existing));
        }
        tables.push(Arc::clone(&built));
        Ok(built)
    }

    /// The box means of `table` for these weights, `box_frames` frames a box (the sequence
    /// search's bounds), built on first use and kept for later queries.
    pub(crate) fn box_table(
        &self,
        table: &FeatureTable,
        weights: &SearchWeights,
        box_frames: usize,
    ) -> Result<Arc<BoxTable>, SearchError> {
        let matches = |b: &&Arc<BoxTable>| b.matches(weights, box_frames);
        if let Some(built) = self.boxes.lock().iter().find(matches) {
            return Ok(Arc::clone(built));
        }
        // Built outside the lock, as the window tables are.
        let built = Arc::new(BoxTable::build(table, weights, box_frames)?);
        let mut boxes = self.boxes.lock();
        if let Some(existing) = boxes.iter().find(matches) {
            return Ok(Arc::clone(existing));
        }
        boxes.push(Arc::clone(&built));
        Ok(built)
    }
}
