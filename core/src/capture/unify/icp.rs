//! Point-to-point ICP (Besl and McKay 1992) with the paper's closed-form step (eqs. 4–7).
//!
//! Each iteration pairs every source point, moved by the current estimate, with its nearest target
//! point within the correspondence distance, then solves eq. 4 for those pairs: the centroids
//! (eq. 6) give the translation `T = p̄ᴿ − R p̄` (eq. 5) and the rotation is `R = U Vᵀ` from the
//! SVD of the correlation matrix `W = Σ p̂ᴿ p̂ᵀ = U C Vᵀ` (eq. 7), with the last column of `U`
//! flipped when `det(U Vᵀ) < 0` so a noisy, nearly planar set cannot yield a reflection.
//!
//! Clouds of sensors around a dancer overlap only in part, so pairs are rejected unless they are
//! within the distance and, optionally, their normals agree (a point on the front of an arm never
//! pairs with one on its back). The distance shrinks in stages, coarse to fine, and one estimate
//! can be fitted to several (source, target) pairs at once: the same sensor pair at many moments,
//! so that coverage builds up as the dancer moves.

use glam::{Mat3, Quat, Vec3};
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

use super::cloud::Cloud;
use super::grid::PointGrid;
use crate::capture::rig::RigidTransform;

/// Sums over point pairs (source `p`, target `pᴿ`) from which eq. 4's solution follows.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairStats {
    pub count: usize,
    sum_source: Vector3<f64>,
    sum_target: Vector3<f64>,
    /// Σ pᴿ pᵀ.
    sum_outer: Matrix3<f64>,
    /// Σ of the pairs' squared distances when they were found.
    sum_distance_sq: f64,
}

impl PairStats {
    /// Adds a pair and the squared distance it was found at.
    #[inline]
    pub fn add(&mut self, source_m: Vec3, target_m: Vec3, distance_sq_m2: f32) {
        let s = Vector3::new(
            f64::from(source_m.x),
            f64::from(source_m.y),
            f64::from(source_m.z),
        );
        let t = Vector3::new(
            f64::from(target_m.x),
            f64::from(target_m.y),
            f64::from(target_m.z),
        );
        self.count += 1;
        self.sum_source += s;
        self.sum_target += t;
        self.sum_outer += t * s.transpose();
        self.sum_distance_sq += f64::from(distance_sq_m2);
    }

    #[must_use]
    pub fn merge(mut self, other: Self) -> Self {
        self.count += other.count;
        self.sum_source += other.sum_source;
        self.sum_target += other.sum_target;
        self.sum_outer += other.sum_outer;
        self.sum_distance_sq += other.sum_distance_sq;
        self
    }

    /// Root mean square of the pairs' distances (metres).
    pub fn rms_m(&self) -> f32 {
        if self.count == 0 {
            return f32::INFINITY;
        }
        (self.sum_distance_sq / self.count as f64).sqrt() as f32
    }

    /// `target_from_source` minimising eq. 4 over the pairs; `None` for fewer than three pairs or
    /// a degenerate set.
    pub fn solve(&self) -> Option<RigidTransform> {
        if self.count < 3 {
            return None;
        }
        let n = self.count as f64;
        let mean_source = self.sum_source / n;
        let mean_target = self.sum_target / n;
        // W = Σ (pᴿ − p̄ᴿ)(p − p̄)ᵀ = Σ pᴿ pᵀ − n p̄ᴿ p̄ᵀ.
        let w = self.sum_outer - mean_target * mean_source.transpose() * n;
        let svd = w.svd(true, true);
        let (mut u, v_t) = (svd.u?, svd.v_t?);
        if svd.singular_values[1] < 1e-12 * svd.singular_values[0].max(1e-300) {
            return None;
        }
        if (u * v_t).determinant() < 0.0 {
            let flipped = -u.column(2);
            u.set_column(2, &flipped);
        }
        let r = u * v_t;
        let t = mean_target - r * mean_source;
        let rotation = Mat3::from_cols_array(&[
            r[(0, 0)] as f32,
            r[(1, 0)] as f32,
            r[(2, 0)] as f32,
            r[(0, 1)] as f32,
            r[(1, 1)] as f32,
            r[(2, 1)] as f32,
            r[(0, 2)] as f32,
            r[(1, 2)] as f32,
            r[(2, 2)] as f32,
        ]);
        let rotation = Quat::from_mat3(&rotation).normalize();
        rotation.is_finite().then(|| RigidTransform {
            translation_m: Vec3::new(t.x as f32, t.y as f32, t.z as f32),
            rotation,
        })
    }
}

/// The rigid `target_from_source` best fitting known pairs (source, target): eqs. 5–7 once.
/// (`motion::ik::best_fit_rotation` fits directions by a fixed-point iteration; here the points
/// have centroids and the paper's closed-form SVD step is the definition.)
pub fn kabsch(pairs: &[(Vec3, Vec3)]) -> Option<RigidTransform> {
    let mut stats = PairStats::default();
    for (source, target) in pairs {
        stats.add(*source, *target, source.distance_squared(*target));
    }
    stats.solve()
}

