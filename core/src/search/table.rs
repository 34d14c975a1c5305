//! `FeatureTable`: the search features of every frame of every clip, one contiguous `f32` column
//! per feature dimension over all clips on one frame axis.
//!
//! Column `d` holds dimension `d` of [`PostureFeatures::to_array`] for frame `0 … frame_count − 1`
//! of the table, clip after clip ([`ClipRange`] says where each clip starts), followed by
//! [`COLUMN_PAD_FRAMES`] zeros so kernels can read whole blocks past a clip's end. The columns live
//! in memory, or in a file for tables larger than memory (`from_column_file`), from which only the
//! clips that a query re-ranks are read.

use std::os::unix::fs::FileExt as _;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use super::huge_pages::HugeBuffer;
use super::{ClipId, SearchError};
use crate::db::StoredFeatures;
use crate::motion::features::{FEATURE_DIMS, NORMAL_COUNT, PostureFeatures, VECTOR_COUNT};
use crate::motion::{Category, Clip};

/// Zero frames after each column, so a kernel may read up to this many frames past a clip's end.
pub const COLUMN_PAD_FRAMES: usize = 64;

/// Where one clip lies on the table's frame axis.
#[derive(Clone, Debug, PartialEq)]
pub struct ClipRange {
    pub clip_id: ClipId,
    pub category: Category,
    /// Index of the clip's frame 0 on the table's frame axis.
    pub first_frame: u32,
    pub frame_count: u32,
    /// Frame rate of the features (the archive's 30 fps for database clips).
    pub fps: f32,
}

impl ClipRange {
    fn frames(&self) -> std::ops::Range<usize> {
        self.first_frame as usize..self.first_frame as usize + self.frame_count as usize
    }
}

/// The per-frame columns: in memory, or in a file (read per clip).
enum FrameStore {
    Memory(HugeBuffer<f32>),
    File { file: std::fs::File, path: PathBuf },
}

/// The search features of all frames of all clips, column-wise.
pub struct FeatureTable {
    store: FrameStore,
    /// Floats per column: `frame_count + COLUMN_PAD_FRAMES`.
    stride: usize,
    frame_count: usize,
    clips: Vec<ClipRange>,
    /// Smallest and largest value of each dimension over all frames.
    ranges: [[f32; 2]; FEATURE_DIMS],
    /// Largest length of a torso normal over all frames (1 for unit normals; bounds below how
    /// negative a frame's normal term can be).
    max_normal_norm: f32,
}

impl std::fmt::Debug for FeatureTable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FeatureTable")
            .field("clips", &self.clips.len())
            .field("frame_count", &self.frame_count)
            .finish_non_exhaustive()
    }
}

/// The 21 columns of one clip: `columns[d][frame]`, each `frame_count + COLUMN_PAD_FRAMES` long.
pub(crate) type ClipColumns<'a> = [&'a [f32]; FEATURE_DIMS];

impl FeatureTable {
    /// A table of the features of clips (computed by forward kinematics and the clip's standing
    /// height, the same way the database stores them).
    pub fn from_clips<'a>(
        clips: impl IntoIterator<Item = (ClipId, &'a Clip)>,
    ) -> Result<Self, SearchError> {
        let clips: Vec<_> = clips.into_iter().collect();
        let columns: Vec<Vec<f32>> = clips
            .par_iter()
            .map(|(_, clip)| crate::db::codec::feature_columns(clip))
            .collect();
        let mut builder = FeatureTableBuilder::default();
        for ((clip_id, clip), columns) in clips.iter().zip(&columns) {
            builder.push(*clip_id, clip.meta.category.clone(), clip.fps, columns)?;
        }
        Ok(builder.finish())
    }

    /// A table of the features the database stores (`MotionDb::feature_columns`).
    pub fn from_stored(stored: Vec<StoredFeatures>) -> Result<Self, SearchError> {
        let mut builder = FeatureTableBuilder::default();
        for clip in stored {
            builder.push(clip.clip_id, clip.category, clip.fps, &clip.columns)?;
        }
        Ok(builder.finish())
    }

