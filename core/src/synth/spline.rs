//! Clamped uniform cubic B-splines in the floor plane: least-squares fitting, evaluation, local
//! control-point edits and a tabulated, invertible arc-length parameterisation.
//!
//! Floor vectors are `Vec2 { x: world x, y: world z }` in metres. A curve with `n ≥ 4` control
//! points has `n − 3` spans over `u ∈ [0, 1]` on the knot vector `[0,0,0,0, 1/m, …, 1,1,1,1]`, so it
//! starts at the first control point and ends at the last, and moving one control point changes
//! at most the four spans that point influences (B-spline locality).

use glam::Vec2;

/// The degree of every spline here.
const DEGREE: usize = 3;

/// Arc-length table resolution: chords per span. 16 chords keep the chord-sum error of a span
/// turning by 90° under 0.1 %.
const CHORDS_PER_SPAN: usize = 16;

/// Why a least-squares fit failed.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FitError {
    #[error("a cubic B-spline needs at least 4 control points, got {0}")]
    TooFewControlPoints(usize),
    #[error("need at least 2 samples to fit, got {0}")]
    TooFewSamples(usize),
    #[error("the normal equations are singular")]
    Singular,
}

/// A clamped uniform cubic B-spline over floor points.
#[derive(Clone, Debug, PartialEq)]
pub struct CubicBSpline {
    control_points_m: Vec<Vec2>,
}

/// Basis functions of one parameter value: the first control point they weigh and the weights of
/// it and the next three, for the position and its derivative `d/du`.
#[derive(Clone, Copy, Debug)]
struct Basis {
    first: usize,
    values: [f32; 4],
    derivatives: [f32; 4],
}

impl CubicBSpline {
    /// A spline through these control points (at least 4).
    pub fn from_control_points(control_points_m: Vec<Vec2>) -> Result<Self, FitError> {
        if control_points_m.len() < DEGREE + 1 {
            return Err(FitError::TooFewControlPoints(control_points_m.len()));
        }
        Ok(Self { control_points_m })
    }

    /// Least-squares fit of `control_count` control points to samples `points_m[k]` at parameters
    /// `params[k]` (non-decreasing, in [0, 1]). The end control points are pinned to the first and
    /// last sample so the curve starts and ends where the samples do. A small second-difference
    /// penalty (`smoothing`, relative to the data term) keeps control points of spans without
    /// samples well defined instead of letting them fly off.
    pub fn fit(
        points_m: &[Vec2],
        params: &[f32],
        control_count: usize,
        smoothing: f32,
    ) -> Result<Self, FitError> {
        debug_assert_eq!(points_m.len(), params.len(), "one parameter per sample");
        if control_count < DEGREE + 1 {
            return Err(FitError::TooFewControlPoints(control_count));
        }
        let (Some(&first), Some(&last)) = (points_m.first(), points_m.last()) else {
            return Err(FitError::TooFewSamples(points_m.len()));
        };
        if points_m.len() < 2 {
            return Err(FitError::TooFewSamples(points_m.len()));
        }
        let mut spline = Self {
            control_points_m: vec![first; control_count],
        };
        spline.control_points_m[control_count - 1] = last;
        // Unknowns are the interior control points 1..n-1; `band[i][d]` is A[i][i-d].
        let unknowns = control_count - 2;
        let mut band = vec![[0.0f64; 4]; unknowns];
        let mut rhs = vec![[0.0f64; 2]; unknowns];
        let fixed = |c: usize| -> Option<Vec2> {
            if c == 0 {
                Some(first)
            } else if c == control_count - 1 {
                Some(last)
            } else {
                None
            }
        };
        for (&p, &u) in points_m.iter().zip(params) {
            let basis = spline.basis(u);
            let mut target = [f64::from(p.x), f64::from(p.y)];
            for (k, &w) in basis.values.iter().enumerate() {
                if let Some(q) = fixed(basis.first + k) {
                    target[0] -= f64::from(w * q.x);
                    target[1] -= f64::from(w * q.y);
                }
            }
            for (a, &wa) in basis.values.iter().enumerate() {
                let ca = basis.first + a;
                if fixed(ca).is_some() {
                    continue;
                }
                let ia = ca - 1;
                rhs[ia][0] += f64::from(wa) * target[0];
                rhs[ia][1] += f64::from(wa) * target[1];
                for (b, &wb) in basis.values.iter().enumerate().take(a + 1) {
                    let cb = basis.first + b;
                    if fixed(cb).is_none() {
                        band[ia][ca - cb] += f64::from(wa) * f64::from(wb);
                    }
                }
            }
        }
        // Second differences P[r] − 2 P[r+1] + P[r+2], weighted relative to the samples per control.
        let lambda = f64::from(smoothing) * (points_m.len() as f64 / control_count as f64).max(1.0);
        for r in 0..control_count - 2 {
            let terms = [(r, 1.0f64), (r + 1, -2.0), (r + 2, 1.0)];
            let mut target = [0.0f64; 2];
            for &(c, w) in &terms {
                if let Some(q) = fixed(c) {
                    target[0] -= w * f64::from(q.x);
                    target[1] -= w * f64::from(q.y);
                }
            }
            for (a, &(ca, wa)) in terms.iter().enumerate() {
                if fixed(ca).is_some() {
                    continue;
                }
                rhs[ca - 1][0] += lambda * wa * target[0];
                rhs[ca - 1][1] += lambda * wa * target[1];
                for &(cb, wb) in terms.iter().take(a + 1) {
                    if fixed(cb).is_none() {
                        band[ca - 1][ca - cb] += lambda * wa * wb;
                    }
                }
            }
        }
        let solution = solve_banded_spd(&mut band, &rhs)?;
        for (i, [x, y]) in solution.into_iter().enumerate() {
            spline.control_points_m[i + 1] = Vec2::new(x as f32, y as f32);
        }
        Ok(spline)
    }

