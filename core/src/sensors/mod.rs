//! Sensor input, through two seams.
//!
//! Postures: anything that can say "this is the person's posture right now". The compose screen
//! queries the motion database with the latest posture of a [`PostureSource`]. Today the sources
//! are the on-screen mannequin, a frame of a stored clip and a pose file; a depth sensor's skeleton
//! tracker (Kinect v2) plugs in through the same trait.
//!
//! Frames: a [`FrameSource`] delivers raw per-sensor depth and colour images (`frames`), which the
//! capture pipeline tracks; take replay is one, live sensors another.

mod frames;

pub use frames::{Channel, FrameImage, FrameSource, FrameSourceError, SensorFrame, StreamInfo};

use crate::skeleton::JointPositions;

/// One posture observation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PostureSample {
    /// The 21 joint positions in the source's world frame (Y up, metres).
    pub positions_m: JointPositions,
    /// When the posture was observed, in seconds on the source's own monotonic clock. A source
    /// reports a new timestamp exactly when the posture changed, so consumers can skip repeats.
    pub timestamp_s: f64,
}

/// A source of postures, polled by the consumer (typically once per UI frame).
pub trait PostureSource: Send {
    /// Short human-readable name ("Mannequin", "Kinect v2", "05_06 frame 120").
    fn name(&self) -> &str;

    /// The most recent posture, or `None` while the source has none (a sensor that sees nobody).
    fn latest(&mut self) -> Option<PostureSample>;
}

/// A source holding one posture set from outside (by a widget, a file or a clip frame); each
/// [`FixedPosture::set`] stamps it with a new, strictly increasing timestamp.
#[derive(Clone, Debug)]
pub struct FixedPosture {
    name: String,
    sample: Option<PostureSample>,
    revision: u64,
}

impl FixedPosture {
    /// A source with no posture yet.
    pub fn new(name: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            sample: None,
            revision: 0,
        }
    }

    /// Replaces the posture. The timestamp is the revision count, so it is monotonic and changes
    /// on every call even when the clock would not have advanced.
    pub fn set(&mut self, positions_m: JointPositions) {
        self.revision += 1;
        self.sample = Some(PostureSample {
            positions_m,
            timestamp_s: self.revision as f64,
        });
    }

    /// Renames the source (e.g. after picking another clip frame).
    pub fn rename(&mut self, name: impl Into<String>) {
        self.name = name.into();
    }
}

impl PostureSource for FixedPosture {
    fn name(&self) -> &str {
        &self.name
    }

    fn latest(&mut self) -> Option<PostureSample> {
        self.sample
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::Skeleton;

    #[test]
    fn fixed_posture_timestamps_increase_on_every_set() {
        let mut source = FixedPosture::new("test");
        assert!(source.latest().is_none());
        let rest = Skeleton::default().rest_positions_m();
        source.set(rest);
        let first = source.latest().unwrap();
        source.set(rest);
        let second = source.latest().unwrap();
        assert!(second.timestamp_s > first.timestamp_s);
        assert_eq!(second.positions_m, rest);
        let as_dyn: &mut dyn PostureSource = &mut source;
        assert_eq!(as_dyn.name(), "test");
    }
}
