//! The eq. 11 score, its closed-form alignment, the window taper and the similarity mapping.
//!
//! # The score of one window
//!
//! A query is `N_f` postures `q_j` (a single posture is repeated), a window is `N_f` consecutive
//! database frames `f_{t+j}`. With the database window rotated about Y by `θ` and shifted along
//! the floor by `s` (the paper's `T(θ, x̄, z̄)`, applied to the whole window as to a clip being
//! placed):
//!
//! ```text
//! S_t = min over θ, s of  Σ_j τ_j [ Σ_i w_i ‖u_ij − (R_θ v_i,t+j + s)‖²  +  Σ_k ω_k (1 − m_kj · R_θ n_k,t+j) ]
//! ```
//!
//! `u`, `v` are the five end-effector vectors (in standing heights), `m`, `n` the two torso
//! normals, `w_i` the vector weights, `ω_k` the normal weights and `τ_j` the taper
//! ([`Taper`], summing to 1). So `D_v` is the paper's weighted squared vector distance and
//! `D_n = Σ ω_k (1 − cos ∠(m_k, n_k))`, the weighted angular difference through the dot product
//! (0 for the same direction, 1 at 90°, 2 opposite).
//!
//! Everything inside the minimum is linear in `cos θ`, `sin θ` and `s` except `|s|²`, so the
//! optimum is closed form (as in Kovar et al.'s motion-graph alignment): `s* = (H − R_θ G) / W`
//! and `θ* = atan2(B', A')`, where `A`, `B` are the weighted sums of the x–z dot and cross products
//! of query and database (normals included), `H`, `G` the weighted x–z centroids of the query and
//! the window vectors and `W = Σ w_i`. See [`WindowSums::score`].
//!
//! [`Align::Off`] skips the alignment (θ = 0, s = 0); [`Align::Yaw`] only rotates; the paper's
//! full `T` is [`Align::YawShift`]. The shift only moves the vectors: normals are directions.

use glam::{Quat, Vec2, Vec3};

use crate::motion::features::{NORMAL_COUNT, PostureFeatures, VECTOR_COUNT};

/// Weights of the eq. 11 score.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SearchWeights {
    /// `w_i^V` for SpineBase → HandRight, HandLeft, AnkleRight, AnkleLeft, Head.
    ///
    /// Default 1 each: every end effector counts the same, and a score of 0.01 per vector is an
    /// effector 10 % of the body height (about 17 cm for an adult) from where the query has it.
    pub vectors: [f32; VECTOR_COUNT],
    /// Weights of the hip and shoulder normals in `D_n`.
    ///
    /// Default 0.05 each: a torso tilted or twisted by 25° relative to the limbs costs
    /// 0.05 · (1 − cos 25°) ≈ 0.005 per normal, as much as one hand 7 % of the height away. The
    /// normals are short baselines (the hips are 25 cm apart), so sensor noise turns them most:
    /// with 5 cm joint noise, weights 0.25 find the source window in the top 5 for 87 % of
    /// postures of the shared clips, 0.05 for 93 % (0 for 91 %).
    pub normals: [f32; NORMAL_COUNT],
}

impl Default for SearchWeights {
    fn default() -> Self {
        Self {
            vectors: [1.0; VECTOR_COUNT],
            normals: [0.05; NORMAL_COUNT],
        }
    }
}

impl SearchWeights {
    /// `W = Σ w_i`, the total vector weight.
    pub fn vector_total(&self) -> f64 {
        self.vectors.iter().map(|&w| f64::from(w)).sum()
    }

    /// The score shown as 50 % similarity: every end effector 10 % of the body height away and
    /// both normals 20° off, `Σ w_i · 0.1² + Σ ω_k (1 − cos 20°)` (0.056 with the defaults).
    pub fn half_similarity_score(&self) -> f64 {
        let vectors = 0.01 * self.vector_total();
        let normals: f64 = self
            .normals
            .iter()
            .map(|&w| f64::from(w) * (1.0 - 20f64.to_radians().cos()))
            .sum();
        vectors + normals
    }

    /// Checks that every weight is finite and not negative and that some vector weight is
    /// positive (the shift alignment divides by `W`).
    pub fn validate(&self) -> Result<(), String> {
        for (name, w) in self
            .vectors
            .iter()
            .map(|w| ("vector", w))
            .chain(self.normals.iter().map(|w| ("normal", w)))
        {
            if !(w.is_finite() && *w >= 0.0) {
                return Err(format!("{name} weight {w} must be finite and ≥ 0"));
            }
        }
        if self.vector_total() <= 0.0 {
            return Err("at least one vector weight must be positive".to_owned());
        }
        Ok(())
    }
}

