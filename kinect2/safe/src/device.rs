//! An open Kinect: its serial, pipeline and factory calibration, and the frames it streams.
//! Dropping it stops the streams and closes the device (the handle's `Drop` in
//! `freenect2_sys`).

use std::time::{Duration, Instant};

use freenect2_sys::DeviceHandle;

use crate::frame::convert_set;
use crate::{Calibration, Error, FrameSet, Pipeline, Registration};

/// An open, streaming Kinect v2.
pub struct Device {
    handle: DeviceHandle,
    serial: String,
    pipeline: Pipeline,
    calibration: Calibration,
}

impl Device {
    pub(crate) fn start(
        handle: DeviceHandle,
        serial: &str,
        pipeline: Pipeline,
    ) -> Result<Self, Error> {
        let (ir, color) = handle.calibration().map_err(Error::from_failure)?;
        Ok(Self {
            handle,
            serial: serial.to_owned(),
            pipeline,
            calibration: Calibration::from_params(&ir, &color),
        })
    }

    pub fn serial(&self) -> &str {
        &self.serial
    }

    pub fn pipeline(&self) -> Pipeline {
        self.pipeline
    }

    /// The factory calibration read from the device.
    pub fn calibration(&self) -> &Calibration {
        &self.calibration
    }

    /// Depth-to-colour registration from the factory calibration.
    pub fn registration(&self) -> Registration {
        Registration::new(&self.calibration)
    }

    /// Waits up to `timeout` for the next frames of the opened streams; `None` when none came.
    /// A device that was unplugged only times out: [`crate::Kinect2Source`] tells the two apart.
    pub fn wait_frames(&mut self, timeout: Duration) -> Result<Option<FrameSet>, Error> {
        let timeout_ms = u32::try_from(timeout.as_millis()).unwrap_or(u32::MAX);
        let Some(frames) = self.handle.wait(timeout_ms).map_err(Error::from_failure)? else {
            return Ok(None);
        };
        convert_set(&self.serial, &frames, Instant::now()).map(Some)
    }
}
