//! One stream file of a take: a checksummed header, then append-only framed records.
//!
//! Each record is written with one `write` call after the previous one completed, so a killed
//! recorder leaves whole records followed by at most one partial one. A reader stops cleanly at
//! a partial or torn last record (the take replays up to its last complete frame) and reports a
//! damaged record anywhere else with the file, the frame and the byte offset. Layout (all
//! little-endian, `docs/take-format.md`):
//!
//! ```text
//! header  0  8  magic "CHTAKEST"        record  0  4  magic "CHFR"
//!         8  2  version (1)                     4  4  payload bytes
//!        10  1  channel (0 depth, 1 colour)     8  8  sequence
//!        11  1  codec (1 RVL, 2 QOI)           16  8  device time, ns
//!        12  4  width px                       24  8  host time, ns
//!        16  4  height px                      32  8  BLAKE3 of bytes 4..32 and the payload
//!        20  4  reserved (0)                   40  …  payload
//!        24  8  BLAKE3 of bytes 0..24
//! ```

use std::fs::File;
use std::io::{BufReader, Read as _, Seek as _, SeekFrom, Write as _};
use std::path::{Path, PathBuf};

use super::TakeError;
use crate::sensors::Channel;

const STREAM_MAGIC: &[u8; 8] = b"CHTAKEST";
const RECORD_MAGIC: &[u8; 4] = b"CHFR";
/// The stream file version this build writes and the newest it reads.
pub const STREAM_VERSION: u16 = 1;
pub const HEADER_BYTES: u64 = 32;
pub const RECORD_HEADER_BYTES: u64 = 40;
/// No frame of a supported sensor comes near this; a larger length is damage.
const MAX_PAYLOAD_BYTES: u32 = 64 << 20;

/// How a stream's payloads are compressed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Codec {
    Rvl,
    Qoi,
}

impl Codec {
    /// The codec for a channel.
    pub const fn for_channel(channel: Channel) -> Self {
        match channel {
            Channel::Depth => Self::Rvl,
            Channel::Colour => Self::Qoi,
        }
    }

    pub const fn name(self) -> &'static str {
        match self {
            Self::Rvl => "rvl",
            Self::Qoi => "qoi",
        }
    }

    const fn code(self) -> u8 {
        match self {
            Self::Rvl => 1,
            Self::Qoi => 2,
        }
    }
}

/// What a stream file's header says.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StreamHeader {
    pub channel: Channel,
    pub codec: Codec,
    pub width_px: u32,
    pub height_px: u32,
}

impl StreamHeader {
    fn to_bytes(self) -> [u8; HEADER_BYTES as usize] {
        let mut bytes = [0_u8; HEADER_BYTES as usize];
        bytes[0..8].copy_from_slice(STREAM_MAGIC);
        bytes[8..10].copy_from_slice(&STREAM_VERSION.to_le_bytes());
        bytes[10] = match self.channel {
            Channel::Depth => 0,
            Channel::Colour => 1,
        };
        bytes[11] = self.codec.code();
        bytes[12..16].copy_from_slice(&self.width_px.to_le_bytes());
        bytes[16..20].copy_from_slice(&self.height_px.to_le_bytes());
        let checksum = checksum(&[&bytes[0..24]]);
        bytes[24..32].copy_from_slice(&checksum);
        bytes
    }

    fn parse(bytes: &[u8; HEADER_BYTES as usize]) -> Result<Self, String> {
        if &bytes[0..8] != STREAM_MAGIC {
            return Err("not a Choreo take stream (bad magic)".into());
        }
        let version = u16::from_le_bytes([bytes[8], bytes[9]]);
        if version > STREAM_VERSION {
            return Err(format!(
                "stream version {version} is newer than this Choreo reads (version {STREAM_VERSION}); update Choreo"
            ));
        }
        if checksum(&[&bytes[0..24]]) != bytes[24..32] {
            return Err("header checksum mismatch".into());
        }
        let channel = match bytes[10] {
            0 => Channel::Depth,
            1 => Channel::Colour,
            other => return Err(format!("unknown channel code {other}")),
        };
        let codec = match bytes[11] {
            1 => Codec::Rvl,
            2 => Codec::Qoi,
            other => return Err(format!("unknown codec code {other}")),
        };
        let word = |at: usize| {
            u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]])
        };
        Ok(Self {
            channel,
            codec,
            width_px: word(12),
            height_px: word(16),
        })
    }
}

