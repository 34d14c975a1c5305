//! The C ABI of Choreo's Kinect v2 binding, and safe handles over it.
//!
//! `shim/choreo_freenect2.h` is the ABI. Two C libraries implement it and `build.rs` links one:
//! with the `libfreenect2` feature, `shim/choreo_freenect2.cpp` over libfreenect2's C++ API
//! (found with `pkg-config freenect2`); without it, `playback/choreo_freenect2_playback.c`,
//! which replays frames from a folder and simulates several devices, unplugging and broken
//! installations. The ABI is small on purpose (scan, open, calibration, wait/release, close):
//! everything that can be Rust is in the `freenect2` crate above, so the playback library tests
//! the same Rust code a real Kinect runs.
//!
//! This is the workspace's only crate with `unsafe`. It is confined to the handles below, which
//! own the C objects: a [`Context`] (shared, its calls serialised by a mutex) and the
//! [`DeviceHandle`]s opened from it (each keeps its context alive, so the context is freed last),
//! and [`Frames`], which borrows a device until its frames are released.
#![allow(
    unsafe_code,
    reason = "FFI: the extern declarations and the handles that make them safe to call"
)]

use std::ffi::{CStr, CString, c_char};
use std::path::Path;
use std::ptr::NonNull;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};

/// The declarations of `shim/choreo_freenect2.h`, one to one.
pub mod ffi {
    use std::ffi::c_char;

    pub const ABI_VERSION: u32 = 1;

    pub const OK: i32 = 0;
    pub const TIMEOUT: i32 = 1;
    pub const LIBRARY_MISSING: i32 = 2;
    pub const NO_DEVICE: i32 = 3;
    pub const PERMISSION: i32 = 4;
    pub const USB_BANDWIDTH: i32 = 5;
    pub const USB_CONTROLLER: i32 = 6;
    pub const PIPELINE_UNAVAILABLE: i32 = 7;
    pub const INVALID_ARGUMENT: i32 = 8;
    pub const UNSUPPORTED: i32 = 9;
    pub const FAILED: i32 = 10;

    pub const PIPELINE_CPU: u32 = 0;
    pub const PIPELINE_OPENGL: u32 = 1;
    pub const PIPELINE_OPENCL: u32 = 2;
    pub const PIPELINE_CUDA: u32 = 3;

    pub const STREAM_COLOR: u32 = 1;
    pub const STREAM_IR: u32 = 2;
    pub const STREAM_DEPTH: u32 = 4;

    pub const FORMAT_FLOAT: u32 = 2;
    pub const FORMAT_BGRX: u32 = 4;
    pub const FORMAT_RGBX: u32 = 5;

    /// The depth (IR) camera's factory intrinsics: pinhole in pixels, Brown distortion.
    #[repr(C)]
    #[derive(Clone, Copy, Debug, Default, PartialEq)]
    pub struct IrParams {
        pub fx: f32,
        pub fy: f32,
        pub cx: f32,
        pub cy: f32,
        pub k1: f32,
        pub k2: f32,
        pub k3: f32,
        pub p1: f32,
        pub p2: f32,
    }

    /// The colour camera's factory calibration (see the header for the coefficient order).
    #[repr(C)]
    #[derive(Clone, Copy, Debug, Default, PartialEq)]
    pub struct ColorParams {
        pub fx: f32,
        pub fy: f32,
        pub cx: f32,
        pub cy: f32,
        pub shift_d: f32,
        pub shift_m: f32,
        pub mx: [f32; 10],
        pub my: [f32; 10],
    }

    #[repr(C)]
    #[derive(Clone, Copy, Debug)]
    pub struct Frame {
        pub data: *const u8,
        pub width_px: u32,
        pub height_px: u32,
        pub bytes_per_pixel: u32,
        pub format: u32,
        pub timestamp_ticks: u32,
        pub sequence: u32,
    }

    #[repr(C)]
    #[derive(Clone, Copy, Debug)]
    pub struct Frames {
        pub color: Frame,
        pub ir: Frame,
        pub depth: Frame,
    }

    /// `choreo_fn2_context`, opaque.
    #[repr(C)]
    pub struct Context {
        _private: [u8; 0],
    }

    /// `choreo_fn2_device`, opaque.
    #[repr(C)]
    pub struct Device {
        _private: [u8; 0],
    }

