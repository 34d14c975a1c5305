//! One depth sensor's view of the dancer, prepared for fitting: the foreground (background
//! subtraction), its back-projected points, and a distance transform of the silhouette.
//!
//! Background subtraction is by volume: the stage is known, so a return is the dancer when it lies
//! above the floor, below the ceiling and within a radius of where the dancer was. Walls, floor and
//! the other sensors fall outside. Flying pixels at the dancer's edges fall inside: they stay in
//! the silhouette but give no points, as they match no neighbour's depth.
//!
//! The silhouette distance transform gives, for every pixel, the distance in pixels to the nearest
//! pixel that is not background — the dancer, or a pixel without a return, which is no evidence of
//! free space (the chamfer 3-4 metric, two passes). A body point that projects outside the
//! silhouette is in space the sensor sees as empty; its distance, scaled by depth over focal
//! length, is a residual in metres with a smooth gradient (bilinear in the transform), which a
//! per-pixel "see-through" depth test does not give.

use glam::{Vec2, Vec3};

use super::colour::{ANY_CAPSULE, Camera, CapsuleMask};
use crate::capture::rig::{Intrinsics, RigidTransform};

/// Where the dancer can be: a vertical cylinder on the floor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Volume {
    /// The cylinder's axis on the floor (y ignored).
    pub centre_m: Vec3,
    pub radius_m: f32,
    /// Returns below this height are the floor.
    pub floor_m: f32,
    pub ceiling_m: f32,
}

impl Volume {
    /// The studio's floor cut. Depth noise spreads a levelled floor's returns about a centimetre
    /// either way at 3 m; with a 2.5 cm cut, enough of them rose into the volume to drag the feet
    /// (ankles within 10 cm fell from 95 to 64 % on the harness's calibrated takes), and a shoe's
    /// sole below 4 cm is barely seen anyway.
    pub const STUDIO_FLOOR_M: f32 = 0.04;

    /// The volume around a dancer at `centre_m`.
    pub fn around(centre_m: Vec3) -> Self {
        Self {
            centre_m,
            radius_m: 1.3,
            floor_m: Self::STUDIO_FLOOR_M,
            ceiling_m: 2.5,
        }
    }

    #[inline]
    pub fn contains(&self, point_m: Vec3) -> bool {
        let dx = point_m.x - self.centre_m.x;
        let dz = point_m.z - self.centre_m.z;
        point_m.y > self.floor_m
            && point_m.y < self.ceiling_m
            && dx * dx + dz * dz < self.radius_m * self.radius_m
    }
}

/// A depth sensor's frame, segmented.
#[derive(Clone, Debug)]
pub struct DepthView {
    /// Index of the sensor in the rig.
    pub sensor: usize,
    pub intrinsics: Intrinsics,
    pub camera_from_world: RigidTransform,
    /// Foreground (dancer) pixels, row-major.
    pub foreground: Vec<bool>,
    /// Chamfer distance in pixels from each pixel to the nearest pixel that is not background
    /// (the dancer, or no return).
    pub distance_px: Vec<f32>,
    /// World points of the foreground (every `point_step`-th foreground pixel).
    pub points_m: Vec<Vec3>,
    /// How many foreground pixels the view has before thinning.
    pub foreground_count: usize,
    /// Per point, its colour in the station's colour camera ([`Self::sample_colours`]); empty
    /// when the moment brought no colour for this view.
    pub colours: Vec<Option<[u8; 3]>>,
    /// Per point, the capsules that may explain it ([`super::colour::ColourModel::label`]); empty when any may.
    pub allowed: Vec<CapsuleMask>,
}

/// How far outside the silhouette, in pixels, still counts as inside.
const SILHOUETTE_TOLERANCE_PX: f32 = 1.5;

/// Distance transform value for "no foreground anywhere".
const FAR_PX: f32 = 1.0e4;

