//! Writing playback folders: the input of the playback library that stands in for libfreenect2
//! (the format is documented in `kinect2/sys/playback/choreo_freenect2_playback.c`).
//!
//! Tests write simulated scenes with it; a recorder can write real frames the same way. Frames
//! are stored in Choreo's formats (depth and IR u16, colour RGB8) after a 24-byte header; the
//! playback library converts them to libfreenect2's on the way back.

use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};

use crate::{
    Calibration, ColorCalibration, ColorFrame, DepthFrame, DepthIntrinsics, Error, FrameStamp,
    IrFrame, Pipeline,
};

/// A broken installation to simulate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SimulatedFailure {
    /// No context can be made, as without libfreenect2.
    LibraryMissing,
    /// Scans see Kinects this user may not open (no udev rule).
    Permission,
    /// Opening fails for lack of usbfs memory or bandwidth.
    UsbBandwidth,
    /// Opening fails on a USB 2 port or an unsupported controller.
    UsbController,
}

impl SimulatedFailure {
    fn key(self) -> &'static str {
        match self {
            Self::LibraryMissing => "library_missing",
            Self::Permission => "permission",
            Self::UsbBandwidth => "usb_bandwidth",
            Self::UsbController => "usb_controller",
        }
    }
}

/// A simulated unplug: the device disappears when frame `at_frame` is due and stays out of
/// `absent_scans` scans, then returns and plays on from that frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Unplug {
    pub at_frame: u32,
    pub absent_scans: u32,
}

/// One simulated Kinect.
#[derive(Clone, Debug, PartialEq)]
pub struct SimulatedDevice {
    pub serial: String,
    pub calibration: Calibration,
    pub unplug: Option<Unplug>,
}

/// A playback folder's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct PlaybackConfig {
    pub devices: Vec<SimulatedDevice>,
    /// The packet pipelines to offer.
    pub pipelines: Vec<Pipeline>,
    pub failure: Option<SimulatedFailure>,
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    fs::write(path, bytes).map_err(|source| Error::Io {
        path: path.to_owned(),
        source,
    })
}

fn device_dir(dir: &Path, serial: &str) -> PathBuf {
    dir.join(serial)
}

fn pipeline_key(pipeline: Pipeline) -> &'static str {
    match pipeline {
        Pipeline::Cpu => "cpu",
        Pipeline::OpenGl => "opengl",
        Pipeline::OpenCl => "opencl",
        Pipeline::Cuda => "cuda",
    }
}

