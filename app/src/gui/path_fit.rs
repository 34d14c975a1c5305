//! Fitting the drawn stroke: the bridge to `choreo_core::synth`'s path spline.

use glam::Vec2;

/// Control points of the spline fitted to a drawn stroke.
pub fn fit_control_points(raw_points_m: &[Vec2]) -> Vec<Vec2> {
    // Wired to synth's fit once it lands on main.
    let _ = raw_points_m;
    Vec::new()
}
