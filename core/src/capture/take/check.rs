//! Checking a take (every record's checksum, optionally every payload's decoding) and repairing
//! it (rewriting damaged streams with only their good frames).

use std::path::{Path, PathBuf};

use super::codec;
use super::stream::{Codec, Damage, Record, StreamReader, StreamWriter};
use super::{RIG_FILE, TRUTH_FILE, TakeError, TakeMeta};
use crate::capture::rig::Rig;
use crate::sensors::StreamInfo;

/// What checking one stream found.
#[derive(Clone, Debug, PartialEq)]
pub struct StreamCheck {
    pub file: PathBuf,
    pub info: StreamInfo,
    pub file_bytes: u64,
    /// Whole, checksummed frames.
    pub frames: u64,
    /// Frames missing by the sequence numbers (the sensor dropped them, or damage did).
    pub missing_frames: u64,
    /// Device clock of the first and last good frame (nanoseconds).
    pub device_span_ns: Option<(i64, i64)>,
    pub damage: Vec<Damage>,
    /// Frames whose checksum holds but whose payload does not decode: (frame, offset, why).
    pub undecodable: Vec<(u64, u64, String)>,
}

impl StreamCheck {
    /// Seconds between the first and last good frame on the device clock.
    pub fn device_span_s(&self) -> f64 {
        self.device_span_ns
            .map_or(0.0, |(first, last)| (last - first) as f64 * 1e-9)
    }

    /// Whether only a killed recording's torn tail is wrong (replay is unaffected).
    pub fn only_torn_tail(&self) -> bool {
        self.undecodable.is_empty()
            && self
                .damage
                .iter()
                .all(|d| matches!(d, Damage::TornTail { .. }))
    }
}

/// What checking a take found.
#[derive(Clone, Debug)]
pub struct TakeCheck {
    pub meta: TakeMeta,
    pub rig: Rig,
    pub streams: Vec<StreamCheck>,
    /// Whether a truth file is present (simulated takes).
    pub has_truth: bool,
}

impl TakeCheck {
    /// No damage at all.
    pub fn is_clean(&self) -> bool {
        self.streams
            .iter()
            .all(|s| s.damage.is_empty() && s.undecodable.is_empty())
    }

    /// Replays in full: at most torn tails, which replay stops at.
    pub fn replays(&self) -> bool {
        self.streams.iter().all(StreamCheck::only_torn_tail)
    }
}

/// How deeply to check.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CheckDepth {
    /// Framing and checksums.
    Checksums,
    /// Also decode every payload.
    Decode,
}

/// Checks the take in `dir`: metadata, rig, and every record of every stream.
pub fn check_take(dir: &Path, depth: CheckDepth) -> Result<TakeCheck, TakeError> {
    let meta = TakeMeta::load(dir)?;
    let rig = Rig::load(&dir.join(RIG_FILE))?;
    let infos = meta.stream_infos();
    let mut streams = Vec::with_capacity(infos.len());
    for (entry, info) in meta.streams.iter().zip(infos) {
        let file = dir.join(&entry.file);
        let mut check = StreamCheck {
            file: file.clone(),
            info,
            file_bytes: 0,
            frames: 0,
            missing_frames: 0,
            device_span_ns: None,
            damage: Vec::new(),
            undecodable: Vec::new(),
        };
        let mut next_sequence: Option<u64> = None;
        scan_stream(&file, |reader_result| match reader_result {
            ScanItem::Opened(bytes) => check.file_bytes = bytes,
            ScanItem::Record(index, record) => {
                if depth == CheckDepth::Decode
                    && let Err(why) = decode(&check.info, record)
                {
                    check.undecodable.push((index, record.offset, why));
                    return;
                }
                check.frames += 1;
                let sequence = record.stamp.sequence;
                if let Some(expected) = next_sequence {
                    check.missing_frames += sequence.saturating_sub(expected);
                }
                next_sequence = Some(sequence + 1);
                let t = record.stamp.device_time_ns;
                check.device_span_ns =
                    Some(check.device_span_ns.map_or((t, t), |(first, _)| (first, t)));
            }
            ScanItem::Damage(damage) => check.damage.push(damage),
        })?;
        streams.push(check);
    }
    Ok(TakeCheck {
        meta,
        rig,
        streams,
        has_truth: dir.join(TRUTH_FILE).is_file(),
    })
}

