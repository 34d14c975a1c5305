//! What the sequence bounds share: the rounding margins of the `f32` kernels and a kernel query
//! built frame by frame (a leaf of `query::sequence`).

use super::super::super::bounds::f32_down;
use super::super::super::kernel::{SubsetFrame, SubsetTotals};
use super::super::super::score::{PostureTerms, SearchWeights};
use super::super::super::table::FeatureTable;
use crate::motion::features::{PostureFeatures, VECTOR_COUNT};

/// What bounds the rounding of the `f32` kernels: the table's longest normal and the largest
/// length of a window's five vectors (stacked), and for boxes the largest spread.
#[derive(Clone, Copy, Debug)]
pub(super) struct Norms {
    max_normal: f64,
    vector_max: f64,
    pub(super) spread_max: f64,
}

impl Norms {
    pub(super) fn new(table: &FeatureTable, spread_max: f64) -> Self {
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
pub(super) fn term_magnitude(p: &PostureFeatures, weights: &SearchWeights, norms: &Norms) -> f64 {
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
pub(super) fn frame_floor(p: &PostureFeatures, weights: &SearchWeights, norms: &Norms) -> f64 {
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
pub(super) struct KernelQuery {
    frames: Vec<SubsetFrame>,
    pub(super) constant: f64,
    centroid_xz: [f64; 2],
    taper_total: f64,
    pub(super) magnitude: f64,
    pub(super) roundings: f64,
}

impl KernelQuery {
    pub(super) fn new() -> Self {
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
    pub(super) fn push(&mut self, t: &PostureTerms, offset: usize, taper: f64, spread: f32) {
        self.frames.push(kernel_frame(t, offset, taper, spread));
        self.constant += t.constant;
        self.centroid_xz[0] += t.centroid_xz[0];
        self.centroid_xz[1] += t.centroid_xz[1];
        self.taper_total += taper;
    }

    /// The kernel's query, its constant lowered by the worst rounding.
    pub(super) fn finish(self, weights: &SearchWeights) -> SubsetQuery {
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

/// A sequence variant's kernel query: its frames and totals.
pub(in crate::search::query) type SubsetQuery = (Vec<SubsetFrame>, SubsetTotals);