fn join_floats(values: &[f32]) -> String {
    values
        .iter()
        .map(|v| format!("{v:?}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Writes `playback.txt` and each device's `device.txt` into `dir` (which must exist).
pub fn write_config(dir: &Path, config: &PlaybackConfig) -> Result<(), Error> {
    let mut playback = String::from("# Choreo Kinect v2 playback folder, version 1\n");
    for device in &config.devices {
        let _ = writeln!(playback, "device={}", device.serial);
    }
    let pipelines: Vec<&str> = config.pipelines.iter().copied().map(pipeline_key).collect();
    let _ = writeln!(playback, "pipelines={}", pipelines.join(","));
    if let Some(failure) = config.failure {
        let _ = writeln!(playback, "fail={}", failure.key());
    }
    write(&dir.join("playback.txt"), playback.as_bytes())?;
    for device in &config.devices {
        let device_dir = device_dir(dir, &device.serial);
        fs::create_dir_all(&device_dir).map_err(|source| Error::Io {
            path: device_dir.clone(),
            source,
        })?;
        let (ir, color) = device.calibration.to_params();
        let mut text = String::new();
        let ir_values = [
            ir.fx, ir.fy, ir.cx, ir.cy, ir.k1, ir.k2, ir.k3, ir.p1, ir.p2,
        ];
        let _ = writeln!(text, "ir={}", join_floats(&ir_values));
        let mut color_values = vec![
            color.fx,
            color.fy,
            color.cx,
            color.cy,
            color.shift_d,
            color.shift_m,
        ];
        color_values.extend(color.mx);
        color_values.extend(color.my);
        let _ = writeln!(text, "color={}", join_floats(&color_values));
        if let Some(unplug) = device.unplug {
            let _ = writeln!(text, "unplug_at_frame={}", unplug.at_frame);
            let _ = writeln!(text, "unplugged_scans={}", unplug.absent_scans);
        }
        write(&device_dir.join("device.txt"), text.as_bytes())?;
    }
    Ok(())
}

fn frame_path(dir: &Path, serial: &str, stream: &str, index: u32) -> PathBuf {
    device_dir(dir, serial).join(format!("{stream}-{index:06}.raw"))
}

fn write_frame_file(
    path: &Path,
    size_px: [u32; 2],
    bytes_per_pixel: u32,
    stamp: FrameStamp,
    pixels: &[u8],
) -> Result<(), Error> {
    let mut bytes = Vec::with_capacity(24 + pixels.len());
    bytes.extend_from_slice(b"CFN2");
    let header = [
        size_px[0],
        size_px[1],
        bytes_per_pixel,
        stamp.timestamp_ticks,
        stamp.sequence,
    ];
    for value in header {
        bytes.extend_from_slice(&value.to_le_bytes());
    }
    bytes.extend_from_slice(pixels);
    write(path, &bytes)
}

fn u16_bytes(values: &[u16]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// Writes frame `index` of the depth stream of device `serial`.
pub fn write_depth(dir: &Path, serial: &str, index: u32, frame: &DepthFrame) -> Result<(), Error> {
    let size_px = [frame.width_px, frame.height_px];
    write_frame_file(
        &frame_path(dir, serial, "depth", index),
        size_px,
        2,
        frame.stamp,
        &u16_bytes(&frame.depth_mm),
    )
}

/// Writes frame `index` of the IR stream of device `serial`.
pub fn write_ir(dir: &Path, serial: &str, index: u32, frame: &IrFrame) -> Result<(), Error> {
    let size_px = [frame.width_px, frame.height_px];
    write_frame_file(
        &frame_path(dir, serial, "ir", index),
        size_px,
        2,
        frame.stamp,
        &u16_bytes(&frame.amplitude),
    )
}

/// Writes frame `index` of the colour stream of device `serial`.
pub fn write_color(dir: &Path, serial: &str, index: u32, frame: &ColorFrame) -> Result<(), Error> {
    let size_px = [frame.width_px, frame.height_px];
    write_frame_file(
        &frame_path(dir, serial, "color", index),
        size_px,
        3,
        frame.stamp,
        &frame.rgb8,
    )
}

/// A Kinect v2-like calibration of an ideal camera pair: no lens distortion, the colour camera
/// `baseline_mm` to the depth camera's right (+x) and parallel to it, so that the registration
/// model reduces to two pinhole projections (the polynomial coefficients follow from
/// [`crate::registration`]'s equations). Focal lengths and centres are a real Kinect's.
pub fn ideal_calibration(baseline_mm: f32) -> Calibration {
    const DEPTH_Q: f32 = 0.01;
    const COLOR_Q: f32 = 0.002199;
    let depth = DepthIntrinsics {
        fx_px: 365.5,
        fy_px: 365.5,
        cx_px: 254.9,
        cy_px: 205.4,
        k1: 0.0,
        k2: 0.0,
        k3: 0.0,
        p1: 0.0,
        p2: 0.0,
    };
    let (fx_px, fy_px, cx_px, cy_px) = (1081.37, 1081.37, 959.5, 539.5);
    let shift_divisor_mm = 863.0;
    // x_c = fx_c·(x − cx_d)/fx_d − fx_c·baseline/z + cx_c and y_c = fy_c·(y − cy_d)/fy_d + cy_c.
    let shift_mm = -baseline_mm;
    let mut mx = [0.0; 10];
    mx[7] = fx_px * COLOR_Q / (depth.fx_px * DEPTH_Q);
    mx[9] = shift_mm / shift_divisor_mm * fx_px * COLOR_Q;
    let mut my = [0.0; 10];
    my[8] = fy_px * COLOR_Q / (depth.fy_px * DEPTH_Q);
    Calibration {
        depth,
        color: ColorCalibration {
            fx_px,
            fy_px,
            cx_px,
            cy_px,
            shift_mm,
            shift_divisor_mm,
            mx,
            my,
        },
    }
}