/// How ICP pairs points and when it stops.
#[derive(Clone, Debug, PartialEq)]
pub struct IcpSettings {
    /// Correspondence distance of each stage, coarse to fine.
    pub stages_m: Vec<f32>,
    /// Iterations per stage at most.
    pub max_iterations: usize,
    /// Pairs need normals at most this far apart (the cosine); `None` pairs by distance only.
    pub normal_min_cos: Option<f32>,
    /// A stage ends when an iteration moves the estimate less than this.
    pub converged_m: f32,
    pub converged_rad: f32,
    /// What a source point pairs with.
    pub target_point: TargetPoint,
    /// Coarse stages use every n-th source point: `coarse_stride` at the first stage, halving at
    /// each stage after, and every point at the last.
    pub coarse_stride: usize,
}

impl Default for IcpSettings {
    fn default() -> Self {
        Self {
            stages_m: vec![0.10, 0.05, 0.025],
            max_iterations: 20,
            normal_min_cos: Some(0.5),
            target_point: TargetPoint::Surface,
            converged_m: 1e-5,
            converged_rad: 1e-5,
            coarse_stride: 4,
        }
    }
}

/// The target point a source point pairs with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TargetPoint {
    /// The nearest target sample (classic point-to-point, as Open3D's).
    Sample,
    /// The nearest sample's tangent plane's point nearest the source point: the closest point on
    /// the surface, as Besl and McKay define it. Sensors sample a dancer ~2–3 cm apart at 3 m, so
    /// two clouds' samples never coincide; pairing samples biases the fit by up to half that
    /// spacing, pairing with the surface does not. The step is still eqs. 5–7.
    Surface,
}

/// What ICP found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IcpResult {
    pub target_from_source: RigidTransform,
    /// Pairs at the last stage's distance with the final estimate.
    pub pairs: usize,
    /// Of the source points (all pairs' together) that found a partner.
    pub overlap_ratio: f32,
    /// Root mean square distance of those pairs (to the surface for [`TargetPoint::Surface`]).
    pub rms_m: f32,
    pub iterations: usize,
}

/// One source cloud and the target it should be brought onto.
#[derive(Clone, Copy, Debug)]
pub struct IcpPair<'a> {
    pub source: &'a Cloud,
    pub target: &'a Cloud,
}

/// Source points matched per parallel task.
const CHUNK: usize = 1024;

