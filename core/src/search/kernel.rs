//! The inner loops: plain lane-block loops over contiguous columns that the compiler vectorises,
//! compiled for the best instruction set the CPU has (AVX2 + FMA where present) through `pulp`'s
//! runtime dispatch.

use super::score::Align;
use super::windows::{FoldedTerms, WINDOW_DIMS};
use crate::motion::features::FEATURE_DIMS;

/// Windows per block of the quantised scan.
const LANES: usize = 8;

/// Windows per block of the sequence correlation (accumulators stay in registers).
pub(crate) const SEQUENCE_BLOCK: usize = 16;

/// Scores `windows` windows from their quantised codes (`codes[d][w]`, padded past `windows`)
/// with each term set and keeps, per window, the smallest: `out[w]`. Returns the smallest score.
pub(crate) fn score_quantised(
    codes: &[&[u16]; WINDOW_DIMS],
    windows: usize,
    terms: &[FoldedTerms],
    align: Align,
    out: &mut Vec<f32>,
) -> f32 {
    out.clear();
    out.resize(windows.div_ceil(LANES) * LANES, f32::INFINITY);
    pulp::Arch::new().dispatch(QuantisedScan {
        codes,
        windows,
        terms,
        align,
        out,
    });
    out.truncate(windows);
    out.iter().copied().fold(f32::INFINITY, f32::min)
}

/// The quantised scan as a `pulp` operation: `with_simd` is inlined into the function compiled
/// for the detected instruction set, and so is everything it calls (all `#[inline(always)]`), so
/// the lane loops vectorise and `mul_add` is one FMA instruction. (A closure would be compiled
/// apart, for the baseline CPU, where `mul_add` is a slow library call.)
struct QuantisedScan<'a> {
    codes: &'a [&'a [u16]; WINDOW_DIMS],
    windows: usize,
    terms: &'a [FoldedTerms],
    align: Align,
    out: &'a mut [f32],
}

impl pulp::WithSimd for QuantisedScan<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let Self {
            codes,
            windows,
            terms,
            align,
            out,
        } = self;
        match align {
            Align::Off => score_blocks::<0>(codes, windows, terms, out),
            Align::Yaw => score_blocks::<1>(codes, windows, terms, out),
            Align::YawShift => score_blocks::<2>(codes, windows, terms, out),
        }
    }
}

#[inline(always)]
fn score_blocks<const ALIGN: u8>(
    codes: &[&[u16]; WINDOW_DIMS],
    windows: usize,
    terms: &[FoldedTerms],
    out: &mut [f32],
) {
    for (block, out) in out.chunks_exact_mut(LANES).enumerate() {
        let w0 = block * LANES;
        debug_assert!(w0 < windows, "blocks cover the windows only");
        let load = |d: usize| -> [f32; LANES] {
            let c = &codes[d][w0..w0 + LANES];
            std::array::from_fn(|l| f32::from(c[l]))
        };
        let x: [[f32; LANES]; WINDOW_DIMS] = std::array::from_fn(load);
        for t in terms {
            let score = score_lanes::<ALIGN>(&x, t);
            for l in 0..LANES {
                out[l] = out[l].min(score[l]);
            }
        }
    }
}

#[inline(always)]
fn score_lanes<const ALIGN: u8>(x: &[[f32; LANES]; WINDOW_DIMS], t: &FoldedTerms) -> [f32; LANES] {
    let [k0, a0, b0, gx0, gz0] = t.constant;
    let mut kappa = [k0; LANES];
    let mut a = [a0; LANES];
    let mut b = [b0; LANES];
    let mut gx = [gx0; LANES];
    let mut gz = [gz0; LANES];
    for slot in 0..7 {
        let [ax, az, bx, bz, ky] = t.slot[slot];
        let (cx, cy, cz) = (&x[3 * slot], &x[3 * slot + 1], &x[3 * slot + 2]);
        for l in 0..LANES {
            a[l] = ax.mul_add(cx[l], az.mul_add(cz[l], a[l]));
            kappa[l] = ky.mul_add(cy[l], kappa[l]);
            if ALIGN != 0 {
                b[l] = bx.mul_add(cx[l], bz.mul_add(cz[l], b[l]));
            }
            if ALIGN == 2 && slot < t.centroid.len() {
                let [wx, wz] = t.centroid[slot];
                gx[l] = wx.mul_add(cx[l], gx[l]);
                gz[l] = wz.mul_add(cz[l], gz[l]);
            }
        }
    }
    let energy = &x[FEATURE_DIMS];
    let mut score = [0.0; LANES];
    for l in 0..LANES {
        let base = t.energy.mul_add(energy[l], kappa[l]);
        score[l] = match ALIGN {
            0 => base - a[l],
            1 => base - a[l].mul_add(a[l], b[l] * b[l]).sqrt(),
            _ => {
                let [hx, hz] = t.query_centroid;
                let inv_w = t.inv_vector_total;
                let (g_x, g_z) = (gx[l], gz[l]);
                let a2 = a[l] - 2.0 * inv_w * hx.mul_add(g_x, hz * g_z);
                let b2 = b[l] - 2.0 * inv_w * hx.mul_add(g_z, -(hz * g_x));
                let centroids = hx.mul_add(hx, hz.mul_add(hz, g_x.mul_add(g_x, g_z * g_z)));
                base - inv_w * centroids - a2.mul_add(a2, b2 * b2).sqrt()
            }
        };
    }
    score
}

