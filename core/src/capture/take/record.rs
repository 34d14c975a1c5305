//! Recording a take: the small files first, then every frame appended to its stream.

use std::path::{Path, PathBuf};
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use rayon::prelude::*;

use super::codec::{self, CodecError};
use super::stream::{Codec, RecordStamp, StreamHeader, StreamWriter};
use super::{
    META_FILE, RIG_FILE, STREAMS_DIR, StreamEntry, TAKE_FORMAT, TAKE_VERSION, TRUTH_FILE,
    TakeError, TakeMeta, TakeSource,
};
use crate::capture::rig::Rig;
use crate::capture::studio::Studio;
use crate::capture::write_atomic;
use crate::sensors::{FrameImage, SensorFrame, StreamInfo};

/// Writes a take as frames arrive (from the studio or, later, live sensors).
pub struct TakeRecorder {
    dir: PathBuf,
    writers: Vec<StreamWriter>,
    infos: Vec<StreamInfo>,
    frames: Vec<u64>,
}

impl TakeRecorder {
    /// Creates the take folder (which must not exist, or be empty) with its rig and metadata.
    pub fn create(
        dir: &Path,
        rig: &Rig,
        source: TakeSource,
        streams: &[StreamInfo],
    ) -> Result<Self, TakeError> {
        let io = |path: &Path| {
            let path = path.to_owned();
            move |source| TakeError::Io { path, source }
        };
        if dir.exists() && std::fs::read_dir(dir).map_err(io(dir))?.next().is_some() {
            return Err(TakeError::Exists {
                path: dir.to_owned(),
            });
        }
        let streams_dir = dir.join(STREAMS_DIR);
        std::fs::create_dir_all(&streams_dir).map_err(io(&streams_dir))?;
        rig.save(&dir.join(RIG_FILE))?;
        let meta = TakeMeta {
            format: TAKE_FORMAT.to_owned(),
            version: TAKE_VERSION,
            created_unix_s: SystemTime::now()
                .duration_since(UNIX_EPOCH)
                .map_or(0, |d| d.as_secs() as i64),
            source,
            streams: streams.iter().map(StreamEntry::from_info).collect(),
        };
        let meta_path = dir.join(META_FILE);
        let text = toml::to_string_pretty(&meta).map_err(|e| TakeError::Meta {
            path: meta_path.clone(),
            message: e.to_string(),
        })?;
        write_atomic(&meta_path, text.as_bytes()).map_err(io(&meta_path))?;
        let writers = meta
            .streams
            .iter()
            .zip(streams)
            .map(|(entry, info)| {
                StreamWriter::create(
                    &dir.join(&entry.file),
                    StreamHeader {
                        channel: info.channel,
                        codec: Codec::for_channel(info.channel),
                        width_px: info.width_px,
                        height_px: info.height_px,
                    },
                )
            })
            .collect::<Result<_, _>>()?;
        Ok(Self {
            dir: dir.to_owned(),
            writers,
            infos: streams.to_vec(),
            frames: vec![0; streams.len()],
        })
    }

    /// Appends one already-encoded frame (see [`encode`]) to its stream.
    pub fn append_encoded(
        &mut self,
        stream: usize,
        stamp: RecordStamp,
        payload: &[u8],
    ) -> Result<(), TakeError> {
        let Some(writer) = self.writers.get_mut(stream) else {
            return Err(TakeError::Meta {
                path: self.dir.join(META_FILE),
                message: format!("a frame for stream {stream} of {}", self.infos.len()),
            });
        };
        writer.append(stamp, payload)?;
        self.frames[stream] += 1;
        Ok(())
    }

    /// The file of one stream.
    pub fn stream_path(&self, stream: usize) -> PathBuf {
        self.writers
            .get(stream)
            .map_or_else(|| self.dir.join(STREAMS_DIR), |w| w.path().to_owned())
    }

    /// Frames written per stream.
    pub fn frames(&self) -> &[u64] {
        &self.frames
    }

    /// Syncs every stream to disk.
    pub fn finish(self) -> Result<Vec<u64>, TakeError> {
        for writer in &self.writers {
            writer.sync()?;
        }
        Ok(self.frames)
    }
}

/// Compresses a frame's image with its channel's codec.
pub fn encode(frame: &SensorFrame) -> Result<Vec<u8>, CodecError> {
    match &frame.image {
        FrameImage::Depth(depth_mm) => Ok(codec::rvl_encode(depth_mm)),
        FrameImage::Colour(rgb) => codec::qoi_encode(rgb, frame.width_px, frame.height_px),
    }
}

/// One rendered frame ready to append: stream, stamps, payload, thread-seconds it took.
type Encoded = (usize, RecordStamp, Result<Vec<u8>, CodecError>, f64);

/// What recording a simulated take did, per stream.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RecordStats {
    pub frames: Vec<u64>,
    /// Thread-seconds spent rendering and encoding.
    pub render_s: Vec<f64>,
}

/// Simulates and records a whole take into `dir`: the truth file beside the streams, then the
/// frames in arrival order, rendered in parallel batches. `progress(done, total)` is called after
/// each batch.
pub fn record_simulated_take(
    studio: &Studio,
    rig: &Rig,
    dir: &Path,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<RecordStats, TakeError> {
    let options = studio.options();
    let source = TakeSource {
        kind: "simulated".to_owned(),
        clip: studio.truth().clip.clone(),
        clip_start_s: options.clip_start_s,
        duration_s: studio.take_duration_s(),
        registration_s: options.registration_s,
        realism: options.realism.label(),
        costume: options.costume.name().to_owned(),
        seed: options.seed,
    };
    let mut recorder = TakeRecorder::create(dir, rig, source, studio.streams())?;
    let truth_path = dir.join(TRUTH_FILE);
    let truth = serde_json::to_vec(studio.truth()).map_err(|e| TakeError::Meta {
        path: truth_path.clone(),
        message: e.to_string(),
    })?;
    write_atomic(&truth_path, &truth).map_err(|source| TakeError::Io {
        path: truth_path.clone(),
        source,
    })?;
    let jobs = studio.jobs();
    // A few frames per thread: enough to keep every core busy, few enough that a kill loses little.
    let batch = 2 * rayon::current_num_threads().max(1);
    let mut done = 0;
    let mut render_s = vec![0.0; studio.streams().len()];
    for chunk in jobs.chunks(batch) {
        let encoded: Vec<Encoded> = chunk
            .par_iter()
            .map(|job| {
                let started = Instant::now();
                let frame = studio.render(job);
                let stamp = RecordStamp {
                    sequence: frame.sequence,
                    device_time_ns: frame.device_time_ns,
                    host_time_ns: frame.host_time_ns,
                };
                let payload = encode(&frame);
                (job.stream, stamp, payload, started.elapsed().as_secs_f64())
            })
            .collect();
        for (stream, stamp, payload, seconds) in encoded {
            render_s[stream] += seconds;
            let payload = payload.map_err(|source| TakeError::Encode {
                path: recorder.stream_path(stream),
                frame: stamp.sequence,
                source,
            })?;
            recorder.append_encoded(stream, stamp, &payload)?;
        }
        done += chunk.len();
        progress(done, jobs.len());
    }
    Ok(RecordStats {
        frames: recorder.finish()?,
        render_s,
    })
}
