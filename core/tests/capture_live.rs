//! The kiosk's live tracker on simulated visitors of real clips: one Kinect, a T-pose, a held
//! pose; the floor found from depth; a visitor leaving and the next one registering afresh.

use std::path::Path;

use choreo_core::capture::live::{LiveSettings, LiveState, LiveTracker};
use choreo_core::capture::rig::Rig;
use choreo_core::capture::studio::{Realism, Studio, StudioFrames, StudioOptions};
use choreo_core::capture::track::DepthFrame;
use choreo_core::capture::unify::floor::floor_from_depth;
use choreo_core::db::{MotionDb, OpenMode};
use choreo_core::sensors::{Channel, FrameImage, FrameSource};
use choreo_core::skeleton::{Joint, JointPositions};

/// A visitor holding `frame` of the sample clip `name` for 3 s, after a 1 s T-pose and 1 s of
/// the clip leading to it, seen by the `kinect1` rig.
fn visitor(name: &str, frame: usize, realism: Realism) -> (Rig, Studio) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../sample-db/choreo.sqlite");
    let db = MotionDb::open(&path, OpenMode::ReadOnly).expect("the sample database");
    let clip = db
        .load_clip(db.find_clip(name).expect("a sample clip").clip_id)
        .expect("its frames");
    let rig = Rig::preset("kinect1").expect("the kiosk rig");
    let options = StudioOptions {
        realism,
        registration_s: 1.0,
        ..StudioOptions::default()
    };
    let studio = Studio::visitor(&rig, &clip, frame, 3.0, options).expect("a studio");
    (rig, studio)
}

/// The front sensor's depth frames, in order.
fn depth_frames(studio: &Studio) -> Vec<DepthFrame> {
    let mut source = StudioFrames::new(studio, &[Channel::Depth]);
    let mut frames = Vec::new();
    while let Some(frame) = source.next_frame().expect("a frame") {
        if let FrameImage::Depth(depth_mm) = frame.image {
            frames.push(DepthFrame {
                sensor: 0,
                stream: frame.stream,
                sequence: frame.sequence,
                host_time_ns: frame.host_time_ns,
                depth_mm,
            });
        }
    }
    frames
}

/// Feeds `frames` from `start_s` on; the states seen and the held postures given.
fn feed(
    live: &mut LiveTracker,
    frames: &[DepthFrame],
    start_s: f64,
) -> (Vec<LiveState>, Vec<JointPositions>) {
    let (mut states, mut held) = (Vec::new(), Vec::new());
    for (i, frame) in frames.iter().enumerate() {
        let update = live.push(frame.clone(), start_s + i as f64 / 30.0);
        if states.last() != Some(&update.state) {
            states.push(update.state);
        }
        held.extend(update.held);
    }
    (states, held)
}

fn error_cm(held: &JointPositions, truth: &JointPositions, joint: Joint) -> f32 {
    100.0 * held[joint.index()].distance(truth[joint.index()])
}

#[test]
fn a_visitor_is_registered_tracked_and_their_held_pose_given_once() {
    let (rig, studio) = visitor("60_01", 763, Realism::FULL);
    let truth = *studio.truth().joint_positions_m.last().expect("truth");
    let frames = depth_frames(&studio);
    let mut live = LiveTracker::new(rig, LiveSettings::default());
    let (states, held) = feed(&mut live, &frames, 0.0);
    assert_eq!(
        states,
        [LiveState::AwaitingTPose, LiveState::Tracking],
        "the T-pose registers the visitor, who stays tracked"
    );
    // The T-pose is not offered: only the pose the visitor moved into and held.
    assert_eq!(held.len(), 1, "one held pose");
    // Measured: head 4 cm, ankles 4 cm, wrists 17 and 33 cm (the held pose: one view's arms
    // are what the database proposals correct).
    for joint in [Joint::Head, Joint::AnkleLeft, Joint::AnkleRight] {
        let e = error_cm(&held[0], &truth, joint);
        assert!(e < 10.0, "{joint:?} {e:.1} cm from the truth");
    }
}

#[test]
fn the_floor_is_found_under_a_miscalibrated_sensor() {
    let (rig, studio) = visitor("93_04", 72, Realism::FULL);
    let true_pose = studio.truth().sensors[0].world_from_sensor;
    let believed = rig.sensors[0].world_from_sensor;
    let frames = depth_frames(&studio);
    let intrinsics = rig.sensors[0].depth.expect("depth");
    let corrected =
        floor_from_depth(&frames[0].depth_mm, &intrinsics, &believed).expect("the floor in view");
    // Compare where each pose puts a point on the floor at the visitor's feet.
    let height_error_cm = |pose: &choreo_core::capture::rig::RigidTransform| {
        let in_sensor = true_pose
            .inverse()
            .transform_point(glam::Vec3::new(0.3, 0.0, 0.2));
        100.0 * pose.transform_point(in_sensor).y.abs()
    };
    let before = height_error_cm(&believed);
    let after = height_error_cm(&corrected);
    // Measured: 1.7 cm before, 0.04 cm after.
    assert!(before > 1.0, "the simulated rig is off by {before:.2} cm");
    assert!(
        after < 0.3,
        "floor {after:.2} cm off after the fit ({before:.2} before)"
    );
}

#[test]
fn a_visitor_who_leaves_is_forgotten_and_the_next_registers_afresh() {
    let (rig, studio) = visitor("93_04", 72, Realism::IDEAL);
    let frames = depth_frames(&studio);
    let settings = LiveSettings::default();
    let mut live = LiveTracker::new(rig, settings.clone());
    let (_, first) = feed(&mut live, &frames, 0.0);
    assert_eq!(first.len(), 1);
    // Nobody in view (no returns) for longer than the leave time.
    let empty = DepthFrame {
        depth_mm: vec![0; frames[0].depth_mm.len()],
        ..frames[0].clone()
    };
    let gone_at_s = frames.len() as f64 / 30.0;
    let gone = vec![empty; (settings.leave_after_s * 45.0) as usize];
    let (states, _) = feed(&mut live, &gone, gone_at_s);
    assert_eq!(states.last(), Some(&LiveState::NoVisitor));
    let again_at_s = gone_at_s + gone.len() as f64 / 30.0;
    let (states, second) = feed(&mut live, &frames, again_at_s);
    assert_eq!(states, [LiveState::AwaitingTPose, LiveState::Tracking]);
    assert_eq!(second.len(), 1, "the next visitor's held pose");
}