impl DepthView {
    /// Segments `depth_mm` (0 = no return) seen by a camera at `world_from_camera`, keeping at
    /// most about `max_points` foreground points.
    pub fn new(
        sensor: usize,
        intrinsics: Intrinsics,
        world_from_camera: &RigidTransform,
        depth_mm: &[u16],
        volume: &Volume,
        max_points: usize,
    ) -> Self {
        let width = intrinsics.width_px as usize;
        let height = intrinsics.height_px as usize;
        let mut foreground = vec![false; width * height];
        // Free-space evidence is a return from behind the dancer; a pixel with no return (dark
        // cloth, grazing skin, another sensor's interference) says nothing either way.
        let mut not_background = vec![false; width * height];
        let mut all_points = Vec::new();
        for row in 0..height {
            for column in 0..width {
                let i = row * width + column;
                let Some(&depth) = depth_mm.get(i) else {
                    continue;
                };
                if depth == 0 {
                    not_background[i] = true;
                    continue;
                }
                let in_camera =
                    intrinsics.ray(column as f32, row as f32) * (f32::from(depth) * 1e-3);
                let world = world_from_camera.transform_point(in_camera);
                if volume.contains(world) {
                    foreground[i] = true;
                    not_background[i] = true;
                    if on_a_surface(depth_mm, width, height, row, column) {
                        all_points.push(world);
                    }
                }
            }
        }
        let foreground_count = all_points.len();
        let step = foreground_count.div_ceil(max_points.max(1)).max(1);
        let points_m = all_points.into_iter().step_by(step).collect();
        let distance_px = chamfer_distance(&not_background, width, height);
        Self {
            sensor,
            intrinsics,
            camera_from_world: world_from_camera.inverse(),
            foreground,
            distance_px,
            points_m,
            foreground_count,
            colours: Vec::new(),
            allowed: Vec::new(),
        }
    }

    /// Reads every point's colour where it lands in `camera`'s frame `rgb`.
    pub fn sample_colours(&mut self, camera: &Camera, rgb: &[u8]) {
        self.colours = self
            .points_m
            .iter()
            .map(|&p| camera.colour_at(rgb, p))
            .collect();
    }

    /// The capsules that may explain point `i`.
    #[inline]
    pub fn allowed(&self, i: usize) -> CapsuleMask {
        self.allowed.get(i).copied().unwrap_or(ANY_CAPSULE)
    }

    /// The silhouette residual of a body point: its distance outside the silhouette in metres at
    /// its depth (0 inside), and that distance's gradient in world space. `None` when the point is
    /// behind the camera or outside the image (no evidence either way).
    pub fn silhouette_residual(&self, point_m: Vec3) -> Option<(f32, Vec3)> {
        let p = self.camera_from_world.transform_point(point_m);
        if p.z < 0.1 {
            return None;
        }
        let k = &self.intrinsics;
        let (u, v) = k.project(p)?;
        let (w, h) = (k.width_px as f32, k.height_px as f32);
        if !(0.0..w - 1.0).contains(&u) || !(0.0..h - 1.0).contains(&v) {
            return None;
        }
        let (d_px, grad_px) = self.distance_at(u, v);
        // Within a pixel and a half of the silhouette counts as inside: holes (interference,
        // dark cloth) and a slightly wrong calibration move its edge by about that much.
        let d_px = d_px - SILHOUETTE_TOLERANCE_PX;
        if d_px <= 0.0 || d_px >= FAR_PX {
            return Some((0.0, Vec3::ZERO));
        }
        // metres = d_px · z / f; its gradient through the projection (z held, as it barely moves
        // the residual compared with the image-plane motion).
        let scale = p.z / k.fx_px;
        let grad_camera = Vec3::new(
            grad_px.x * k.fx_px / p.z,
            grad_px.y * k.fy_px / p.z,
            -(grad_px.x * k.fx_px * p.x + grad_px.y * k.fy_px * p.y) / (p.z * p.z),
        ) * scale;
        let grad_world = self.camera_from_world.rotation.inverse() * grad_camera;
        Some((d_px * scale, grad_world))
    }

    /// Bilinear distance and its gradient (pixels per pixel) at sub-pixel (u, v).
    fn distance_at(&self, u: f32, v: f32) -> (f32, Vec2) {
        let width = self.intrinsics.width_px as usize;
        let (c0, r0) = (u.floor() as usize, v.floor() as usize);
        let (fu, fv) = (u - c0 as f32, v - r0 as f32);
        let at = |c: usize, r: usize| self.distance_px[r * width + c];
        let (d00, d10, d01, d11) = (
            at(c0, r0),
            at(c0 + 1, r0),
            at(c0, r0 + 1),
            at(c0 + 1, r0 + 1),
        );
        let top = d00 + (d10 - d00) * fu;
        let bottom = d01 + (d11 - d01) * fu;
        let value = top + (bottom - top) * fv;
        let du = (d10 - d00) * (1.0 - fv) + (d11 - d01) * fv;
        let dv = bottom - top;
        (value, Vec2::new(du, dv))
    }
}

/// Depth within this of a neighbour's is the same surface, millimetres.
const SAME_SURFACE_MM: u16 = 30;