    unsafe extern "C" {
        pub fn choreo_fn2_abi_version() -> u32;
        pub fn choreo_fn2_backend() -> *const c_char;
        pub fn choreo_fn2_context_new(
            out: *mut *mut Context,
            error: *mut c_char,
            error_len: usize,
        ) -> i32;
        pub fn choreo_fn2_playback_context_new(
            dir: *const c_char,
            out: *mut *mut Context,
            error: *mut c_char,
            error_len: usize,
        ) -> i32;
        pub fn choreo_fn2_context_free(ctx: *mut Context);
        pub fn choreo_fn2_last_error(ctx: *const Context) -> *const c_char;
        pub fn choreo_fn2_pipelines(ctx: *const Context) -> u32;
        pub fn choreo_fn2_enumerate(ctx: *mut Context, count: *mut u32) -> i32;
        pub fn choreo_fn2_serial(
            ctx: *const Context,
            index: u32,
            buf: *mut c_char,
            buf_len: usize,
        ) -> i32;
        pub fn choreo_fn2_open(
            ctx: *mut Context,
            serial: *const c_char,
            pipeline: u32,
            streams: u32,
            out: *mut *mut Device,
        ) -> i32;
        pub fn choreo_fn2_calibration(
            dev: *const Device,
            ir: *mut IrParams,
            color: *mut ColorParams,
        ) -> i32;
        pub fn choreo_fn2_wait(dev: *mut Device, timeout_ms: u32, out: *mut Frames) -> i32;
        pub fn choreo_fn2_device_error(dev: *const Device) -> *const c_char;
        pub fn choreo_fn2_release(dev: *mut Device);
        pub fn choreo_fn2_close(dev: *mut Device);
    }
}

pub use ffi::{ColorParams, IrParams};

/// A failed call: the `ffi` status and the backend's explanation.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Failure {
    pub status: i32,
    pub detail: String,
}

/// Serials and errors are short; longer text is truncated by the C side.
const MESSAGE_BYTES: usize = 1024;

/// The backend linked, for messages: `"libfreenect2 0.2.0"` or `"playback"`.
pub fn backend() -> &'static str {
    // SAFETY: both backends return a pointer to a static NUL-terminated string.
    let name = unsafe { CStr::from_ptr(ffi::choreo_fn2_backend()) };
    name.to_str().unwrap_or("unknown")
}

/// The ABI version of the library linked (`ffi::ABI_VERSION` when it matches this crate).
pub fn abi_version() -> u32 {
    // SAFETY: takes nothing, returns a number.
    unsafe { ffi::choreo_fn2_abi_version() }
}

/// Copies a C string owned by the library; `""` for null.
///
/// # Safety
/// `text` is null or points to a NUL-terminated string that stays valid during the call.
unsafe fn copy_c_str(text: *const c_char) -> String {
    if text.is_null() {
        return String::new();
    }
    // SAFETY: non-null and NUL-terminated, as the caller promises.
    unsafe { CStr::from_ptr(text) }
        .to_string_lossy()
        .into_owned()
}

fn message_from_buffer(buffer: &[u8]) -> String {
    let end = buffer.iter().position(|&b| b == 0).unwrap_or(buffer.len());
    String::from_utf8_lossy(&buffer[..end]).into_owned()
}

fn c_string(text: &str) -> Result<CString, Failure> {
    CString::new(text).map_err(|error| Failure {
        status: ffi::INVALID_ARGUMENT,
        detail: format!("{text:?} holds a NUL byte at {}", error.nul_position()),
    })
}

/// Owns a `choreo_fn2_context`.
struct RawContext(NonNull<ffi::Context>);

// SAFETY: a context is not tied to the thread that made it (libfreenect2 runs its own USB thread;
// the playback library is plain data); `Context` serialises all calls through a mutex.
unsafe impl Send for RawContext {}

impl RawContext {
    fn last_error(&self) -> String {
        // SAFETY: the pointer is live (owned by self); the string is copied before the next call.
        unsafe { copy_c_str(ffi::choreo_fn2_last_error(self.0.as_ptr())) }
    }

    fn failure(&self, status: i32) -> Failure {
        Failure {
            status,
            detail: self.last_error(),
        }
    }
}

impl Drop for RawContext {
    fn drop(&mut self) {
        // SAFETY: the context is owned by self and every device holds a clone of the `Arc`
        // around it, so none is left open.
        unsafe { ffi::choreo_fn2_context_free(self.0.as_ptr()) }
    }
}

/// A backend context: scans the bus and opens devices. Cloning shares it.
#[derive(Clone)]
pub struct Context {
    raw: Arc<Mutex<RawContext>>,
}

impl Context {
    /// The default context: libfreenect2, or the playback folder named by
    /// `CHOREO_KINECT2_PLAYBACK` in the playback build.
    pub fn new() -> Result<Self, Failure> {
        let mut error = [0_u8; MESSAGE_BYTES];
        let mut out = std::ptr::null_mut();
        // SAFETY: `out` and `error` are valid for writes of their sizes.
        let status = unsafe {
            ffi::choreo_fn2_context_new(&mut out, error.as_mut_ptr().cast(), error.len())
        };
        Self::adopt(status, out, &error)
    }

