//! Per-block lower bounds of single-posture window scores from yaw-invariant summaries.
//!
//! For a single posture `u` and a window with taper-weighted mean features `v̄` (see
//! [`super::windows`]), the score splits into the window's own spread and an aligned distance:
//!
//! ```text
//! S = V + min over θ (, s) of [ Σ_i w_i |u_i − R_θ v̄_i (− s)|²  +  Σ_k ω_k (1 − m_k · R_θ n̄_k) ]
//! V = Σ_j τ_j Σ_i w_i |v_ij|² − Σ_i w_i |v̄_i|²   (≥ 0, the taper-weighted variance)
//! ```
//!
//! A minimum of a sum is at least the sum of the minima, and each slot alone can be turned to
//! its best: `min_θ |u − R v̄|² = (|u_xz| − |v̄_xz|)² + (u_y − v̄_y)²` and
//! `min_θ ω (1 − m · R n̄) = ω (1 − m_y n̄_y − |m_xz| |n̄_xz|)`. So a window's score is at least a
//! function of the yaw-invariant heights `y` and horizontal radii `r = |·_xz|` of its mean
//! features. With the floor shift ([`Align::YawShift`]) the optimal shift centres the vectors'
//! x–z parts on their weighted centroids (`u' = u_xz − H / W`, `v̄' = v̄_xz − G / W`) and the same
//! holds with the centred radii `|v̄'|`. No alignment scores at least as much as yaw alignment, so
//! [`Align::Off`] uses the yaw bound.
//!
//! A block (up to [`BLOCK_WINDOWS`] consecutive windows of one clip) stores the smallest and
//! largest `y`, `r` and centred `r` of each slot over its windows and the smallest `V`: the bound
//! of the block is the bound of the nearest point of that box, at most the bound of each of its
//! windows. Values are rounded outward to `f32`; the bound is computed in `f32` and lowered by
//! the worst rounding of that arithmetic.

use super::best_first::{BlockSpan, push_blocks};
use super::huge_pages::HugeBuffer;
use super::layout::{BLOCK_WINDOWS, ENERGY_DIM, WINDOW_DIMS};
use super::score::{Align, SearchWeights};
use crate::motion::features::{FEATURE_DIMS, NORMAL_COUNT, PostureFeatures, VECTOR_COUNT};

const SLOTS: usize = VECTOR_COUNT + NORMAL_COUNT;

/// Fields of a block summary: per slot (5 vectors, 2 normals) the height and radius ranges, per
/// vector the centred radius range, then the smallest spread.
const fn y_lo(slot: usize) -> usize {
    4 * slot
}
const fn y_hi(slot: usize) -> usize {
    4 * slot + 1
}
const fn r_lo(slot: usize) -> usize {
    4 * slot + 2
}
const fn r_hi(slot: usize) -> usize {
    4 * slot + 3
}
const fn centred_lo(vector: usize) -> usize {
    4 * SLOTS + 2 * vector
}
const fn centred_hi(vector: usize) -> usize {
    4 * SLOTS + 2 * vector + 1
}
const V_MIN: usize = 4 * SLOTS + 2 * VECTOR_COUNT;
/// Values per block summary.
pub(crate) const SUMMARY_FIELDS: usize = V_MIN + 1;

/// Blocks per lane group of the bound kernel.
const LANES: usize = 16;

/// The relative rounding of the bound kernel: a dozen `f32` operations on non-negative terms.
const RELATIVE_MARGIN: f32 = 32.0 * f32::EPSILON;

/// The largest `f32` at most `x`.
pub(crate) fn f32_down(x: f64) -> f32 {
    let f = x as f32;
    if f64::from(f) > x { f.next_down() } else { f }
}

/// The smallest `f32` at least `x`.
pub(crate) fn f32_up(x: f64) -> f32 {
    let f = x as f32;
    if f64::from(f) < x { f.next_up() } else { f }
}

/// The block summaries of a window table, field-major (`fields[field * stride + block]`).
#[derive(Default)]
pub(crate) struct BlockSummaries {
    blocks: Vec<BlockSpan>,
    /// First block of each clip (and the total at the end).
    clip_first_block: Vec<usize>,
    fields: HugeBuffer<f32>,
    /// Blocks rounded up to whole lane groups.
    stride: usize,
}

impl BlockSummaries {
    /// Collects per-clip summaries (from [`summarise_clip`], in clip order).
    pub(crate) fn from_clips(per_clip: &[Vec<[f32; SUMMARY_FIELDS]>], windows: &[usize]) -> Self {
        let mut blocks = Vec::new();
        let mut clip_first_block = Vec::with_capacity(per_clip.len() + 1);
        for (index, &n) in windows.iter().enumerate() {
            clip_first_block.push(blocks.len());
            push_blocks(index, n, BLOCK_WINDOWS, &mut blocks);
        }
        clip_first_block.push(blocks.len());
        let stride = blocks.len().div_ceil(LANES) * LANES;
        let mut fields = HugeBuffer::zeroed(SUMMARY_FIELDS * stride);
        for (b, summary) in per_clip.iter().flatten().enumerate() {
            for (f, &value) in summary.iter().enumerate() {
                fields[f * stride + b] = value;
            }
        }
        debug_assert_eq!(per_clip.iter().map(Vec::len).sum::<usize>(), blocks.len());
        Self {
            blocks,
            clip_first_block,
            fields,
            stride,
        }
    }

