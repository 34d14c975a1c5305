//! `choreo take …`: what a recorded take holds, and checking (and repairing) it.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context as _, bail};
use choreo_core::capture::take::stream::Damage;
use choreo_core::capture::take::{CheckDepth, StreamCheck, TakeCheck, check_take, repair_take};
use clap::Subcommand;

/// `choreo take` subcommands.
#[derive(Debug, Subcommand)]
pub enum TakeCommand {
    /// What a take holds: its source, rig and streams (frames, duration, size).
    Info {
        /// The take folder.
        take: PathBuf,
    },
    /// Check every frame's checksum and decoding; fails unless the take is whole.
    Check {
        /// The take folder.
        take: PathBuf,
        /// Rewrite damaged streams with only their whole frames (after a killed recording, this
        /// trims the partial last frame).
        #[arg(long)]
        repair: bool,
    },
}

/// Runs `choreo take …`.
pub fn run(command: &TakeCommand, out: &mut dyn Write) -> anyhow::Result<()> {
    match command {
        TakeCommand::Info { take } => info(take, out),
        TakeCommand::Check { take, repair } => check(take, *repair, out),
    }
}

fn open_check(take: &Path, depth: CheckDepth) -> anyhow::Result<TakeCheck> {
    check_take(take, depth).with_context(|| format!("reading the take {}", take.display()))
}

fn info(take: &Path, out: &mut dyn Write) -> anyhow::Result<()> {
    let check = open_check(take, CheckDepth::Checksums)?;
    let meta = &check.meta;
    writeln!(
        out,
        "Take {} (take format version {})",
        take.display(),
        meta.version
    )?;
    let source = &meta.source;
    if source.kind == "simulated" {
        writeln!(
            out,
            "  simulated: clip {} from {:.1} s for {:.1} s, realism {}, costume {}, seed {}",
            source.clip,
            source.clip_start_s,
            source.duration_s,
            source.realism,
            source.costume,
            source.seed
        )?;
    } else {
        writeln!(out, "  source: {}", source.kind)?;
    }
    writeln!(out, "  rig {}", super::capture::describe_rig(&check.rig))?;
    let total_bytes: u64 = check.streams.iter().map(|s| s.file_bytes).sum();
    let total_frames: u64 = check.streams.iter().map(|s| s.frames).sum();
    writeln!(
        out,
        "  {} streams, {total_frames} frames, {}",
        check.streams.len(),
        super::db::format_bytes(total_bytes)
    )?;
    for stream in &check.streams {
        stream_line(stream, out)?;
    }
    if check.has_truth {
        writeln!(
            out,
            "  truth.json: the simulator's ground truth (read by the accuracy harness only)"
        )?;
    }
    Ok(())
}

fn stream_line(stream: &StreamCheck, out: &mut dyn Write) -> anyhow::Result<()> {
    let info = &stream.info;
    let span_s = stream.device_span_s();
    let rate = if stream.frames > 1 && span_s > 0.0 {
        format!("{:.1} fps", (stream.frames - 1) as f64 / span_s)
    } else {
        "-".to_owned()
    };
    let per_frame = stream.file_bytes / stream.frames.max(1);
    writeln!(
        out,
        "    {:<8} {:<6} {:>4}×{:<4} {:>6} frames {:>6.2} s {:>9} (nominal {:.0} Hz) {:>10}/frame{}",
        info.sensor,
        info.channel.name(),
        info.width_px,
        info.height_px,
        stream.frames,
        span_s,
        rate,
        info.rate_hz,
        super::db::format_bytes(per_frame),
        if stream.missing_frames > 0 {
            format!(", {} missing by sequence", stream.missing_frames)
        } else {
            String::new()
        }
    )?;
    for damage in &stream.damage {
        match damage {
            Damage::TornTail { offset, bytes } => writeln!(
                out,
                "      {}: partial last frame: {bytes} bytes at byte {offset} (replay stops before it)",
                stream.file.display()
            )?,
            Damage::Corrupt {
                offset,
                frame,
                message,
            } => writeln!(
                out,
                "      {}: frame {frame} at byte {offset}: {message}",
                stream.file.display()
            )?,
        }
    }
    for (frame, offset, why) in &stream.undecodable {
        writeln!(
            out,
            "      {}: frame {frame} at byte {offset}: {why}",
            stream.file.display()
        )?;
    }
    Ok(())
}

fn check(take: &Path, repair: bool, out: &mut dyn Write) -> anyhow::Result<()> {
    let check = open_check(take, CheckDepth::Decode)?;
    for stream in &check.streams {
        stream_line(stream, out)?;
    }
    if check.is_clean() {
        writeln!(
            out,
            "{}: all {} streams whole",
            take.display(),
            check.streams.len()
        )?;
        return Ok(());
    }
    if !repair {
        let advice = if check.replays() {
            "it replays up to each stream's last whole frame"
        } else {
            "replay stops at the first damaged frame"
        };
        bail!(
            "{} is damaged ({advice}); `choreo take check --repair` keeps only whole frames",
            take.display()
        );
    }
    let repairs = repair_take(take).with_context(|| format!("repairing {}", take.display()))?;
    for repair in &repairs {
        writeln!(
            out,
            "repaired {}: kept {} frames, dropped {}",
            repair.file.display(),
            repair.kept_frames,
            super::db::format_bytes(repair.dropped_bytes)
        )?;
    }
    let again = open_check(take, CheckDepth::Decode)?;
    if !again.is_clean() {
        bail!("{} is still damaged after the repair", take.display());
    }
    writeln!(
        out,
        "{}: all {} streams whole",
        take.display(),
        again.streams.len()
    )?;
    Ok(())
}
