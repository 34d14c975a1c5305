//! A sensor's point cloud of the dancer: depth back-projected, segmented by volume, averaged per
//! voxel (the paper's P_t: the depth space tessellated into N_p voxels, one mean point p_j each),
//! with a normal per point from the covariance of its neighbours, turned toward the sensor.

use std::collections::HashMap;

use glam::{Mat3, Vec3};
use nalgebra::{Matrix3, SymmetricEigen};

use super::grid::PointGrid;
use crate::capture::rig::{Intrinsics, RigidTransform};
use crate::capture::track::view::Volume;

/// Points with normals, in one space (named by whoever holds the cloud).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Cloud {
    pub points_m: Vec<Vec3>,
    /// Unit normals, turned toward the sensor that saw each point.
    pub normals: Vec<Vec3>,
}

/// How a cloud is built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CloudSettings {
    /// Voxel edge for averaging.
    pub voxel_m: f32,
    /// Neighbours within this radius give a point's normal.
    pub normal_radius_m: f32,
    /// Points with fewer neighbours (isolated returns, flying pixels) are dropped.
    pub min_neighbours: usize,
    /// A pixel whose depth differs from a 4-neighbour's by more than this (or with no neighbour
    /// that returns) is dropped before averaging.
    pub max_depth_jump_m: f32,
}

impl Default for CloudSettings {
    fn default() -> Self {
        Self {
            voxel_m: 0.03,
            normal_radius_m: 0.07,
            min_neighbours: 5,
            max_depth_jump_m: 0.15,
        }
    }
}

impl Cloud {
    /// The dancer as a sensor sees it, in the sensor's frame: the returns of `depth_mm` that fall
    /// inside `volume` when placed by the (nominal) `world_from_sensor`, away from depth edges,
    /// voxel-averaged, with normals.
    pub fn of_dancer(
        depth_mm: &[u16],
        intrinsics: &Intrinsics,
        world_from_sensor: &RigidTransform,
        volume: &Volume,
        settings: &CloudSettings,
    ) -> Self {
        let width = intrinsics.width_px as usize;
        let height = intrinsics.height_px as usize;
        let max_jump_mm = (settings.max_depth_jump_m * 1000.0) as i32;
        let mut points = Vec::new();
        for row in 1..height.saturating_sub(1) {
            for column in 1..width.saturating_sub(1) {
                let i = row * width + column;
                let Some(&depth) = depth_mm.get(i) else {
                    continue;
                };
                if depth == 0 {
                    continue;
                }
                // A return beside a depth edge is likely a flying pixel (a mix of the dancer and
                // what lies behind): the silhouette loses its outer ring. Holes beside it are
                // dropouts and say nothing.
                let mut valid = 0;
                let smooth =
                    [i - 1, i + 1, i - width, i + width]
                        .iter()
                        .all(|&n| match depth_mm.get(n) {
                            Some(&d) if d != 0 => {
                                valid += 1;
                                (i32::from(d) - i32::from(depth)).abs() <= max_jump_mm
                            }
                            _ => true,
                        })
                        && valid >= 1;
                if !smooth {
                    continue;
                }
                let in_sensor =
                    intrinsics.ray(column as f32, row as f32) * (f32::from(depth) * 1e-3);
                if volume.contains(world_from_sensor.transform_point(in_sensor)) {
                    points.push(in_sensor);
                }
            }
        }
        Self::from_points(
            &voxel_average(&points, settings.voxel_m),
            Vec3::ZERO,
            settings,
        )
    }