    /// The control points, in order.
    pub fn control_points_m(&self) -> &[Vec2] {
        &self.control_points_m
    }

    /// Number of polynomial spans.
    pub fn span_count(&self) -> usize {
        self.control_points_m.len() - DEGREE
    }

    /// Moves one control point; returns the range of spans whose shape changed, or `None` if the
    /// index is out of range.
    pub fn set_control_point(
        &mut self,
        index: usize,
        position_m: Vec2,
    ) -> Option<std::ops::Range<usize>> {
        let point = self.control_points_m.get_mut(index)?;
        *point = position_m;
        Some(self.spans_of_control_point(index))
    }

    /// The spans a control point influences.
    pub fn spans_of_control_point(&self, index: usize) -> std::ops::Range<usize> {
        let first = index.saturating_sub(DEGREE);
        let end = (index + 1).min(self.span_count());
        first..end.max(first)
    }

    /// The point at parameter `u` (clamped to [0, 1]).
    pub fn point(&self, u: f32) -> Vec2 {
        let basis = self.basis(u);
        self.combine(basis.first, &basis.values)
    }

    /// The point and the derivative `dP/du` at parameter `u`.
    pub fn point_and_derivative(&self, u: f32) -> (Vec2, Vec2) {
        let basis = self.basis(u);
        (
            self.combine(basis.first, &basis.values),
            self.combine(basis.first, &basis.derivatives),
        )
    }

    fn combine(&self, first: usize, weights: &[f32; 4]) -> Vec2 {
        let points = &self.control_points_m[first..first + 4];
        points
            .iter()
            .zip(weights)
            .fold(Vec2::ZERO, |acc, (&p, &w)| acc + p * w)
    }

    fn knot(&self, index: usize) -> f32 {
        let spans = self.span_count() as f32;
        ((index as f32 - DEGREE as f32) / spans).clamp(0.0, 1.0)
    }

