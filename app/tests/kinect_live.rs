//! The kiosk's Kinect path over the playback library (`--features kinect2-playback`): a
//! simulated visitor's depth replayed as a Kinect v2 that is unplugged mid-pose; the frame
//! source says the sensor was lost, resumes when it returns, and the kiosk's tracker still
//! registers the visitor and gives their held pose.
#![cfg(all(feature = "kinect2-playback", not(feature = "kinect2")))]

use choreo_app::kinect_frames::Kinect2Frames;
use choreo_app::live_posture::kiosk_depth_frame;
use choreo_core::capture::live::{LiveSettings, LiveTracker};
use choreo_core::capture::studio::{Realism, Studio, StudioFrames, StudioOptions};
use choreo_core::sensors::{Channel, FrameImage, FrameSource};
use choreo_core::skeleton::{Joint, JointPositions};
use freenect2::playback::{
    PlaybackConfig, SimulatedDevice, Unplug, ideal_calibration, write_config, write_depth,
};
use freenect2::{DepthFrame, FrameStamp, Freenect2, Pipeline};

const SERIAL: &str = "011054343347";

/// The depth frames of a visitor holding 93_04 frame 72, as the kinect1 rig's Kinect sees them,
/// and the true joints of the pose held.
fn visitor_depth() -> (Vec<Vec<u16>>, JointPositions) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../sample-db/choreo.sqlite");
    let db = choreo_app::user_data::open_read_only(&path).expect("the sample database");
    let clip = db
        .load_clip(db.find_clip("93_04").expect("a sample clip").clip_id)
        .expect("its frames");
    let rig = choreo_core::capture::rig::Rig::preset("kinect1").expect("the kiosk rig");
    let options = StudioOptions {
        realism: Realism::IDEAL,
        registration_s: 1.0,
        ..StudioOptions::default()
    };
    let studio = Studio::visitor(&rig, &clip, 72, 3.0, options).expect("a studio");
    let mut source = StudioFrames::new(&studio, &[Channel::Depth]);
    let mut frames = Vec::new();
    while let Some(frame) = source.next_frame().expect("a frame") {
        if let FrameImage::Depth(depth_mm) = frame.image {
            frames.push(depth_mm);
        }
    }
    let truth = *studio.truth().joint_positions_m.last().expect("truth");
    (frames, truth)
}

#[test]
fn an_unplugged_kinect_is_reported_and_tracking_resumes_when_it_returns() {
    let (depth, truth) = visitor_depth();
    let dir = tempfile::tempdir().expect("a temporary folder");
    let unplug_at = 60;
    let config = PlaybackConfig {
        devices: vec![SimulatedDevice {
            serial: SERIAL.to_owned(),
            calibration: ideal_calibration(52.0),
            unplug: Some(Unplug {
                at_frame: unplug_at,
                absent_scans: 3,
            }),
        }],
        pipelines: vec![Pipeline::Cpu],
        failure: None,
    };
    write_config(dir.path(), &config).expect("the playback folder");
    for (i, depth_mm) in depth.iter().enumerate() {
        // A Kinect through libfreenect2 delivers its images mirrored; so does this one.
        let mut mirrored = depth_mm.clone();
        for row in mirrored.chunks_exact_mut(512) {
            row.reverse();
        }
        let frame = DepthFrame {
            width_px: 512,
            height_px: 424,
            depth_mm: mirrored,
            // The device clock counts 0.125 ms ticks: 30 fps is 267 ticks a frame.
            stamp: FrameStamp {
                timestamp_ticks: 1000 + 267 * i as u32,
                sequence: i as u32,
            },
        };
        write_depth(dir.path(), SERIAL, i as u32, &frame).expect("a depth frame");
    }
    let context = Freenect2::playback(dir.path()).expect("the playback library");
    let mut source = Kinect2Frames::open_in(&context, None).expect("the simulated Kinect");
    let rig = source.rig();
    let mut live = LiveTracker::new(rig.clone(), LiveSettings::default());
    let (mut frames, mut lost, mut held) = (0, 0, Vec::new());
    while frames < depth.len() {
        match source.next_frame() {
            Ok(Some(frame)) => {
                let depth = kiosk_depth_frame(frame, 0, rig.front).expect("a depth frame");
                let time_s = frames as f64 / 30.0;
                held.extend(live.push(depth, time_s).held);
                frames += 1;
            }
            Ok(None) => panic!("a Kinect never ends"),
            Err(error) => {
                assert_eq!(frames, unplug_at as usize, "lost where it was unplugged");
                let message = format!("{:#}", anyhow::Error::from(error));
                assert!(message.contains("unplugged"), "{message}");
                lost += 1;
            }
        }
    }
    assert!(lost >= 1, "the unplug was reported");
    assert_eq!(
        held.len(),
        1,
        "the visitor's held pose, after the sensor came back"
    );
    // Un-mirrored, the visitor's left is their left: each ankle lies near its own side.
    for joint in [Joint::AnkleLeft, Joint::AnkleRight, Joint::Head] {
        let error_m = held[0][joint.index()].distance(truth[joint.index()]);
        assert!(error_m < 0.10, "{joint:?} {error_m:.3} m from the truth");
    }
}
