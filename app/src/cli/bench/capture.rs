//! `choreo bench capture`: the tracking pipeline's cost per stage on a simulated take, as a ratio
//! to the sensors' frame rate (the physical bound: the pipeline keeps up when it is ≥ 1).
//!
//! The frames are rendered and RVL-compressed first (not timed: that is the studio's and the
//! recorder's work), then the timed pipeline runs as on a recorded take: decode every depth frame,
//! group the sensors' frames into moments, segment each view, fit, restart lost limbs.

use std::io::Write;
use std::time::Instant;

use anyhow::Context as _;
use choreo_core::capture::rig::Rig;
use choreo_core::capture::studio::{Realism, Studio, StudioFrames, StudioOptions};
use choreo_core::capture::take::codec::{rvl_decode, rvl_encode};
use choreo_core::capture::track::{ChoreoTracker, MomentSync, TrackerSettings};
use choreo_core::sensors::{Channel, FrameImage, FrameSource as _, SensorFrame};
use clap::Args;

use super::super::Cli;

/// Options of `choreo bench capture`.
#[derive(Debug, Args)]
pub struct CaptureBenchArgs {
    /// The rig (hex6: six ToF sensors).
    #[arg(long, default_value = "hex6")]
    pub rig: String,
    /// The clip performed.
    #[arg(long, default_value = "05_13")]
    pub clip: String,
    /// Seconds of the clip (after a 1 s registration T-pose).
    #[arg(long, default_value_t = 4.0)]
    pub seconds: f64,
}

/// Runs the benchmark.
pub fn run(cli: &Cli, args: &CaptureBenchArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let rig: Rig = super::super::capture::load_rig(&args.rig)?;
    let db = super::super::open_read_only(&cli.db_path()?)?;
    let summary = db.find_clip(&args.clip)?;
    let clip = db.load_clip(summary.clip_id)?;
    let studio = Studio::new(
        &rig,
        &clip,
        StudioOptions {
            realism: Realism::FULL,
            duration_s: args.seconds,
            clip_start_s: 1.0_f64
                .min(f64::from(clip.duration_s()) - args.seconds)
                .max(0.0),
            registration_s: 1.0,
            ..StudioOptions::default()
        },
    )
    .context("setting up the studio")?;
    // Rendered and compressed beforehand, as a recorded take holds them.
    let mut source = StudioFrames::new(&studio, &[Channel::Depth]);
    let mut encoded: Vec<(SensorFrame, Vec<u8>)> = Vec::new();
    while let Some(frame) = source.next_frame()? {
        if let FrameImage::Depth(depth) = &frame.image {
            let bytes = rvl_encode(depth);
            encoded.push((frame, bytes));
        }
    }
    let streams = source.streams().to_vec();
    let depth_sensors = rig.sensors.iter().filter(|s| s.depth.is_some()).count();
    let threads = rayon::current_num_threads();

    let mut sync = MomentSync::new(&rig, &streams)?;
    let mut tracker = ChoreoTracker::new(rig.clone(), TrackerSettings::default());
    let mut decode_s = 0.0;
    let mut track_s = 0.0;
    let mut moments = 0u32;
    let started = Instant::now();
    for (frame, bytes) in encoded {
        let t = Instant::now();
        let pixels = frame.width_px as usize * frame.height_px as usize;
        let depth = rvl_decode(&bytes, pixels)?;
        decode_s += t.elapsed().as_secs_f64();
        let frame = SensorFrame {
            image: FrameImage::Depth(depth),
            ..frame
        };
        if let Some(moment) = sync.push(frame) {
            let t = Instant::now();
            tracker.track(&moment);
            track_s += t.elapsed().as_secs_f64();
            moments += 1;
        }
    }
    let total_s = started.elapsed().as_secs_f64();
    let times = tracker.times();
    let sensor_hz = f64::from(rig.sensors[rig.front].rate_hz);
    let fps = |seconds: f64| f64::from(moments) / seconds.max(1e-9);
    writeln!(
        out,
        "Tracking {} on {} ({depth_sensors} depth sensors at {sensor_hz:.0} fps, full realism), {moments} moments, {threads} threads{}",
        args.clip,
        rig.name,
        super::load_average()
            .map(|l| format!(", load {l}"))
            .unwrap_or_default()
    )?;
    writeln!(
        out,
        "{:<34} {:>10} {:>12} {:>14}",
        "stage", "ms/moment", "moments/s", "× sensor rate"
    )?;
    let sync_s = (total_s - decode_s - track_s).max(0.0);
    for (stage, seconds) in [
        ("decode depth (RVL)", decode_s),
        ("group into moments", sync_s),
        ("segment + distance transforms", times.views_s),
        ("fit (LM over every view)", times.fit_s),
        ("limb restarts", times.recovery_s),
        ("whole pipeline", total_s),
    ] {
        writeln!(
            out,
            "{stage:<34} {:>10.2} {:>12.1} {:>14.2}",
            1000.0 * seconds / f64::from(moments.max(1)),
            fps(seconds),
            fps(seconds) / sensor_hz
        )?;
    }
    writeln!(
        out,
        "The pipeline keeps up with the sensors when the whole pipeline's ratio is ≥ 1 (the paper: 10.6–13.8 fps)."
    )?;
    Ok(())
}
