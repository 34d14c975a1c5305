//! Pairing frames of several Kinects by timestamp.
//!
//! Kinect v2s cannot be hardware-synchronised: each runs its own 30 Hz clock, so the frames of
//! two sensors are up to half a frame (16.7 ms) apart and drift. Two steps put them together:
//!
//! - [`ClockAlignment`] maps a device's timestamps onto this process's clock. The offset
//!   `received − device` of one frame is the true offset plus a transfer and decode delay that is
//!   never negative, so the smallest offset seen so far is the best estimate (its error is the
//!   shortest delay, about the same for every sensor on one PC).
//! - [`pair_by_timestamp`] takes one frame of every sensor per tuple, nearest in time to the
//!   reference sensor's frame, and reports each tuple's skew (latest minus earliest timestamp)
//!   so consumers can weigh or drop badly skewed tuples.

/// Maps one device's clock onto the host's (see the module docs). Reset it when the device
/// returns after an unplug: its clock restarts.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ClockAlignment {
    host_from_device_s: Option<f64>,
}

impl ClockAlignment {
    /// Records a frame stamped `device_s` by the device and received at `received_s` on the
    /// host's clock; returns the frame's time on the host's clock.
    pub fn observe(&mut self, device_s: f64, received_s: f64) -> f64 {
        let offset_s = received_s - device_s;
        let best_s = match self.host_from_device_s {
            Some(previous_s) => previous_s.min(offset_s),
            None => offset_s,
        };
        self.host_from_device_s = Some(best_s);
        device_s + best_s
    }

    /// The current offset host − device in seconds, `None` before the first frame.
    pub fn host_from_device_s(&self) -> Option<f64> {
        self.host_from_device_s
    }
}

/// One frame of every sensor, taken as simultaneous.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameTuple {
    /// For each sensor, the index of its frame in the timeline given.
    pub frame_index: Vec<usize>,
    /// Latest minus earliest timestamp of the tuple, in seconds.
    pub skew_s: f64,
}

/// Pairs the frames of several sensors, each given as its increasing timestamps on one common
/// clock (`timelines_s[sensor][frame]`). For every frame of the first sensor it takes each
/// other sensor's nearest frame not used yet; tuples whose skew exceeds `max_skew_s` are
/// dropped (a sensor that skipped a frame). Returns the tuples in time order.
pub fn pair_by_timestamp(timelines_s: &[&[f64]], max_skew_s: f64) -> Vec<FrameTuple> {
    let Some((reference, others)) = timelines_s.split_first() else {
        return Vec::new();
    };
    // Per other sensor, the first frame that may still be used: tuples never share a frame.
    let mut next_free = vec![0_usize; others.len()];
    let mut tuples = Vec::new();
    for (reference_index, &reference_s) in reference.iter().enumerate() {
        let mut frame_index = vec![reference_index];
        let (mut earliest_s, mut latest_s) = (reference_s, reference_s);
        for (sensor, timeline) in others.iter().enumerate() {
            let Some(nearest) = nearest_from(timeline, next_free[sensor], reference_s) else {
                break;
            };
            frame_index.push(nearest);
            earliest_s = earliest_s.min(timeline[nearest]);
            latest_s = latest_s.max(timeline[nearest]);
        }
        let skew_s = latest_s - earliest_s;
        if frame_index.len() == timelines_s.len() && skew_s <= max_skew_s {
            for (sensor, &index) in frame_index[1..].iter().enumerate() {
                next_free[sensor] = index + 1;
            }
            tuples.push(FrameTuple {
                frame_index,
                skew_s,
            });
        }
    }
    tuples
}

/// The index in `timeline[from..]` nearest to `t_s`.
fn nearest_from(timeline: &[f64], from: usize, t_s: f64) -> Option<usize> {
    let rest = timeline.get(from..)?;
    let after = rest.partition_point(|&s| s < t_s);
    let candidates = [after.checked_sub(1), Some(after)];
    candidates
        .into_iter()
        .flatten()
        .filter(|&i| i < rest.len())
        .min_by(|&a, &b| (rest[a] - t_s).abs().total_cmp(&(rest[b] - t_s).abs()))
        .map(|i| from + i)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_sensors_pair_with_their_constant_skew() {
        let a: Vec<f64> = (0..30).map(|k| f64::from(k) / 30.0).collect();
        let b: Vec<f64> = a.iter().map(|t| t + 0.007).collect();
        let tuples = pair_by_timestamp(&[&a, &b], 0.010);
        assert_eq!(tuples.len(), 30);
        for (k, tuple) in tuples.iter().enumerate() {
            assert_eq!(tuple.frame_index, vec![k, k]);
            assert!((tuple.skew_s - 0.007).abs() < 1e-9);
        }
    }

    #[test]
    fn a_dropped_frame_leaves_its_reference_frame_unpaired() {
        let a: Vec<f64> = (0..10).map(|k| f64::from(k) / 30.0).collect();
        let b: Vec<f64> = a
            .iter()
            .enumerate()
            .filter(|(k, _)| *k != 4)
            .map(|(_, t)| t + 0.002)
            .collect();
        let tuples = pair_by_timestamp(&[&a, &b], 0.010);
        assert_eq!(tuples.len(), 9);
        assert!(tuples.iter().all(|t| t.frame_index[0] != 4));
        // Frames after the gap pair with the shifted indices of b.
        assert_eq!(tuples[4].frame_index, vec![5, 4]);
    }

    #[test]
    fn clock_alignment_keeps_the_smallest_delay() {
        let mut clock = ClockAlignment::default();
        // The device clock starts at 100 s; the host receives each frame 30 to 50 ms later and
        // its clock is 2 s ahead of the device's.
        let delays_s = [0.050, 0.031, 0.045, 0.030, 0.040];
        let mut last_host_s = 0.0;
        for (k, delay_s) in delays_s.iter().enumerate() {
            let device_s = 100.0 + k as f64 / 30.0;
            last_host_s = clock.observe(device_s, device_s + 2.0 + delay_s);
        }
        let offset_s = clock.host_from_device_s().unwrap();
        assert!((offset_s - 2.030).abs() < 1e-9);
        assert!((last_host_s - (100.0 + 4.0 / 30.0 + 2.030)).abs() < 1e-9);
    }
}
