//! Marker-free tracking: from depth frames of every sensor to the dancer's joints.
//!
//! - [`body`]: the tracker's capsule body and its pose (root and world rotations).
//! - [`view`]: one sensor's frame segmented into the dancer's points and silhouette.
//! - [`fit`]: model fitting over all views at once (Levenberg–Marquardt).
//! - [`sync`]: depth frames of free-running sensors grouped into moments.
//! - [`tracker`]: Choreo's tracker: registration from a T-pose, then a fit per moment.

pub mod body;
pub mod fit;
pub mod sync;
pub mod tracker;
pub mod view;

pub use self::sync::{DepthFrame, DepthMoment, MomentError, MomentSync, for_each_moment};
pub use self::tracker::{ChoreoTracker, StageTimes, Tracked, TrackerSettings};