/// Correlation coefficients of a posture sequence, per slot (5 vectors, 2 normals) and window
/// offset `j`: `[cos·x, cos·z, sin·x, sin·z, vertical·y]`, taper folded in.
pub(crate) type SequenceCoefficients = Vec<[[f32; 5]; 7]>;

/// Sums, for each of `windows` windows starting at `t`, over the window offsets `j` and slots:
/// `a_t = Σ cos·f_{t+j}`, `b_t = Σ sin·f_{t+j}`, `y_t = Σ vertical·f_{t+j}` (columns padded by at
/// least [`SEQUENCE_BLOCK`] frames past the clip).
pub(crate) fn correlate_sequence(
    columns: &[&[f32]; FEATURE_DIMS],
    windows: usize,
    coefficients: &[[[f32; 5]; 7]],
    out: &mut [Vec<f32>; 3],
) {
    let blocks = windows.div_ceil(SEQUENCE_BLOCK);
    for o in out.iter_mut() {
        o.clear();
        o.resize(blocks * SEQUENCE_BLOCK, 0.0);
    }
    pulp::Arch::new().dispatch(SequenceCorrelation {
        columns,
        blocks,
        coefficients,
        out,
    });
    for o in out.iter_mut() {
        o.truncate(windows);
    }
}

/// The correlation as a `pulp` operation (see [`QuantisedScan`] for why not a closure).
struct SequenceCorrelation<'a> {
    columns: &'a [&'a [f32]; FEATURE_DIMS],
    blocks: usize,
    coefficients: &'a [[[f32; 5]; 7]],
    out: &'a mut [Vec<f32>; 3],
}

impl pulp::WithSimd for SequenceCorrelation<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let [out_a, out_b, out_y] = self.out;
        for block in 0..self.blocks {
            let t0 = block * SEQUENCE_BLOCK;
            let (a, b, y) = correlate_block(self.columns, t0, self.coefficients);
            out_a[t0..t0 + SEQUENCE_BLOCK].copy_from_slice(&a);
            out_b[t0..t0 + SEQUENCE_BLOCK].copy_from_slice(&b);
            out_y[t0..t0 + SEQUENCE_BLOCK].copy_from_slice(&y);
        }
    }
}

type Block = [f32; SEQUENCE_BLOCK];

#[inline(always)]
fn correlate_block(
    columns: &[&[f32]; FEATURE_DIMS],
    t0: usize,
    coefficients: &[[[f32; 5]; 7]],
) -> (Block, Block, Block) {
    let mut a = [0.0; SEQUENCE_BLOCK];
    let mut b = [0.0; SEQUENCE_BLOCK];
    let mut y = [0.0; SEQUENCE_BLOCK];
    for slot in 0..7 {
        let (cx, cy, cz) = (
            columns[3 * slot],
            columns[3 * slot + 1],
            columns[3 * slot + 2],
        );
        for (j, c) in coefficients.iter().enumerate() {
            let [ax, az, bx, bz, vy] = c[slot];
            let x = &cx[t0 + j..t0 + j + SEQUENCE_BLOCK];
            let z = &cz[t0 + j..t0 + j + SEQUENCE_BLOCK];
            let v = &cy[t0 + j..t0 + j + SEQUENCE_BLOCK];
            for l in 0..SEQUENCE_BLOCK {
                a[l] = ax.mul_add(x[l], az.mul_add(z[l], a[l]));
                b[l] = bx.mul_add(x[l], bz.mul_add(z[l], b[l]));
                y[l] = vy.mul_add(v[l], y[l]);
            }
        }
    }
    (a, b, y)
}
