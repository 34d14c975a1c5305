//! Box means of the frame features: the query-independent half of the sequence search's first
//! bound.
//!
//! Each clip's frames are cut into boxes of consecutive frames from its first frame (a short
//! tail is left out): [`COARSE_BOX_FRAMES`] for the bound of every window, [`FINE_BOX_FRAMES`]
//! for the windows of the blocks the search opens. Per box [`BoxTable`] keeps the mean of each of the 21
//! features, the mean of `Σ_i w_i |v_i|²`, the mean vector centroid `Σ_i w_i v_i` (x, z) and the
//! spread `A = √(Σ_j Σ_i 2 w_i |δv_ij|² + Σ_j Σ_k ω_k |δn_kj|²)` of the frames about the box
//! means. A 60-frame window holds four or five whole boxes, so a bound over box means reads a
//! twelfth of the frame columns and does a tenth of the work of all 60 frames; `query::sequence`
//! explains the bound.

use super::SearchError;
use super::bounds::f32_up;
use super::huge_pages::HugeBuffer;
use super::kernel::SEQUENCE_BLOCK;
use super::score::SearchWeights;
use super::table::FeatureTable;
use crate::motion::features::{FEATURE_DIMS, VECTOR_COUNT};

/// Frames per box of the bound of every window. Shorter boxes bound tighter (less of each
/// window's motion is averaged away) and cost more per window (more boxes per window): on the
/// Bandai-Namco archive (sequences of its own clips, turned and jittered), 12 frames leave 1–6 %
/// of the blocks to open, 6 frames about 1 % at twice the cost.
pub(crate) const COARSE_BOX_FRAMES: usize = 12;

/// Frames per box of the bound of an opened block's windows.
pub(crate) const FINE_BOX_FRAMES: usize = 6;

/// Index of the mean energy column, then the centroid x and z columns, then the spread.
pub(crate) const BOX_ENERGY: usize = FEATURE_DIMS;
pub(crate) const BOX_CENTROID_X: usize = FEATURE_DIMS + 1;
pub(crate) const BOX_CENTROID_Z: usize = FEATURE_DIMS + 2;
pub(crate) const BOX_SPREAD: usize = FEATURE_DIMS + 3;
/// Columns per box.
const BOX_COLUMNS: usize = FEATURE_DIMS + 4;

/// The box means of a [`FeatureTable`] for one set of weights.
pub(crate) struct BoxTable {
    box_frames: usize,
    weights: SearchWeights,
    /// First box of each clip (and the total at the end).
    clip_first_box: Vec<usize>,
    /// Column-major: column `c` of box `b` at `columns[c * stride + b]`.
    columns: HugeBuffer<f32>,
    /// Boxes plus [`SEQUENCE_BLOCK`] of padding, so the kernel's whole lane blocks stay inside.
    stride: usize,
    /// The largest spread (for rounding margins).
    spread_max: f64,
}

impl std::fmt::Debug for BoxTable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BoxTable")
            .field("boxes", &(self.stride - SEQUENCE_BLOCK))
            .finish_non_exhaustive()
    }
}

impl BoxTable {
    /// Computes the box means of every clip, `box_frames` frames a box.
    pub(crate) fn build(
        table: &FeatureTable,
        weights: &SearchWeights,
        box_frames: usize,
    ) -> Result<Self, SearchError> {
        use rayon::prelude::*;
        let clips = table.clips();
        let mut clip_first_box = Vec::with_capacity(clips.len() + 1);
        let mut total = 0;
        for clip in clips {
            clip_first_box.push(total);
            total += clip.frame_count as usize / box_frames;
        }
        clip_first_box.push(total);
        let stride = total + SEQUENCE_BLOCK;
        let per_clip: Vec<Vec<[f32; BOX_COLUMNS]>> = (0..clips.len())
            .into_par_iter()
            .map_init(Vec::new, |scratch, index| {
                let columns = table.clip_columns(index, scratch)?;
                let boxes = clips[index].frame_count as usize / box_frames;
                Ok((0..boxes)
                    .map(|b| box_values(&columns, b * box_frames..(b + 1) * box_frames, weights))
                    .collect())
            })
            .collect::<Result<_, SearchError>>()?;
        let mut columns = HugeBuffer::zeroed(BOX_COLUMNS * stride);
        let mut spread_max = 0.0f64;
        for (b, values) in per_clip.iter().flatten().enumerate() {
            for (c, &v) in values.iter().enumerate() {
                columns[c * stride + b] = v;
            }
            spread_max = spread_max.max(f64::from(values[BOX_SPREAD]));
        }
        Ok(Self {
            box_frames,
            weights: *weights,
            clip_first_box,
            columns,
            stride,
            spread_max,
        })
    }