/// How the database window is aligned to the query before comparing.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Align {
    /// Compare as is: the facing in the world counts.
    Off,
    /// Rotate the window about the vertical axis by the optimal angle.
    #[default]
    Yaw,
    /// The paper's `T(θ, x̄, z̄)`: optimal rotation and floor shift of the vectors.
    YawShift,
}

/// The rigid alignment that gave a window its score: database window → query.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Alignment {
    /// Rotation about +Y applied to the database window, radians.
    pub yaw_rad: f32,
    /// Floor shift (x, z) applied to the rotated database vectors, in standing heights.
    pub shift_xz_heights: Vec2,
}

impl Alignment {
    /// Applies the alignment to database features (the shift moves the vectors only).
    pub fn apply(&self, features: &PostureFeatures) -> PostureFeatures {
        let rotation = Quat::from_rotation_y(self.yaw_rad);
        let shift = Vec3::new(self.shift_xz_heights.x, 0.0, self.shift_xz_heights.y);
        PostureFeatures {
            vectors: features.vectors.map(|v| rotation * v + shift),
            normals: features.normals.map(|n| rotation * n),
        }
    }
}

/// The window taper `τ_j`, `j = 0 … N_f − 1`: a triangle over the central `taper_frames` frames
/// `T` of the window, peaking at its centre and zero outside, normalised to sum to 1. With
/// `T = N_f = 60` it is 1, 2, …, 30, 30, …, 2, 1 over 930; with `N_f = 60, T = 9` it is
/// 1, 2, 3, 4, 5, 4, 3, 2, 1 over 25 on frames 25–33.
///
/// A triangle is the convolution of two boxes (of `⌈T / 2⌉` and `⌊T / 2⌋ + 1` frames), which lets
/// a window sum be taken from two running sums instead of `T` products.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Taper {
    pub window_frames: u32,
    /// `T`, between 1 and `window_frames`.
    pub taper_frames: u32,
}

impl Taper {
    /// A taper over the central `taper_frames` of a window (clamped to `1 ..= window_frames`).
    pub fn new(window_frames: u32, taper_frames: u32) -> Self {
        Self {
            window_frames,
            taper_frames: taper_frames.clamp(1, window_frames.max(1)),
        }
    }

    /// The first window frame with a non-zero weight.
    pub fn offset(&self) -> usize {
        (self.window_frames - self.taper_frames) as usize / 2
    }

    /// The two box lengths whose convolution is the triangle (their product is its raw sum).
    pub(crate) fn boxes(&self) -> (usize, usize) {
        let t = self.taper_frames as usize;
        let first = t.div_ceil(2);
        (first, t + 1 - first)
    }

    /// `τ_j` for the whole window.
    pub fn weights(&self) -> Vec<f64> {
        let (first, second) = self.boxes();
        let total = (first * second) as f64;
        let t = self.taper_frames as usize;
        let mut out = vec![0.0; self.window_frames as usize];
        for (j, w) in out[self.offset()..self.offset() + t].iter_mut().enumerate() {
            *w = (j + 1).min(t - j) as f64 / total;
        }
        out
    }
}

/// Maps a score to the 0–100 % similarity the UI shows: `100 · 2^(−S / S½)` with
/// `S½ =` [`SearchWeights::half_similarity_score`]. 100 % is an exact match, 50 % the half score,
/// 25 % twice it.
pub fn similarity_pct(score: f64, weights: &SearchWeights) -> f32 {
    let half = weights.half_similarity_score().max(f64::MIN_POSITIVE);
    (100.0 * (-score.max(0.0) / half).exp2()) as f32
}

/// The body's facing as a yaw about +Y (0 = facing +Z), from the sum of its two torso normals.
pub fn facing_yaw_rad(features: &PostureFeatures) -> f32 {
    let facing = features.normals[0] + features.normals[1];
    if facing.x.abs() + facing.z.abs() > 1e-6 {
        facing.x.atan2(facing.z)
    } else {
        0.0
    }
}