fn checksum(parts: &[&[u8]]) -> [u8; 8] {
    let mut hasher = blake3::Hasher::new();
    for part in parts {
        hasher.update(part);
    }
    let mut out = [0_u8; 8];
    out.copy_from_slice(&hasher.finalize().as_bytes()[..8]);
    out
}

/// One record's stamps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RecordStamp {
    pub sequence: u64,
    pub device_time_ns: i64,
    pub host_time_ns: i64,
}

/// Appends records to a new stream file.
pub struct StreamWriter {
    file: File,
    path: PathBuf,
    buffer: Vec<u8>,
}

impl StreamWriter {
    /// Creates the file (refusing to overwrite one) and writes its header.
    pub fn create(path: &Path, header: StreamHeader) -> Result<Self, TakeError> {
        let io = |source| TakeError::Io {
            path: path.to_owned(),
            source,
        };
        let mut file = File::create_new(path).map_err(io)?;
        file.write_all(&header.to_bytes()).map_err(io)?;
        Ok(Self {
            file,
            path: path.to_owned(),
            buffer: Vec::new(),
        })
    }

    /// Appends one record in a single write.
    pub fn append(&mut self, stamp: RecordStamp, payload: &[u8]) -> Result<(), TakeError> {
        let payload_bytes = u32::try_from(payload.len())
            .ok()
            .filter(|&n| n <= MAX_PAYLOAD_BYTES)
            .ok_or_else(|| TakeError::Io {
                path: self.path.clone(),
                source: std::io::Error::other(format!(
                    "a {}-byte frame is too large",
                    payload.len()
                )),
            })?;
        self.buffer.clear();
        self.buffer.extend_from_slice(RECORD_MAGIC);
        self.buffer.extend_from_slice(&payload_bytes.to_le_bytes());
        self.buffer.extend_from_slice(&stamp.sequence.to_le_bytes());
        self.buffer
            .extend_from_slice(&stamp.device_time_ns.to_le_bytes());
        self.buffer
            .extend_from_slice(&stamp.host_time_ns.to_le_bytes());
        let sum = checksum(&[&self.buffer[4..32], payload]);
        self.buffer.extend_from_slice(&sum);
        self.buffer.extend_from_slice(payload);
        self.file
            .write_all(&self.buffer)
            .map_err(|source| TakeError::Io {
                path: self.path.clone(),
                source,
            })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Flushes the file to disk.
    pub fn sync(&self) -> Result<(), TakeError> {
        self.file.sync_data().map_err(|source| TakeError::Io {
            path: self.path.clone(),
            source,
        })
    }
}

/// Where a stream stopped being readable.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Damage {
    /// The last record is incomplete or torn (a recording that was killed): `bytes` from
    /// `offset` to the end of the file are not a whole record.
    TornTail { offset: u64, bytes: u64 },
    /// A record in the middle is damaged.
    Corrupt {
        offset: u64,
        frame: u64,
        message: String,
    },
}

/// One record read back.
pub struct Record {
    pub offset: u64,
    pub stamp: RecordStamp,
    pub payload: Vec<u8>,
}

/// Reads a stream file's records in order.
pub struct StreamReader {
    reader: BufReader<File>,
    path: PathBuf,
    header: StreamHeader,
    offset: u64,
    file_bytes: u64,
    frames: u64,
}

impl StreamReader {
    /// Opens a stream file and checks its header.
    pub fn open(path: &Path) -> Result<Self, TakeError> {
        let io = |source| TakeError::Io {
            path: path.to_owned(),
            source,
        };
        let file = File::open(path).map_err(io)?;
        let file_bytes = file.metadata().map_err(io)?.len();
        let mut reader = BufReader::with_capacity(1 << 20, file);
        let mut bytes = [0_u8; HEADER_BYTES as usize];
        if file_bytes < HEADER_BYTES {
            return Err(TakeError::Stream {
                path: path.to_owned(),
                frame: None,
                offset: 0,
                message: format!(
                    "{file_bytes} bytes is shorter than the {HEADER_BYTES}-byte header"
                ),
            });
        }
        reader.read_exact(&mut bytes).map_err(io)?;
        let header = StreamHeader::parse(&bytes).map_err(|message| TakeError::Stream {
            path: path.to_owned(),
            frame: None,
            offset: 0,
            message,
        })?;
        Ok(Self {
            reader,
            path: path.to_owned(),
            header,
            offset: HEADER_BYTES,
            file_bytes,
            frames: 0,
        })
    }