/// Whether a pixel lies on a surface rather than flying between two: a flying pixel (a ToF pixel
/// straddling a silhouette edge mixes both returns) matches neither neighbour, while a pixel of
/// the body, even at its edge or on a limb three pixels wide, matches at least three of its eight.
fn on_a_surface(depth_mm: &[u16], width: usize, height: usize, row: usize, column: usize) -> bool {
    let depth = depth_mm[row * width + column];
    let mut same = 0;
    for dr in [-1isize, 0, 1] {
        for dc in [-1isize, 0, 1] {
            if dr == 0 && dc == 0 {
                continue;
            }
            let (r, c) = (row as isize + dr, column as isize + dc);
            if r < 0 || c < 0 || r >= height as isize || c >= width as isize {
                continue;
            }
            let other = depth_mm[r as usize * width + c as usize];
            same += u32::from(other != 0 && other.abs_diff(depth) <= SAME_SURFACE_MM);
        }
    }
    same >= 2
}

/// Two-pass chamfer (3-4) distance to the nearest `true` pixel, in pixels.
pub(crate) fn chamfer_distance(mask: &[bool], width: usize, height: usize) -> Vec<f32> {
    const STRAIGHT: u32 = 3;
    const DIAGONAL: u32 = 4;
    let far = (FAR_PX as u32) * 3;
    let mut d: Vec<u32> = mask.iter().map(|&m| if m { 0 } else { far }).collect();
    for r in 0..height {
        for c in 0..width {
            let i = r * width + c;
            let mut best = d[i];
            if c > 0 {
                best = best.min(d[i - 1] + STRAIGHT);
            }
            if r > 0 {
                best = best.min(d[i - width] + STRAIGHT);
                if c > 0 {
                    best = best.min(d[i - width - 1] + DIAGONAL);
                }
                if c + 1 < width {
                    best = best.min(d[i - width + 1] + DIAGONAL);
                }
            }
            d[i] = best;
        }
    }
    for r in (0..height).rev() {
        for c in (0..width).rev() {
            let i = r * width + c;
            let mut best = d[i];
            if c + 1 < width {
                best = best.min(d[i + 1] + STRAIGHT);
            }
            if r + 1 < height {
                best = best.min(d[i + width] + STRAIGHT);
                if c + 1 < width {
                    best = best.min(d[i + width + 1] + DIAGONAL);
                }
                if c > 0 {
                    best = best.min(d[i + width - 1] + DIAGONAL);
                }
            }
            d[i] = best;
        }
    }
    d.into_iter().map(|v| v as f32 / STRAIGHT as f32).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_silhouette_residual_grows_away_from_the_dancer() {
        // A camera 3 m in front of a 20 cm wide box standing at the stage centre.
        let intrinsics = Intrinsics::with_horizontal_fov(80, 60, 70.0);
        let world_from_camera =
            RigidTransform::looking_at(Vec3::new(0.0, 1.0, 3.0), Vec3::new(0.0, 1.0, 0.0)).unwrap();
        let camera_from_world = world_from_camera.inverse();
        let mut depth_mm = vec![5000u16; 80 * 60];
        for row in 0..60 {
            for column in 0..80 {
                let ray =
                    world_from_camera.transform_vector(intrinsics.ray(column as f32, row as f32));
                // Intersect the plane z = 0.
                let t = 3.0 / -ray.z;
                let hit = Vec3::new(0.0, 1.0, 3.0) + ray * t;
                if hit.x.abs() < 0.1 && hit.y > 0.5 && hit.y < 1.5 {
                    depth_mm[row * 80 + column] =
                        (camera_from_world.transform_point(hit).z * 1000.0) as u16;
                }
            }
        }
        let view = DepthView::new(
            0,
            intrinsics,
            &world_from_camera,
            &depth_mm,
            &Volume::around(Vec3::ZERO),
            10_000,
        );
        assert!(view.foreground_count > 20, "{}", view.foreground_count);
        assert!(
            view.points_m
                .iter()
                .all(|p| p.z.abs() < 0.02 && p.x.abs() < 0.11)
        );
        let (inside, _) = view.silhouette_residual(Vec3::new(0.0, 1.0, 0.0)).unwrap();
        assert_eq!(inside, 0.0);
        let (near, grad) = view.silhouette_residual(Vec3::new(0.3, 1.0, 0.0)).unwrap();
        let (far, _) = view.silhouette_residual(Vec3::new(0.5, 1.0, 0.0)).unwrap();
        // About the distance to the box's edge, in metres at its depth.
        assert!((near - 0.2).abs() < 0.06, "{near}");
        assert!((far - 0.4).abs() < 0.06, "{far}");
        // Moving right (+x) increases it.
        assert!(grad.x > 0.5, "{grad}");
    }
}
