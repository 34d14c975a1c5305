//! Baking a [`Composition`] into one continuous 30 fps motion ([`Bake`]), incrementally.
//!
//! - [`placement`]: how each clip's root is laid onto the drawn path and aligned to the previous
//!   clip at a seam.
//! - [`cache`]: what [`Baker`] keeps between bakes (clip bodies, seam blends).
//! - [`invalidate`]: which output frames an edit forces recomputing (the last bake's head is kept by
//!   output index, its tail by timeline frame).
//! - [`composite`]: the per-frame composition of roots, rotations and planted feet.
//!
//! ## Seams
//! See [`composition`](super::composition) for gaps, cuts and overlaps. At each window start the
//! next clip's root is aligned to the previous clip's (floor position and yaw) and the alignment
//! released with an ease over the window (at least [`SETTLE_S`]); joint rotations are slerped with
//! the window's ease-in/out weight. Feet planted in the dominant clip are pinned with two-bone IK
//! over the whole dance ([`foot_contact::pin_feet`]), so neither blends nor path bending skate.

mod cache;
mod composite;
mod invalidate;
mod placement;

use std::collections::HashMap;
use std::sync::Arc;

use glam::{Quat, Vec3};
use rayon::prelude::*;

use super::blend::{FrameMix, Timeline};
use super::composition::{ClipRef, ComposeError, Composition, PlacedClip};
use super::foot_contact::{self, ContactParams, FootPin, FootPlanting, PinReport, PinState};
use super::path::FloorPath;
use super::travel::ClipTravel;
use crate::motion::{ARCHIVE_FPS, Clip, ClipMeta};
use crate::skeleton::{JOINT_COUNT, Skeleton};
use cache::{BlendedFrame, ClipBodies, SeamKey};
use composite::{FrameContext, compose_dirty_frames};
use invalidate::reusable;
use placement::{Placement, place_clips};

/// Shortest time over which a seam's root alignment is released, seconds (used by cuts and short
/// blends; longer blends release over their window).
pub const SETTLE_S: f32 = 0.5;

/// What baking needs to know about one source clip, computed once per clip.
#[derive(Clone, Debug, PartialEq)]
pub struct ClipAnalysis {
    /// Travel, sway and facing per frame.
    pub travel: ClipTravel,
    /// Foot contacts per frame, `[left, right]`.
    pub contacts: Vec<[bool; 2]>,
}

impl ClipAnalysis {
    /// Analyses a clip.
    pub fn new(clip: &Clip, path: &FloorPath) -> Self {
        Self {
            travel: ClipTravel::analyse(clip, path.params()),
            contacts: foot_contact::detect(clip, &ContactParams::default()),
        }
    }
}

/// The baked dance.
#[derive(Clone, Debug, PartialEq)]
pub struct Bake {
    /// The composed motion at 30 fps on the first clip's skeleton.
    pub clip: Clip,
    /// Timeline frame of output frame 0.
    pub first_frame: i64,
    /// Arc position along the drawn path per frame, metres.
    pub path_arc_m: Vec<f32>,
    /// Which source frames each output frame mixes.
    pub mixes: Vec<FrameMix>,
    /// Planted feet per frame, `[left, right]`.
    pub contacts: Vec<[bool; 2]>,
    /// What foot planting did per frame, `[left, right]`.
    pub pins: Vec<[FootPin; 2]>,
    /// Each foot's pin after every frame, so an incremental bake resumes planting mid-dance.
    pin_states: Vec<[PinState; 2]>,
}

impl Bake {
    /// Bakes a composition from scratch.
    pub fn new(composition: &Composition) -> Result<Self, ComposeError> {
        Baker::default().bake(composition).cloned()
    }

    /// Timeline time of output frame 0, seconds.
    pub fn start_s(&self) -> f32 {
        self.first_frame as f32 / ARCHIVE_FPS
    }

    /// Counts of pinned and unreached foot-frames.
    pub fn pin_report(&self) -> PinReport {
        PinReport::count(&self.pins)
    }
}

/// Incremental baker: caches clip analyses and the last bake.
#[derive(Debug, Default)]
pub struct Baker {
    analyses: HashMap<ClipRef, Arc<ClipAnalysis>>,
    /// Each clip's body frames on `bodies_skeleton`.
    bodies: HashMap<ClipRef, Arc<ClipBodies>>,
    /// The output skeleton the body frames (and seam blends) were measured on.
    bodies_skeleton: Option<Skeleton>,
    /// The blended frames of the last bake's seams.
    seams: HashMap<SeamKey, Arc<[BlendedFrame]>>,
    planting: FootPlanting,
    last: Option<Baked>,
}