    /// Opens a table whose columns are in a file: for each dimension in order,
    /// `frame_count + COLUMN_PAD_FRAMES` little-endian `f32` (the clips' frames, then zeros).
    /// `clips` must cover the frame axis in order without gaps.
    pub fn from_column_file(path: &Path, clips: Vec<ClipRange>) -> Result<Self, SearchError> {
        let frame_count = check_clip_ranges(&clips)?;
        let stride = frame_count + COLUMN_PAD_FRAMES;
        let file = std::fs::File::open(path).map_err(|source| SearchError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let len_bytes = file
            .metadata()
            .map_err(|source| SearchError::Io {
                path: path.to_path_buf(),
                source,
            })?
            .len();
        let expected_bytes = (FEATURE_DIMS * stride * 4) as u64;
        if len_bytes != expected_bytes {
            return Err(SearchError::ColumnFileSize {
                path: path.to_path_buf(),
                expected_bytes,
                actual_bytes: len_bytes,
            });
        }
        let mut table = Self {
            store: FrameStore::File {
                file,
                path: path.to_path_buf(),
            },
            stride,
            frame_count,
            clips,
            ranges: [[0.0; 2]; FEATURE_DIMS],
            max_normal_norm: 0.0,
        };
        (table.ranges, table.max_normal_norm) = table.scan_ranges()?;
        Ok(table)
    }

    /// Writes a column file for [`FeatureTable::from_column_file`]: `fill(dim, column)` fills the
    /// `frame_count` values of one dimension at a time (the pad is written here).
    pub fn write_column_file(
        path: &Path,
        frame_count: usize,
        mut fill: impl FnMut(usize, &mut [f32]),
    ) -> Result<(), SearchError> {
        use std::io::Write as _;
        let io = |source| SearchError::Io {
            path: path.to_path_buf(),
            source,
        };
        let mut out = std::io::BufWriter::new(std::fs::File::create(path).map_err(io)?);
        let mut column = vec![0.0f32; frame_count + COLUMN_PAD_FRAMES];
        for dim in 0..FEATURE_DIMS {
            fill(dim, &mut column[..frame_count]);
            column[frame_count..].fill(0.0);
            let bytes: Vec<u8> = column.iter().flat_map(|v| v.to_le_bytes()).collect();
            out.write_all(&bytes).map_err(io)?;
        }
        out.flush().map_err(io)
    }

    /// The clips, in frame-axis order.
    pub fn clips(&self) -> &[ClipRange] {
        &self.clips
    }

    /// Total frames of all clips.
    pub fn frame_count(&self) -> usize {
        self.frame_count
    }

    /// Dimension `dim` over all frames, for tables in memory (`None` for a column file).
    pub fn column(&self, dim: usize) -> Option<&[f32]> {
        match &self.store {
            FrameStore::Memory(data) if dim < FEATURE_DIMS => {
                Some(&data[dim * self.stride..dim * self.stride + self.frame_count])
            }
            _ => None,
        }
    }

    /// Index into [`FeatureTable::clips`] of a clip.
    pub fn clip_index(&self, clip_id: ClipId) -> Option<usize> {
        self.clips.iter().position(|c| c.clip_id == clip_id)
    }

    /// Smallest and largest value of each feature dimension.
    pub(crate) fn ranges(&self) -> &[[f32; 2]; FEATURE_DIMS] {
        &self.ranges
    }

    /// Largest length of a torso normal over all frames.
    pub(crate) fn max_normal_norm(&self) -> f32 {
        self.max_normal_norm
    }

    /// The features of one frame of a clip.
    pub fn frame_features(
        &self,
        clip_id: ClipId,
        frame: u32,
    ) -> Result<PostureFeatures, SearchError> {
        let index = self
            .clip_index(clip_id)
            .ok_or(SearchError::NoSuchClip(clip_id))?;
        let clip = &self.clips[index];
        if frame >= clip.frame_count {
            return Err(SearchError::FrameOutOfRange {
                clip_id,
                frame,
                frame_count: clip.frame_count,
            });
        }
        let mut scratch = Vec::new();
        let columns = self.clip_columns(index, &mut scratch)?;
        let mut values = [0.0; FEATURE_DIMS];
        for (value, column) in values.iter_mut().zip(columns) {
            *value = column[frame as usize];
        }
        Ok(PostureFeatures::from_array(&values))
    }

    /// The columns of clip `index` (borrowed from memory, or read into `scratch` from the file),
    /// each its `frame_count` frames followed by [`COLUMN_PAD_FRAMES`] more values.
    pub(crate) fn clip_columns<'a>(
        &'a self,
        index: usize,
        scratch: &'a mut Vec<f32>,
    ) -> Result<ClipColumns<'a>, SearchError> {
        let len = self.clips[index].frame_count as usize + COLUMN_PAD_FRAMES;
        self.frame_columns(index, 0..len, scratch)
    }

    /// Frames `frames` (clip frame numbers, up to [`COLUMN_PAD_FRAMES`] past the clip's end) of
    /// clip `index`, one slice per dimension, borrowed from memory or read into `scratch`.
    pub(crate) fn frame_columns<'a>(
        &'a self,
        index: usize,
        frames: std::ops::Range<usize>,
        scratch: &'a mut Vec<f32>,
    ) -> Result<ClipColumns<'a>, SearchError> {
        let clip = &self.clips[index];
        debug_assert!(frames.end <= clip.frame_count as usize + COLUMN_PAD_FRAMES);
        let first = clip.first_frame as usize + frames.start;
        let len = frames.len();
        match &self.store {
            FrameStore::Memory(data) => Ok(std::array::from_fn(|d| {
                &data[d * self.stride + first..d * self.stride + first + len]
            })),
            FrameStore::File { file, path } => {
                scratch.clear();
                scratch.resize(FEATURE_DIMS * len, 0.0);
                for (d, column) in scratch.chunks_exact_mut(len.max(1)).enumerate() {
                    let offset = ((d * self.stride + first) * 4) as u64;
                    file.read_exact_at(bytemuck::cast_slice_mut(column), offset)
                        .map_err(|source| SearchError::Io {
                            path: path.clone(),
                            source,
                        })?;
                    for v in column.iter_mut() {
                        *v = f32::from_bits(u32::from_le(v.to_bits()));
                    }
                }
                let scratch: &'a [f32] = scratch;
                Ok(std::array::from_fn(|d| &scratch[d * len..(d + 1) * len]))
            }
        }
    }

    /// The ranges of the dimensions and the largest normal length.
    fn scan_ranges(&self) -> Result<([[f32; 2]; FEATURE_DIMS], f32), SearchError> {
        let mut ranges = [[f32::INFINITY, f32::NEG_INFINITY]; FEATURE_DIMS];
        let mut max_normal_norm = 0.0f32;
        let mut scratch = Vec::new();
        for index in 0..self.clips.len() {
            let n = self.clips[index].frame_count as usize;
            let columns = self.clip_columns(index, &mut scratch)?;
            max_normal_norm = max_normal_norm.max(largest_normal_norm(&columns, n));
            for (range, column) in ranges.iter_mut().zip(columns) {
                for &v in &column[..n] {
                    if !v.is_finite() {
                        return Err(SearchError::NonFiniteFeature {
                            clip_id: self.clips[index].clip_id,
                        });
                    }
                    range[0] = range[0].min(v);
                    range[1] = range[1].max(v);
                }
            }
        }
        Ok((ranges, max_normal_norm))
    }
}