    /// All blocks, clip after clip.
    pub(crate) fn blocks(&self) -> &[BlockSpan] {
        &self.blocks
    }

    /// The number of a block of these summaries (as in [`BlockSummaries::blocks`]).
    pub(crate) fn block_number(&self, block: &BlockSpan) -> usize {
        self.clip_first_block[block.clip_index as usize]
            + block.first_window as usize / BLOCK_WINDOWS
    }

    /// The blocks of clip `index`, as a range of block numbers.
    pub(crate) fn clip_blocks(&self, index: usize) -> std::ops::Range<usize> {
        self.clip_first_block[index]..self.clip_first_block[index + 1]
    }

    /// Bytes of the summaries (for reports).
    pub(crate) fn bytes(&self) -> usize {
        self.fields.len() * std::mem::size_of::<f32>()
    }

    /// Lower bounds of all blocks for these query postures (a window keeps its best posture).
    pub(crate) fn lower_bounds(&self, probes: &[PostureProbe], align: Align) -> Vec<f32> {
        use rayon::prelude::*;
        const CHUNK: usize = 64 * LANES;
        let mut out = vec![f32::INFINITY; self.stride];
        // A worker takes 16k blocks at least (about 50 µs): a smaller table is scanned on the
        // query's own thread rather than waking another.
        out.par_chunks_mut(CHUNK)
            .with_min_len(16)
            .enumerate()
            .for_each(|(chunk, out)| {
                pulp::Arch::new().dispatch(BoundScan {
                    fields: &self.fields,
                    stride: self.stride,
                    first_block: chunk * CHUNK,
                    probes,
                    centred: align == Align::YawShift,
                    out,
                });
            });
        out.truncate(self.blocks.len());
        out
    }
}

/// The summaries of one clip's blocks from its exact window features (dimension-major,
/// `features[d * windows + t]`, as [`super::windows::window_features`] makes them).
pub(crate) fn summarise_clip(
    features: &[f64],
    windows: usize,
    weights: &SearchWeights,
) -> Vec<[f32; SUMMARY_FIELDS]> {
    let w: [f64; VECTOR_COUNT] = weights.vectors.map(f64::from);
    let inv_w = 1.0 / w.iter().sum::<f64>();
    let value = |d: usize, t: usize| features[d * windows + t];
    let mut out = Vec::with_capacity(windows.div_ceil(BLOCK_WINDOWS));
    for first in (0..windows).step_by(BLOCK_WINDOWS) {
        let mut lo = [f64::INFINITY; SUMMARY_FIELDS];
        let mut hi = [f64::NEG_INFINITY; SUMMARY_FIELDS];
        let mut keep = |field: usize, x: f64| {
            lo[field] = lo[field].min(x);
            hi[field] = hi[field].max(x);
        };
        for t in first..(first + BLOCK_WINDOWS).min(windows) {
            let (mut gx, mut gz, mut spread) = (0.0, 0.0, value(ENERGY_DIM, t));
            for (i, w) in w.iter().enumerate() {
                let (x, y, z) = (value(3 * i, t), value(3 * i + 1, t), value(3 * i + 2, t));
                gx += w * x;
                gz += w * z;
                spread -= w * (x * x + y * y + z * z);
            }
            for slot in 0..SLOTS {
                let (x, y, z) = (
                    value(3 * slot, t),
                    value(3 * slot + 1, t),
                    value(3 * slot + 2, t),
                );
                keep(y_lo(slot), y);
                keep(r_lo(slot), x.hypot(z));
                if slot < VECTOR_COUNT {
                    keep(centred_lo(slot), (x - gx * inv_w).hypot(z - gz * inv_w));
                }
            }
            keep(V_MIN, spread);
        }
        let mut summary = [0.0f32; SUMMARY_FIELDS];
        for slot in 0..SLOTS {
            summary[y_lo(slot)] = f32_down(lo[y_lo(slot)]);
            summary[y_hi(slot)] = f32_up(hi[y_lo(slot)]);
            summary[r_lo(slot)] = f32_down(lo[r_lo(slot)]);
            summary[r_hi(slot)] = f32_up(hi[r_lo(slot)]);
            if slot < VECTOR_COUNT {
                summary[centred_lo(slot)] = f32_down(lo[centred_lo(slot)]);
                summary[centred_hi(slot)] = f32_up(hi[centred_lo(slot)]);
            }
        }
        summary[V_MIN] = f32_down(lo[V_MIN]);
        out.push(summary);
    }
    out
}

