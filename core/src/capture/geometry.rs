//! Sensor geometry on the stage: depth images back-projected to world points, and a camera's
//! viewing frustum. Pure functions over a sensor's intrinsics and `world_from_sensor`, shared by
//! the Capture tab's views and, later, the point clouds of unification (paper eqs. 4–7).

use glam::Vec3;

use super::rig::{Intrinsics, RigidTransform};

/// The world points (metres) of a depth image (`depth_mm`, row-major, 0 = no return) seen by a
/// camera with `intrinsics` at `world_from_camera`, taking every `stride`-th pixel of every
/// `stride`-th row. Depth is along the optical axis, so a pixel's point is its ray (at z = 1)
/// scaled by the depth.
pub fn back_project(
    depth_mm: &[u16],
    intrinsics: &Intrinsics,
    world_from_camera: &RigidTransform,
    stride: usize,
) -> Vec<Vec3> {
    let stride = stride.max(1);
    let width = intrinsics.width_px as usize;
    let height = intrinsics.height_px as usize;
    let mut points = Vec::with_capacity((width / stride + 1) * (height / stride + 1));
    for row in (0..height).step_by(stride) {
        for column in (0..width).step_by(stride) {
            let Some(&depth) = depth_mm.get(row * width + column) else {
                continue;
            };
            if depth == 0 {
                continue;
            }
            let in_camera = intrinsics.ray(column as f32, row as f32) * (f32::from(depth) * 1e-3);
            points.push(world_from_camera.transform_point(in_camera));
        }
    }
    points
}

/// The corners (world, metres) of a camera's image plane at depth `range_m`, clockwise from the
/// top left as the camera sees it, and the camera's centre: the frustum's edges run from the
/// centre to each corner.
pub fn frustum_m(
    intrinsics: &Intrinsics,
    world_from_camera: &RigidTransform,
    range_m: f32,
) -> ([Vec3; 4], Vec3) {
    let (w, h) = (intrinsics.width_px as f32, intrinsics.height_px as f32);
    let corners = [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)]
        .map(|(c, r)| world_from_camera.transform_point(intrinsics.ray(c, r) * range_m));
    (corners, world_from_camera.transform_point(Vec3::ZERO))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flat_wall_back_projects_to_a_plane_at_its_depth() {
        let intrinsics = Intrinsics::with_horizontal_fov(64, 48, 70.0);
        // A camera 3 m in front of the stage centre, looking at it.
        let world_from_camera =
            RigidTransform::looking_at(Vec3::new(0.0, 1.0, 3.0), Vec3::new(0.0, 1.0, 0.0)).unwrap();
        let mut depth_mm = vec![2000u16; 64 * 48];
        depth_mm[5] = 0;
        let points = back_project(&depth_mm, &intrinsics, &world_from_camera, 1);
        assert_eq!(points.len(), 64 * 48 - 1);
        // Depth is along the axis: every point lies on the plane z = 1 m (2 m from the camera).
        for p in &points {
            assert!((p.z - 1.0).abs() < 1e-4, "{p}");
        }
        let (corners, centre) = frustum_m(&intrinsics, &world_from_camera, 2.0);
        assert!((centre - Vec3::new(0.0, 1.0, 3.0)).length() < 1e-5);
        // The image corners at 2 m bound the wall's points.
        let min_x = corners.iter().map(|c| c.x).fold(f32::INFINITY, f32::min);
        let max_x = corners
            .iter()
            .map(|c| c.x)
            .fold(f32::NEG_INFINITY, f32::max);
        assert!(
            points
                .iter()
                .all(|p| p.x >= min_x - 1e-4 && p.x <= max_x + 1e-4)
        );
        assert!((max_x - min_x - 2.0 * 2.0 * 35f32.to_radians().tan()).abs() < 1e-3);
        let strided = back_project(&depth_mm, &intrinsics, &world_from_camera, 4);
        assert_eq!(strided.len(), 16 * 12);
    }
}
