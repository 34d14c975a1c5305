//! The paper's pre-alignment R_N: the body's rotation between two clouds from the plane of three
//! points, the head and the two hand regions, found in each cloud.
//!
//! In a frame where "up" is known, the head is the top of the cloud and the hands are the two ends
//! of the cloud's widest horizontal axis (below the head): in a T-pose, or any pose with the arms
//! out, the fingertips. A sensor sees only the near side of each region, so each region's centroid
//! is pushed away from the sensor by about the part's radius toward its centre. The rigid motion
//! taking one triangle onto the other (eqs. 5–7 on three points) is R_N; which hand is which is
//! ambiguous from geometry, so both orders are candidates, the one whose hands lie nearer first.

use glam::Vec3;

use super::icp::kabsch;
use crate::capture::rig::RigidTransform;

/// The head and hand regions of a dancer's cloud.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Landmarks {
    pub head_m: Vec3,
    pub hands_m: [Vec3; 2],
}

/// Points this close to the top are the head.
const HEAD_BAND_M: f32 = 0.12;
/// Points this close to either end of the arm axis are a hand.
const HAND_BAND_M: f32 = 0.07;
/// The hands must be this far apart for a usable plane.
pub const MIN_SPAN_M: f32 = 1.0;
/// How far the centre of each part lies behind the surface a sensor sees.
const HEAD_DEPTH_M: f32 = 0.08;
const HAND_DEPTH_M: f32 = 0.02;

impl Landmarks {
    /// The landmarks of `points_m`, in a frame whose vertical is `up` (unit), seen from
    /// `viewpoint_m`. `None` when the cloud is too small or the arms are not spread
    /// ([`MIN_SPAN_M`]).
    pub fn find(points_m: &[Vec3], up: Vec3, viewpoint_m: Vec3) -> Option<Self> {
        if points_m.len() < 50 {
            return None;
        }
        let top = points_m
            .iter()
            .map(|p| p.dot(up))
            .fold(f32::NEG_INFINITY, f32::max);
        let head: Vec<Vec3> = points_m
            .iter()
            .copied()
            .filter(|p| p.dot(up) >= top - HEAD_BAND_M)
            .collect();
        let body: Vec<Vec3> = points_m
            .iter()
            .copied()
            .filter(|p| p.dot(up) < top - HEAD_BAND_M)
            .collect();
        // The widest horizontal axis: the principal direction of the body's horizontal spread.
        let e1 = up.any_orthonormal_vector();
        let e2 = up.cross(e1);
        let mean = body.iter().sum::<Vec3>() / body.len().max(1) as f32;
        let (mut cxx, mut cxy, mut cyy) = (0.0f32, 0.0f32, 0.0f32);
        for p in &body {
            let (x, y) = ((*p - mean).dot(e1), (*p - mean).dot(e2));
            cxx += x * x;
            cxy += x * y;
            cyy += y * y;
        }
        let angle = 0.5 * (2.0 * cxy).atan2(cxx - cyy);
        let axis = e1 * angle.cos() + e2 * angle.sin();
        let along = |p: &Vec3| p.dot(axis);
        let lo = body.iter().map(along).fold(f32::INFINITY, f32::min);
        let hi = body.iter().map(along).fold(f32::NEG_INFINITY, f32::max);
        if hi - lo < MIN_SPAN_M {
            return None;
        }
        let ends = [
            region(body.iter().filter(|p| along(p) <= lo + HAND_BAND_M))?,
            region(body.iter().filter(|p| along(p) >= hi - HAND_BAND_M))?,
        ];
        let behind = |centroid: Vec3, depth_m: f32| {
            let view = centroid - viewpoint_m;
            let horizontal = (view - up * view.dot(up))
                .try_normalize()
                .unwrap_or(Vec3::ZERO);
            centroid + horizontal * depth_m
        };
        Some(Self {
            head_m: behind(region(head.iter())?, HEAD_DEPTH_M),
            hands_m: ends.map(|hand| behind(hand, HAND_DEPTH_M)),
        })
    }