/// One query posture as the bound kernel needs it.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct PostureProbe {
    /// Per slot: the horizontal radius of the query feature (centred for vectors when the shift
    /// is aligned).
    radius: [f32; SLOTS],
    /// Per slot: the height of the query feature.
    height: [f32; SLOTS],
    /// `w_i`, then `ω_k`.
    weight: [f32; SLOTS],
    /// How far the `f32` arithmetic can raise the bound, besides [`RELATIVE_MARGIN`] of it.
    margin: f32,
}

impl PostureProbe {
    /// The probe of query posture `query`; `feature_max_abs` bounds the absolute value of every
    /// window feature.
    pub(crate) fn new(
        query: &PostureFeatures,
        weights: &SearchWeights,
        align: Align,
        feature_max_abs: f64,
    ) -> Self {
        let w: [f64; VECTOR_COUNT] = weights.vectors.map(f64::from);
        let inv_w = 1.0 / w.iter().sum::<f64>();
        let (mut hx, mut hz) = (0.0, 0.0);
        for (u, &w) in query.vectors.iter().zip(&w) {
            hx += w * f64::from(u.x);
            hz += w * f64::from(u.z);
        }
        let mut probe = Self::default();
        let mut scale = 0.0;
        for (slot, u) in query.vectors.iter().chain(&query.normals).enumerate() {
            let (x, y, z) = (f64::from(u.x), f64::from(u.y), f64::from(u.z));
            let is_vector = slot < VECTOR_COUNT;
            let radius = if is_vector && align == Align::YawShift {
                (x - hx * inv_w).hypot(z - hz * inv_w)
            } else {
                x.hypot(z)
            };
            let weight = if is_vector {
                w[slot]
            } else {
                f64::from(weights.normals[slot - VECTOR_COUNT])
            };
            probe.radius[slot] = radius as f32;
            probe.height[slot] = y as f32;
            probe.weight[slot] = weight as f32;
            // A distance d computed from a query value rounded by up to 2^-24 · |q| is off by
            // 2^-24 (|q| + d), so d² by 2^-23 (|q| + d) d ≤ 2^-24 (|q|² + 3 d²): an absolute part
            // from the values' size and a relative part (in `RELATIVE_MARGIN`).
            let size = radius.max(y.abs()).max(feature_max_abs) + 1.0;
            scale += weight * size * size;
        }
        probe.margin = (8.0 * f64::from(f32::EPSILON) * scale) as f32;
        probe
    }
}

/// The bound kernel as a `pulp` operation (see `kernel::QuantisedScan` for why not a closure).
struct BoundScan<'a> {
    fields: &'a [f32],
    stride: usize,
    first_block: usize,
    probes: &'a [PostureProbe],
    centred: bool,
    out: &'a mut [f32],
}

impl pulp::WithSimd for BoundScan<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let Self {
            fields,
            stride,
            first_block,
            probes,
            centred,
            out,
        } = self;
        for (group, out) in out.chunks_exact_mut(LANES).enumerate() {
            let b0 = first_block + group * LANES;
            // A plain copy, not `std::array::from_fn` (see `kernel::score_blocks`).
            let load = |field: usize| -> [f32; LANES] {
                let mut lanes = [0.0; LANES];
                lanes.copy_from_slice(&fields[field * stride + b0..][..LANES]);
                lanes
            };
            let mut best = [f32::INFINITY; LANES];
            for probe in probes {
                let mut bound = load(V_MIN);
                for slot in 0..SLOTS {
                    let (ylo, yhi) = (load(y_lo(slot)), load(y_hi(slot)));
                    let (eta, rho, w) =
                        (probe.height[slot], probe.radius[slot], probe.weight[slot]);
                    if slot < VECTOR_COUNT {
                        let (rlo, rhi) = if centred {
                            (load(centred_lo(slot)), load(centred_hi(slot)))
                        } else {
                            (load(r_lo(slot)), load(r_hi(slot)))
                        };
                        for l in 0..LANES {
                            let dy = (ylo[l] - eta).max(eta - yhi[l]).max(0.0);
                            let dr = (rlo[l] - rho).max(rho - rhi[l]).max(0.0);
                            bound[l] = w.mul_add(dy.mul_add(dy, dr * dr), bound[l]);
                        }
                    } else {
                        let rhi = load(r_hi(slot));
                        for l in 0..LANES {
                            let along = (eta * ylo[l]).max(eta * yhi[l]);
                            bound[l] = w.mul_add(1.0 - rho.mul_add(rhi[l], along), bound[l]);
                        }
                    }
                }
                for l in 0..LANES {
                    let lowered = bound[l]
                        .abs()
                        .mul_add(-RELATIVE_MARGIN, bound[l] - probe.margin);
                    best[l] = best[l].min(lowered);
                }
            }
            out.copy_from_slice(&best);
        }
    }
}

/// Only the window feature dimensions the summaries read.
const _: () = assert!(ENERGY_DIM == FEATURE_DIMS && WINDOW_DIMS == FEATURE_DIMS + 1);
