//! [`Kinect2Source`]: one Kinect as a source of frames that survives unplugging.
//!
//! libfreenect2 says nothing when a Kinect is unplugged: its frames just stop. So a wait that
//! times out is followed by a scan of the bus; a serial missing from it means the sensor is lost.
//! The source then drops the device (closing it) and, on each later poll, scans again and reopens
//! the serial once it is back, reporting each step, so the app can say "sensor lost" and resume
//! without restarting. A returned Kinect's clock restarts, so its clock alignment does too.

use std::time::{Duration, Instant};

use crate::{
    Calibration, ClockAlignment, Device, Error, FrameSet, Freenect2, OpenOptions, Pipeline,
};

/// What one [`Kinect2Source::poll`] saw.
#[derive(Debug)]
pub enum SourcePoll {
    /// New frames.
    Frames(SourceFrames),
    /// No frame within the timeout, but the sensor is still connected.
    Idle,
    /// The sensor is not connected (reported on every poll until it returns).
    Lost,
    /// The sensor is back and streaming again (frames follow on the next polls).
    Returned,
}

/// Frames from a source, with their time on the host's clock.
#[derive(Debug)]
pub struct SourceFrames {
    pub frames: FrameSet,
    /// The frames' device timestamp (depth's, else colour's, else IR's) mapped onto this
    /// process's clock: seconds since the source was created ([`ClockAlignment`]).
    pub host_timestamp_s: f64,
}

/// Whether the source's sensor is connected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SensorState {
    Streaming,
    Lost,
}

/// One Kinect v2 by serial, reopened when it comes back after an unplug.
pub struct Kinect2Source {
    context: Freenect2,
    serial: String,
    options: OpenOptions,
    device: Option<Device>,
    calibration: Calibration,
    pipeline: Pipeline,
    clock: ClockAlignment,
    epoch: Instant,
}

impl Kinect2Source {
    /// Opens the Kinect `serial` of `context`.
    pub fn open(context: &Freenect2, serial: &str, options: &OpenOptions) -> Result<Self, Error> {
        Ok(Self::with_device(
            context,
            context.open(serial, options)?,
            options,
        ))
    }

    /// A source for every Kinect connected, in scan order.
    pub fn open_all(context: &Freenect2, options: &OpenOptions) -> Result<Vec<Self>, Error> {
        let devices = context.open_all(options)?;
        Ok(devices
            .into_iter()
            .map(|device| Self::with_device(context, device, options))
            .collect())
    }

    fn with_device(context: &Freenect2, device: Device, options: &OpenOptions) -> Self {
        Self {
            context: context.clone(),
            serial: device.serial().to_owned(),
            options: *options,
            calibration: *device.calibration(),
            pipeline: device.pipeline(),
            device: Some(device),
            clock: ClockAlignment::default(),
            epoch: Instant::now(),
        }
    }

    pub fn serial(&self) -> &str {
        &self.serial
    }

    pub fn pipeline(&self) -> Pipeline {
        self.pipeline
    }

    /// The calibration of the device as last opened.
    pub fn calibration(&self) -> &Calibration {
        &self.calibration
    }

    pub fn state(&self) -> SensorState {
        if self.device.is_some() {
            SensorState::Streaming
        } else {
            SensorState::Lost
        }
    }

    /// Waits up to `timeout` for frames; while the sensor is lost, sleeps `timeout` and looks
    /// for it again. A timeout of 100 ms or more keeps the bus scans that check for an unplug
    /// to a few a second, and only while frames are not coming.
    pub fn poll(&mut self, timeout: Duration) -> Result<SourcePoll, Error> {
        let Some(device) = self.device.as_mut() else {
            return self.look_for_return(timeout);
        };
        if let Some(frames) = device.wait_frames(timeout)? {
            let stamp = frames
                .depth
                .as_ref()
                .map(|f| f.stamp)
                .or(frames.color.as_ref().map(|f| f.stamp))
                .or(frames.ir.as_ref().map(|f| f.stamp));
            let received_s = frames.received.duration_since(self.epoch).as_secs_f64();
            let host_timestamp_s = stamp.map_or(received_s, |stamp| {
                self.clock.observe(stamp.timestamp_s(), received_s)
            });
            return Ok(SourcePoll::Frames(SourceFrames {
                frames,
                host_timestamp_s,
            }));
        }
        if self.is_connected()? {
            return Ok(SourcePoll::Idle);
        }
        // Dropping the device closes it; the handle of an unplugged Kinect never recovers.
        self.device = None;
        Ok(SourcePoll::Lost)
    }

    fn is_connected(&self) -> Result<bool, Error> {
        Ok(self.context.devices()?.contains(&self.serial))
    }

    fn look_for_return(&mut self, timeout: Duration) -> Result<SourcePoll, Error> {
        if !self.is_connected()? {
            std::thread::sleep(timeout);
            return Ok(SourcePoll::Lost);
        }
        let device = self.context.open(&self.serial, &self.options)?;
        self.calibration = *device.calibration();
        self.pipeline = device.pipeline();
        self.device = Some(device);
        self.clock = ClockAlignment::default();
        Ok(SourcePoll::Returned)
    }
}