/// The largest length of a torso normal over the first `frames` frames of columns.
fn largest_normal_norm(columns: &[&[f32]], frames: usize) -> f32 {
    let mut largest = 0.0f32;
    for slot in VECTOR_COUNT..VECTOR_COUNT + NORMAL_COUNT {
        let (x, y, z) = (
            columns[3 * slot],
            columns[3 * slot + 1],
            columns[3 * slot + 2],
        );
        for f in 0..frames {
            largest = largest.max((x[f] * x[f] + y[f] * y[f] + z[f] * z[f]).sqrt());
        }
    }
    // Rounding of the square root above.
    largest * (1.0 + 4.0 * f32::EPSILON)
}

/// Checks that clip ranges tile the frame axis in order; returns the total frame count.
fn check_clip_ranges(clips: &[ClipRange]) -> Result<usize, SearchError> {
    let mut next = 0usize;
    for clip in clips {
        if clip.first_frame as usize != next || clip.frame_count == 0 {
            return Err(SearchError::BadClipRange {
                clip_id: clip.clip_id,
                expected_first_frame: next as u64,
            });
        }
        next = clip.frames().end;
    }
    if u32::try_from(next).is_err() {
        return Err(SearchError::TooManyFrames(next as u64));
    }
    Ok(next)
}