/// The left/right-swapped posture, mirrored across the vertical plane through the facing
/// `yaw_rad` (use [`facing_yaw_rad`] for the body's own sagittal plane), so that it faces where
/// the original faces.
pub fn mirrored_about_yaw(features: &PostureFeatures, yaw_rad: f32) -> PostureFeatures {
    let to_front = Quat::from_rotation_y(-yaw_rad);
    let back = Quat::from_rotation_y(yaw_rad);
    let fronted = PostureFeatures {
        vectors: features.vectors.map(|v| to_front * v),
        normals: features.normals.map(|n| to_front * n),
    };
    let mirrored = fronted.mirrored_in_x();
    PostureFeatures {
        vectors: mirrored.vectors.map(|v| back * v),
        normals: mirrored.normals.map(|n| back * n),
    }
}

/// Per-dimension coefficients that turn database features into the linear parts of the score
/// for one query posture with its taper weight folded in.
///
/// For database features `f` (the 21 floats of [`PostureFeatures::to_array`]):
/// `a = Σ cos[d] f[d]`, `b = Σ sin[d] f[d]`, `y = Σ vertical[d] f[d]`, so the posture term is
/// `const − y − (a cos θ + b sin θ)` plus the database's own `Σ w_i |v_i|²`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct PostureTerms {
    /// Coefficients of `cos θ` (x and z dims).
    pub cos: [f32; 21],
    /// Coefficients of `sin θ` (x and z dims).
    pub sin: [f32; 21],
    /// Coefficients of the θ-free part (y dims), subtracted.
    pub vertical: [f32; 21],
    /// `τ (Σ w_i |u_i|² + Σ ω_k)`.
    pub constant: f64,
    /// `τ Σ w_i u_i`, x and z: the query's share of `H`.
    pub centroid_xz: [f64; 2],
}

impl PostureTerms {
    /// Terms of query posture `query` with taper weight `taper`.
    pub fn new(query: &PostureFeatures, weights: &SearchWeights, taper: f64) -> Self {
        let mut terms = Self::default();
        let mut constant = 0.0;
        let mut centroid_xz = [0.0f64; 2];
        let items = query
            .vectors
            .iter()
            .zip(weights.vectors)
            .map(|(u, w)| (*u, 2.0 * f64::from(w), true))
            .chain(
                query
                    .normals
                    .iter()
                    .zip(weights.normals)
                    .map(|(m, w)| (*m, f64::from(w), false)),
            );
        for (slot, (u, scale, is_vector)) in items.enumerate() {
            let (x, y, z) = (f64::from(u.x), f64::from(u.y), f64::from(u.z));
            let c = scale * taper;
            let d = 3 * slot;
            terms.cos[d] = (c * x) as f32;
            terms.cos[d + 2] = (c * z) as f32;
            terms.sin[d] = (-c * z) as f32;
            terms.sin[d + 2] = (c * x) as f32;
            terms.vertical[d + 1] = (c * y) as f32;
            if is_vector {
                // scale = 2 w.
                let w = 0.5 * scale;
                constant += w * (x * x + y * y + z * z);
                centroid_xz[0] += w * x;
                centroid_xz[1] += w * z;
            } else {
                constant += scale;
            }
        }
        terms.constant = constant * taper;
        terms.centroid_xz = centroid_xz.map(|c| c * taper);
        terms
    }
}

/// Query-side totals of a whole window (all `N_f` query postures).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct QueryTotals {
    /// `Σ_j τ_j (Σ w_i |u_ij|² + Σ ω_k)`.
    pub constant: f64,
    /// `H`, x and z.
    pub centroid_xz: [f64; 2],
    /// `1 / W`.
    pub inv_vector_total: f64,
}

impl QueryTotals {
    /// Totals over per-posture terms.
    pub fn from_terms<'a>(
        terms: impl IntoIterator<Item = &'a PostureTerms>,
        weights: &SearchWeights,
    ) -> Self {
        let mut totals = Self {
            inv_vector_total: 1.0 / weights.vector_total(),
            ..Self::default()
        };
        for t in terms {
            totals.constant += t.constant;
            totals.centroid_xz[0] += t.centroid_xz[0];
            totals.centroid_xz[1] += t.centroid_xz[1];
        }
        totals
    }
}

/// The database-side sums of one window that the score needs, all taper-weighted.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct WindowSums {
    /// `Σ τ (Σ w_i |v_i|²) − y`: the θ-free part.
    pub kappa: f64,
    /// Coefficient of `cos θ` (with the query folded in).
    pub a: f64,
    /// Coefficient of `sin θ`.
    pub b: f64,
    /// `G`, the taper-weighted vector centroid of the window (Σ w_i v_i), x and z.
    pub centroid_xz: [f64; 2],
}