/// The last bake with what it was baked from.
#[derive(Debug)]
struct Baked {
    bake: Bake,
    composition: Composition,
    placements: Vec<Placement>,
    /// The output frames this bake computed (the others were reused).
    recomposed: std::ops::Range<usize>,
}

impl Baker {
    /// A baker with empty caches.
    pub fn new() -> Self {
        Self::default()
    }

    /// A baker that plants feet or not (for measuring what planting does).
    pub fn with_planting(planting: FootPlanting) -> Self {
        Self {
            planting,
            ..Self::default()
        }
    }

    /// The analyses of a composition's clips in timeline order, computing (in parallel) and
    /// caching those not seen before.
    pub fn analyses(&mut self, composition: &Composition) -> Vec<Arc<ClipAnalysis>> {
        let clips = composition.clips();
        let mut missing: Vec<&PlacedClip> = clips
            .iter()
            .filter(|p| !self.analyses.contains_key(&p.clip_ref))
            .collect();
        missing.dedup_by(|a, b| a.clip_ref == b.clip_ref);
        let fresh: Vec<(ClipRef, Arc<ClipAnalysis>)> = missing
            .par_iter()
            .map(|p| {
                let analysis = ClipAnalysis::new(&p.clip, composition.path());
                (p.clip_ref.clone(), Arc::new(analysis))
            })
            .collect();
        self.analyses.extend(fresh);
        clips
            .iter()
            .filter_map(|p| self.analyses.get(&p.clip_ref).cloned())
            .collect()
    }

    /// The last successful bake.
    pub fn last(&self) -> Option<&Bake> {
        self.last.as_ref().map(|b| &b.bake)
    }

    /// The output frames the last bake computed (the others it reused from the bake before).
    pub fn recomposed_frames(&self) -> std::ops::Range<usize> {
        self.last.as_ref().map_or(0..0, |b| b.recomposed.clone())
    }

    /// Drops the cached bake (clip analyses stay), so the next call recomputes every frame.
    pub fn forget_bake(&mut self) {
        self.last = None;
    }

    /// Bakes a composition, reusing what the last bake computed where the composition is the same.
    pub fn bake(&mut self, composition: &Composition) -> Result<&Bake, ComposeError> {
        // The whole bake is handed to the thread pool once, so its parallel steps start on a pool
        // thread rather than each waking one from the caller's (a round trip each, which a busy
        // machine makes long).
        let baked = rayon::scope(|_| self.bake_in_pool(composition))?;
        Ok(&self.last.insert(baked).bake)
    }

    /// [`Self::bake`] on the calling thread (taking the last bake to reuse).
    fn bake_in_pool(&mut self, composition: &Composition) -> Result<Baked, ComposeError> {
        let timeline = Timeline::new(composition)?;
        let clips = composition.clips();
        let analyses = self.analyses(composition);
        let skeleton = clips[0].clip.skeleton.clone();
        let bodies = self.bodies(composition, &timeline, &analyses, &skeleton);
        let placements = place_clips(composition, &timeline, &analyses, &skeleton);
        let seam_blends = self.seam_blends(composition, &timeline, &bodies, &skeleton);
        let seam_starts: Vec<i64> = composition
            .seams()
            .iter()
            .map(|seam| seam.window_start_frame)
            .collect();
        let frames = timeline.frame_count();

        let reuse = self
            .last
            .take()
            .and_then(|last| reusable(last, composition, &timeline, &placements, &skeleton));
        let (mut bake, dirty, pins_after) = match reuse {
            Some(reuse) => (reuse.bake, reuse.dirty, reuse.tail_pins_before),
            None => (
                Bake {
                    clip: Clip {
                        meta: ClipMeta::default(),
                        fps: ARCHIVE_FPS,
                        skeleton: skeleton.clone(),
                        root_positions_m: vec![Vec3::ZERO; frames],
                        local_rotations: vec![Quat::IDENTITY; frames * JOINT_COUNT],
                    },
                    first_frame: timeline.first_frame,
                    path_arc_m: vec![0.0; frames],
                    mixes: Vec::new(),
                    contacts: vec![[false; 2]; frames],
                    pins: vec![[FootPin::Free; 2]; frames],
                    pin_states: vec![[PinState::Free; 2]; frames],
                },
                0..frames,
                [PinState::Free; 2],
            ),
        };
        bake.clip.meta = ClipMeta {
            name: composition.name.clone(),
            source: String::from("Choreo composition"),
            notes: composition_notes(composition),
            ..ClipMeta::default()
        };
        bake.clip.skeleton.clone_from(&skeleton);
        bake.first_frame = timeline.first_frame;
        let context = FrameContext {
            path: composition.path(),
            clips,
            analyses: &analyses,
            bodies: &bodies,
            seam_blends: &seam_blends,
            seam_starts: &seam_starts,
            placements: &placements,
            first_frame: timeline.first_frame,
        };
        let recomposed = compose_dirty_frames(
            &context,
            &timeline.mixes,
            dirty,
            pins_after,
            self.planting,
            &mut bake,
        );
        bake.mixes = timeline.mixes;
        Ok(Baked {
            bake,
            composition: composition.clone(),
            placements,
            recomposed,
        })
    }
}

