//! What went wrong, said so that an operator can fix it: each variant names what is missing
//! and where the fix is documented (`packaging/kinect2.md`).

use std::path::PathBuf;

use freenect2_sys::{Failure, ffi};

use crate::Pipeline;

/// A Kinect v2 error.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(
        "Kinect v2 support needs libfreenect2, which this build does not use ({detail}); \
         build with `--features kinect2` against an installed libfreenect2 (packaging/kinect2.md)"
    )]
    LibraryMissing { detail: String },
    #[error("no Kinect v2 found{}", with_detail(detail))]
    NoDevice { detail: String },
    #[error(
        "a Kinect v2 is connected but this user may not open it: install the udev rule \
         90-kinect2.rules (packaging/kinect2.md) and replug the Kinect ({detail})"
    )]
    Permission { detail: String },
    #[error(
        "the Kinect v2's USB 3 transfers could not be set up: raise usbfs_memory_mb and give each \
         Kinect its own USB 3 controller (packaging/kinect2.md) ({detail})"
    )]
    UsbBandwidth { detail: String },
    #[error(
        "the Kinect v2's port cannot carry it: it needs a USB 3 port on a supported controller, \
         not a USB 2 port or hub (packaging/kinect2.md) ({detail})"
    )]
    UsbController { detail: String },
    #[error("the {requested} packet pipeline is not available; this build offers {available}")]
    PipelineUnavailable {
        requested: Pipeline,
        available: String,
    },
    #[error(
        "Kinect v2 {serial}: {stream} frame of {width_px}x{height_px} in format {format}: {problem}"
    )]
    BadFrame {
        serial: String,
        stream: &'static str,
        width_px: u32,
        height_px: u32,
        format: u32,
        problem: &'static str,
    },
    #[error("writing {}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(
        "Kinect v2 backend ({}): {detail} (status {status})",
        freenect2_sys::backend()
    )]
    Backend { status: i32, detail: String },
}

fn with_detail(detail: &str) -> String {
    if detail.is_empty() {
        String::new()
    } else {
        format!(" ({detail})")
    }
}

impl Error {
    /// The error a failed C call stands for. `PIPELINE_UNAVAILABLE` is reported by the caller,
    /// which knows what was asked for.
    pub(crate) fn from_failure(failure: Failure) -> Self {
        let Failure { status, detail } = failure;
        match status {
            ffi::LIBRARY_MISSING => Self::LibraryMissing { detail },
            ffi::NO_DEVICE => Self::NoDevice { detail },
            ffi::PERMISSION => Self::Permission { detail },
            ffi::USB_BANDWIDTH => Self::UsbBandwidth { detail },
            ffi::USB_CONTROLLER => Self::UsbController { detail },
            _ => Self::Backend { status, detail },
        }
    }
}