    /// A context replaying the playback folder `dir`; `ffi::UNSUPPORTED` with libfreenect2.
    pub fn playback(dir: &Path) -> Result<Self, Failure> {
        let dir = c_string(&dir.to_string_lossy())?;
        let mut error = [0_u8; MESSAGE_BYTES];
        let mut out = std::ptr::null_mut();
        // SAFETY: `dir` is NUL-terminated; `out` and `error` are valid for writes.
        let status = unsafe {
            ffi::choreo_fn2_playback_context_new(
                dir.as_ptr(),
                &mut out,
                error.as_mut_ptr().cast(),
                error.len(),
            )
        };
        Self::adopt(status, out, &error)
    }

    fn adopt(status: i32, out: *mut ffi::Context, error: &[u8]) -> Result<Self, Failure> {
        match NonNull::new(out) {
            Some(raw) if status == ffi::OK => Ok(Self {
                raw: Arc::new(Mutex::new(RawContext(raw))),
            }),
            _ => Err(Failure {
                status: if status == ffi::OK {
                    ffi::FAILED
                } else {
                    status
                },
                detail: message_from_buffer(error),
            }),
        }
    }

    fn lock(&self) -> MutexGuard<'_, RawContext> {
        // A panic while holding the lock leaves no C state half-changed: every call is atomic.
        self.raw.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// The bit mask `1 << ffi::PIPELINE_*` of the packet pipelines available.
    pub fn pipelines(&self) -> u32 {
        let raw = self.lock();
        // SAFETY: the context is live while the guard is held.
        unsafe { ffi::choreo_fn2_pipelines(raw.0.as_ptr()) }
    }

    /// Scans the bus and returns the serials found, in the backend's order.
    pub fn scan(&self) -> Result<Vec<String>, Failure> {
        let raw = self.lock();
        let mut count = 0_u32;
        // SAFETY: the context is live and used by this thread alone while the guard is held.
        let status = unsafe { ffi::choreo_fn2_enumerate(raw.0.as_ptr(), &mut count) };
        if status != ffi::OK {
            return Err(raw.failure(status));
        }
        (0..count)
            .map(|index| {
                let mut buffer = [0_u8; MESSAGE_BYTES];
                // SAFETY: as above; `buffer` is valid for writes of its length.
                let status = unsafe {
                    ffi::choreo_fn2_serial(
                        raw.0.as_ptr(),
                        index,
                        buffer.as_mut_ptr().cast(),
                        buffer.len(),
                    )
                };
                if status == ffi::OK {
                    Ok(message_from_buffer(&buffer))
                } else {
                    Err(raw.failure(status))
                }
            })
            .collect()
    }

    /// Opens and starts the device `serial` of the last scan, decoding with `pipeline`
    /// (`ffi::PIPELINE_*`) and streaming `streams` (`ffi::STREAM_*` bits).
    pub fn open(&self, serial: &str, pipeline: u32, streams: u32) -> Result<DeviceHandle, Failure> {
        let serial = c_string(serial)?;
        let raw = self.lock();
        let mut out = std::ptr::null_mut();
        // SAFETY: the context is live and locked; `serial` is NUL-terminated; `out` is writable.
        let status = unsafe {
            ffi::choreo_fn2_open(raw.0.as_ptr(), serial.as_ptr(), pipeline, streams, &mut out)
        };
        match NonNull::new(out) {
            Some(device) if status == ffi::OK => Ok(DeviceHandle {
                raw: device,
                context: self.clone(),
            }),
            _ => Err(raw.failure(if status == ffi::OK {
                ffi::FAILED
            } else {
                status
            })),
        }
    }
}

/// An open, streaming device. Dropping it stops the streams and closes the device.
pub struct DeviceHandle {
    raw: NonNull<ffi::Device>,
    context: Context,
}

// SAFETY: a device may be used from any one thread at a time (the ABI's contract); `&mut self`
// on `wait` and the context lock around `close` keep to it.
unsafe impl Send for DeviceHandle {}

impl DeviceHandle {
    fn failure(&self, status: i32) -> Failure {
        // SAFETY: the device is live; the string is copied before the next call on it.
        let detail = unsafe { copy_c_str(ffi::choreo_fn2_device_error(self.raw.as_ptr())) };
        Failure { status, detail }
    }

