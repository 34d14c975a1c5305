//! The inner loops: plain lane-block loops over contiguous columns that the compiler vectorises,
//! compiled for the best instruction set the CPU has (AVX2 + FMA where present) through `pulp`'s
//! runtime dispatch.

use super::layout::{BLOCK_WINDOWS, WINDOW_DIMS};
use super::score::Align;
use crate::motion::features::{FEATURE_DIMS, VECTOR_COUNT};

/// Query coefficients folded with a quantised table's offsets and steps: `f32` values the kernel
/// applies to raw `u16` codes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct FoldedTerms {
    /// Per slot (5 vectors, 2 normals): `[cos·x, cos·z, sin·x, sin·z, −vertical·y]` per step.
    pub slot: [[f32; 5]; 7],
    /// `w_i` per step for the x and z of each vector (the centroid `G`).
    pub centroid: [[f32; 2]; VECTOR_COUNT],
    /// Energy coefficient (its step).
    pub energy: f32,
    /// Constants of `κ`, `a`, `b`, `G_x`, `G_z` from the offsets.
    pub constant: [f32; 5],
    /// The query's `H` (x, z) and `1 / W`.
    pub query_centroid: [f32; 2],
    pub inv_vector_total: f32,
}

/// Windows per block of the quantised scan.
const LANES: usize = 8;

// The scan reads whole lane blocks, and the window table's blocks hold whole lane blocks.
const _: () = assert!(BLOCK_WINDOWS.is_multiple_of(LANES));

/// Windows per block of the sequence correlation (accumulators stay in registers).
pub(crate) const SEQUENCE_BLOCK: usize = 16;

/// Scores `windows` windows from their quantised codes (`codes[d][w]`, padded past `windows` to
/// whole lane blocks) with each term set and keeps, per window, the smallest: `out[w]`.
pub(crate) fn score_quantised(
    codes: &[&[u16]; WINDOW_DIMS],
    windows: usize,
    terms: &[FoldedTerms],
    align: Align,
    out: &mut Vec<f32>,
) {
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
        // Plain loops, not `std::array::from_fn`: that is not always inlined, and out of line
        // it runs on the baseline instruction set.
        let mut x = [[0.0f32; LANES]; WINDOW_DIMS];
        for (x, codes) in x.iter_mut().zip(codes) {
            let c = &codes[w0..w0 + LANES];
            for l in 0..LANES {
                x[l] = f32::from(c[l]);
            }
        }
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
    let [hx, hz] = t.query_centroid;
    let mut score = [0.0; LANES];
    for l in 0..LANES {
        let base = t.energy.mul_add(energy[l], kappa[l]);
        score[l] = aligned_score::<ALIGN>(
            base,
            a[l],
            b[l],
            [gx[l], gz[l]],
            [hx, hz],
            t.inv_vector_total,
        );
    }
    score
}

/// The eq. 11 score from a window's sums (see `WindowSums::score`, here in `f32`): `base` is the
/// alignment-free part, `a`, `b` the coefficients of `cos θ`, `sin θ`, `g` the window's and `h`
/// the query's weighted x–z centroid, `inv_w = 1 / W`.
#[inline(always)]
fn aligned_score<const ALIGN: u8>(
    base: f32,
    a: f32,
    b: f32,
    g: [f32; 2],
    h: [f32; 2],
    inv_w: f32,
) -> f32 {
    match ALIGN {
        0 => base - a,
        1 => base - a.mul_add(a, b * b).sqrt(),
        _ => {
            let ([gx, gz], [hx, hz]) = (g, h);
            let a2 = a - 2.0 * inv_w * hx.mul_add(gx, hz * gz);
            let b2 = b - 2.0 * inv_w * hx.mul_add(gz, -(hz * gx));
            let centroids = hx.mul_add(hx, hz.mul_add(hz, gx.mul_add(gx, gz * gz)));
            base - inv_w * centroids - a2.mul_add(a2, b2 * b2).sqrt()
        }
    }
}

/// One frame of the subset of a sequence query that bounds its window scores: the window offset
/// `j`, per slot (5 vectors, 2 normals) `[cos·x, cos·z, sin·x, sin·z, vertical·y]` with the taper
/// folded in, the taper weight `τ_j`, and the coefficient of the database's spread column (0 for
/// frames; negative for box means, see `query::sequence`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct SubsetFrame {
    pub offset: usize,
    pub slot: [[f32; 5]; 7],
    pub taper: f32,
    pub spread: f32,
}

/// What the subset bound adds to every window: the query's constant (with every correction and
/// margin folded in), its x–z centroid `H` over the subset and `1 / W` of the subset.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SubsetTotals {
    pub constant: f32,
    pub centroid: [f32; 2],
    pub inv_vector_total: f32,
}

/// Per-frame database values the subset bound needs besides the 21 features: `Σ_i w_i |v_i|²`,
/// the weighted x–z centroid `Σ_i w_i v_i` and, for box means, the spread (`None` for frames).
#[derive(Clone, Copy)]
pub(crate) struct FrameExtras<'a> {
    pub energy: &'a [f32],
    pub centroid: [&'a [f32]; 2],
    pub spread: Option<&'a [f32]>,
}

/// Fills the per-frame extras of `frames` frames (`Σ_i w_i |v_i|²`, `Σ_i w_i v_i` x and z) into
/// `out`, each as long as the columns (zero past `frames`).
pub(crate) fn frame_extras(
    columns: &[&[f32]; FEATURE_DIMS],
    frames: usize,
    vector_weights: &[f32; VECTOR_COUNT],
    out: &mut [Vec<f32>; 3],
) {
    let len = columns[0].len();
    for o in out.iter_mut() {
        o.clear();
        o.resize(len, 0.0);
    }
    pulp::Arch::new().dispatch(ExtrasScan {
        columns,
        frames,
        vector_weights,
        out,
    });
}