/// Builds an in-memory [`FeatureTable`] clip by clip.
#[derive(Default)]
pub struct FeatureTableBuilder {
    columns: Vec<Vec<f32>>,
    clips: Vec<ClipRange>,
    frame_count: usize,
}

impl FeatureTableBuilder {
    /// Appends a clip given its per-frame features dimension-major
    /// (`columns[dim * frame_count + frame]`, `FEATURE_DIMS` dimensions).
    pub fn push(
        &mut self,
        clip_id: ClipId,
        category: Category,
        fps: f32,
        columns: &[f32],
    ) -> Result<(), SearchError> {
        if self.columns.is_empty() {
            self.columns = vec![Vec::new(); FEATURE_DIMS];
        }
        let frame_count = columns.len() / FEATURE_DIMS;
        if frame_count == 0 || columns.len() != frame_count * FEATURE_DIMS {
            return Err(SearchError::FeatureCount {
                clip_id,
                actual: columns.len(),
            });
        }
        if let Some(frame) = (0..frame_count)
            .find(|&f| (0..FEATURE_DIMS).any(|d| !columns[d * frame_count + f].is_finite()))
        {
            return Err(SearchError::NonFiniteFeatureAt {
                clip_id,
                frame: frame as u32,
            });
        }
        let total = self.frame_count + frame_count;
        if u32::try_from(total).is_err() {
            return Err(SearchError::TooManyFrames(total as u64));
        }
        // Fits: it is below `total`.
        let first_frame = self.frame_count as u32;
        for (d, column) in self.columns.iter_mut().enumerate() {
            column.extend_from_slice(&columns[d * frame_count..(d + 1) * frame_count]);
        }
        self.clips.push(ClipRange {
            clip_id,
            category,
            first_frame,
            frame_count: frame_count as u32,
            fps,
        });
        self.frame_count = total;
        Ok(())
    }

    /// The table.
    pub fn finish(self) -> FeatureTable {
        let stride = self.frame_count + COLUMN_PAD_FRAMES;
        let mut data = HugeBuffer::zeroed(FEATURE_DIMS * stride);
        let mut ranges = [[0.0f32; 2]; FEATURE_DIMS];
        for (d, column) in self.columns.iter().enumerate() {
            data[d * stride..d * stride + column.len()].copy_from_slice(column);
            let (lo, hi) = column
                .iter()
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
                    (lo.min(v), hi.max(v))
                });
            ranges[d] = if column.is_empty() {
                [0.0, 0.0]
            } else {
                [lo, hi]
            };
        }
        let columns: Vec<&[f32]> = self.columns.iter().map(Vec::as_slice).collect();
        let max_normal_norm = if columns.is_empty() {
            0.0
        } else {
            largest_normal_norm(&columns, self.frame_count)
        };
        FeatureTable {
            store: FrameStore::Memory(data),
            stride,
            frame_count: self.frame_count,
            clips: self.clips,
            ranges,
            max_normal_norm,
        }
    }
}
