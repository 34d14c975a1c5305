//! A Kinect v2 as a [`FrameSource`]: the depth stream of one [`Kinect2Source`], placed where the
//! `kinect1` rig puts the kiosk's sensor, with the device's own depth intrinsics.
//!
//! libfreenect2 delivers every image mirrored left to right (libfreenect2 issue #172), so each
//! depth row is flipped back and the principal point with it: Choreo's back-projection then
//! gives the room as it is, not its mirror image, and the visitor's left arm is their left.
//!
//! Only depth is opened: the kiosk tracks from depth, and the colour stream's JPEG decode would
//! cost a CPU-only kiosk more than the tracker does. While the sensor is unplugged every pull
//! answers an error that says so, and pulls go on working once it is back, so the caller can
//! show "sensor lost" and carry on.

use std::time::Duration;

use anyhow::Context as _;
use choreo_core::capture::rig::{Intrinsics, Rig};
use choreo_core::sensors::{
    Channel, FrameImage, FrameSource, FrameSourceError, SensorFrame, StreamInfo,
};
use freenect2::{Freenect2, Kinect2Source, OpenOptions, SourcePoll, Streams};

/// The name of the kiosk's sensor in its rig.
const SENSOR: &str = "kinect";

/// The Kinect v2's depth image.
const DEPTH_WIDTH_PX: u32 = 512;
const DEPTH_HEIGHT_PX: u32 = 424;

/// One Kinect's depth frames.
pub struct Kinect2Frames {
    source: Kinect2Source,
    name: String,
    streams: Vec<StreamInfo>,
    sequence: u64,
}

impl Kinect2Frames {
    /// Opens the Kinect `serial`, or the first one found.
    pub fn open(serial: Option<&str>) -> anyhow::Result<Self> {
        let context = Freenect2::new().context("starting libfreenect2")?;
        Self::open_in(&context, serial)
    }

    /// Opens the Kinect `serial` of `context`, or its first one.
    pub fn open_in(context: &Freenect2, serial: Option<&str>) -> anyhow::Result<Self> {
        let options = OpenOptions {
            streams: Streams {
                color: false,
                depth: true,
                ir: false,
            },
            ..OpenOptions::default()
        };
        let source = match serial {
            Some(serial) => Kinect2Source::open(context, serial, &options),
            None => Kinect2Source::open_all(context, &options).map(|mut all| all.swap_remove(0)),
        }
        .context("opening the Kinect v2")?;
        Ok(Self {
            name: format!("Kinect v2 {} ({})", source.serial(), source.pipeline()),
            source,
            streams: vec![StreamInfo {
                sensor: SENSOR.to_owned(),
                channel: Channel::Depth,
                width_px: DEPTH_WIDTH_PX,
                height_px: DEPTH_HEIGHT_PX,
                rate_hz: 30.0,
            }],
            sequence: 0,
        })
    }

    /// The kiosk's rig (`kinect1`: 2.5 m in front of the visitor, 1 m up) with this device's
    /// factory depth intrinsics, for the un-mirrored image.
    pub fn rig(&self) -> Rig {
        let mut rig = Rig::preset("kinect1").expect("the kinect1 preset");
        let d = self.source.calibration().depth;
        rig.sensors[rig.front].depth = Some(Intrinsics {
            width_px: DEPTH_WIDTH_PX,
            height_px: DEPTH_HEIGHT_PX,
            fx_px: d.fx_px,
            fy_px: d.fy_px,
            // libfreenect2 back-projects mirrored column c as (c + 0.5 − cx) / fx; the same
            // point at the un-mirrored column is ours at (c − cx') / fx.
            cx_px: DEPTH_WIDTH_PX as f32 - 0.5 - d.cx_px,
            cy_px: d.cy_px,
        });
        rig
    }

    fn error(&self, cause: impl std::error::Error + Send + Sync + 'static) -> FrameSourceError {
        FrameSourceError {
            source_name: self.name.clone(),
            cause: Box::new(cause),
        }
    }
}

impl FrameSource for Kinect2Frames {
    fn name(&self) -> &str {
        &self.name
    }

    fn streams(&self) -> &[StreamInfo] {
        &self.streams
    }

    fn next_frame(&mut self) -> Result<Option<SensorFrame>, FrameSourceError> {
        loop {
            match self
                .source
                .poll(Duration::from_millis(200))
                .map_err(|e| self.error(e))?
            {
                SourcePoll::Frames(set) => {
                    let Some(mut depth) = set.frames.depth else {
                        continue;
                    };
                    for row in depth
                        .depth_mm
                        .chunks_exact_mut(depth.width_px.max(1) as usize)
                    {
                        row.reverse();
                    }
                    self.sequence += 1;
                    return Ok(Some(SensorFrame {
                        stream: 0,
                        sequence: self.sequence,
                        device_time_ns: (depth.stamp.timestamp_s() * 1e9) as i64,
                        host_time_ns: (set.host_timestamp_s * 1e9) as i64,
                        width_px: depth.width_px,
                        height_px: depth.height_px,
                        image: FrameImage::Depth(depth.depth_mm),
                    }));
                }
                SourcePoll::Idle | SourcePoll::Returned => {}
                SourcePoll::Lost => {
                    let lost = std::io::Error::other(format!(
                        "the Kinect v2 {} was unplugged or lost power; waiting for it to come back",
                        self.source.serial()
                    ));
                    return Err(self.error(lost));
                }
            }
        }
    }
}
