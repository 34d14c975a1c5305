//! A safe Kinect v2 API for Choreo, over the C ABI of `freenect2_sys`.
//!
//! - [`Freenect2`] lists Kinects by serial and opens one ([`Freenect2::open`]) or all
//!   ([`Freenect2::open_all`]) with a packet pipeline ([`PipelineChoice::Fastest`] tries CUDA,
//!   OpenCL, OpenGL, then the CPU) and the streams wanted ([`Streams`]).
//! - A [`Device`] streams [`FrameSet`]s: colour (RGB8), depth (u16 mm) and IR, each with the
//!   device's timestamp and sequence number ([`FrameStamp`]), and carries its factory
//!   [`Calibration`]; [`Registration`] maps depth pixels into the colour image with it.
//!   Dropping a device stops and closes it.
//! - [`Kinect2Source`] is one Kinect by serial that keeps going through an unplug: it reports
//!   [`SourcePoll::Lost`] and [`SourcePoll::Returned`] and reopens the device itself.
//! - Several Kinects cannot be hardware-synchronised: [`ClockAlignment`] puts their clocks on the
//!   host's and [`pair_by_timestamp`] pairs their frames, reporting the skew.
//! - [`Error`] says what is missing: the library, a device, permission (the udev rule), USB 3
//!   bandwidth or controller.
//!
//! Which backend runs is chosen at build time by `freenect2_sys`: libfreenect2 with the
//! `libfreenect2` feature, else the playback library, which replays folders written by
//! [`playback`] and simulates several devices, unplugs and broken installations. Everything in
//! this crate runs the same on both.
//!
//! Decode cost: libfreenect2's CPU depth decoder alone takes about 74 ms a frame on a laptop CPU,
//! so a CPU-only PC cannot decode even one Kinect at 30 fps, let alone several; use a GPU
//! pipeline, or spread the sensors over PCs (`packaging/kinect2.md` has the figures).

mod context;
mod device;
mod error;
mod frame;
mod pairing;
pub mod playback;
pub mod registration;
mod source;

pub use context::{Freenect2, OpenOptions, Pipeline, PipelineChoice, Streams};
pub use device::Device;
pub use error::Error;
pub use frame::{ColorFrame, DepthFrame, FrameSet, FrameStamp, IrFrame, TICKS_PER_S};
pub use pairing::{ClockAlignment, FrameTuple, pair_by_timestamp};
pub use registration::{
    Calibration, ColorCalibration, DepthIntrinsics, RegisteredFrame, Registration,
};
pub use source::{Kinect2Source, SensorState, SourceFrames, SourcePoll};