impl WindowSums {
    /// The window's score and the alignment that achieves it.
    pub fn score(&self, query: &QueryTotals, align: Align) -> (f64, Alignment) {
        let base = query.constant + self.kappa;
        match align {
            Align::Off => (base - self.a, Alignment::default()),
            Align::Yaw => {
                let yaw = self.b.atan2(self.a);
                (
                    base - self.a.hypot(self.b),
                    Alignment {
                        yaw_rad: yaw as f32,
                        shift_xz_heights: Vec2::ZERO,
                    },
                )
            }
            Align::YawShift => {
                let [hx, hz] = query.centroid_xz;
                let [gx, gz] = self.centroid_xz;
                let inv_w = query.inv_vector_total;
                let a = self.a - 2.0 * inv_w * (hx * gx + hz * gz);
                let b = self.b - 2.0 * inv_w * (hx * gz - hz * gx);
                let score = base - inv_w * (hx * hx + hz * hz + gx * gx + gz * gz) - a.hypot(b);
                let yaw = b.atan2(a);
                let (sin, cos) = yaw.sin_cos();
                // s* = (H − R G) / W with R G = (gx cos + gz sin, −gx sin + gz cos).
                let shift = Vec2::new(
                    (inv_w * (hx - (gx * cos + gz * sin))) as f32,
                    (inv_w * (hz - (-gx * sin + gz * cos))) as f32,
                );
                (
                    score,
                    Alignment {
                        yaw_rad: yaw as f32,
                        shift_xz_heights: shift,
                    },
                )
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn taper_peaks_in_the_middle_and_sums_to_one() {
        for (n, t) in [
            (1, 1),
            (2, 2),
            (3, 3),
            (59, 59),
            (60, 60),
            (61, 61),
            (60, 9),
            (60, 10),
            (7, 1),
        ] {
            let taper = Taper::new(n, t);
            let w = taper.weights();
            assert_eq!(w.len(), n as usize);
            assert!(
                (w.iter().sum::<f64>() - 1.0).abs() < 1e-12,
                "n = {n}, t = {t}"
            );
            let (a, b) = taper.boxes();
            assert_eq!(a + b - 1, t as usize, "boxes convolve to the taper");
            assert_eq!(w.iter().filter(|&&x| x > 0.0).count(), t as usize);
            let peak = w.iter().copied().fold(0.0, f64::max);
            assert!(
                w[n as usize / 2] == peak || w[(n as usize - 1) / 2] == peak,
                "peak at the centre"
            );
        }
        let w = Taper::new(60, 60).weights();
        assert!((w[0] * 930.0 - 1.0).abs() < 1e-12 && (w[29] * 930.0 - 30.0).abs() < 1e-12);
        let w = Taper::new(60, 9).weights();
        assert!(
            w[24] == 0.0
                && (w[25] * 25.0 - 1.0).abs() < 1e-12
                && (w[29] * 25.0 - 5.0).abs() < 1e-12
        );
        assert_eq!(Taper::new(60, 100).taper_frames, 60);
    }

    #[test]
    fn similarity_is_100_at_zero_and_50_at_the_half_score() {
        let w = SearchWeights::default();
        assert!((similarity_pct(0.0, &w) - 100.0).abs() < 1e-4);
        assert!((similarity_pct(w.half_similarity_score(), &w) - 50.0).abs() < 1e-4);
        assert!((similarity_pct(-1e-9, &w) - 100.0).abs() < 1e-4);
        assert!((w.half_similarity_score() - 0.056).abs() < 1e-3);
    }

    #[test]
    fn mirroring_a_turned_pose_keeps_its_facing() {
        let skeleton = crate::skeleton::Skeleton::default();
        let mut rest = skeleton.rest_positions_m();
        // Left hand forward: the mirror has the right hand forward.
        rest[crate::skeleton::Joint::HandLeft.index()] = Vec3::new(0.2, 0.4, 0.6);
        let features = PostureFeatures::from_positions(&rest, 1.0);
        let turn = Quat::from_rotation_y(1.0);
        let turned = PostureFeatures {
            vectors: features.vectors.map(|v| turn * v),
            normals: features.normals.map(|n| turn * n),
        };
        let expected = features.mirrored_in_x();
        let got = mirrored_about_yaw(&turned, facing_yaw_rad(&turned));
        for (e, g) in expected.vectors.iter().zip(got.vectors) {
            assert!((turn * *e - g).length() < 1e-5, "{e} vs {g}");
        }
    }
}
