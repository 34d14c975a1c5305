//! The drawn floor path: rough input points → Gaussian smoothing → a cubic B-spline with
//! `N_c + 1` control points (paper eq. 12) → arc-length parameterisation `Â(u)`.
//!
//! Points are in the `floor` space: `Vec2 { x: world x, y: world z }`, metres. Headings are yaw
//! angles about +Y in radians, 0 facing +Z, `π/2` facing +X (`heading = atan2(x, z)`).
//!
//! ## Choosing `N_c` (eq. 12) and what `S_f` means
//! `N_c = ⌈Σ S_f ‖s_i − s_{i−1}‖⌉ = ⌈S_f · L⌉` for a smoothed path of length `L` metres, so `S_f`
//! is control spans per metre. The paper calls it "the ratio of a user's height and average of
//! step lengths, approximately 0.41"; 0.41 is in fact step length over stature (gait studies put
//! an adult's step at 0.41–0.45 × stature), so one span covers `1 / S_f ≈ 2.4 m`, about three
//! and a half steps of a 1.75 m dancer (step ≈ 0.72 m). A smaller `S_f` gives a smoother curve
//! that ignores more of the drawing's wiggles; a larger one follows tighter detail. For a dancer
//! of other proportions use [`PathParams::for_dancer`] (step length / height, per metre).
//!
//! ## Degenerate input
//! No points or non-finite points are errors. Repeated points are dropped. A single point, or
//! points that all coincide, give a zero-length path at that point facing +Z. Every path is
//! extended straight along its end tangents, so clips that travel further than the drawn path
//! continue straight past its end (and in place clips before its start stay put). Self-crossing
//! loops need nothing special: the arc length follows the drawing order.

use glam::Vec2;
use serde::{Deserialize, Serialize};

use super::spline::{ArcLengthTable, CubicBSpline, FitError};

/// How a drawn path is smoothed and fitted.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PathParams {
    /// `S_f` of eq. 12: control spans per metre of smoothed path.
    pub scale_factor_per_m: f32,
    /// Width of the 1D Gaussian filter in samples (the paper's window of 8).
    pub smoothing_window: usize,
    /// The drawn polyline is resampled at this spacing before smoothing, so the filter and the fit
    /// behave the same for a 60 Hz mouse, a 240 Hz pen or a few clicked points.
    pub sample_spacing_m: f32,
}

impl Default for PathParams {
    fn default() -> Self {
        Self {
            scale_factor_per_m: 0.41,
            smoothing_window: 8,
            sample_spacing_m: 0.05,
        }
    }
}

impl PathParams {
    /// Parameters whose `S_f` is this dancer's step length over height (per metre).
    pub fn for_dancer(height_m: f32, step_length_m: f32) -> Self {
        let default = Self::default();
        let ratio = step_length_m / height_m;
        Self {
            scale_factor_per_m: if ratio.is_finite() && ratio > 0.0 {
                ratio
            } else {
                default.scale_factor_per_m
            },
            ..default
        }
    }
}

/// Why a path could not be built or edited.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PathError {
    #[error("the drawn path has no points")]
    Empty,
    #[error("drawn point {index} is not finite")]
    NonFinite { index: usize },
    #[error("control point {index} does not exist (the path has {count})")]
    NoSuchControlPoint { index: usize, count: usize },
    #[error("control point {index} is not finite")]
    NonFiniteControlPoint { index: usize },
    #[error(transparent)]
    Fit(#[from] FitError),
}

/// A point on the path with its direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathSample {
    /// Position on the floor, metres.
    pub position_m: Vec2,
    /// Unit tangent in the direction of travel.
    pub tangent: Vec2,
    /// Yaw of the tangent, radians (`atan2(x, z)`), unwrapped along the path: it changes
    /// continuously with arc length, without 2π jumps, so loops add up.
    pub heading_rad: f32,
}

/// Where the last [`FloorPath::sample_near`] found its arc length, so the next search starts
/// there.
#[derive(Clone, Copy, Debug, Default)]
pub struct PathCursor {
    chord: usize,
}