    pub fn header(&self) -> StreamHeader {
        self.header
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn file_bytes(&self) -> u64 {
        self.file_bytes
    }

    /// Frames read so far.
    pub fn frames_read(&self) -> u64 {
        self.frames
    }

    /// The next record; `Ok(Err(damage))` where reading stops (`TornTail` at the end is the
    /// normal end of a killed recording; the caller decides what `Corrupt` means).
    pub fn next_record(&mut self) -> Result<Option<Result<Record, Damage>>, TakeError> {
        let remaining = self.file_bytes - self.offset;
        if remaining == 0 {
            return Ok(None);
        }
        let torn = Damage::TornTail {
            offset: self.offset,
            bytes: remaining,
        };
        if remaining < RECORD_HEADER_BYTES {
            return Ok(Some(Err(torn)));
        }
        let io = |source| TakeError::Io {
            path: self.path.clone(),
            source,
        };
        let mut head = [0_u8; RECORD_HEADER_BYTES as usize];
        self.reader.read_exact(&mut head).map_err(io)?;
        let corrupt = |message: String| Damage::Corrupt {
            offset: self.offset,
            frame: self.frames,
            message,
        };
        if &head[0..4] != RECORD_MAGIC {
            return Ok(Some(Err(corrupt("bad record magic".into()))));
        }
        let word =
            |at: usize| u32::from_le_bytes([head[at], head[at + 1], head[at + 2], head[at + 3]]);
        let long = |at: usize| {
            let mut b = [0_u8; 8];
            b.copy_from_slice(&head[at..at + 8]);
            b
        };
        let payload_bytes = word(4);
        if payload_bytes > MAX_PAYLOAD_BYTES {
            return Ok(Some(Err(corrupt(format!(
                "implausible frame length {payload_bytes}"
            )))));
        }
        let end = self.offset + RECORD_HEADER_BYTES + u64::from(payload_bytes);
        if end > self.file_bytes {
            return Ok(Some(Err(torn)));
        }
        let mut payload = vec![0_u8; payload_bytes as usize];
        self.reader.read_exact(&mut payload).map_err(io)?;
        if checksum(&[&head[4..32], &payload]) != head[32..40] {
            // A torn last write reads as a checksum mismatch on the final record.
            return Ok(Some(Err(if end == self.file_bytes {
                torn
            } else {
                corrupt("checksum mismatch".into())
            })));
        }
        let record = Record {
            offset: self.offset,
            stamp: RecordStamp {
                sequence: u64::from_le_bytes(long(8)),
                device_time_ns: i64::from_le_bytes(long(16)),
                host_time_ns: i64::from_le_bytes(long(24)),
            },
            payload,
        };
        self.offset = end;
        self.frames += 1;
        Ok(Some(Ok(record)))
    }

    /// After `Corrupt`, moves to the next offset past `from` where a whole valid record starts;
    /// `false` when none does.
    pub fn resync(&mut self, from: u64) -> Result<bool, TakeError> {
        let path = self.path.clone();
        let io = |source| TakeError::Io {
            path: path.clone(),
            source,
        };
        let mut candidate = from + 1;
        let mut window = vec![0_u8; 1 << 16];
        while candidate + RECORD_HEADER_BYTES <= self.file_bytes {
            self.reader.seek(SeekFrom::Start(candidate)).map_err(io)?;
            let read = self.reader.read(&mut window).map_err(io)?;
            if read < RECORD_MAGIC.len() {
                return Ok(false);
            }
            let Some(at) = window[..read]
                .windows(RECORD_MAGIC.len())
                .position(|w| w == RECORD_MAGIC)
            else {
                candidate += (read - RECORD_MAGIC.len() + 1) as u64;
                continue;
            };
            let start = candidate + at as u64;
            self.reader.seek(SeekFrom::Start(start)).map_err(io)?;
            self.offset = start;
            // Valid only if the whole record checks out; else keep looking past it.
            let frames = self.frames;
            if let Some(Ok(_)) = self.next_record()? {
                self.reader.seek(SeekFrom::Start(start)).map_err(io)?;
                self.offset = start;
                self.frames = frames;
                return Ok(true);
            }
            self.frames = frames;
            candidate = start + 1;
        }
        Ok(false)
    }
}
