//! A composition: a floor path and loaded clips placed on a timeline — what [`Baker`](super::Baker)
//! turns into one dance. Editors change a [`Project`](super::project::Project), which refers to
//! clips without holding them, and build a composition from it to bake.
//!
//! ## Timeline, gaps and overlaps
//! Times are snapped to whole frames of the 30 fps archive rate. Clips are kept sorted by start
//! time. Between two neighbouring clips A (ending at `end_A`) and B (starting at `start_B`) lies a
//! *seam* whose blend window is `[min(end_A, start_B), max(end_A, start_B))`, so the blend duration
//! is `|start_B − end_A|` (paper: "the gap between two motion clips in the timing editor determines
//! the blending duration"):
//! - **gap** (`start_B > end_A`): over the gap A plays on past its out point and B runs in before
//!   its in point — using the source frames the trim cut away where they exist, holding A's last
//!   and B's first frame where they do not — and the two are cross-faded.
//! - **overlap** (`start_B < end_A`): both clips play their own frames over the overlap and are
//!   cross-faded; nothing is extended.
//! - **zero gap** (`start_B = end_A`): a cut. Joint rotations switch from A's last frame to B's
//!   first; the root is still aligned, so the dancer does not jump.
//!
//! In every case B's root is aligned (floor position and yaw) to A's at the window's start, and
//! the alignment is released with the same ease-in/out over the window, or over
//! [`SETTLE_S`](super::bake::SETTLE_S) for windows shorter than that. A clip must keep some of
//! its body: the windows into and out of it may not overlap (an error names the clip).

use std::sync::Arc;

use glam::Vec2;
use serde::{Deserialize, Serialize};

use super::path::{FloorPath, PathError};
use crate::db::ClipId;
use crate::motion::{ARCHIVE_FPS, Clip};

/// A clip as stored in the motion database: its id and the hash of its content, so a project
/// can tell when the clip behind an id has changed or gone.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ClipRef {
    /// Database clip id.
    pub clip_id: ClipId,
    /// Content hash of the clip as the database reports it (hex).
    pub content_hash: String,
}

/// Which part of a source clip plays, in source seconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Trim {
    /// First played source time, seconds (0 = the clip's start).
    pub in_s: f32,
    /// End of the played part, seconds; `None` = the clip's end.
    pub out_s: Option<f32>,
}

/// One clip on the timeline.
#[derive(Clone, Debug)]
pub struct PlacedClip {
    /// Where the clip comes from; identifies its content (analyses are cached by it).
    pub clip_ref: ClipRef,
    /// The clip itself (30 fps), shared between undo steps.
    pub clip: Arc<Clip>,
    /// Timeline time of the clip's in point, seconds.
    pub start_s: f32,
    /// The played part of the clip.
    pub trim: Trim,
}

impl PartialEq for PlacedClip {
    /// Same clip reference, timing and trim (the clip content is identified by its reference).
    fn eq(&self, other: &Self) -> bool {
        self.clip_ref == other.clip_ref && self.start_s == other.start_s && self.trim == other.trim
    }
}

impl PlacedClip {
    /// A clip placed at `start_s`, untrimmed.
    pub fn new(clip_ref: ClipRef, clip: Arc<Clip>, start_s: f32) -> Self {
        Self {
            clip_ref,
            clip,
            start_s,
            trim: Trim::default(),
        }
    }

    /// Timeline frame of the in point.
    pub fn start_frame(&self) -> i64 {
        frame_of_s(self.start_s)
    }

    /// The played source frames, `in..out` (possibly empty if the trim is).
    pub fn source_frames(&self) -> std::ops::Range<usize> {
        let count = self.clip.frame_count() as i64;
        let in_frame = frame_of_s(self.trim.in_s).clamp(0, count);
        let out_frame = self
            .trim
            .out_s
            .map_or(count, frame_of_s)
            .clamp(in_frame, count);
        in_frame as usize..out_frame as usize
    }

    /// Timeline frame one past the last played frame.
    pub fn end_frame(&self) -> i64 {
        self.start_frame() + self.source_frames().len() as i64
    }

    /// Timeline time one past the last played frame, seconds.
    pub fn end_s(&self) -> f32 {
        self.end_frame() as f32 / ARCHIVE_FPS
    }

    /// Played duration, seconds.
    pub fn duration_s(&self) -> f32 {
        self.source_frames().len() as f32 / ARCHIVE_FPS
    }
}

/// The timeline frame nearest to a time (30 fps).
pub fn frame_of_s(time_s: f32) -> i64 {
    let frame = (time_s * ARCHIVE_FPS).round();
    if frame.is_finite() { frame as i64 } else { 0 }
}

/// How two neighbouring clips meet.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SeamKind {
    /// Space between them: extended and cross-faded over the gap.
    Gap,
    /// Back to back: a cut with the root aligned.
    Cut,
    /// The second starts before the first ends: cross-faded over the overlap.
    Overlap,
}