/// A fitted path: the drawn points, their smoothed resampling, the spline and its arc length.
#[derive(Clone, Debug, PartialEq)]
pub struct FloorPath {
    params: PathParams,
    drawn_m: Vec<Vec2>,
    smoothed_m: Vec<Vec2>,
    spline: CubicBSpline,
    arc: ArcLengthTable,
}

impl FloorPath {
    /// Fits a path to drawn points (any density, in drawing order).
    pub fn fit(drawn_m: &[Vec2], params: &PathParams) -> Result<Self, PathError> {
        if drawn_m.is_empty() {
            return Err(PathError::Empty);
        }
        if let Some(index) = drawn_m.iter().position(|p| !p.is_finite()) {
            return Err(PathError::NonFinite { index });
        }
        let resampled = resample_polyline(drawn_m, params.sample_spacing_m);
        let smoothed = gaussian_smooth(&resampled, params.smoothing_window);
        let lengths: Vec<f32> = smoothed.windows(2).map(|w| w[0].distance(w[1])).collect();
        let length_m: f32 = lengths.iter().sum();
        let spline = if length_m > 0.0 && smoothed.len() >= 2 {
            let control_count = control_point_count(length_m, params).min(smoothed.len().max(4));
            let mut params_u = Vec::with_capacity(smoothed.len());
            let mut arc = 0.0;
            params_u.push(0.0);
            for l in &lengths {
                arc += l;
                params_u.push(arc / length_m);
            }
            CubicBSpline::fit(&smoothed, &params_u, control_count, 1e-4)?
        } else {
            CubicBSpline::from_control_points(vec![drawn_m[0]; 4])?
        };
        let arc = ArcLengthTable::new(&spline);
        Ok(Self {
            params: *params,
            drawn_m: drawn_m.to_vec(),
            smoothed_m: smoothed,
            spline,
            arc,
        })
    }

    /// A path from saved control points (a project file), keeping the drawn points for display.
    pub fn from_control_points(
        drawn_m: Vec<Vec2>,
        control_points_m: Vec<Vec2>,
        params: &PathParams,
    ) -> Result<Self, PathError> {
        if let Some(index) = control_points_m.iter().position(|p| !p.is_finite()) {
            return Err(PathError::NonFiniteControlPoint { index });
        }
        if let Some(index) = drawn_m.iter().position(|p| !p.is_finite()) {
            return Err(PathError::NonFinite { index });
        }
        let spline = CubicBSpline::from_control_points(control_points_m)?;
        let arc = ArcLengthTable::new(&spline);
        let smoothed_m = gaussian_smooth(
            &resample_polyline(&drawn_m, params.sample_spacing_m),
            params.smoothing_window,
        );
        Ok(Self {
            params: *params,
            drawn_m,
            smoothed_m,
            spline,
            arc,
        })
    }

    /// The parameters the path was fitted with.
    pub fn params(&self) -> &PathParams {
        &self.params
    }

    /// The points as drawn.
    pub fn drawn_points_m(&self) -> &[Vec2] {
        &self.drawn_m
    }

    /// The resampled, smoothed points the spline was fitted to (`s_i` of eq. 12).
    pub fn smoothed_points_m(&self) -> &[Vec2] {
        &self.smoothed_m
    }

    /// The `N_c + 1` control points.
    pub fn control_points_m(&self) -> &[Vec2] {
        self.spline.control_points_m()
    }

    /// Moves one control point. Only the (at most four) spans it influences change shape, and
    /// only their arc-length table entries are re-measured. Returns the arc length (unchanged by
    /// the edit) from which the curve's arc-length parameterisation changed.
    pub fn set_control_point(&mut self, index: usize, position_m: Vec2) -> Result<f32, PathError> {
        if !position_m.is_finite() {
            return Err(PathError::NonFiniteControlPoint { index });
        }
        let count = self.control_points_m().len();
        let spans = self
            .spline
            .set_control_point(index, position_m)
            .ok_or(PathError::NoSuchControlPoint { index, count })?;
        self.arc.update(&self.spline, spans.clone());
        Ok(self.arc.arc_at_span_start(spans.start))
    }

    /// Length of the fitted curve in metres.
    pub fn length_m(&self) -> f32 {
        self.arc.length_m()
    }

    /// `Â(u)`: arc length at curve parameter `u ∈ [0, 1]`.
    pub fn arc_at_u(&self, u: f32) -> f32 {
        self.arc.arc_at_u(u)
    }