/// The extras as a `pulp` operation (see [`QuantisedScan`] for why not a closure).
struct ExtrasScan<'a> {
    columns: &'a [&'a [f32]; FEATURE_DIMS],
    frames: usize,
    vector_weights: &'a [f32; VECTOR_COUNT],
    out: &'a mut [Vec<f32>; 3],
}

impl pulp::WithSimd for ExtrasScan<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let [energy, centroid_x, centroid_z] = self.out;
        let (energy, centroid_x, centroid_z) = (
            &mut energy[..self.frames],
            &mut centroid_x[..self.frames],
            &mut centroid_z[..self.frames],
        );
        for (i, &w) in self.vector_weights.iter().enumerate() {
            let x = &self.columns[3 * i][..self.frames];
            let y = &self.columns[3 * i + 1][..self.frames];
            let z = &self.columns[3 * i + 2][..self.frames];
            for f in 0..self.frames {
                energy[f] = w.mul_add(
                    x[f].mul_add(x[f], y[f].mul_add(y[f], z[f] * z[f])),
                    energy[f],
                );
                centroid_x[f] = w.mul_add(x[f], centroid_x[f]);
                centroid_z[f] = w.mul_add(z[f], centroid_z[f]);
            }
        }
    }
}

/// For each of `windows` windows starting at `t`, the score of the subset query (its frames
/// only, aligned on its own) against the window's frames `t + offset` (columns padded by at least
/// [`SEQUENCE_BLOCK`] frames past the last window's last frame), into `out`.
pub(crate) fn subset_scores(
    columns: &[&[f32]; FEATURE_DIMS],
    extras: &FrameExtras<'_>,
    windows: usize,
    frames: &[SubsetFrame],
    totals: &SubsetTotals,
    align: Align,
    out: &mut Vec<f32>,
) {
    out.clear();
    out.resize(windows.div_ceil(SEQUENCE_BLOCK) * SEQUENCE_BLOCK, 0.0);
    pulp::Arch::new().dispatch(SubsetScan {
        columns,
        extras,
        frames,
        totals,
        align,
        out,
    });
    out.truncate(windows);
}

/// The subset scan as a `pulp` operation (see [`QuantisedScan`] for why not a closure).
struct SubsetScan<'a> {
    columns: &'a [&'a [f32]; FEATURE_DIMS],
    extras: &'a FrameExtras<'a>,
    frames: &'a [SubsetFrame],
    totals: &'a SubsetTotals,
    align: Align,
    out: &'a mut [f32],
}

impl pulp::WithSimd for SubsetScan<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        match self.align {
            Align::Off => subset_blocks::<0>(self),
            Align::Yaw => subset_blocks::<1>(self),
            Align::YawShift => subset_blocks::<2>(self),
        }
    }
}

type Block = [f32; SEQUENCE_BLOCK];

#[inline(always)]
fn subset_blocks<const ALIGN: u8>(scan: SubsetScan<'_>) {
    let SubsetScan {
        columns,
        extras,
        frames,
        totals,
        out,
        ..
    } = scan;
    let FrameExtras {
        energy,
        centroid: [centroid_x, centroid_z],
        spread,
    } = *extras;
    for (block, out) in out.chunks_exact_mut(SEQUENCE_BLOCK).enumerate() {
        let t0 = block * SEQUENCE_BLOCK;
        let mut kappa: Block = [totals.constant; SEQUENCE_BLOCK];
        let mut a: Block = [0.0; SEQUENCE_BLOCK];
        let mut b: Block = [0.0; SEQUENCE_BLOCK];
        let mut gx: Block = [0.0; SEQUENCE_BLOCK];
        let mut gz: Block = [0.0; SEQUENCE_BLOCK];
        for frame in frames {
            let f0 = t0 + frame.offset;
            for slot in 0..7 {
                let [ax, az, bx, bz, vy] = frame.slot[slot];
                let x = &columns[3 * slot][f0..f0 + SEQUENCE_BLOCK];
                let y = &columns[3 * slot + 1][f0..f0 + SEQUENCE_BLOCK];
                let z = &columns[3 * slot + 2][f0..f0 + SEQUENCE_BLOCK];
                for l in 0..SEQUENCE_BLOCK {
                    a[l] = ax.mul_add(x[l], az.mul_add(z[l], a[l]));
                    b[l] = bx.mul_add(x[l], bz.mul_add(z[l], b[l]));
                    kappa[l] = (-vy).mul_add(y[l], kappa[l]);
                }
            }
            let e = &energy[f0..f0 + SEQUENCE_BLOCK];
            for l in 0..SEQUENCE_BLOCK {
                kappa[l] = frame.taper.mul_add(e[l], kappa[l]);
            }
            if let Some(spread) = spread {
                let a = &spread[f0..f0 + SEQUENCE_BLOCK];
                for l in 0..SEQUENCE_BLOCK {
                    kappa[l] = frame.spread.mul_add(a[l], kappa[l]);
                }
            }
            if ALIGN == 2 {
                let cx = &centroid_x[f0..f0 + SEQUENCE_BLOCK];
                let cz = &centroid_z[f0..f0 + SEQUENCE_BLOCK];
                for l in 0..SEQUENCE_BLOCK {
                    gx[l] = frame.taper.mul_add(cx[l], gx[l]);
                    gz[l] = frame.taper.mul_add(cz[l], gz[l]);
                }
            }
        }
        for l in 0..SEQUENCE_BLOCK {
            out[l] = aligned_score::<ALIGN>(
                kappa[l],
                a[l],
                b[l],
                [gx[l], gz[l]],
                totals.centroid,
                totals.inv_vector_total,
            );
        }
    }
}
