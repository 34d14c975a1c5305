//! Frames in Choreo's formats, owned and detached from the device: depth as u16 millimetres,
//! infrared as u16 amplitude, colour as RGB8, each with the device's timestamp and sequence
//! number. libfreenect2 delivers depth and IR as f32 and colour as BGRX; the conversion copies
//! once and releases the backend's buffers straight away, so a slow consumer never stalls the
//! decoder.

use std::time::Instant;

use freenect2_sys::{RawFrame, ffi};

use crate::Error;

/// The Kinect v2's clock counts 0.125 ms ticks.
pub const TICKS_PER_S: f64 = 8000.0;

/// When and which frame: the device's own clock and counter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameStamp {
    /// The device's clock in 0.125 ms ticks. Each Kinect counts from its own power-up (and
    /// again after a replug), so stamps of two devices compare only after alignment
    /// ([`crate::ClockAlignment`]).
    pub timestamp_ticks: u32,
    /// The device's frame counter.
    pub sequence: u32,
}

impl FrameStamp {
    /// The device timestamp in seconds.
    pub fn timestamp_s(self) -> f64 {
        f64::from(self.timestamp_ticks) / TICKS_PER_S
    }
}

/// A depth image: millimetres along the camera's z axis, 0 where there is no measurement.
#[derive(Clone, Debug, PartialEq)]
pub struct DepthFrame {
    pub width_px: u32,
    pub height_px: u32,
    /// Row-major, top row first.
    pub depth_mm: Vec<u16>,
    pub stamp: FrameStamp,
}

impl DepthFrame {
    /// The depth at pixel (x, y), `None` outside the image.
    pub fn at(&self, x_px: u32, y_px: u32) -> Option<u16> {
        if x_px >= self.width_px || y_px >= self.height_px {
            return None;
        }
        self.depth_mm
            .get(y_px as usize * self.width_px as usize + x_px as usize)
            .copied()
    }
}

/// An infrared amplitude image (the active illumination's return), 0 to 65535.
#[derive(Clone, Debug, PartialEq)]
pub struct IrFrame {
    pub width_px: u32,
    pub height_px: u32,
    pub amplitude: Vec<u16>,
    pub stamp: FrameStamp,
}

/// A colour image, 3 bytes per pixel, row-major, top row first.
#[derive(Clone, Debug, PartialEq)]
pub struct ColorFrame {
    pub width_px: u32,
    pub height_px: u32,
    pub rgb8: Vec<u8>,
    pub stamp: FrameStamp,
}

impl ColorFrame {
    /// The colour at pixel (x, y), `None` outside the image.
    pub fn at(&self, x_px: u32, y_px: u32) -> Option<[u8; 3]> {
        if x_px >= self.width_px || y_px >= self.height_px {
            return None;
        }
        let start = 3 * (y_px as usize * self.width_px as usize + x_px as usize);
        let pixel = self.rgb8.get(start..start + 3)?;
        Some([pixel[0], pixel[1], pixel[2]])
    }
}

/// The frames of the opened streams that arrived together.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameSet {
    pub color: Option<ColorFrame>,
    pub depth: Option<DepthFrame>,
    pub ir: Option<IrFrame>,
    /// When this process received the set (for aligning device clocks).
    pub received: Instant,
}

pub(crate) fn convert_set(
    serial: &str,
    frames: &freenect2_sys::Frames<'_>,
    received: Instant,
) -> Result<FrameSet, Error> {
    Ok(FrameSet {
        color: frames
            .color()
            .map(|f| convert_color(serial, &f))
            .transpose()?,
        depth: frames
            .depth()
            .map(|f| convert_depth(serial, &f))
            .transpose()?,
        ir: frames.ir().map(|f| convert_ir(serial, &f)).transpose()?,
        received,
    })
}

fn stamp(frame: &RawFrame<'_>) -> FrameStamp {
    FrameStamp {
        timestamp_ticks: frame.timestamp_ticks,
        sequence: frame.sequence,
    }
}

fn bad_frame(
    serial: &str,
    stream: &'static str,
    frame: &RawFrame<'_>,
    problem: &'static str,
) -> Error {
    Error::BadFrame {
        serial: serial.to_owned(),
        stream,
        width_px: frame.width_px,
        height_px: frame.height_px,
        format: frame.format,
        problem,
    }
}

/// Saturating f32 → u16, with the non-measurements (NaN, infinite, non-positive) as 0.
fn to_u16(value: f32) -> u16 {
    if value.is_finite() && value > 0.0 {
        // `as` saturates; the value is in range or clamped, which is what is wanted.
        value.round().min(f32::from(u16::MAX)) as u16
    } else {
        0
    }
}

/// The pixels of a float frame (depth in mm, IR amplitude) as u16.
fn float_pixels(
    serial: &str,
    stream: &'static str,
    frame: &RawFrame<'_>,
) -> Result<Vec<u16>, Error> {
    if frame.format != ffi::FORMAT_FLOAT || frame.bytes_per_pixel != 4 {
        return Err(bad_frame(serial, stream, frame, "expected f32 pixels"));
    }
    Ok(frame
        .data
        .chunks_exact(4)
        .map(|b| to_u16(f32::from_ne_bytes([b[0], b[1], b[2], b[3]])))
        .collect())
}

fn convert_depth(serial: &str, frame: &RawFrame<'_>) -> Result<DepthFrame, Error> {
    let depth_mm = float_pixels(serial, "depth", frame)?;
    Ok(DepthFrame {
        width_px: frame.width_px,
        height_px: frame.height_px,
        depth_mm,
        stamp: stamp(frame),
    })
}

fn convert_ir(serial: &str, frame: &RawFrame<'_>) -> Result<IrFrame, Error> {
    let amplitude = float_pixels(serial, "ir", frame)?;
    Ok(IrFrame {
        width_px: frame.width_px,
        height_px: frame.height_px,
        amplitude,
        stamp: stamp(frame),
    })
}

fn convert_color(serial: &str, frame: &RawFrame<'_>) -> Result<ColorFrame, Error> {
    if frame.bytes_per_pixel != 4 {
        return Err(bad_frame(
            serial,
            "color",
            frame,
            "expected 4 bytes per pixel",
        ));
    }
    let order: [usize; 3] = match frame.format {
        ffi::FORMAT_BGRX => [2, 1, 0],
        ffi::FORMAT_RGBX => [0, 1, 2],
        _ => return Err(bad_frame(serial, "color", frame, "expected BGRX or RGBX")),
    };
    let mut rgb8 = Vec::with_capacity(frame.data.len() / 4 * 3);
    for pixel in frame.data.chunks_exact(4) {
        rgb8.extend(order.iter().map(|&i| pixel[i]));
    }
    Ok(ColorFrame {
        width_px: frame.width_px,
        height_px: frame.height_px,
        rgb8,
        stamp: stamp(frame),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_values_that_are_not_measurements_become_zero() {
        assert_eq!(to_u16(f32::NAN), 0);
        assert_eq!(to_u16(f32::INFINITY), 0);
        assert_eq!(to_u16(-3.0), 0);
        assert_eq!(to_u16(0.0), 0);
        assert_eq!(to_u16(1234.4), 1234);
        assert_eq!(to_u16(1.0e9), u16::MAX);
    }

    #[test]
    fn stamps_convert_ticks_to_seconds() {
        let stamp = FrameStamp {
            timestamp_ticks: 8000 * 3 + 266,
            sequence: 9,
        };
        assert!((stamp.timestamp_s() - (3.0 + 266.0 / 8000.0)).abs() < 1e-12);
    }
}