    /// `Â⁻¹(s)`: curve parameter at arc length `arc_m` (clamped to the curve).
    pub fn u_at_arc(&self, arc_m: f32) -> f32 {
        self.arc.u_at_arc(arc_m)
    }

    /// The curve point at parameter `u` (for drawing the curve).
    pub fn point_at_u(&self, u: f32) -> Vec2 {
        self.spline.point(u)
    }

    /// The point and direction at arc length `arc_m`; beyond either end the path continues
    /// straight along its end tangent.
    pub fn sample(&self, arc_m: f32) -> PathSample {
        let clamped = arc_m.clamp(0.0, self.length_m());
        self.sample_at_u(arc_m, self.arc.u_at_arc(clamped))
    }

    /// [`Self::sample`] for arc lengths met in order (the frames of a dance): the arc-length
    /// search starts where `cursor` last left off. Gives exactly what `sample` gives.
    pub fn sample_near(&self, arc_m: f32, cursor: &mut PathCursor) -> PathSample {
        let clamped = arc_m.clamp(0.0, self.length_m());
        self.sample_at_u(arc_m, self.arc.u_at_arc_near(clamped, &mut cursor.chord))
    }

    /// The sample at arc length `arc_m`, whose clamped arc length is at curve parameter `u`.
    fn sample_at_u(&self, arc_m: f32, u: f32) -> PathSample {
        let clamped = arc_m.clamp(0.0, self.length_m());
        let (position_m, derivative) = self.spline.point_and_derivative(u);
        // Below a micrometre per unit parameter the derivative is rounding noise.
        let direction = |v: Vec2| (v.length() > 1e-6).then(|| v / v.length());
        let tangent = direction(derivative)
            .or_else(|| {
                // A cusp or coincident control points: use the chord around `u`.
                let h = 1e-3;
                direction(self.spline.point((u + h).min(1.0)) - self.spline.point((u - h).max(0.0)))
            })
            .unwrap_or(Vec2::Y);
        let overshoot = arc_m - clamped;
        PathSample {
            position_m: position_m
                + tangent
                    * if overshoot.is_finite() {
                        overshoot
                    } else {
                        0.0
                    },
            tangent,
            heading_rad: self.arc.unwrapped_heading_rad(u, tangent),
        }
    }

    /// Distance from a floor point to the fitted curve (to its [`Self::polyline_m`]; the end
    /// extensions are not considered), for measuring path adherence. Measuring many points:
    /// take the polyline once and use [`distance_to_polyline_m`].
    pub fn distance_to_m(&self, point_m: Vec2) -> f32 {
        distance_to_polyline_m(point_m, &self.polyline_m())
    }

    /// The fitted curve as a polyline of 64 segments per span, metres.
    pub fn polyline_m(&self) -> Vec<Vec2> {
        let steps = (self.spline.span_count() * 64).max(1);
        (0..=steps)
            .map(|k| self.spline.point(k as f32 / steps as f32))
            .collect()
    }
}

/// Distance from a floor point to a polyline (one point: the distance to it), metres.
pub fn distance_to_polyline_m(point_m: Vec2, polyline_m: &[Vec2]) -> f32 {
    match polyline_m {
        [] => f32::INFINITY,
        [only] => point_m.distance(*only),
        _ => polyline_m
            .windows(2)
            .map(|w| distance_to_segment(point_m, w[0], w[1]))
            .fold(f32::INFINITY, f32::min),
    }
}

/// `N_c + 1` from eq. 12, at least 4 (a cubic needs four control points; a path shorter than
/// `1 / S_f` gets a single span).
fn control_point_count(length_m: f32, params: &PathParams) -> usize {
    let n_c = (params.scale_factor_per_m.max(0.0) * length_m).ceil();
    let n_c = if n_c.is_finite() { n_c as usize } else { 1 };
    (n_c + 1).max(4)
}