    /// The distance between the hands.
    pub fn span_m(&self) -> f32 {
        self.hands_m[0].distance(self.hands_m[1])
    }

    /// The same landmarks in space `a`, these being in `b`.
    #[must_use]
    pub fn transformed(&self, a_from_b: &RigidTransform) -> Self {
        Self {
            head_m: a_from_b.transform_point(self.head_m),
            hands_m: self.hands_m.map(|h| a_from_b.transform_point(h)),
        }
    }
}

fn region<'a>(points: impl Iterator<Item = &'a Vec3>) -> Option<Vec3> {
    let (sum, count) = points.fold((Vec3::ZERO, 0usize), |(s, n), p| (s + *p, n + 1));
    (count > 0).then(|| sum / count as f32)
}

/// R_N candidates taking `source`'s triangle onto `reference`'s (`reference_from_source`), both
/// hand orders, the order whose hands are nearer each other first.
pub fn prealign(reference: &Landmarks, source: &Landmarks) -> Vec<RigidTransform> {
    let [a, b] = source.hands_m;
    let orders = [[a, b], [b, a]];
    let mut candidates: Vec<(f32, RigidTransform)> = orders
        .iter()
        .filter_map(|hands| {
            let pairs = [
                (source.head_m, reference.head_m),
                (hands[0], reference.hands_m[0]),
                (hands[1], reference.hands_m[1]),
            ];
            let distance =
                hands[0].distance(reference.hands_m[0]) + hands[1].distance(reference.hands_m[1]);
            Some((distance, kabsch(&pairs)?))
        })
        .collect();
    candidates.sort_by(|x, y| x.0.total_cmp(&y.0));
    candidates.into_iter().map(|(_, t)| t).collect()
}

#[cfg(test)]
mod tests {
    use glam::Quat;

    use super::*;

    /// A stick T-pose: a column body, a head ball on top, arms out along x.
    fn t_pose() -> Vec<Vec3> {
        let mut points = Vec::new();
        for i in 0..60 {
            let y = i as f32 * 0.025;
            for k in 0..8 {
                let a = k as f32 * std::f32::consts::TAU / 8.0;
                points.push(Vec3::new(0.15 * a.cos(), y, 0.1 * a.sin()));
            }
        }
        for i in 0..70 {
            let x = -0.85 + i as f32 * 0.025;
            points.push(Vec3::new(x, 1.4, 0.0));
            points.push(Vec3::new(x, 1.43, 0.0));
        }
        for i in 0..20 {
            let a = i as f32 * 0.3;
            points.push(Vec3::new(
                0.08 * a.cos(),
                1.62 + 0.01 * (i % 3) as f32,
                0.08 * a.sin(),
            ));
        }
        points
    }

    #[test]
    fn the_head_and_hands_plane_recovers_a_large_turn() {
        let reference = Landmarks::find(&t_pose(), Vec3::Y, Vec3::new(0.0, 1.2, 3.0)).unwrap();
        assert!(
            (reference.span_m() - 1.725).abs() < 0.06,
            "{}",
            reference.span_m()
        );
        // The same dancer 30° turned and 20 cm off, as another frame would hold it.
        let moved = RigidTransform {
            translation_m: Vec3::new(0.2, 0.0, -0.1),
            rotation: Quat::from_rotation_y(30f32.to_radians()),
        };
        let points: Vec<Vec3> = t_pose().iter().map(|p| moved.transform_point(*p)).collect();
        let source = Landmarks::find(
            &points,
            Vec3::Y,
            moved.transform_point(Vec3::new(0.0, 1.2, 3.0)),
        )
        .unwrap();
        let candidates = prealign(&reference, &source);
        assert_eq!(candidates.len(), 2);
        let undo = moved.inverse();
        let best = candidates[0];
        assert!(best.rotation.angle_between(undo.rotation) < 2f32.to_radians());
        assert!(best.translation_m.distance(undo.translation_m) < 0.03);
        let arms_down: Vec<Vec3> = t_pose().into_iter().filter(|p| p.y < 1.3).collect();
        assert!(Landmarks::find(&arms_down, Vec3::Y, Vec3::Z).is_none());
    }
}
