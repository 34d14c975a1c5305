//! The stage camera: orbits a target point on a sphere, pans in the view plane, zooms along the
//! view ray. Right-handed, Y up, WebGPU projection (NDC depth in [0, 1]).

use glam::{Mat4, Vec2, Vec3};

/// Nearest and farthest camera distance from the target, in metres.
const DISTANCE_RANGE_M: (f32, f32) = (0.8, 60.0);
/// Pitch limits: from just above the floor to nearly straight down.
const PITCH_RANGE_RAD: (f32, f32) = (-0.2, 1.45);

/// Views narrower than this keep the horizontal field of view such a view would have (the
/// vertical one widens instead), so a tall stage panel still shows the whole stage width.
const FIT_WIDTH_ASPECT: f32 = 1.6;

/// An orbit camera around `target_m`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OrbitCamera {
    /// The point looked at and orbited, in world (m).
    pub target_m: Vec3,
    /// Rotation about world Y; 0 puts the eye on +Z (the audience side), looking towards −Z.
    pub yaw_rad: f32,
    /// Elevation of the eye above the target's horizontal plane.
    pub pitch_rad: f32,
    /// Distance from eye to target (m).
    pub distance_m: f32,
    /// Vertical field of view of views at least 1.6 times as wide as tall (narrower views widen
    /// it to keep their horizontal field of view; see [`OrbitCamera::fov_y_for_aspect`]).
    pub fov_y_rad: f32,
}

impl Default for OrbitCamera {
    /// The audience's view of the stage centre.
    fn default() -> Self {
        Self {
            target_m: Vec3::new(0.0, 1.0, 0.0),
            yaw_rad: 0.0,
            pitch_rad: 0.22,
            distance_m: 8.0,
            fov_y_rad: 45_f32.to_radians(),
        }
    }
}

impl OrbitCamera {
    /// Unit vector from the target towards the eye.
    pub fn backward(&self) -> Vec3 {
        let (sin_yaw, cos_yaw) = self.yaw_rad.sin_cos();
        let (sin_pitch, cos_pitch) = self.pitch_rad.sin_cos();
        Vec3::new(sin_yaw * cos_pitch, sin_pitch, cos_yaw * cos_pitch)
    }

    /// The eye position in world (m).
    pub fn eye_m(&self) -> Vec3 {
        self.target_m + self.backward() * self.distance_m
    }

    /// `view_from_world`: world → camera space (right-handed, looking along −Z).
    pub fn view_from_world(&self) -> Mat4 {
        glam::camera::rh::view::look_at_mat4(self.eye_m(), self.target_m, Vec3::Y)
    }

    /// The vertical field of view used for a viewport of this width / height: `fov_y_rad`, widened
    /// for views narrower than 1.6 : 1 so they see as much of the stage's width as such a view.
    pub fn fov_y_for_aspect(&self, aspect_ratio: f32) -> f32 {
        let aspect_ratio = aspect_ratio.max(1e-3);
        if aspect_ratio >= FIT_WIDTH_ASPECT {
            return self.fov_y_rad;
        }
        let half_tan = (0.5 * self.fov_y_rad).tan() * FIT_WIDTH_ASPECT / aspect_ratio;
        (2.0 * half_tan.atan()).min(120_f32.to_radians())
    }

    /// `projection_from_view` for a viewport of this width / height.
    pub fn projection_from_view(&self, aspect_ratio: f32) -> Mat4 {
        let (near_m, far_m) = self.depth_range_m();
        glam::camera::rh::proj::directx::perspective(
            self.fov_y_for_aspect(aspect_ratio),
            aspect_ratio.max(1e-3),
            near_m,
            far_m,
        )
    }

    /// `projection_from_world` for a viewport of this width / height.
    pub fn projection_from_world(&self, aspect_ratio: f32) -> Mat4 {
        self.projection_from_view(aspect_ratio) * self.view_from_world()
    }

    /// Near and far planes: tight around the target for depth precision, far enough for the
    /// open-air stage's trees.
    fn depth_range_m(&self) -> (f32, f32) {
        ((self.distance_m * 0.02).clamp(0.05, 0.5), 250.0)
    }