fn distance_to_segment(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let ab = b - a;
    let t = if ab.length_squared() > 0.0 {
        ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    p.distance(a + ab * t)
}

/// Points along the polyline every `spacing_m`, always including both ends; repeated points
/// vanish. A polyline of zero length gives its one point.
fn resample_polyline(points_m: &[Vec2], spacing_m: f32) -> Vec<Vec2> {
    let Some(&first) = points_m.first() else {
        return Vec::new();
    };
    let length_m: f32 = points_m.windows(2).map(|w| w[0].distance(w[1])).sum();
    if length_m.is_nan() || length_m <= 0.0 {
        return vec![first];
    }
    // At least 8 points per polyline so a short stroke is still smoothed and fitted, and at most
    // 20,000 so a very long one stays cheap.
    let steps = ((length_m / spacing_m.max(1e-3)).ceil() as usize).clamp(8, 20_000);
    let step_m = length_m / steps as f32;
    let mut out = Vec::with_capacity(steps + 1);
    out.push(first);
    let mut segment = 0;
    let mut segment_start_m = 0.0;
    for k in 1..steps {
        let target_m = k as f32 * step_m;
        while segment + 1 < points_m.len() - 1
            && segment_start_m + points_m[segment].distance(points_m[segment + 1]) < target_m
        {
            segment_start_m += points_m[segment].distance(points_m[segment + 1]);
            segment += 1;
        }
        let (a, b) = (points_m[segment], points_m[segment + 1]);
        let segment_m = a.distance(b);
        let t = if segment_m > 0.0 {
            ((target_m - segment_start_m) / segment_m).clamp(0.0, 1.0)
        } else {
            0.0
        };
        out.push(a.lerp(b, t));
    }
    out.push(points_m[points_m.len() - 1]);
    out
}

/// The paper's 1D Gaussian filter of `window` samples: σ = window / 4, taps ±window/2. The end
/// points stay where they are so the path starts and ends where the user drew it.
fn gaussian_smooth(points_m: &[Vec2], window: usize) -> Vec<Vec2> {
    gaussian_filter(points_m, window as f32 / 4.0, window / 2)
}

/// A Gaussian filter with taps `±radius`. Beyond the ends the polyline is reflected through its
/// end point (`2 p₀ − p_k`), so straight runs stay straight up to the ends and the end points do
/// not move.
pub(super) fn gaussian_filter(points: &[Vec2], sigma: f32, radius: usize) -> Vec<Vec2> {
    let (Some(&first), Some(&last)) = (points.first(), points.last()) else {
        return Vec::new();
    };
    if radius == 0 || sigma.is_nan() || sigma <= 0.0 || points.len() < 3 {
        return points.to_vec();
    }
    let radius = radius as isize;
    let end = points.len() as isize - 1;
    let at = |j: isize| -> Vec2 {
        if j < 0 {
            2.0 * first - points[(-j).min(end) as usize]
        } else if j > end {
            2.0 * last - points[(2 * end - j).max(0) as usize]
        } else {
            points[j as usize]
        }
    };
    let weights: Vec<f32> = (-radius..=radius)
        .map(|k| (-0.5 * (k as f32 / sigma).powi(2)).exp())
        .collect();
    let total: f32 = weights.iter().sum();
    // The reflected track laid out once (plus a block of slack at the end), so each output is a
    // plain dot product over a window. Outputs are summed a block at a time: the block's sums are
    // independent, so they run side by side, while each still adds its taps in order (the same
    // result as one sum at a time).
    const BLOCK: usize = 8;
    let count = points.len();
    let mut padded: Vec<Vec2> = (-radius..=end + radius).map(at).collect();
    padded.resize(padded.len() + BLOCK, Vec2::ZERO);
    let mut out: Vec<Vec2> = Vec::with_capacity(count + BLOCK);
    for block_start in (0..count).step_by(BLOCK) {
        let mut sums = [Vec2::ZERO; BLOCK];
        for (k, &w) in weights.iter().enumerate() {
            let window = &padded[block_start + k..block_start + k + BLOCK];
            for (sum, &p) in sums.iter_mut().zip(window) {
                *sum += p * w;
            }
        }
        out.extend(sums.iter().map(|&sum| sum / total));
    }
    out.truncate(count);
    // Equal by symmetry of the reflection; set exactly so rounding cannot move the ends.
    out[0] = first;
    out[end as usize] = last;
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn jittered_arc(count: usize) -> Vec<Vec2> {
        // A quarter circle of radius 4 m drawn with a shaky hand (±2 cm).
        (0..count)
            .map(|k| {
                let a = std::f32::consts::FRAC_PI_2 * k as f32 / (count - 1) as f32;
                let jitter = 0.02 * ((k * 7919 % 13) as f32 / 6.0 - 1.0);
                Vec2::new(4.0 * a.cos(), 4.0 * a.sin()) * (1.0 + jitter / 4.0)
            })
            .collect()
    }

    #[test]
    fn blocked_gaussian_filter_equals_one_sum_per_point() {
        // The plain per-point sum, taps in order, reflecting through the end points.
        let points = jittered_arc(37);
        let (sigma, radius) = (2.5, 8isize);
        let end = points.len() as isize - 1;
        let at = |j: isize| {
            if j < 0 {
                2.0 * points[0] - points[(-j).min(end) as usize]
            } else if j > end {
                2.0 * points[end as usize] - points[(2 * end - j).max(0) as usize]
            } else {
                points[j as usize]
            }
        };
        let weights: Vec<f32> = (-radius..=radius)
            .map(|k| (-0.5 * (k as f32 / sigma).powi(2)).exp())
            .collect();
        let total: f32 = weights.iter().sum();
        let mut expected: Vec<Vec2> = (0..=end)
            .map(|i| {
                (-radius..=radius)
                    .zip(&weights)
                    .fold(Vec2::ZERO, |sum, (k, &w)| sum + at(i + k) * w)
                    / total
            })
            .collect();
        expected[0] = points[0];
        expected[end as usize] = points[end as usize];
        // Bit for bit: blocking changes the order of work, not of any sum.
        assert_eq!(gaussian_filter(&points, sigma, radius as usize), expected);
    }

    #[test]
    fn control_points_follow_eq_12_and_curve_follows_the_drawing() {
        let drawn = jittered_arc(300);
        let path = FloorPath::fit(&drawn, &PathParams::default()).unwrap();
        let smoothed_length: f32 = path
            .smoothed_points_m()
            .windows(2)
            .map(|w| w[0].distance(w[1]))
            .sum();
        // Quarter circle of radius 4: 6.28 m, so N_c = ⌈0.41 · 6.28⌉ = 3 → 4 control points.
        assert_eq!(
            path.control_points_m().len(),
            ((0.41 * smoothed_length).ceil() as usize + 1).max(4)
        );
        assert!((path.length_m() - std::f32::consts::TAU).abs() < 0.05);
        for p in &drawn {
            assert!(path.distance_to_m(*p) < 0.06, "{p}");
        }
        assert_eq!(path.sample(0.0).position_m, drawn[0]);
        // Starts heading +Z (drawn from (4, 0) towards (0, 4) in floor x–z).
        assert!(path.sample(0.0).tangent.y > 0.95);
        // The same path drawn ten times as densely gives the same curve.
        let dense = FloorPath::fit(&jittered_arc(3000), &PathParams::default()).unwrap();
        for u in [0.1, 0.5, 0.9] {
            assert!((dense.point_at_u(u) - path.point_at_u(u)).length() < 0.02);
        }
        // A longer path gets more control points: a 20 m line → N_c = ⌈8.2⌉ = 9.
        let line: Vec<Vec2> = (0..=40).map(|k| Vec2::new(0.0, k as f32 * 0.5)).collect();
        let line = FloorPath::fit(&line, &PathParams::default()).unwrap();
        assert_eq!(line.control_points_m().len(), 10);
        let s = line.sample(7.0);
        assert!((s.position_m - Vec2::new(0.0, 7.0)).length() < 1e-3 && s.heading_rad.abs() < 1e-3);
    }

    #[test]
    fn degenerate_input_is_handled() {
        let params = PathParams::default();
        assert_eq!(FloorPath::fit(&[], &params), Err(PathError::Empty));
        assert_eq!(
            FloorPath::fit(&[Vec2::ZERO, Vec2::new(f32::NAN, 0.0)], &params),
            Err(PathError::NonFinite { index: 1 })
        );
        let p = Vec2::new(1.0, 2.0);
        for points in [vec![p], vec![p; 50]] {
            let path = FloorPath::fit(&points, &params).unwrap();
            assert_eq!(path.length_m(), 0.0);
            let s = path.sample(0.0);
            assert_eq!(s.position_m, p);
            assert_eq!(s.tangent, Vec2::Y);
            // Beyond the end the path goes on straight.
            assert!((path.sample(1.0).position_m - (p + Vec2::Y)).length() < 1e-6);
        }
        // Repeated points inside a stroke change nothing.
        let mut stuttered = jittered_arc(100);
        let again = stuttered[40];
        stuttered.splice(40..40, std::iter::repeat_n(again, 20));
        let a = FloorPath::fit(&stuttered, &params).unwrap();
        let b = FloorPath::fit(&jittered_arc(100), &params).unwrap();
        assert!((a.length_m() - b.length_m()).abs() < 0.01);
        // A figure-eight crosses itself; arc length still grows along the drawing.
        let eight: Vec<Vec2> = (0..400)
            .map(|k| {
                let t = std::f32::consts::TAU * k as f32 / 399.0;
                Vec2::new(2.0 * t.sin(), 2.0 * t.sin() * t.cos())
            })
            .collect();
        let path = FloorPath::fit(&eight, &params).unwrap();
        let mut previous = -1.0;
        for k in 0..=100 {
            let arc = path.arc_at_u(k as f32 / 100.0);
            assert!(arc >= previous);
            previous = arc;
        }
        assert!(path.control_points_m().len() >= 6);
        // Eq. 12's coarse default rounds the lobes off; a finer S_f follows the drawn loops.
        let fine = PathParams {
            scale_factor_per_m: 2.0,
            ..params
        };
        let path = FloorPath::fit(&eight, &fine).unwrap();
        for p in eight.iter().step_by(10) {
            assert!(path.distance_to_m(*p) < 0.05, "{p}");
        }
    }

    #[test]
    fn headings_add_up_around_loops() {
        // Two turns of a circle of radius 1.5 m, anticlockwise seen from above (+Y): the heading
        // decreases by 2π per turn (heading = atan2(x, z)) and never jumps.
        let loops: Vec<Vec2> = (0..=400)
            .map(|k| {
                let a = 2.0 * std::f32::consts::TAU * k as f32 / 400.0;
                Vec2::new(1.5 * a.cos(), 1.5 * a.sin())
            })
            .collect();
        let fine = PathParams {
            scale_factor_per_m: 2.0,
            ..PathParams::default()
        };
        let path = FloorPath::fit(&loops, &fine).unwrap();
        let steps = 500;
        let mut previous = path.sample(0.0).heading_rad;
        for k in 1..=steps {
            let heading = path
                .sample(path.length_m() * k as f32 / steps as f32)
                .heading_rad;
            assert!((heading - previous).abs() < 0.2, "jump at step {k}");
            previous = heading;
        }
        let turned = previous - path.sample(0.0).heading_rad;
        assert!(
            (turned.abs() - 2.0 * std::f32::consts::TAU).abs() < 0.2,
            "{turned}"
        );
    }

    #[test]
    fn editing_a_control_point_is_local() {
        let line: Vec<Vec2> = (0..=40).map(|k| Vec2::new(0.0, k as f32 * 0.5)).collect();
        let mut path = FloorPath::fit(&line, &PathParams::default()).unwrap();
        let before = path.clone();
        let moved = path.control_points_m()[6] + Vec2::new(1.0, 0.0);
        let changed_from_m = path.set_control_point(6, moved).unwrap();
        assert!(
            changed_from_m > 5.0 && changed_from_m < 12.0,
            "{changed_from_m}"
        );
        for arc in [0.0, 2.0, changed_from_m - 0.01] {
            assert!((path.sample(arc).position_m - before.sample(arc).position_m).length() < 1e-4);
        }
        assert!(path.length_m() > before.length_m());
        // Rebuilding the path from the edited control points gives the same curve and table.
        let rebuilt = FloorPath::from_control_points(
            path.drawn_points_m().to_vec(),
            path.control_points_m().to_vec(),
            path.params(),
        )
        .unwrap();
        assert_eq!(rebuilt, path);
        assert_eq!(
            path.set_control_point(99, Vec2::ZERO),
            Err(PathError::NoSuchControlPoint {
                index: 99,
                count: 10
            })
        );
    }
}
