//! Unification (paper eqs. 4–7): every depth sensor's frame brought into the front sensor's.
//!
//! - [`cloud`]: a sensor's point cloud of the dancer, voxel-averaged (eq. 4's p_j), with normals.
//! - [`grid`]: fixed-radius nearest neighbours over a cloud.
//! - [`icp`]: point-to-point ICP with the closed-form SVD step (eqs. 5–7), rejecting pairs by
//!   distance and normals, over many (source, target) pairs at once.
//! - [`prealign`]: the pre-alignment R_N from the plane of the head and the two hands.
//! - [`colour`]: each station's colour camera aligned with its depth sensor, from the take.
//! - [`floor`]: the front sensor's floor plane, and the correction that levels it at y = 0.
//! - [`calibrate`]: static calibration of a session: each sensor's `front_from_sensor` from the
//!   moments of a take, registered outward from the front sensor, then refined all against all.

pub mod calibrate;
pub mod cloud;
pub mod colour;
pub mod floor;
pub mod grid;
pub mod icp;
pub mod prealign;

pub use self::calibrate::{
    Calibration, CalibrationError, CalibrationSettings, MomentClouds, SensorCalibration, Start,
    calibrate, calibrate_clouds, collect_clouds, pose_difference,
};
pub use self::cloud::{Cloud, CloudSettings, voxel_average};
pub use self::colour::{ColourAligner, ColourAlignment};
pub use self::icp::{IcpPair, IcpResult, IcpSettings, PairStats, TargetPoint, icp, kabsch};
pub use self::prealign::{Landmarks, prealign};