    /// Turns the eye around the target (yaw about world Y, pitch clamped above the floor).
    pub fn orbit(&mut self, delta_yaw_rad: f32, delta_pitch_rad: f32) {
        self.yaw_rad = (self.yaw_rad + delta_yaw_rad).rem_euclid(std::f32::consts::TAU);
        self.pitch_rad =
            (self.pitch_rad + delta_pitch_rad).clamp(PITCH_RANGE_RAD.0, PITCH_RANGE_RAD.1);
    }

    /// Moves target and eye in the view plane so the floor under the cursor follows a drag of
    /// `delta_px` (x right, y down) in a viewport of `viewport_px` (width, height).
    pub fn pan(&mut self, delta_px: Vec2, viewport_px: Vec2) {
        let height_px = viewport_px.y.max(1.0);
        let fov_y_rad = self.fov_y_for_aspect(viewport_px.x / height_px);
        let metres_per_px = 2.0 * self.distance_m * (0.5 * fov_y_rad).tan() / height_px;
        let backward = self.backward();
        let right = Vec3::Y.cross(backward).try_normalize().unwrap_or(Vec3::X);
        let up = backward.cross(right);
        self.target_m += (-right * delta_px.x + up * delta_px.y) * metres_per_px;
        // Keep the target above the floor and near the stage.
        self.target_m = self
            .target_m
            .clamp(Vec3::new(-30.0, 0.0, -30.0), Vec3::new(30.0, 8.0, 30.0));
    }

    /// Multiplies the distance by `factor` (< 1 zooms in), within a sensible range.
    pub fn zoom(&mut self, factor: f32) {
        if factor.is_finite() && factor > 0.0 {
            self.distance_m =
                (self.distance_m * factor).clamp(DISTANCE_RANGE_M.0, DISTANCE_RANGE_M.1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_view_looks_at_the_stage_from_the_audience() {
        let camera = OrbitCamera::default();
        assert!(camera.eye_m().z > 5.0 && camera.eye_m().y > camera.target_m.y);
        let projected = camera.projection_from_world(16.0 / 9.0) * camera.target_m.extend(1.0);
        let ndc = projected.truncate() / projected.w;
        assert!(
            ndc.x.abs() < 1e-5 && ndc.y.abs() < 1e-5,
            "target at the centre: {ndc}"
        );
        assert!((0.0..1.0).contains(&ndc.z), "depth {ndc}");
        // A dancer faces +Z, towards this camera, so world +X (the dancer's left) is on screen right.
        let right = camera.projection_from_world(1.0) * Vec3::new(1.0, 1.0, 0.0).extend(1.0);
        assert!(right.x / right.w > 0.0);
    }

    #[test]
    fn narrow_views_still_see_the_stage_width() {
        let camera = OrbitCamera::default();
        // A dancer at the side of the stage (x = 3.5 m, on the front line z = 0).
        let side = Vec3::new(3.5, 1.0, 0.0).extend(1.0);
        for aspect in [1.0, 1.1, 1.6, 2.4] {
            let projected = camera.projection_from_world(aspect) * side;
            assert!(
                projected.x / projected.w < 0.95,
                "aspect {aspect}: ndc x {}",
                projected.x / projected.w
            );
        }
        assert_eq!(camera.fov_y_for_aspect(2.0), camera.fov_y_rad);
        assert!(camera.fov_y_for_aspect(1.0) > camera.fov_y_rad);
    }

    #[test]
    fn orbit_pan_and_zoom_stay_in_range() {
        let mut camera = OrbitCamera::default();
        camera.orbit(0.5, 10.0);
        assert!(camera.pitch_rad <= PITCH_RANGE_RAD.1);
        camera.zoom(0.0001);
        assert_eq!(camera.distance_m, DISTANCE_RANGE_M.0);
        camera.zoom(f32::NAN);
        assert_eq!(camera.distance_m, DISTANCE_RANGE_M.0);
        let before = camera.target_m;
        camera.pan(Vec2::new(100.0, 0.0), Vec2::new(1280.0, 800.0));
        assert!(camera.target_m.distance(before) > 0.0);
        // Dragging right moves the target left in view space.
        let right_in_view = camera
            .view_from_world()
            .transform_vector3(camera.target_m - before);
        assert!(right_in_view.x < 0.0);
    }
}