/// The seam between clip `after - 1` and clip `after` (indices in timeline order).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Seam {
    /// Index of the second clip.
    pub after: usize,
    pub kind: SeamKind,
    /// First timeline frame of the blend window.
    pub window_start_frame: i64,
    /// Timeline frame one past the window (equal to the start for a cut).
    pub window_end_frame: i64,
}

impl Seam {
    /// Blend duration, seconds.
    pub fn blend_duration_s(&self) -> f32 {
        (self.window_end_frame - self.window_start_frame) as f32 / ARCHIVE_FPS
    }
}

/// Why a composition cannot be baked or edited.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ComposeError {
    #[error("the composition has no clips")]
    NoClips,
    #[error("clip {index} does not exist (the composition has {count})")]
    NoSuchClip { index: usize, count: usize },
    #[error("clip {index} ({name}) is at {fps} fps; compositions need {ARCHIVE_FPS} fps clips")]
    FrameRate {
        index: usize,
        name: String,
        fps: f32,
    },
    #[error("clip {index} ({name}): the trim leaves no frames")]
    EmptyTrim { index: usize, name: String },
    #[error(
        "clip {index} ({name}): the blends into and out of it overlap; move its neighbours apart or shorten the overlaps"
    )]
    BlendsCollide { index: usize, name: String },
    #[error("clip {index} ({name}): a start time or trim is not finite")]
    NonFiniteTime { index: usize, name: String },
    #[error("clip {index} ({name}) is not loaded")]
    ClipNotLoaded { index: usize, name: String },
    #[error(transparent)]
    Path(#[from] PathError),
}

/// Clips on a timeline along a floor path. Cloning is cheap (clips are shared).
#[derive(Clone, Debug, PartialEq)]
pub struct Composition {
    /// Display name (also the baked clip's name).
    pub name: String,
    path: FloorPath,
    clips: Vec<PlacedClip>,
}

impl Composition {
    /// An empty composition on a path.
    pub fn new(name: impl Into<String>, path: FloorPath) -> Self {
        Self {
            name: name.into(),
            path,
            clips: Vec::new(),
        }
    }

    /// The drawn path.
    pub fn path(&self) -> &FloorPath {
        &self.path
    }

    /// Replaces the path (a redrawn curve).
    pub fn set_path(&mut self, path: FloorPath) {
        self.path = path;
    }

    /// Moves one control point of the path; returns the arc length from which the path changed.
    pub fn set_control_point(&mut self, index: usize, position_m: Vec2) -> Result<f32, PathError> {
        self.path.set_control_point(index, position_m)
    }

    /// The clips in timeline order.
    pub fn clips(&self) -> &[PlacedClip] {
        &self.clips
    }

    /// Adds a clip; returns its index in timeline order.
    pub fn add_clip(&mut self, clip: PlacedClip) -> usize {
        let index = self.clips.partition_point(|c| c.start_s <= clip.start_s);
        self.clips.insert(index, clip);
        index
    }

    /// Removes and returns a clip.
    pub fn remove_clip(&mut self, index: usize) -> Result<PlacedClip, ComposeError> {
        self.check_index(index)?;
        Ok(self.clips.remove(index))
    }

    /// Moves a clip to a new start time; returns its new index (clips stay in timeline order).
    pub fn set_start(&mut self, index: usize, start_s: f32) -> Result<usize, ComposeError> {
        let mut clip = self.remove_clip(index)?;
        clip.start_s = start_s;
        Ok(self.add_clip(clip))
    }

    /// Changes a clip's trim.
    pub fn set_trim(&mut self, index: usize, trim: Trim) -> Result<(), ComposeError> {
        self.check_index(index)?;
        self.clips[index].trim = trim;
        Ok(())
    }

    fn check_index(&self, index: usize) -> Result<(), ComposeError> {
        if index < self.clips.len() {
            Ok(())
        } else {
            Err(ComposeError::NoSuchClip {
                index,
                count: self.clips.len(),
            })
        }
    }

    /// Timeline frame of the first output frame (the first clip's start), if any clip.
    pub fn first_frame(&self) -> Option<i64> {
        self.clips.first().map(PlacedClip::start_frame)
    }

    /// Timeline frame one past the last output frame.
    pub fn end_frame(&self) -> Option<i64> {
        self.clips.iter().map(PlacedClip::end_frame).max()
    }

    /// Duration of the composed dance, seconds.
    pub fn duration_s(&self) -> f32 {
        match (self.first_frame(), self.end_frame()) {
            (Some(first), Some(end)) => (end - first) as f32 / ARCHIVE_FPS,
            _ => 0.0,
        }
    }

    /// The seams between neighbouring clips, in timeline order.
    pub fn seams(&self) -> Vec<Seam> {
        self.clips
            .windows(2)
            .enumerate()
            .map(|(k, pair)| {
                let end_a = pair[0].end_frame();
                let start_b = pair[1].start_frame();
                Seam {
                    after: k + 1,
                    kind: match start_b.cmp(&end_a) {
                        std::cmp::Ordering::Greater => SeamKind::Gap,
                        std::cmp::Ordering::Equal => SeamKind::Cut,
                        std::cmp::Ordering::Less => SeamKind::Overlap,
                    },
                    window_start_frame: end_a.min(start_b),
                    window_end_frame: end_a.max(start_b),
                }
            })
            .collect()
    }