    /// The device's factory calibration.
    pub fn calibration(&self) -> Result<(IrParams, ColorParams), Failure> {
        let mut ir = IrParams::default();
        let mut color = ColorParams::default();
        // SAFETY: the device is live; both outputs are valid for writes.
        let status = unsafe { ffi::choreo_fn2_calibration(self.raw.as_ptr(), &mut ir, &mut color) };
        if status == ffi::OK {
            Ok((ir, color))
        } else {
            Err(self.failure(status))
        }
    }

    /// Waits up to `timeout_ms` for the next frames; `Ok(None)` on timeout.
    pub fn wait(&mut self, timeout_ms: u32) -> Result<Option<Frames<'_>>, Failure> {
        let empty = ffi::Frame {
            data: std::ptr::null(),
            width_px: 0,
            height_px: 0,
            bytes_per_pixel: 0,
            format: 0,
            timestamp_ticks: 0,
            sequence: 0,
        };
        let mut raw = ffi::Frames {
            color: empty,
            ir: empty,
            depth: empty,
        };
        // SAFETY: the device is live and borrowed mutably (no frames are held: `Frames`
        // releases them on drop and borrows `self` until then); `raw` is writable.
        let status = unsafe { ffi::choreo_fn2_wait(self.raw.as_ptr(), timeout_ms, &mut raw) };
        match status {
            ffi::OK => Ok(Some(Frames { device: self, raw })),
            ffi::TIMEOUT => Ok(None),
            _ => Err(self.failure(status)),
        }
    }
}

impl Drop for DeviceHandle {
    fn drop(&mut self) {
        // Closing removes the device from the context's list: hold the context's lock.
        let _context = self.context.lock();
        // SAFETY: the device is owned by self and no frames borrow it (they borrow self).
        unsafe { ffi::choreo_fn2_close(self.raw.as_ptr()) }
    }
}

/// The frames of one wait, borrowed from the device until dropped.
pub struct Frames<'a> {
    device: &'a mut DeviceHandle,
    raw: ffi::Frames,
}

/// One stream's frame as the backend delivered it.
#[derive(Clone, Copy, Debug)]
pub struct RawFrame<'a> {
    /// `width_px * height_px * bytes_per_pixel` bytes, rows top to bottom.
    pub data: &'a [u8],
    pub width_px: u32,
    pub height_px: u32,
    pub bytes_per_pixel: u32,
    /// `ffi::FORMAT_*`.
    pub format: u32,
    /// The device's clock, in units of 0.125 ms.
    pub timestamp_ticks: u32,
    pub sequence: u32,
}

impl Frames<'_> {
    fn frame(&self, raw: &ffi::Frame) -> Option<RawFrame<'_>> {
        if raw.data.is_null() {
            return None;
        }
        let len = usize::try_from(
            u64::from(raw.width_px) * u64::from(raw.height_px) * u64::from(raw.bytes_per_pixel),
        )
        .ok()?;
        // SAFETY: the ABI guarantees `data` points to the frame's pixels, which stay valid
        // until `choreo_fn2_release`; that happens in `Drop`, after this borrow of `self` ends.
        let data = unsafe { std::slice::from_raw_parts(raw.data, len) };
        Some(RawFrame {
            data,
            width_px: raw.width_px,
            height_px: raw.height_px,
            bytes_per_pixel: raw.bytes_per_pixel,
            format: raw.format,
            timestamp_ticks: raw.timestamp_ticks,
            sequence: raw.sequence,
        })
    }

    pub fn color(&self) -> Option<RawFrame<'_>> {
        self.frame(&self.raw.color)
    }

    pub fn ir(&self) -> Option<RawFrame<'_>> {
        self.frame(&self.raw.ir)
    }

    pub fn depth(&self) -> Option<RawFrame<'_>> {
        self.frame(&self.raw.depth)
    }
}

impl Drop for Frames<'_> {
    fn drop(&mut self) {
        // SAFETY: the device is live (borrowed) and holds exactly these frames.
        unsafe { ffi::choreo_fn2_release(self.device.raw.as_ptr()) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_linked_library_speaks_this_abi() {
        assert_eq!(abi_version(), ffi::ABI_VERSION);
        assert!(!backend().is_empty());
    }

    #[test]
    fn a_missing_playback_folder_is_named_in_the_failure() {
        let dir = Path::new("/nonexistent/choreo-playback");
        let Err(failure) = Context::playback(dir) else {
            panic!("a missing folder opened");
        };
        if backend() == "playback" {
            assert_eq!(failure.status, ffi::FAILED);
            assert!(
                failure
                    .detail
                    .contains("/nonexistent/choreo-playback/playback.txt")
            );
        } else {
            assert_eq!(failure.status, ffi::UNSUPPORTED);
        }
    }
}