/// One line per clip for the exported clip's notes.
fn composition_notes(composition: &Composition) -> String {
    composition
        .clips()
        .iter()
        .map(|p| {
            format!(
                "{} (clip {}) at {:.2} s, source {:.2}–{:.2} s",
                p.clip.meta.name,
                p.clip_ref.clip_id,
                p.start_s,
                p.source_frames().start as f32 / ARCHIVE_FPS,
                p.source_frames().end as f32 / ARCHIVE_FPS
            )
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::synth::floor_angle::wrap_angle;
    use crate::synth::test_clips::clip_along_track;
    use crate::synth::travel::facing_rad;
    use crate::synth::{PathParams, Trim};
    use glam::Vec2;

    /// A quarter circle of radius 5 m, drawn from (0, 0) heading +Z, curving towards +X.
    fn curve() -> FloorPath {
        let points: Vec<Vec2> = (0..=200)
            .map(|k| {
                let a = std::f32::consts::FRAC_PI_2 * k as f32 / 200.0;
                Vec2::new(5.0 - 5.0 * a.cos(), 5.0 * a.sin())
            })
            .collect();
        FloorPath::fit(&points, &PathParams::default()).unwrap()
    }

    /// Walks along world +X at 0.8 m/s facing its travel, swaying ±8 cm sideways.
    fn walk(seconds: f32) -> Arc<Clip> {
        Arc::new(clip_along_track(
            seconds,
            |t| {
                Vec2::new(
                    3.0 + 0.8 * t,
                    -2.0 + 0.08 * (std::f32::consts::TAU * t).sin(),
                )
            },
            |_| std::f32::consts::FRAC_PI_2,
        ))
    }

    fn spin(seconds: f32) -> Arc<Clip> {
        Arc::new(clip_along_track(
            seconds,
            |t| Vec2::new(-1.0 + 0.03 * (4.0 * t).sin(), 0.5),
            |t| 0.3 + 4.0 * t,
        ))
    }

    fn clip_ref(clip_id: i64) -> ClipRef {
        ClipRef {
            clip_id: crate::db::ClipId(clip_id),
            content_hash: format!("{clip_id:016x}"),
        }
    }

    fn ground(p: Vec3) -> Vec2 {
        Vec2::new(p.x, p.z)
    }

    #[test]
    fn a_walk_follows_the_curve_and_faces_along_it() {
        let mut composition = Composition::new("walk", curve());
        composition.add_clip(PlacedClip::new(clip_ref(1), walk(8.0), 0.0));
        let bake = Bake::new(&composition).unwrap();
        let path = composition.path();
        assert_eq!(bake.clip.frame_count(), 240);
        for (f, root) in bake.clip.root_positions_m.iter().enumerate() {
            let distance = path.distance_to_m(ground(*root));
            assert!(distance < 0.1, "frame {f}: {distance} m off the path");
            let arc = bake.path_arc_m[f];
            let heading = path.sample(arc).heading_rad;
            let facing = facing_rad(bake.clip.pose(f)[0]);
            assert!(
                wrap_angle(facing - heading).abs() < 0.05,
                "frame {f}: facing {facing} vs path {heading}"
            );
        }
        // 8 s at 0.8 m/s: 6.4 m along the 7.85 m curve; starts at the curve's start.
        assert!((bake.path_arc_m[239] - 0.8 * 239.0 / 30.0).abs() < 0.1);
        assert!(ground(bake.clip.root_positions_m[0]).length() < 0.1);
        // Height is kept.
        assert!((bake.clip.root_positions_m[100].y - 0.95).abs() < 1e-5);
    }

    #[test]
    fn a_spin_on_the_spot_stays_where_the_walk_ended() {
        let mut composition = Composition::new("walk and spin", curve());
        composition.add_clip(PlacedClip::new(clip_ref(1), walk(4.0), 0.0));
        composition.add_clip(PlacedClip::new(clip_ref(2), spin(3.0), 4.5));
        let bake = Bake::new(&composition).unwrap();
        let seam_end = (4.5 * 30.0) as usize;
        let end_of_walk = ground(bake.clip.root_positions_m[seam_end]);
        for f in seam_end..bake.clip.frame_count() {
            let drift = ground(bake.clip.root_positions_m[f]).distance(end_of_walk);
            assert!(drift < 0.1, "frame {f} drifted {drift} m");
            assert!((bake.path_arc_m[f] - bake.path_arc_m[seam_end]).abs() < 1e-4);
        }
        // The spin keeps spinning: 4 rad/s.
        let turn = wrap_angle(
            facing_rad(bake.clip.pose(seam_end + 10)[0]) - facing_rad(bake.clip.pose(seam_end)[0]),
        );
        assert!((turn - 4.0 / 3.0).abs() < 0.02, "{turn}");
    }

    #[test]
    fn seams_keep_the_root_continuous() {
        let mut composition = Composition::new("three walks", curve());
        composition.add_clip(PlacedClip::new(clip_ref(1), walk(3.0), 0.0));
        let mut trimmed = PlacedClip::new(clip_ref(2), spin(3.0), 3.0); // cut
        trimmed.trim = Trim {
            in_s: 0.5,
            out_s: Some(2.5),
        };
        composition.add_clip(trimmed);
        composition.add_clip(PlacedClip::new(clip_ref(3), walk(3.0), 5.5)); // gap 0.5 s
        composition.add_clip(PlacedClip::new(clip_ref(4), walk(3.0), 8.0)); // overlap 0.5 s
        let bake = Bake::new(&composition).unwrap();
        let roots = &bake.clip.root_positions_m;
        let worst_step = roots
            .windows(2)
            .map(|w| ground(w[1]).distance(ground(w[0])))
            .fold(0.0f32, f32::max);
        // Walking at 0.8 m/s with sway moves under 4 cm a frame; no seam may jump.
        assert!(worst_step < 0.05, "root jumps {worst_step} m in one frame");
        // Spinning at 4 rad/s turns 0.13 rad a frame. Blending the spin into a walk over 0.5 s
        // turns faster (the blend weight's slope times the facing difference), but no frame may
        // snap round.
        let (worst_frame, worst_turn) = (1..bake.clip.frame_count())
            .map(|f| {
                (
                    f,
                    bake.clip.pose(f)[0].angle_between(bake.clip.pose(f - 1)[0]),
                )
            })
            .fold((0, 0.0f32), |a, b| if b.1 > a.1 { b } else { a });
        assert!(
            worst_turn < 0.35,
            "root turns {worst_turn} rad in one frame at {worst_frame}"
        );
    }

    pub(crate) fn assert_same(a: &Bake, b: &Bake, edit: usize) {
        assert_eq!(a.mixes, b.mixes, "edit {edit}: mixes");
        let frames = a.clip.frame_count();
        assert_eq!(frames, b.clip.frame_count(), "edit {edit}: frame count");
        for f in 0..frames {
            assert_eq!(
                (a.clip.root_positions_m[f], a.path_arc_m[f], a.contacts[f]),
                (b.clip.root_positions_m[f], b.path_arc_m[f], b.contacts[f]),
                "edit {edit}: frame {f} of {frames}"
            );
            assert_eq!(a.clip.pose(f), b.clip.pose(f), "edit {edit}: frame {f}");
        }
        assert_eq!(a, b, "edit {edit}");
    }

    #[test]
    fn incremental_bakes_equal_fresh_ones() {
        let mut composition = Composition::new("edits", curve());
        for k in 0..6 {
            let clip = if k % 3 == 1 { spin(2.0) } else { walk(2.0) };
            composition.add_clip(PlacedClip::new(clip_ref(k), clip, 2.3 * k as f32));
        }
        let mut baker = Baker::new();
        baker.bake(&composition).unwrap();
        type Edit = Box<dyn Fn(&mut Composition)>;
        let mut edits: Vec<Edit> = vec![
            Box::new(|c| {
                c.set_start(3, 7.2).unwrap();
            }),
            Box::new(|c| {
                let p = c.path().control_points_m()[2] + Vec2::new(0.5, 0.0);
                c.set_control_point(2, p).unwrap();
            }),
            Box::new(|c| {
                c.set_trim(
                    4,
                    Trim {
                        in_s: 0.2,
                        out_s: None,
                    },
                )
                .unwrap();
            }),
            Box::new(|c| {
                c.set_start(5, 12.0).unwrap();
            }),
            Box::new(|c| {
                c.remove_clip(1).unwrap();
            }),
            Box::new(|c| {
                c.set_start(0, 0.4).unwrap();
            }),
        ];
        for (k, edit) in edits.drain(..).enumerate() {
            edit(&mut composition);
            let incremental = baker.bake(&composition).unwrap().clone();
            let fresh = Bake::new(&composition).unwrap();
            assert_same(&incremental, &fresh, k);
        }
    }
}
