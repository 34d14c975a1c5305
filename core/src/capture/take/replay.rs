//! Replaying a take through the [`FrameSource`] seam, frames in arrival order across streams.

use std::path::{Path, PathBuf};

use super::codec;
use super::stream::{Codec, Damage, Record, StreamReader};
use super::{RIG_FILE, TakeError, TakeMeta};
use crate::capture::rig::Rig;
use crate::sensors::{Channel, FrameImage, FrameSource, FrameSourceError, SensorFrame, StreamInfo};

/// A take opened for replay. It reads the streams, the rig and the metadata, never the truth.
pub struct TakeReplay {
    name: String,
    meta: TakeMeta,
    rig: Rig,
    infos: Vec<StreamInfo>,
    readers: Vec<StreamReader>,
    /// The next record of each stream, read ahead; `None` once the stream has ended.
    pending: Vec<Option<Record>>,
    /// Why each ended stream ended early (a killed recording's torn last frame).
    torn: Vec<Option<Damage>>,
}

impl TakeReplay {
    /// Opens the take in `dir` and checks that its streams match `take.toml`.
    pub fn open(dir: &Path) -> Result<Self, TakeError> {
        let meta = TakeMeta::load(dir)?;
        let rig = Rig::load(&dir.join(RIG_FILE))?;
        let infos = meta.stream_infos();
        let mut readers = Vec::with_capacity(infos.len());
        for (entry, info) in meta.streams.iter().zip(&infos) {
            let path = dir.join(&entry.file);
            let reader = StreamReader::open(&path)?;
            let header = reader.header();
            let expected = (
                info.channel,
                Codec::for_channel(info.channel),
                info.width_px,
                info.height_px,
            );
            let found = (
                header.channel,
                header.codec,
                header.width_px,
                header.height_px,
            );
            if expected != found {
                return Err(TakeError::Stream {
                    path,
                    frame: None,
                    offset: 0,
                    message: format!("header says {found:?}, take.toml says {expected:?}"),
                });
            }
            readers.push(reader);
        }
        let name = dir.file_name().map_or_else(
            || dir.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        let count = readers.len();
        let mut replay = Self {
            name: format!("take {name}"),
            meta,
            rig,
            infos,
            readers,
            pending: (0..count).map(|_| None).collect(),
            torn: vec![None; count],
        };
        for stream in 0..count {
            replay.read_ahead(stream)?;
        }
        Ok(replay)
    }

    pub fn meta(&self) -> &TakeMeta {
        &self.meta
    }

    /// The rig as the recording knew it.
    pub fn rig(&self) -> &Rig {
        &self.rig
    }

    /// The replay of `channels` only: the other streams are neither read nor decoded (the
    /// harness decodes colour only for the one tracker that reads it).
    #[must_use]
    pub fn only_channels(mut self, channels: &[Channel]) -> Self {
        for (pending, info) in self.pending.iter_mut().zip(&self.infos) {
            if !channels.contains(&info.channel) {
                *pending = None;
            }
        }
        self
    }

    /// Per stream, where it was cut short (after the last complete frame), once replay reached it.
    pub fn torn_tails(&self) -> &[Option<Damage>] {
        &self.torn
    }

    fn read_ahead(&mut self, stream: usize) -> Result<(), TakeError> {
        let reader = &mut self.readers[stream];
        self.pending[stream] = match reader.next_record()? {
            None => None,
            Some(Ok(record)) => Some(record),
            Some(Err(damage @ Damage::TornTail { .. })) => {
                self.torn[stream] = Some(damage);
                None
            }
            Some(Err(Damage::Corrupt {
                offset,
                frame,
                message,
            })) => {
                return Err(TakeError::Stream {
                    path: reader.path().to_owned(),
                    frame: Some(frame),
                    offset,
                    message,
                });
            }
        };
        Ok(())
    }

    /// The next frame in host-time order.
    pub fn next_take_frame(&mut self) -> Result<Option<SensorFrame>, TakeError> {
        let next = self
            .pending
            .iter()
            .enumerate()
            .filter_map(|(stream, record)| record.as_ref().map(|r| (r.stamp.host_time_ns, stream)))
            .min();
        let Some((_, stream)) = next else {
            return Ok(None);
        };
        let Some(record) = self.pending[stream].take() else {
            return Ok(None);
        };
        let frame_index = self.readers[stream].frames_read() - 1;
        self.read_ahead(stream)?;
        let info = &self.infos[stream];
        let decode_error = |source| TakeError::Decode {
            path: PathBuf::from(self.readers[stream].path()),
            frame: frame_index,
            offset: record.offset,
            source,
        };
        let pixels = info.width_px as usize * info.height_px as usize;
        let image = match Codec::for_channel(info.channel) {
            Codec::Rvl => {
                FrameImage::Depth(codec::rvl_decode(&record.payload, pixels).map_err(decode_error)?)
            }
            Codec::Qoi => FrameImage::Colour(
                codec::qoi_decode(&record.payload, info.width_px, info.height_px)
                    .map_err(decode_error)?,
            ),
        };
        Ok(Some(SensorFrame {
            stream,
            sequence: record.stamp.sequence,
            device_time_ns: record.stamp.device_time_ns,
            host_time_ns: record.stamp.host_time_ns,
            width_px: info.width_px,
            height_px: info.height_px,
            image,
        }))
    }
}

impl FrameSource for TakeReplay {
    fn name(&self) -> &str {
        &self.name
    }

    fn streams(&self) -> &[StreamInfo] {
        &self.infos
    }

    fn next_frame(&mut self) -> Result<Option<SensorFrame>, FrameSourceError> {
        self.next_take_frame().map_err(|error| FrameSourceError {
            source_name: self.name.clone(),
            cause: Box::new(error),
        })
    }
}
