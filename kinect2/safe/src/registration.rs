//! Depth-to-colour registration from the Kinect v2's factory calibration.
//!
//! The model is the one libfreenect2 reads from the device and applies in its `Registration`
//! (reimplemented here so both backends run it and it can be tested without hardware; the
//! compile-check against libfreenect2 compared the two, see `packaging/kinect2.md`):
//!
//! 1. Undistorted depth pixel (x, y) → normalised, scaled coordinates
//!    `u = (x − cx_d)·q_d`, `v = (y − cy_d)·q_d` with `q_d = 0.01`.
//! 2. Two cubic polynomials give the colour camera's coordinates at infinite depth:
//!    `w_x = Σ mx_ij uⁱvʲ`, `w_y = Σ my_ij uⁱvʲ` (i + j ≤ 3).
//! 3. The colour pixel is `x_c = (w_x/(fx_c·q_c) − shift/shift_divisor + shift/z)·fx_c + cx_c`,
//!    `y_c = w_y/q_c + cy_c` with `q_c = 0.002199` and z the depth in mm: the `shift/z` term is
//!    the parallax of the horizontal baseline between the two cameras.
//!
//! The depth image itself is distorted (Brown model, `k1 k2 k3 p1 p2`); [`Registration::distort`]
//! finds the raw depth pixel an undistorted pixel samples.

use freenect2_sys::{ColorParams, IrParams};

use crate::{ColorFrame, DepthFrame};

const DEPTH_Q: f32 = 0.01;
const COLOR_Q: f32 = 0.002199;

/// The depth (IR) camera's intrinsics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepthIntrinsics {
    pub fx_px: f32,
    pub fy_px: f32,
    pub cx_px: f32,
    pub cy_px: f32,
    /// Radial distortion coefficients (dimensionless).
    pub k1: f32,
    pub k2: f32,
    pub k3: f32,
    /// Tangential distortion coefficients (dimensionless).
    pub p1: f32,
    pub p2: f32,
}

/// The colour camera's calibration relative to the depth camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ColorCalibration {
    pub fx_px: f32,
    pub fy_px: f32,
    pub cx_px: f32,
    pub cy_px: f32,
    /// libfreenect2's `shift_m`: the parallax numerator, in mm.
    pub shift_mm: f32,
    /// libfreenect2's `shift_d`, in mm.
    pub shift_divisor_mm: f32,
    /// Coefficients of `w_x`, in the order x³, y³, x²y, xy², x², y², xy, x, y, 1.
    pub mx: [f32; 10],
    /// Coefficients of `w_y`, same order.
    pub my: [f32; 10],
}

/// A Kinect's factory calibration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Calibration {
    pub depth: DepthIntrinsics,
    pub color: ColorCalibration,
}

impl Calibration {
    pub fn from_params(ir: &IrParams, color: &ColorParams) -> Self {
        Self {
            depth: DepthIntrinsics {
                fx_px: ir.fx,
                fy_px: ir.fy,
                cx_px: ir.cx,
                cy_px: ir.cy,
                k1: ir.k1,
                k2: ir.k2,
                k3: ir.k3,
                p1: ir.p1,
                p2: ir.p2,
            },
            color: ColorCalibration {
                fx_px: color.fx,
                fy_px: color.fy,
                cx_px: color.cx,
                cy_px: color.cy,
                shift_mm: color.shift_m,
                shift_divisor_mm: color.shift_d,
                mx: color.mx,
                my: color.my,
            },
        }
    }

    /// The C ABI's form, for writing playback folders.
    pub fn to_params(self) -> (IrParams, ColorParams) {
        let d = &self.depth;
        let c = &self.color;
        (
            IrParams {
                fx: d.fx_px,
                fy: d.fy_px,
                cx: d.cx_px,
                cy: d.cy_px,
                k1: d.k1,
                k2: d.k2,
                k3: d.k3,
                p1: d.p1,
                p2: d.p2,
            },
            ColorParams {
                fx: c.fx_px,
                fy: c.fy_px,
                cx: c.cx_px,
                cy: c.cy_px,
                shift_d: c.shift_divisor_mm,
                shift_m: c.shift_mm,
                mx: c.mx,
                my: c.my,
            },
        )
    }
}

/// Colour sampled for every depth pixel: the depth image undistorted, and the colour seen
/// along each depth pixel's ray.
#[derive(Clone, Debug, PartialEq)]
pub struct RegisteredFrame {
    pub width_px: u32,
    pub height_px: u32,
    /// The undistorted depth, 0 where there is none.
    pub depth_mm: Vec<u16>,
    /// RGB8 per depth pixel, black where the depth is 0 or the colour camera does not see it.
    pub rgb8: Vec<u8>,
}