    /// Frames per box.
    pub(crate) fn box_frames(&self) -> usize {
        self.box_frames
    }

    /// Whether this table has boxes of `box_frames` for these weights.
    pub(crate) fn matches(&self, weights: &SearchWeights, box_frames: usize) -> bool {
        let bits = |w: &SearchWeights| {
            w.vectors
                .iter()
                .chain(&w.normals)
                .map(|x| x.to_bits())
                .collect::<Vec<_>>()
        };
        self.box_frames == box_frames && bits(&self.weights) == bits(weights)
    }

    /// The largest spread of any box.
    pub(crate) fn spread_max(&self) -> f64 {
        self.spread_max
    }

    /// The first box of clip `index` in the table (the number of boxes for one past the last).
    pub(crate) fn clip_first_box(&self, index: usize) -> usize {
        self.clip_first_box[index]
    }

    /// The columns of clip `index` from its box `first`, each running on to the end of the table
    /// (past the clip's boxes into the next clip's and the padding).
    pub(crate) fn clip_columns(&self, index: usize, first: usize) -> [&[f32]; BOX_COLUMNS] {
        let start = self.clip_first_box[index] + first;
        std::array::from_fn(|c| &self.columns[c * self.stride + start..(c + 1) * self.stride])
    }
}

/// The column values of the box of `frames`, in `f64` and rounded to `f32` (the spread upwards:
/// the bound subtracts it).
fn box_values(
    columns: &[&[f32]; FEATURE_DIMS],
    frames: std::ops::Range<usize>,
    weights: &SearchWeights,
) -> [f32; BOX_COLUMNS] {
    let mut mean = [0.0f64; FEATURE_DIMS];
    let mut energy = 0.0;
    for f in frames.clone() {
        for (d, m) in mean.iter_mut().enumerate() {
            let x = f64::from(columns[d][f]);
            *m += x;
            if d < 3 * VECTOR_COUNT {
                energy += f64::from(weights.vectors[d / 3]) * x * x;
            }
        }
    }
    let inv = 1.0 / frames.len() as f64;
    mean = mean.map(|m| m * inv);
    let mut spread = 0.0;
    for f in frames {
        for (d, &m) in mean.iter().enumerate() {
            let slot = d / 3;
            let weight = if slot < VECTOR_COUNT {
                2.0 * f64::from(weights.vectors[slot])
            } else {
                f64::from(weights.normals[slot - VECTOR_COUNT])
            };
            let delta = f64::from(columns[d][f]) - m;
            spread += weight * delta * delta;
        }
    }
    let (mut gx, mut gz) = (0.0, 0.0);
    for (i, &w) in weights.vectors.iter().enumerate() {
        gx += f64::from(w) * mean[3 * i];
        gz += f64::from(w) * mean[3 * i + 2];
    }
    let mut out = [0.0f32; BOX_COLUMNS];
    for (o, &m) in out.iter_mut().zip(&mean) {
        *o = m as f32;
    }
    out[BOX_ENERGY] = (energy * inv) as f32;
    out[BOX_CENTROID_X] = gx as f32;
    out[BOX_CENTROID_Z] = gz as f32;
    out[BOX_SPREAD] = f32_up(spread.sqrt());
    out
}
