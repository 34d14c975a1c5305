//! Choreo's tracker and the accuracy harness on simulated takes of real clips.

use std::path::Path;

use choreo_core::capture::eval::{REPORTED, Variant, evaluate};
use choreo_core::capture::rig::Rig;
use choreo_core::capture::studio::{Realism, Studio, StudioFrames, StudioOptions};
use choreo_core::capture::track::{MomentSync, TrackerSettings};
use choreo_core::db::{MotionDb, OpenMode};
use choreo_core::motion::Clip;
use choreo_core::sensors::{Channel, FrameSource};

fn clip(name: &str) -> Clip {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../sample-db/choreo.sqlite");
    let db = MotionDb::open(&path, OpenMode::ReadOnly).expect("the sample database");
    let summary = db.find_clip(name).expect("a sample clip");
    db.load_clip(summary.clip_id).expect("its frames")
}

fn studio(rig: &Rig, name: &str, realism: Realism, seconds: f64) -> Studio {
    let options = StudioOptions {
        realism,
        duration_s: seconds,
        registration_s: 0.5,
        ..StudioOptions::default()
    };
    Studio::new(rig, &clip(name), options).expect("a studio")
}

#[test]
fn moments_group_every_sensor_within_half_a_frame() {
    let rig = Rig::preset("hex6").unwrap();
    let studio = studio(&rig, "93_04", Realism::FULL, 0.3);
    let mut source = StudioFrames::new(&studio, &[Channel::Depth]);
    let mut sync = MomentSync::new(&rig, source.streams()).unwrap();
    let mut moments = Vec::new();
    while let Some(frame) = source.next_frame().unwrap() {
        moments.extend(sync.push(frame));
    }
    moments.extend(sync.finish());
    // 0.5 s T-pose + 0.6 s blend + 0.3 s of clip at 30 fps.
    assert!((40..=44).contains(&moments.len()), "{}", moments.len());
    let full = moments.iter().filter(|m| m.frames.len() == 6).count();
    assert!(
        full + 1 >= moments.len(),
        "{full} of {} moments had all six sensors",
        moments.len()
    );
    for m in &moments {
        assert_eq!(m.front().sensor, rig.front);
        assert!(m.skew_s <= 0.5 / 30.0, "skew {} s", m.skew_s);
    }
}

#[test]
fn choreo_tracks_a_real_clip_and_six_sensors_beat_the_front_one() {
    let rig = Rig::preset("hex6").unwrap();
    let studio = studio(&rig, "93_04", Realism::IDEAL, 0.6);
    let mut source = StudioFrames::new(&studio, &[Channel::Depth]);
    let runs = evaluate(
        &mut source,
        &rig,
        studio.truth(),
        &[Variant::Choreo, Variant::Front],
        &TrackerSettings::default(),
        &mut |_| {},
    )
    .expect("an evaluation");
    let (choreo, front) = (&runs[0].scores, &runs[1].scores);
    // Only the clip part is scored: 0.6 s at 30 fps.
    let head = choreo.group(REPORTED[2].1);
    assert!((17..=19).contains(&head.frames), "{} frames", head.frames);
    assert_eq!(head.tracked, head.frames, "never lost");
    // Measured: head 100 % within 10 cm, ankles 83 %, MPJPE 6.4 cm (front only: 9.1 cm).
    assert!(head.within_pct(1) >= 95.0, "head {}", head.within_pct(1));
    assert!(choreo.group(REPORTED[1].1).within_pct(1) >= 70.0);
    assert!(choreo.mpjpe_m() < 0.09, "MPJPE {}", choreo.mpjpe_m());
    assert!(
        choreo.mpjpe_m() < front.mpjpe_m(),
        "six views {} vs one {}",
        choreo.mpjpe_m(),
        front.mpjpe_m()
    );
    assert_eq!(
        runs[0].errors.len(),
        head.frames as usize,
        "one plot point per scored moment"
    );
}