/// Maps depth pixels into the colour image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Registration {
    calibration: Calibration,
}

fn cubic(c: &[f32; 10], u: f32, v: f32) -> f32 {
    u * u * u * c[0]
        + v * v * v * c[1]
        + u * u * v * c[2]
        + v * v * u * c[3]
        + u * u * c[4]
        + v * v * c[5]
        + u * v * c[6]
        + u * c[7]
        + v * c[8]
        + c[9]
}

impl Registration {
    pub fn new(calibration: &Calibration) -> Self {
        Self {
            calibration: *calibration,
        }
    }

    /// Where the undistorted depth pixel `depth_px` seeing a surface at `depth_mm` appears in
    /// the colour image, in colour pixels (not rounded, possibly outside the image).
    pub fn color_from_depth(&self, depth_px: [f32; 2], depth_mm: f32) -> [f32; 2] {
        let d = &self.calibration.depth;
        let c = &self.calibration.color;
        let u = (depth_px[0] - d.cx_px) * DEPTH_Q;
        let v = (depth_px[1] - d.cy_px) * DEPTH_Q;
        let x_at_infinity =
            cubic(&c.mx, u, v) / (c.fx_px * COLOR_Q) - c.shift_mm / c.shift_divisor_mm;
        let y = cubic(&c.my, u, v) / COLOR_Q + c.cy_px;
        [
            (x_at_infinity + c.shift_mm / depth_mm) * c.fx_px + c.cx_px,
            y,
        ]
    }

    /// The raw (distorted) depth-image position that the undistorted pixel `undistorted_px`
    /// samples.
    pub fn distort(&self, undistorted_px: [f32; 2]) -> [f32; 2] {
        let d = &self.calibration.depth;
        let x = (undistorted_px[0] - d.cx_px) / d.fx_px;
        let y = (undistorted_px[1] - d.cy_px) / d.fy_px;
        let r2 = x * x + y * y;
        let radial = 1.0 + ((d.k3 * r2 + d.k2) * r2 + d.k1) * r2;
        let xy2 = 2.0 * x * y;
        [
            d.fx_px * (x * radial + d.p2 * (r2 + 2.0 * x * x) + d.p1 * xy2) + d.cx_px,
            d.fy_px * (y * radial + d.p1 * (r2 + 2.0 * y * y) + d.p2 * xy2) + d.cy_px,
        ]
    }

    /// Undistorts `depth` and samples `color` for each of its pixels (nearest colour pixel).
    /// Unlike libfreenect2 it does not filter colour seen past a nearer surface's edge.
    pub fn register(&self, depth: &DepthFrame, color: &ColorFrame) -> RegisteredFrame {
        let pixels = depth.width_px as usize * depth.height_px as usize;
        let mut depth_mm = vec![0_u16; pixels];
        let mut rgb8 = vec![0_u8; 3 * pixels];
        for y_px in 0..depth.height_px {
            for x_px in 0..depth.width_px {
                let index = y_px as usize * depth.width_px as usize + x_px as usize;
                let undistorted = [x_px as f32, y_px as f32];
                let [raw_x, raw_y] = self.distort(undistorted);
                let Some(z_mm) = nearest_pixel(raw_x, raw_y)
                    .and_then(|(x, y)| depth.at(x, y))
                    .filter(|&z| z > 0)
                else {
                    continue;
                };
                depth_mm[index] = z_mm;
                let [color_x, color_y] = self.color_from_depth(undistorted, f32::from(z_mm));
                if let Some(rgb) = nearest_pixel(color_x, color_y).and_then(|(x, y)| color.at(x, y))
                {
                    rgb8[3 * index..3 * index + 3].copy_from_slice(&rgb);
                }
            }
        }
        RegisteredFrame {
            width_px: depth.width_px,
            height_px: depth.height_px,
            depth_mm,
            rgb8,
        }
    }
}

/// The pixel containing (x, y), `None` left of or above the image (the far edges are checked
/// by the image lookups).
fn nearest_pixel(x_px: f32, y_px: f32) -> Option<(u32, u32)> {
    let (x, y) = ((x_px + 0.5).floor(), (y_px + 0.5).floor());
    if x < 0.0 || y < 0.0 || !x.is_finite() || !y.is_finite() {
        return None;
    }
    // Saturating casts: a coordinate past u32::MAX is outside any image anyway.
    Some((x as u32, y as u32))
}
