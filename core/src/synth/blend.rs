//! Blending across seams: the ease-in/out weight, per-joint slerp, and the per-frame plan of which
//! source frames each output frame mixes.

use glam::Quat;

use super::composition::{ComposeError, Composition};

/// Ease-in/out weight (smoothstep): 0 at 0, 1 at 1, zero slope at both ends, so a blend starts
/// and stops without a velocity kink.
#[inline]
pub fn ease_in_out(x: f32) -> f32 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// Blends two poses joint by joint: `out[j] = slerp(from[j], to[j], weight)` (shortest arc).
pub fn blend_poses(from: &[Quat], to: &[Quat], weight: f32, out: &mut [Quat]) {
    debug_assert!(from.len() == to.len() && to.len() == out.len());
    for ((o, &a), &b) in out.iter_mut().zip(from).zip(to) {
        *o = a.slerp(b, weight);
    }
}

/// One frame of one placed clip.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameSource {
    /// Index of the clip in the composition's timeline order.
    pub clip_index: u32,
    /// Frame of that clip's source (outside its trim inside blend windows).
    pub source_frame: u32,
}

/// What one output frame is made of: `from` blended towards `to` by `weight` (0 = all `from`;
/// outside blend windows `to == from` and `weight == 0`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameMix {
    pub from: FrameSource,
    pub to: FrameSource,
    pub weight: f32,
}

impl FrameMix {
    /// Whether this frame blends two clips.
    pub fn is_blend(&self) -> bool {
        self.from.clip_index != self.to.clip_index
    }

    /// The clip that dominates the frame.
    pub fn dominant(&self) -> FrameSource {
        if self.weight < 0.5 {
            self.from
        } else {
            self.to
        }
    }
}

/// The composition laid out frame by frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Timeline {
    /// Timeline frame of output frame 0.
    pub first_frame: i64,
    /// One entry per output frame.
    pub mixes: Vec<FrameMix>,
}

impl Timeline {
    /// Lays a composition out (validating it first).
    pub fn new(composition: &Composition) -> Result<Self, ComposeError> {
        composition.validate()?;
        let clips = composition.clips();
        let seams = composition.seams();
        let first_frame = clips[0].start_frame();
        let end_frame = composition.end_frame().unwrap_or(first_frame);
        let source = |index: usize, t: i64| {
            let placed = &clips[index];
            let frame = placed.source_frames().start as i64 + (t - placed.start_frame());
            FrameSource {
                clip_index: index as u32,
                source_frame: frame.clamp(0, placed.clip.frame_count() as i64 - 1) as u32,
            }
        };
        let mut mixes = Vec::with_capacity((end_frame - first_frame).max(0) as usize);
        for (index, placed) in clips.iter().enumerate() {
            if index > 0 {
                let seam = &seams[index - 1];
                let frames = (seam.window_end_frame - seam.window_start_frame) as f32;
                for t in seam.window_start_frame..seam.window_end_frame {
                    mixes.push(FrameMix {
                        from: source(index - 1, t),
                        to: source(index, t),
                        weight: ease_in_out(((t - seam.window_start_frame) as f32 + 0.5) / frames),
                    });
                }
            }
            for t in super::composition::body_frames(placed, index, &seams) {
                let here = source(index, t);
                mixes.push(FrameMix {
                    from: here,
                    to: here,
                    weight: 0.0,
                });
            }
        }
        debug_assert_eq!(mixes.len() as i64, end_frame - first_frame);
        Ok(Self { first_frame, mixes })
    }

    /// Number of output frames.
    pub fn frame_count(&self) -> usize {
        self.mixes.len()
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use glam::Vec2;

    use super::*;
    use crate::synth::test_clips::clip_along_track;
    use crate::synth::{ClipRef, FloorPath, PathParams, PlacedClip, Trim};

    #[test]
    fn gaps_extend_overlaps_mix_and_cuts_switch() {
        let path = FloorPath::fit(&[Vec2::ZERO], &PathParams::default()).unwrap();
        let mut c = Composition::new("t", path);
        let clip = Arc::new(clip_along_track(2.0, |_| Vec2::ZERO, |_| 0.0));
        let r = |clip_id| ClipRef {
            clip_id: crate::db::ClipId(clip_id),
            content_hash: String::new(),
        };
        let mut first = PlacedClip::new(r(1), clip.clone(), 0.0);
        first.trim = Trim {
            in_s: 0.0,
            out_s: Some(1.0),
        };
        c.add_clip(first); // frames 0..30, source 0..30 (60 frames exist)
        c.add_clip(PlacedClip::new(r(2), clip.clone(), 1.5)); // gap 30..45
        c.add_clip(PlacedClip::new(r(3), clip.clone(), 3.5)); // cut at 105
        c.add_clip(PlacedClip::new(r(4), clip, 5.0)); // overlap 150..165
        let timeline = Timeline::new(&c).unwrap();
        assert_eq!(timeline.frame_count(), 210);
        let m = &timeline.mixes;
        // In the gap the first clip plays on past its trim (source 30..45) and the second holds
        // its first frame.
        assert_eq!(m[30].from.source_frame, 30);
        assert_eq!(m[44].from.source_frame, 44);
        assert_eq!(m[30].to.source_frame, 0);
        assert!(m[30].weight < 0.02 && m[44].weight > 0.98 && m[37].weight == 0.5);
        assert!(!m[29].is_blend() && m[30].is_blend() && !m[45].is_blend());
        // The cut: frame 104 is clip 2's last, 105 clip 3's first.
        assert_eq!((m[104].from.clip_index, m[104].from.source_frame), (1, 59));
        assert_eq!((m[105].from.clip_index, m[105].from.source_frame), (2, 0));
        // The overlap mixes real frames of both.
        assert_eq!(m[150].from.source_frame, 45);
        assert_eq!(m[150].to.source_frame, 0);
        assert_eq!((m[209].from.clip_index, m[209].from.source_frame), (3, 59));
        for w in m.windows(2) {
            if w[0].is_blend() && w[1].is_blend() {
                assert!(w[1].weight >= w[0].weight);
            }
        }
    }
}