/// What a repair did to one stream.
#[derive(Clone, Debug, PartialEq)]
pub struct StreamRepair {
    pub file: PathBuf,
    pub kept_frames: u64,
    pub dropped_bytes: u64,
}

/// Rewrites every damaged stream of the take in `dir` with only its whole, decodable frames (a
/// synced temporary file renamed into place). Streams without damage are left alone.
pub fn repair_take(dir: &Path) -> Result<Vec<StreamRepair>, TakeError> {
    let check = check_take(dir, CheckDepth::Decode)?;
    let mut repairs = Vec::new();
    for stream in check
        .streams
        .iter()
        .filter(|s| !s.damage.is_empty() || !s.undecodable.is_empty())
    {
        let file = &stream.file;
        let reader = StreamReader::open(file)?;
        let header = reader.header();
        drop(reader);
        let temporary = file.with_extension("frames.repair");
        // A repair that died earlier leaves its temporary file; it holds nothing the stream lacks.
        if temporary.exists() {
            std::fs::remove_file(&temporary).map_err(|source| TakeError::Io {
                path: temporary.clone(),
                source,
            })?;
        }
        let mut writer = StreamWriter::create(&temporary, header)?;
        let mut kept_frames = 0;
        let mut result = Ok(());
        scan_stream(file, |item| {
            if let ScanItem::Record(_, record) = item
                && result.is_ok()
                && decode(&stream.info, record).is_ok()
            {
                result = writer.append(record.stamp, &record.payload);
                kept_frames += 1;
            }
        })?;
        result?;
        writer.sync()?;
        drop(writer);
        let new_bytes = std::fs::metadata(&temporary).map_or(0, |m| m.len());
        std::fs::rename(&temporary, file).map_err(|source| TakeError::Io {
            path: file.clone(),
            source,
        })?;
        repairs.push(StreamRepair {
            file: file.clone(),
            kept_frames,
            dropped_bytes: stream.file_bytes.saturating_sub(new_bytes),
        });
    }
    Ok(repairs)
}

enum ScanItem<'a> {
    Opened(u64),
    Record(u64, &'a Record),
    Damage(Damage),
}

/// Reads every record of a stream, skipping past damage to the next whole record.
fn scan_stream(path: &Path, mut visit: impl FnMut(ScanItem<'_>)) -> Result<(), TakeError> {
    let mut reader = StreamReader::open(path)?;
    visit(ScanItem::Opened(reader.file_bytes()));
    let mut index = 0;
    while let Some(item) = reader.next_record()? {
        match item {
            Ok(record) => {
                visit(ScanItem::Record(index, &record));
                index += 1;
            }
            Err(damage @ Damage::TornTail { .. }) => {
                visit(ScanItem::Damage(damage));
                break;
            }
            Err(Damage::Corrupt {
                offset,
                frame,
                message,
            }) => {
                visit(ScanItem::Damage(Damage::Corrupt {
                    offset,
                    frame,
                    message,
                }));
                if !reader.resync(offset)? {
                    break;
                }
            }
        }
    }
    Ok(())
}

fn decode(info: &StreamInfo, record: &Record) -> Result<(), String> {
    let result = match Codec::for_channel(info.channel) {
        Codec::Rvl => codec::rvl_decode(
            &record.payload,
            info.width_px as usize * info.height_px as usize,
        )
        .map(drop),
        Codec::Qoi => codec::qoi_decode(&record.payload, info.width_px, info.height_px).map(drop),
    };
    result.map_err(|e| e.to_string())
}
