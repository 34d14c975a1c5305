//! A clip's ground-projected root path `P^R` split into overall travel and local sway.
//!
//! The travel curve `C(t)` is a cubic B-spline fitted by least squares (parameter ∝ time) to the
//! root's floor track after a Gaussian low-pass of [`TRAVEL_SMOOTHING_S`]: steps, weight shifts
//! and the back-and-forth of a salsa basic are faster than that and stay in the sway
//! `d(t) = P^R(t) − C(t)`, which placement re-applies unchanged in the path's frame. Travel is
//! measured as progress along the travel heading (and, where the heading is held, a lateral
//! part), so mapping it onto a drawn path by arc length bends only the travel, never the steps.
//!
//! Frames where `C` moves slower than [`TRAVELLING_SPEED_M_PER_S`] are *in place*: their heading
//! is interpolated from the travelling frames around them, so a turn on the spot neither spins the
//! clip nor advances it along the path. A clip with less than [`IN_PLACE_TRAVEL_M`] of travelling
//! motion is in place as a whole and is placed rigidly (see `bake`).

use glam::Vec2;

use super::PathParams;
use super::floor_angle::unwrap_angles;
pub use super::floor_angle::{facing_rad, rotate_to, rotate_yaw, wrap_angle};
use super::spline::CubicBSpline;
use crate::motion::Clip;

/// Standard deviation of the time low-pass applied before fitting the travel curve, seconds.
pub const TRAVEL_SMOOTHING_S: f32 = 0.5;
/// Travel curves get at least one span per this many seconds (and eq. 12's count by length).
pub const TRAVEL_SPAN_S: f32 = 2.0;
/// Below this speed of the travel curve a frame is in place.
pub const TRAVELLING_SPEED_M_PER_S: f32 = 0.1;
/// A clip travelling less than this (over its travelling frames) is in place as a whole.
pub const IN_PLACE_TRAVEL_M: f32 = 0.3;

/// Per-frame travel of one clip, in the clip's own units and world axes.
#[derive(Clone, Debug, PartialEq)]
pub struct ClipTravel {
    /// Progress along the travel heading since frame 0, metres.
    pub progress_m: Vec<f32>,
    /// Progress to the left of the travel heading since frame 0, metres (accumulates only where
    /// the heading is held, i.e. while in place).
    pub lateral_m: Vec<f32>,
    /// Travel heading `θ_C` per frame, radians (unwrapped: no jumps of 2π).
    pub heading_rad: Vec<f32>,
    /// Sway `P^R − C` per frame in the travel frame: x to the left, y forward, metres.
    pub sway_local_m: Vec<Vec2>,
    /// Root facing yaw per frame, radians (`atan2` of the root's +Z on the floor).
    pub facing_rad: Vec<f32>,
    /// Whether the whole clip is in place.
    pub in_place: bool,
}

impl ClipTravel {
    /// Analyses a clip's root track.
    pub fn analyse(clip: &Clip, params: &PathParams) -> Self {
        let frames = clip.frame_count();
        let fps = clip.fps;
        let ground: Vec<Vec2> = clip
            .root_positions_m
            .iter()
            .map(|p| Vec2::new(p.x, p.z))
            .collect();
        let facing_rad: Vec<f32> = (0..frames).map(|f| facing_rad(clip.pose(f)[0])).collect();
        let facing_rad = unwrap_angles(&facing_rad);
        let smoothed = low_pass(&ground, TRAVEL_SMOOTHING_S * fps);
        let (curve, velocity) = fit_travel_curve(&smoothed, fps, params);

        let speed: Vec<f32> = velocity.iter().map(|v| v.length()).collect();
        let travelling: Vec<bool> = speed
            .iter()
            .map(|&s| s >= TRAVELLING_SPEED_M_PER_S)
            .collect();
        let travelled_m: f32 = (1..frames)
            .filter(|&f| travelling[f])
            .map(|f| curve[f].distance(curve[f - 1]))
            .sum();
        let in_place = travelled_m < IN_PLACE_TRAVEL_M;
        let raw_heading: Vec<f32> = velocity.iter().map(|v| v.x.atan2(v.y)).collect();
        let heading_rad = if in_place {
            vec![0.0; frames]
        } else {
            held_headings(&raw_heading, &travelling)
        };

        let mut progress_m = vec![0.0; frames];
        let mut lateral_m = vec![0.0; frames];
        for f in 1..frames {
            let step = curve[f] - curve[f - 1];
            let heading = 0.5 * (heading_rad[f] + heading_rad[f - 1]);
            let forward = Vec2::new(heading.sin(), heading.cos());
            let left = Vec2::new(forward.y, -forward.x);
            progress_m[f] = progress_m[f - 1] + step.dot(forward);
            lateral_m[f] = lateral_m[f - 1] + step.dot(left);
        }
        let sway_local_m = (0..frames)
            .map(|f| rotate_yaw(ground[f] - curve[f], -heading_rad[f]))
            .collect();
        Self {
            progress_m,
            lateral_m,
            heading_rad,
            sway_local_m,
            facing_rad,
            in_place,
        }
    }
}