    /// Checks that the composition can be baked: clips at 30 fps, non-empty trims, and every
    /// clip keeping part of its body outside the blends around it.
    pub fn validate(&self) -> Result<(), ComposeError> {
        if self.clips.is_empty() {
            return Err(ComposeError::NoClips);
        }
        let name = |index: usize| self.clips[index].clip.meta.name.clone();
        for (index, placed) in self.clips.iter().enumerate() {
            let finite = placed.start_s.is_finite()
                && placed.trim.in_s.is_finite()
                && placed.trim.out_s.is_none_or(f32::is_finite);
            if !finite {
                return Err(ComposeError::NonFiniteTime {
                    index,
                    name: name(index),
                });
            }
            if (placed.clip.fps - ARCHIVE_FPS).abs() > 1e-3 {
                return Err(ComposeError::FrameRate {
                    index,
                    name: name(index),
                    fps: placed.clip.fps,
                });
            }
            if placed.source_frames().is_empty() {
                return Err(ComposeError::EmptyTrim {
                    index,
                    name: name(index),
                });
            }
        }
        let seams = self.seams();
        for (index, placed) in self.clips.iter().enumerate() {
            // The body of clip `index` runs from the end of the window before it to the start
            // of the window after it; it needs at least one frame.
            let std::ops::Range {
                start: body_start,
                end: body_end,
            } = body_frames(placed, index, &seams);
            let inside = body_start >= placed.start_frame() && body_end <= placed.end_frame();
            if body_end <= body_start || !inside {
                return Err(ComposeError::BlendsCollide {
                    index,
                    name: name(index),
                });
            }
        }
        Ok(())
    }
}

/// Timeline frames of clip `index`'s body: from the end of the blend window before it to the
/// start of the window after it (`seams` as [`Composition::seams`] returns them). Empty or
/// reversed when the blends collide.
pub(crate) fn body_frames(
    placed: &PlacedClip,
    index: usize,
    seams: &[Seam],
) -> std::ops::Range<i64> {
    let start = match index.checked_sub(1) {
        Some(before) => seams[before].window_end_frame,
        None => placed.start_frame(),
    };
    let end = seams
        .get(index)
        .map_or(placed.end_frame(), |s| s.window_start_frame);
    start..end
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::PathParams;
    use crate::synth::test_clips::clip_along_track;

    fn composition() -> Composition {
        let path =
            FloorPath::fit(&[Vec2::ZERO, Vec2::new(0.0, 10.0)], &PathParams::default()).unwrap();
        Composition::new("test", path)
    }

    fn placed(clip_id: i64, seconds: f32, start_s: f32) -> PlacedClip {
        let clip = Arc::new(clip_along_track(seconds, |_| Vec2::ZERO, |_| 0.0));
        PlacedClip::new(
            ClipRef {
                clip_id: ClipId(clip_id),
                content_hash: format!("{clip_id:x}"),
            },
            clip,
            start_s,
        )
    }

    #[test]
    fn seams_classify_gaps_cuts_and_overlaps() {
        let mut c = composition();
        assert_eq!(c.validate(), Err(ComposeError::NoClips));
        c.add_clip(placed(1, 2.0, 0.0));
        c.add_clip(placed(3, 2.0, 4.5)); // cut after clip 2 (which ends at 4.5)
        c.add_clip(placed(2, 2.0, 2.5)); // gap of 0.5 s after clip 1
        c.add_clip(placed(4, 2.0, 6.3)); // overlap of 0.2 s
        let ids: Vec<i64> = c.clips().iter().map(|p| p.clip_ref.clip_id.0).collect();
        assert_eq!(ids, [1, 2, 3, 4]);
        let kinds: Vec<SeamKind> = c.seams().iter().map(|s| s.kind).collect();
        assert_eq!(kinds, [SeamKind::Gap, SeamKind::Cut, SeamKind::Overlap]);
        let durations: Vec<f32> = c.seams().iter().map(Seam::blend_duration_s).collect();
        assert!((durations[0] - 0.5).abs() < 1e-6 && durations[1] == 0.0);
        assert!((durations[2] - 0.2).abs() < 1e-6);
        c.validate().unwrap();
        assert!((c.duration_s() - 8.3).abs() < 1e-6);

        // Dragging clip 4 back over clip 3 so its overlap eats clip 3's body.
        let moved = c.set_start(3, 2.6).unwrap();
        assert_eq!(moved, 2);
        assert!(matches!(
            c.validate(),
            Err(ComposeError::BlendsCollide { .. })
        ));
        c.set_start(moved, 6.3).unwrap();
        c.validate().unwrap();
        c.set_trim(
            0,
            Trim {
                in_s: 1.0,
                out_s: Some(1.0),
            },
        )
        .unwrap();
        assert!(matches!(
            c.validate(),
            Err(ComposeError::EmptyTrim { index: 0, .. })
        ));
        assert_eq!(
            c.remove_clip(9).unwrap_err(),
            ComposeError::NoSuchClip { index: 9, count: 4 }
        );
    }
}
