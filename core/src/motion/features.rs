//! Posture features of paper eq. 11: five end-effector vectors and two torso normals.

use glam::Vec3;

use crate::skeleton::{Joint, JointPositions, Skeleton};

/// Number of end-effector vectors (paper: N_v = 5).
pub const VECTOR_COUNT: usize = 5;
/// Number of torso normals.
pub const NORMAL_COUNT: usize = 2;
/// Floats per posture when flattened: 5 vectors and 2 normals of 3 components each.
pub const FEATURE_DIMS: usize = 3 * (VECTOR_COUNT + NORMAL_COUNT);

/// The end effectors whose vectors from SpineBase are features, in feature order.
pub const END_EFFECTORS: [Joint; VECTOR_COUNT] = [
    Joint::HandRight,
    Joint::HandLeft,
    Joint::AnkleRight,
    Joint::AnkleLeft,
    Joint::Head,
];

/// The features of one posture.
///
/// `vectors[i]` is SpineBase → `END_EFFECTORS[i]` in world axes divided by the body's standing
/// height, so a child and an adult in the same pose give about the same vectors. `normals` are the
/// unit normals of the planes SpineMid–HipRight–HipLeft and SpineMid–ShoulderRight–ShoulderLeft,
/// both oriented to point where the body faces (+Z for the rest pose).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PostureFeatures {
    pub vectors: [Vec3; VECTOR_COUNT],
    pub normals: [Vec3; NORMAL_COUNT],
}

impl PostureFeatures {
    /// Features of a posture of a body with the given standing height.
    pub fn from_positions(positions_m: &JointPositions, height_m: f32) -> Self {
        let p = |j: Joint| positions_m[j.index()];
        let root = p(Joint::SpineBase);
        let inv_height = if height_m > 0.0 {
            height_m.recip()
        } else {
            0.0
        };
        let vectors = END_EFFECTORS.map(|j| (p(j) - root) * inv_height);
        let mid = p(Joint::SpineMid);
        let hips = (p(Joint::HipRight) - mid).cross(p(Joint::HipLeft) - mid);
        let shoulders = (p(Joint::ShoulderLeft) - mid).cross(p(Joint::ShoulderRight) - mid);
        Self {
            vectors,
            normals: [hips.normalize_or_zero(), shoulders.normalize_or_zero()],
        }
    }

    /// Features of a posture whose body size is only known from the posture itself (a sensor's
    /// skeleton): the height comes from the bone lengths measured in it.
    pub fn from_positions_measured(positions_m: &JointPositions) -> Self {
        let height_m = Skeleton::measure(positions_m).standing_height_m();
        Self::from_positions(positions_m, height_m)
    }

    /// The same posture with left and right swapped (mirrored across the body's sagittal plane,
    /// the model's x = 0 plane after facing +Z).
    #[must_use]
    pub fn mirrored_in_x(self) -> Self {
        let flip = |v: Vec3| Vec3::new(-v.x, v.y, v.z);
        let v = self.vectors;
        Self {
            vectors: [flip(v[1]), flip(v[0]), flip(v[3]), flip(v[2]), flip(v[4])],
            normals: self.normals.map(flip),
        }
    }

    /// Flattened as 15 vector floats then 6 normal floats.
    pub fn to_array(self) -> [f32; FEATURE_DIMS] {
        let mut out = [0.0; FEATURE_DIMS];
        for (i, v) in self.vectors.iter().chain(self.normals.iter()).enumerate() {
            out[3 * i..3 * i + 3].copy_from_slice(&v.to_array());
        }
        out
    }

    /// Inverse of [`PostureFeatures::to_array`].
    pub fn from_array(a: &[f32; FEATURE_DIMS]) -> Self {
        let v = |i: usize| Vec3::new(a[3 * i], a[3 * i + 1], a[3 * i + 2]);
        Self {
            vectors: [v(0), v(1), v(2), v(3), v(4)],
            normals: [v(5), v(6)],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rest_pose_features_face_forward_and_scale_free() {
        let adult = Skeleton::default();
        let child = adult.scaled(0.6);
        let a =
            PostureFeatures::from_positions(&adult.rest_positions_m(), adult.standing_height_m());
        let c = PostureFeatures::from_positions_measured(&child.rest_positions_m());
        for n in a.normals {
            assert!((n - Vec3::Z).length() < 1e-5, "{n}");
        }
        for (va, vc) in a.vectors.iter().zip(c.vectors) {
            assert!((*va - vc).length() < 1e-5);
        }
        assert!(
            a.vectors[0].x < 0.0 && a.vectors[1].x > 0.0,
            "right hand on -X, left on +X"
        );
        let m = a.mirrored_in_x();
        assert!(
            (m.vectors[0] - a.vectors[0]).length() < 1e-5,
            "T-pose is symmetric"
        );
        assert_eq!(PostureFeatures::from_array(&a.to_array()), a);
    }
}