    /// Normals for `points_m` seen from `viewpoint_m`; points with too few neighbours are dropped.
    pub fn from_points(points_m: &[Vec3], viewpoint_m: Vec3, settings: &CloudSettings) -> Self {
        let grid = PointGrid::new(points_m, settings.normal_radius_m);
        let mut found = Vec::new();
        let mut cloud = Self::default();
        for &p in points_m {
            grid.within(points_m, p, settings.normal_radius_m, &mut found);
            if found.len() < settings.min_neighbours {
                continue;
            }
            let mean = found.iter().map(|&i| points_m[i]).sum::<Vec3>() / found.len() as f32;
            let mut covariance = Matrix3::<f32>::zeros();
            for &i in &found {
                let d = points_m[i] - mean;
                let d = nalgebra::Vector3::new(d.x, d.y, d.z);
                covariance += d * d.transpose();
            }
            let eigen = SymmetricEigen::new(covariance);
            let smallest = eigen.eigenvalues.imin();
            let n = eigen.eigenvectors.column(smallest);
            let Some(mut normal) = Vec3::new(n[0], n[1], n[2]).try_normalize() else {
                continue;
            };
            if normal.dot(viewpoint_m - p) < 0.0 {
                normal = -normal;
            }
            cloud.points_m.push(p);
            cloud.normals.push(normal);
        }
        cloud
    }

    pub fn len(&self) -> usize {
        self.points_m.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points_m.is_empty()
    }

    /// The cloud moved by `a_from_b` (the cloud is in `b`; the result in `a`).
    #[must_use]
    pub fn transformed(&self, a_from_b: &RigidTransform) -> Self {
        let rotation = Mat3::from_quat(a_from_b.rotation);
        Self {
            points_m: self
                .points_m
                .iter()
                .map(|p| rotation * *p + a_from_b.translation_m)
                .collect(),
            normals: self.normals.iter().map(|n| rotation * *n).collect(),
        }
    }

    /// Appends another cloud in the same space.
    pub fn extend(&mut self, other: &Self) {
        self.points_m.extend_from_slice(&other.points_m);
        self.normals.extend_from_slice(&other.normals);
    }
}

/// The mean point of each occupied voxel of edge `voxel_m` (eq. 4's p_j), in the order the voxels
/// were first met.
pub fn voxel_average(points_m: &[Vec3], voxel_m: f32) -> Vec<Vec3> {
    let voxel_m = voxel_m.max(1e-4);
    let mut slots: HashMap<(i32, i32, i32), usize> = HashMap::with_capacity(points_m.len() / 2);
    let mut sums: Vec<(Vec3, u32)> = Vec::new();
    for &p in points_m {
        let c = (p / voxel_m).floor();
        let key = (c.x as i32, c.y as i32, c.z as i32);
        let slot = *slots.entry(key).or_insert_with(|| {
            sums.push((Vec3::ZERO, 0));
            sums.len() - 1
        });
        sums[slot].0 += p;
        sums[slot].1 += 1;
    }
    sums.into_iter()
        .map(|(sum, count)| sum / count as f32)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn voxels_average_their_points_and_normals_face_the_sensor() {
        // A 1 m × 1 m wall 2 m in front of a sensor at the origin, sampled every 5 mm between voxel
        // boundaries.
        let points: Vec<Vec3> = (0..200)
            .flat_map(|i| {
                (0..200).map(move |j| {
                    Vec3::new(0.0025 + i as f32 * 0.005, 0.0025 + j as f32 * 0.005, 2.0)
                })
            })
            .collect();
        let averaged = voxel_average(&points, 0.05);
        assert_eq!(averaged.len(), 20 * 20);
        // The first voxel holds x, y in [0.0025, 0.0475]: its mean is 0.025.
        assert!((averaged[0] - Vec3::new(0.025, 0.025, 2.0)).length() < 1e-4);
        let cloud = Cloud::from_points(&averaged, Vec3::ZERO, &CloudSettings::default());
        // Within 7 cm an inner voxel has itself and 4 neighbours; the border's 76 have fewer than
        // the 5 needed and go.
        assert_eq!(cloud.len(), 18 * 18);
        for n in &cloud.normals {
            assert!(n.dot(Vec3::NEG_Z) > 0.999, "{n}");
        }
        let moved = cloud.transformed(&RigidTransform {
            translation_m: Vec3::X,
            rotation: glam::Quat::from_rotation_y(std::f32::consts::FRAC_PI_2),
        });
        assert!((moved.normals[0] - Vec3::NEG_X).length() < 1e-5);
    }
}