/// Headings of travelling frames, unwrapped, with in-place frames interpolated between the
/// travelling frames around them and held before the first and after the last.
fn held_headings(raw_rad: &[f32], travelling: &[bool]) -> Vec<f32> {
    let known: Vec<(usize, f32)> = {
        let mut known = Vec::new();
        let mut previous: Option<f32> = None;
        for (f, (&a, &moving)) in raw_rad.iter().zip(travelling).enumerate() {
            if moving {
                let a = previous.map_or(a, |p| p + wrap_angle(a - p));
                known.push((f, a));
                previous = Some(a);
            }
        }
        known
    };
    let mut out = vec![known.first().map_or(0.0, |k| k.1); raw_rad.len()];
    for pair in known.windows(2) {
        let ((f0, a0), (f1, a1)) = (pair[0], pair[1]);
        for (f, slot) in out.iter_mut().enumerate().take(f1 + 1).skip(f0) {
            *slot = a0 + (a1 - a0) * (f - f0) as f32 / (f1 - f0) as f32;
        }
    }
    if let Some(&(last_frame, last)) = known.last() {
        out.iter_mut().skip(last_frame).for_each(|a| *a = last);
    }
    out
}

/// Gaussian low-pass over time (σ in frames, taps ±3σ). Beyond the ends the track is reflected
/// through its end point (`2 p₀ − p_k`), which keeps a steady walk steady up to the last frame
/// where a truncated kernel would pull the ends inwards.
fn low_pass(points: &[Vec2], sigma_frames: f32) -> Vec<Vec2> {
    super::path::gaussian_filter(points, sigma_frames, (3.0 * sigma_frames).ceil() as usize)
}

/// The travel curve and its velocity (m/s) at every frame. Too short or motionless tracks give a
/// constant curve.
fn fit_travel_curve(smoothed: &[Vec2], fps: f32, params: &PathParams) -> (Vec<Vec2>, Vec<Vec2>) {
    let frames = smoothed.len();
    let still = || {
        let mean = smoothed.iter().copied().sum::<Vec2>() / frames.max(1) as f32;
        (vec![mean; frames], vec![Vec2::ZERO; frames])
    };
    if frames < 8 {
        return still();
    }
    let length_m: f32 = smoothed.windows(2).map(|w| w[0].distance(w[1])).sum();
    let duration_s = (frames - 1) as f32 / fps;
    let spans = ((params.scale_factor_per_m * length_m).ceil() as usize)
        .max((duration_s / TRAVEL_SPAN_S).ceil() as usize)
        .max(1)
        .min(frames / 4);
    let u: Vec<f32> = (0..frames)
        .map(|f| f as f32 / (frames - 1) as f32)
        .collect();
    let Ok(spline) = CubicBSpline::fit(smoothed, &u, spans.max(1) + 3, 1e-3) else {
        return still();
    };
    let per_u_to_per_s = 1.0 / duration_s;
    u.iter()
        .map(|&u| {
            let (p, d) = spline.point_and_derivative(u);
            (p, d * per_u_to_per_s)
        })
        .unzip()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::test_clips::clip_along_track;
    use glam::{Quat, Vec3};

    #[test]
    fn walking_with_sway_separates_travel_from_sway() {
        // Walk along +X at 0.8 m/s with a 0.1 m, 1 Hz side-to-side sway.
        let clip = clip_along_track(
            6.0,
            |t| Vec2::new(0.8 * t, 0.1 * (std::f32::consts::TAU * t).sin()),
            |_| std::f32::consts::FRAC_PI_2,
        );
        let travel = ClipTravel::analyse(&clip, &PathParams::default());
        assert!(!travel.in_place);
        let last = clip.frame_count() - 1;
        let expected = 0.8 * last as f32 / 30.0;
        assert!(
            (travel.progress_m[last] - expected).abs() < 0.05,
            "{}",
            travel.progress_m[last]
        );
        for f in 20..last - 20 {
            assert!(
                wrap_angle(travel.heading_rad[f] - std::f32::consts::FRAC_PI_2).abs() < 0.05,
                "frame {f}: {}",
                travel.heading_rad[f]
            );
            // The sway is to the walker's side: lateral in the travel frame, ±0.1 m.
            assert!(travel.sway_local_m[f].x.abs() < 0.13);
        }
        let sway_peak = travel
            .sway_local_m
            .iter()
            .map(|s| s.x.abs())
            .fold(0.0f32, f32::max);
        assert!(
            sway_peak > 0.07,
            "sway must survive the travel fit: {sway_peak}"
        );
    }

    #[test]
    fn spinning_on_the_spot_is_in_place() {
        let clip = clip_along_track(
            4.0,
            |t| Vec2::new(0.05 * (3.0 * t).sin(), 0.05 * (3.0 * t).cos()),
            |t| 3.0 * t,
        );
        let travel = ClipTravel::analyse(&clip, &PathParams::default());
        assert!(travel.in_place);
        // Facing is unwrapped: three radians a second for four seconds.
        let last = *travel.facing_rad.last().unwrap();
        assert!((last - 3.0 * (clip.frame_count() - 1) as f32 / 30.0).abs() < 1e-3);
        assert!((wrap_angle(7.0) - (7.0 - std::f32::consts::TAU)).abs() < 1e-6);
        assert!((rotate_yaw(Vec2::Y, 0.5) - Vec2::new(0.5f32.sin(), 0.5f32.cos())).length() < 1e-6);
        let q = Quat::from_rotation_y(0.5);
        let v = q * Vec3::new(0.3, 0.0, 0.7);
        assert!((rotate_yaw(Vec2::new(0.3, 0.7), 0.5) - Vec2::new(v.x, v.z)).length() < 1e-6);
    }
}