/// Fits one `target_from_source` to every pair at once, starting from `initial`.
pub fn icp(pairs: &[IcpPair<'_>], initial: RigidTransform, settings: &IcpSettings) -> IcpResult {
    let mut estimate = initial;
    let mut iterations = 0;
    let stage_count = settings.stages_m.len();
    let mut last = None;
    for (stage, &radius_m) in settings.stages_m.iter().enumerate() {
        let grids: Vec<PointGrid> = pairs
            .par_iter()
            .map(|pair| PointGrid::new(&pair.target.points_m, radius_m))
            .collect();
        let stride = if stage + 1 == stage_count {
            1
        } else {
            (settings.coarse_stride >> stage.min(16)).max(1)
        };
        for _ in 0..settings.max_iterations {
            let stats = correspond(pairs, &grids, &estimate, radius_m, settings, stride);
            iterations += 1;
            let Some(next) = stats.solve() else {
                break;
            };
            let step_m = next.translation_m.distance(estimate.translation_m);
            let step_rad = next.rotation.angle_between(estimate.rotation);
            estimate = next;
            if step_m < settings.converged_m && step_rad < settings.converged_rad {
                break;
            }
        }
        if stage + 1 == stage_count {
            last = Some(correspond(pairs, &grids, &estimate, radius_m, settings, 1));
        }
    }
    let stats = last.unwrap_or_default();
    let source_points: usize = pairs.iter().map(|p| p.source.len()).sum();
    IcpResult {
        target_from_source: estimate,
        pairs: stats.count,
        overlap_ratio: stats.count as f32 / source_points.max(1) as f32,
        rms_m: stats.rms_m(),
        iterations,
    }
}

/// The pairs of every source point (every `stride`-th) moved by `estimate`.
fn correspond(
    pairs: &[IcpPair<'_>],
    grids: &[PointGrid],
    estimate: &RigidTransform,
    radius_m: f32,
    settings: &IcpSettings,
    stride: usize,
) -> PairStats {
    let rotation = Mat3::from_quat(estimate.rotation);
    let tasks: Vec<(usize, usize)> = pairs
        .iter()
        .enumerate()
        .flat_map(|(p, pair)| (0..pair.source.len()).step_by(CHUNK).map(move |s| (p, s)))
        .collect();
    tasks
        .par_iter()
        .map(|&(p, start)| {
            let (pair, grid) = (&pairs[p], &grids[p]);
            let end = (start + CHUNK).min(pair.source.len());
            let mut stats = PairStats::default();
            let first = start.div_ceil(stride) * stride;
            for i in (first..end).step_by(stride) {
                let source = pair.source.points_m[i];
                let moved = rotation * source + estimate.translation_m;
                let found = match settings.normal_min_cos {
                    Some(min_cos) => {
                        let normal = rotation * pair.source.normals[i];
                        grid.nearest(&pair.target.points_m, moved, radius_m, |j| {
                            pair.target.normals[j].dot(normal) >= min_cos
                        })
                    }
                    None => grid.nearest(&pair.target.points_m, moved, radius_m, |_| true),
                };
                if let Some((j, d_sq)) = found {
                    let sample = pair.target.points_m[j];
                    // Pairs keep the source point unmoved: the solve gives target_from_source.
                    match settings.target_point {
                        TargetPoint::Sample => stats.add(source, sample, d_sq),
                        TargetPoint::Surface => {
                            let n = pair.target.normals[j];
                            let off_plane_m = n.dot(moved - sample);
                            stats.add(source, moved - n * off_plane_m, off_plane_m * off_plane_m);
                        }
                    }
                }
            }
            stats
        })
        .reduce(PairStats::default, PairStats::merge)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::capture::unify::cloud::CloudSettings;

    /// A closed, bumpy surface (a torus with ripples) sampled on a grid of angles.
    fn bumpy_torus() -> Vec<Vec3> {
        let mut points = Vec::new();
        for i in 0..120 {
            for j in 0..40 {
                let (u, v) = (
                    i as f32 * std::f32::consts::TAU / 120.0,
                    j as f32 * std::f32::consts::TAU / 40.0,
                );
                let r = 0.2 + 0.02 * (5.0 * u).sin();
                let ring = 0.6 + r * v.cos();
                points.push(Vec3::new(
                    ring * u.cos(),
                    r * v.sin() + 0.05 * (3.0 * u).cos(),
                    ring * u.sin(),
                ));
            }
        }
        points
    }

    #[test]
    fn kabsch_recovers_a_rigid_motion_and_refuses_degenerate_sets() {
        let truth = RigidTransform {
            translation_m: Vec3::new(0.3, -0.1, 0.2),
            rotation: Quat::from_euler(glam::EulerRot::YXZ, 0.4, -0.2, 0.1),
        };
        let source = bumpy_torus();
        let pairs: Vec<(Vec3, Vec3)> = source
            .iter()
            .map(|p| (*p, truth.transform_point(*p)))
            .collect();
        let fit = kabsch(&pairs).unwrap();
        assert!(fit.translation_m.distance(truth.translation_m) < 1e-5);
        assert!(fit.rotation.angle_between(truth.rotation) < 1e-5);
        assert!(kabsch(&pairs[..2]).is_none());
        let collinear: Vec<(Vec3, Vec3)> = (0..5)
            .map(|i| (Vec3::X * i as f32, Vec3::Y * i as f32))
            .collect();
        assert!(kabsch(&collinear).is_none());
    }

    #[test]
    fn icp_converges_from_a_few_centimetres_and_degrees_on_a_partial_view() {
        let points = bumpy_torus();
        let settings = CloudSettings {
            voxel_m: 0.01,
            normal_radius_m: 0.08,
            min_neighbours: 5,
            max_depth_jump_m: 0.04,
        };
        let target = Cloud::from_points(&points, Vec3::new(0.0, 3.0, 3.0), &settings);
        // The source sees only part of the surface (x > −0.2), moved by a small motion.
        let truth = RigidTransform {
            translation_m: Vec3::new(0.04, -0.03, 0.02),
            rotation: Quat::from_euler(glam::EulerRot::YXZ, 0.06, 0.03, -0.04),
        };
        let seen: Vec<Vec3> = points.iter().copied().filter(|p| p.x > -0.2).collect();
        let source_in_target = Cloud::from_points(&seen, Vec3::new(0.0, 3.0, 3.0), &settings);
        let source = source_in_target.transformed(&truth.inverse());
        let pairs = [IcpPair {
            source: &source,
            target: &target,
        }];
        // The source samples are target samples: pairing samples finds the motion exactly.
        let samples = IcpSettings {
            target_point: TargetPoint::Sample,
            ..IcpSettings::default()
        };
        let result = icp(&pairs, RigidTransform::IDENTITY, &samples);
        let fit = result.target_from_source;
        assert!(
            fit.translation_m.distance(truth.translation_m) < 2e-3,
            "{fit:?}"
        );
        assert!(fit.rotation.angle_between(truth.rotation) < 0.2_f32.to_radians());
        assert!(result.rms_m < 1e-3, "{}", result.rms_m);
        assert!(result.overlap_ratio > 0.95, "{}", result.overlap_ratio);
        // Pairing with the surface slides along it more slowly: about the torus's axis only the
        // ripples hold it (measured 0.5 mm, 0.57°).
        let result = icp(&pairs, RigidTransform::IDENTITY, &IcpSettings::default());
        let fit = result.target_from_source;
        let (t, r) = (
            fit.translation_m.distance(truth.translation_m),
            fit.rotation.angle_between(truth.rotation).to_degrees(),
        );
        assert!(t < 2e-3 && r < 1.0, "{t} m, {r}°");
        assert!(result.rms_m < 1e-3, "{}", result.rms_m);
    }
}