    /// The basis at `u`: the closed form of the uniform cubic B-spline on interior spans (whose
    /// seven knots are evenly spaced), Cox–de Boor near the clamped ends.
    fn basis(&self, u: f32) -> Basis {
        let spans = self.span_count();
        let u = if u.is_finite() {
            u.clamp(0.0, 1.0)
        } else {
            0.0
        };
        let span = ((u * spans as f32) as usize).min(spans - 1);
        if span >= DEGREE && span + DEGREE < spans {
            let m = spans as f32;
            let t = u * m - span as f32;
            let s = 1.0 - t;
            let (t2, t3) = (t * t, t * t * t);
            return Basis {
                first: span,
                values: [
                    s * s * s / 6.0,
                    (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0,
                    (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0,
                    t3 / 6.0,
                ],
                derivatives: [
                    -0.5 * s * s * m,
                    (1.5 * t2 - 2.0 * t) * m,
                    (-1.5 * t2 + t + 0.5) * m,
                    0.5 * t2 * m,
                ],
            };
        }
        self.basis_de_boor(u, span)
    }

    /// Cox–de Boor (The NURBS Book, A2.2) plus first derivatives from the degree-2 functions.
    fn basis_de_boor(&self, u: f32, span: usize) -> Basis {
        let i = span + DEGREE;
        let mut n = [1.0f32, 0.0, 0.0, 0.0];
        let mut left = [0.0f32; 4];
        let mut right = [0.0f32; 4];
        let mut quadratic = [0.0f32; 3];
        for k in 1..=DEGREE {
            left[k] = u - self.knot(i + 1 - k);
            right[k] = self.knot(i + k) - u;
            let mut saved = 0.0;
            for r in 0..k {
                let denominator = right[r + 1] + left[k - r];
                let temp = if denominator > 0.0 {
                    n[r] / denominator
                } else {
                    0.0
                };
                n[r] = saved + right[r + 1] * temp;
                saved = left[k - r] * temp;
            }
            n[k] = saved;
            if k == DEGREE - 1 {
                quadratic.copy_from_slice(&n[..3]);
            }
        }
        // d/du N_{c,3} = 3 (N_{c,2} / (t_{c+3} − t_c) − N_{c+1,2} / (t_{c+4} − t_{c+1})), where the
        // degree-2 functions alive on this span are N_{i−2,2}, N_{i−1,2}, N_{i,2}.
        let first = i - DEGREE;
        let quadratic_of = |c: usize| -> f32 {
            if c + 2 >= i && c <= i {
                quadratic[c + 2 - i]
            } else {
                0.0
            }
        };
        let ratio = |value: f32, width: f32| if width > 0.0 { value / width } else { 0.0 };
        let mut derivatives = [0.0f32; 4];
        for (k, d) in derivatives.iter_mut().enumerate() {
            let c = first + k;
            *d = 3.0
                * (ratio(quadratic_of(c), self.knot(c + 3) - self.knot(c))
                    - ratio(quadratic_of(c + 1), self.knot(c + 4) - self.knot(c + 1)));
        }
        Basis {
            first,
            values: n,
            derivatives,
        }
    }
}

/// Solves `A x = b` for a symmetric positive definite band matrix with half-bandwidth 3, stored as
/// `band[i][d] = A[i][i − d]`, by Cholesky factorisation in place. Two right-hand sides (x and z).
fn solve_banded_spd(band: &mut [[f64; 4]], rhs: &[[f64; 2]]) -> Result<Vec<[f64; 2]>, FitError> {
    let n = band.len();
    for i in 0..n {
        for d in (0..4).rev() {
            if d > i {
                continue;
            }
            let j = i - d;
            let mut sum = band[i][d];
            for k in i.saturating_sub(3)..j {
                if j - k <= 3 {
                    sum -= band[i][i - k] * band[j][j - k];
                }
            }
            if d == 0 {
                if sum.is_nan() || sum <= 1e-12 {
                    return Err(FitError::Singular);
                }
                band[i][0] = sum.sqrt();
            } else {
                band[i][d] = sum / band[j][0];
            }
        }
    }
    let mut y = vec![[0.0f64; 2]; n];
    for i in 0..n {
        let mut sum = rhs[i];
        for k in i.saturating_sub(3)..i {
            sum[0] -= band[i][i - k] * y[k][0];
            sum[1] -= band[i][i - k] * y[k][1];
        }
        y[i] = [sum[0] / band[i][0], sum[1] / band[i][0]];
    }
    for i in (0..n).rev() {
        let mut sum = y[i];
        for k in i + 1..(i + 4).min(n) {
            sum[0] -= band[k][k - i] * y[k][0];
            sum[1] -= band[k][k - i] * y[k][1];
        }
        y[i] = [sum[0] / band[i][0], sum[1] / band[i][0]];
    }
    Ok(y)
}

/// The arc length `Â(u)` of a spline, tabulated as chord sums at `CHORDS_PER_SPAN` uniform
/// parameter steps per span, and its inverse by bisection plus linear interpolation.
#[derive(Clone, Debug, PartialEq)]
pub struct ArcLengthTable {
    /// Length of each chord, span-major.
    chord_lengths_m: Vec<f32>,
    /// Arc length at each table parameter `k / (spans · CHORDS_PER_SPAN)`; starts at 0.
    arc_m: Vec<f32>,
    /// Heading of each chord (`atan2(x, z)`, in (−π, π]).
    chord_heading_raw_rad: Vec<f32>,
    /// The same unwrapped along the curve so it has no 2π jumps: a curve that loops twice ends
    /// 4π from where it started.
    chord_heading_rad: Vec<f32>,
    /// The same as unit floor directions (`sin`, `cos` of the heading).
    chord_direction: Vec<Vec2>,
}

impl ArcLengthTable {
    /// Tabulates a spline.
    pub fn new(spline: &CubicBSpline) -> Self {
        let chords = spline.span_count() * CHORDS_PER_SPAN;
        let mut table = Self {
            chord_lengths_m: vec![0.0; chords],
            arc_m: vec![0.0; chords + 1],
            chord_heading_raw_rad: vec![0.0; chords],
            chord_heading_rad: vec![0.0; chords],
            chord_direction: vec![Vec2::Y; chords],
        };
        table.update(spline, 0..spline.span_count());
        table
    }

    /// Re-measures the given spans after a control-point edit: O(spans changed) chords plus one
    /// prefix sum from the first changed span on.
    pub fn update(&mut self, spline: &CubicBSpline, spans: std::ops::Range<usize>) {
        let chords = self.chord_lengths_m.len() as f32;
        let first_chord = spans.start * CHORDS_PER_SPAN;
        let end_chord = (spans.end * CHORDS_PER_SPAN).min(self.chord_lengths_m.len());
        let mut previous = spline.point(first_chord as f32 / chords);
        for chord in first_chord..end_chord {
            let next = spline.point((chord + 1) as f32 / chords);
            let step = next - previous;
            self.chord_lengths_m[chord] = step.length();
            // Zero-length chords take their predecessor's heading.
            (
                self.chord_heading_raw_rad[chord],
                self.chord_direction[chord],
            ) = if step.length() > 1e-7 {
                (step.x.atan2(step.y), step / step.length())
            } else if chord > 0 {
                (
                    self.chord_heading_raw_rad[chord - 1],
                    self.chord_direction[chord - 1],
                )
            } else {
                (0.0, Vec2::Y)
            };
            previous = next;
        }
        for chord in first_chord..self.chord_lengths_m.len() {
            self.arc_m[chord + 1] = self.arc_m[chord] + self.chord_lengths_m[chord];
            let raw = self.chord_heading_raw_rad[chord];
            self.chord_heading_rad[chord] = match chord.checked_sub(1) {
                Some(previous) => {
                    let before = self.chord_heading_rad[previous];
                    before + super::floor_angle::wrap_angle(raw - before)
                }
                None => raw,
            };
        }
    }

    /// The unwrapped heading of the unit `tangent` at parameter `u`: the heading of the chord
    /// containing `u` plus the small turn from that chord to the tangent. The turn's tangent
    /// `x` is at most 1/8 on a smooth curve, where `atan x` is its odd series to `x¹¹` (the next
    /// term is under 10⁻¹³ of it); sharper turns (cusps) take `atan2`.
    pub fn unwrapped_heading_rad(&self, u: f32, tangent: Vec2) -> f32 {
        let chords = self.chord_heading_rad.len();
        let chord = ((u.clamp(0.0, 1.0) * chords as f32) as usize).min(chords - 1);
        let near = self.chord_heading_rad[chord];
        let direction = self.chord_direction[chord];
        // Sine and cosine of the turn from the chord's heading to the tangent's.
        let sin = tangent.x * direction.y - tangent.y * direction.x;
        let cos = tangent.dot(direction);
        if cos > 0.0 && sin.abs() <= 0.125 * cos {
            let x = sin / cos;
            let x2 = x * x;
            let series = 1.0
                + x2 * (-1.0 / 3.0
                    + x2 * (1.0 / 5.0 + x2 * (-1.0 / 7.0 + x2 * (1.0 / 9.0 - x2 / 11.0))));
            return near + x * series;
        }
        near + super::floor_angle::wrap_angle(tangent.x.atan2(tangent.y) - near)
    }

    /// Total arc length in metres.
    pub fn length_m(&self) -> f32 {
        self.arc_m.last().copied().unwrap_or(0.0)
    }

    /// `Â(u)`: arc length from the start to parameter `u` (clamped to [0, 1]).
    pub fn arc_at_u(&self, u: f32) -> f32 {
        let chords = self.chord_lengths_m.len();
        let x = u.clamp(0.0, 1.0) * chords as f32;
        let chord = (x as usize).min(chords - 1);
        let fraction = x - chord as f32;
        self.arc_m[chord] + fraction * self.chord_lengths_m[chord]
    }

    /// `Â⁻¹(s)`: the parameter at arc length `arc_m` (clamped to [0, length]).
    pub fn u_at_arc(&self, arc_m: f32) -> f32 {
        self.u_at_arc_from(arc_m, |table| table.partition_point(|&a| a <= arc_m))
    }

    /// [`Self::u_at_arc`] for arc lengths met in order (the frames of a dance): the search starts
    /// from the chord `chord` found last time and walks, and `chord` is updated. Gives exactly
    /// what `u_at_arc` gives.
    pub fn u_at_arc_near(&self, arc_m: f32, chord: &mut usize) -> f32 {
        self.u_at_arc_from(arc_m, |table| {
            // `partition_point` of a sorted table: one past the last entry ≤ arc_m.
            let mut end = (*chord + 1).min(table.len());
            while end < table.len() && table[end] <= arc_m {
                end += 1;
            }
            while end > 0 && table[end - 1] > arc_m {
                end -= 1;
            }
            *chord = end.saturating_sub(1);
            end
        })
    }

    /// The parameter at `arc_m`, with `end_of_chord` giving the number of table entries ≤ `arc_m`.
    fn u_at_arc_from(&self, arc_m: f32, end_of_chord: impl FnOnce(&[f32]) -> usize) -> f32 {
        let chords = self.chord_lengths_m.len();
        let length = self.length_m();
        if length <= 0.0 || !arc_m.is_finite() || arc_m <= 0.0 {
            return 0.0;
        }
        if arc_m >= length {
            return 1.0;
        }
        // The last table entry ≤ arc_m; chords of zero length are skipped.
        let chord = (end_of_chord(&self.arc_m) - 1).min(chords - 1);
        let chord_length = self.chord_lengths_m[chord];
        let fraction = if chord_length > 0.0 {
            ((arc_m - self.arc_m[chord]) / chord_length).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (chord as f32 + fraction) / chords as f32
    }

    /// The arc length at the start of a span.
    pub fn arc_at_span_start(&self, span: usize) -> f32 {
        self.arc_m[(span * CHORDS_PER_SPAN).min(self.arc_m.len() - 1)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle(count: usize, radius_m: f32) -> Vec<Vec2> {
        (0..count)
            .map(|k| {
                let a = std::f32::consts::TAU * k as f32 / (count - 1) as f32;
                Vec2::new(radius_m * a.cos(), radius_m * a.sin())
            })
            .collect()
    }

    #[test]
    fn fit_follows_a_circle_and_derivative_matches_differences() {
        let points = circle(400, 2.0);
        let params: Vec<f32> = (0..400).map(|k| k as f32 / 399.0).collect();
        let spline = CubicBSpline::fit(&points, &params, 12, 1e-4).unwrap();
        assert_eq!(spline.control_points_m()[0], points[0]);
        let worst = points
            .iter()
            .zip(&params)
            .map(|(p, &u)| (spline.point(u) - *p).length())
            .fold(0.0f32, f32::max);
        assert!(worst < 0.01, "worst fit error {worst} m");
        for u in [0.001f32, 0.13, 0.5, 0.77, 0.998] {
            let h = 1e-3;
            let numeric = (spline.point(u + h) - spline.point(u - h)) / (2.0 * h);
            let (_, analytic) = spline.point_and_derivative(u);
            assert!(
                (numeric - analytic).length() < 0.02 * analytic.length(),
                "u {u}: {numeric} vs {analytic}"
            );
        }
        let table = ArcLengthTable::new(&spline);
        let length = table.length_m();
        assert!(
            (length - std::f32::consts::TAU * 2.0).abs() < 0.02,
            "{length}"
        );
        for s in [0.0, 1.0, 5.5, length] {
            let back = table.arc_at_u(table.u_at_arc(s));
            assert!((back - s).abs() < 1e-3, "{s} → {back}");
        }
    }

    #[test]
    fn moving_a_control_point_changes_only_its_spans() {
        let points: Vec<Vec2> = (0..100).map(|k| Vec2::new(k as f32 * 0.1, 0.0)).collect();
        let params: Vec<f32> = (0..100).map(|k| k as f32 / 99.0).collect();
        let mut spline = CubicBSpline::fit(&points, &params, 10, 1e-4).unwrap();
        let mut table = ArcLengthTable::new(&spline);
        let before = spline.clone();
        let spans = spline
            .set_control_point(5, Vec2::new(4.5, 1.0))
            .expect("index in range");
        assert_eq!(spans, 2..6);
        table.update(&spline, spans.clone());
        assert_eq!(table, ArcLengthTable::new(&spline));
        let spans_total = spline.span_count() as f32;
        for k in 0..=70 {
            let u = k as f32 / 70.0;
            let span = (u * spans_total) as usize;
            let moved = (spline.point(u) - before.point(u)).length();
            if span < 2 || (span >= 6 && u < 1.0) {
                assert!(moved < 1e-6, "u {u} (span {span}) moved {moved}");
            }
        }
        assert!(spline.point(0.45).y > 0.1);
    }

    #[test]
    fn closed_form_interior_basis_matches_de_boor() {
        let spline = CubicBSpline::from_control_points(
            (0..12)
                .map(|k| Vec2::new(k as f32, (k * k) as f32 * 0.1))
                .collect(),
        )
        .unwrap();
        for k in 0..=900 {
            let u = k as f32 / 900.0;
            let spans = spline.span_count();
            let span = ((u * spans as f32) as usize).min(spans - 1);
            let fast = spline.basis(u);
            let reference = spline.basis_de_boor(u, span);
            assert_eq!(fast.first, reference.first);
            for c in 0..4 {
                assert!((fast.values[c] - reference.values[c]).abs() < 1e-5, "u {u}");
                assert!(
                    (fast.derivatives[c] - reference.derivatives[c]).abs() < 1e-3,
                    "u {u}: {:?} vs {:?}",
                    fast.derivatives,
                    reference.derivatives
                );
            }
        }
    }

    #[test]
    fn sparse_samples_stay_finite() {
        let points = [Vec2::ZERO, Vec2::new(1.0, 0.0)];
        let spline = CubicBSpline::fit(&points, &[0.0, 1.0], 8, 1e-3).unwrap();
        for p in spline.control_points_m() {
            assert!(p.is_finite() && p.y.abs() < 1e-5, "{p}");
        }
        assert!(CubicBSpline::from_control_points(vec![Vec2::ZERO; 3]).is_err());
    }
}
