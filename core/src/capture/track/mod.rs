//! Marker-free tracking: from depth frames of every sensor to the dancer's joints.
//!
//! - [`body`]: the tracker's capsule body and its pose (root and world rotations).
//! - [`view`]: one sensor's frame segmented into the dancer's points and silhouette.
//! - [`colour`]: which capsules may explain a point, from its colour (clothes learned at
//!   registration), and the stations' colour cameras.
//! - [`fit`]: model fitting over all views at once (Levenberg–Marquardt).
//! - [`sync`]: depth frames of free-running sensors grouped into moments.
//! - [`tracker`]: Choreo's tracker: registration from a T-pose, then a fit per moment.
//! - [`paper`]: the paper's tracker (eqs. 1–3): a particle filter per RGB-D station on colour and
//!   depth cues, the baseline the harness reports.

pub mod body;
pub mod colour;
pub mod fit;
pub mod paper;
pub mod sync;
pub mod tracker;
pub mod view;

pub use self::paper::{PaperSettings, PaperTracker};
pub use self::sync::{
    ColourFrame, DepthFrame, DepthMoment, MomentChannels, MomentError, MomentSync, for_each_moment,
};
pub use self::tracker::{ChoreoTracker, PoseProposals, StageTimes, Tracked, TrackerSettings};
