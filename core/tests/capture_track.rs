//! Choreo's tracker and the accuracy harness on simulated takes of real clips.

use std::path::Path;

use choreo_core::capture::archive::{SensorFits, track_source};
use choreo_core::capture::eval::{REPORTED, Variant, evaluate, score_take, truth_at};
use choreo_core::capture::rig::Rig;
use choreo_core::capture::studio::{Realism, Studio, StudioFrames, StudioOptions};
use choreo_core::capture::track::{ChoreoTracker, DepthMoment, MomentSync, TrackerSettings};
use choreo_core::db::{MotionDb, OpenMode};
use choreo_core::motion::Clip;
use choreo_core::sensors::{Channel, FrameSource};
use choreo_core::skeleton::Joint;
use glam::Vec3;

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

#[test]
fn a_take_tracked_per_sensor_once_scores_as_the_harness_tracking_it_again() {
    let rig = Rig::preset("hex6").unwrap();
    let studio = studio(&rig, "93_04", Realism::FULL, 0.4);
    let mut source = StudioFrames::new(&studio, &[Channel::Depth]);
    let take = track_source(
        &mut source,
        &rig,
        &TrackerSettings::default(),
        SensorFits::AlsoPerSensor,
        None,
        &mut |_| {},
    )
    .expect("a tracked take");
    let per_sensor = take.per_sensor.as_ref().expect("tracked per sensor");
    let depth_sensors: Vec<usize> = (0..rig.sensors.len())
        .filter(|&i| rig.sensors[i].depth.is_some())
        .collect();
    assert_eq!(per_sensor.sensors, depth_sensors, "the six ToF sensors");
    assert_eq!(per_sensor.moments.len(), take.moments.len());
    // Every sensor registers from the T-pose; after that each has its own skeleton, and the
    // fusion stands within reach of the one fit.
    let last = per_sensor.moments.last().expect("moments");
    assert!(
        last.observations.iter().all(Option::is_some),
        "{:?}",
        last.observations
            .iter()
            .map(Option::is_some)
            .collect::<Vec<_>>()
    );
    let (Some(fused), Some(one_fit)) = (last.fused, &take.moments.last().unwrap().tracked) else {
        panic!("the last moment is fused and fitted");
    };
    let hips_apart_m =
        fused[Joint::SpineBase.index()].distance(one_fit.joints_m[Joint::SpineBase.index()]);
    assert!(
        hips_apart_m < 0.15,
        "fused hips {hips_apart_m} m from the one fit's"
    );

    // Scored once from what was tracked, exactly as the harness scores tracking the take itself.
    let scored = score_take(&take, &rig, studio.truth()).expect("scores");
    let mut source = StudioFrames::new(&studio, &[Channel::Depth]);
    let harness = evaluate(
        &mut source,
        &rig,
        studio.truth(),
        &[Variant::Choreo, Variant::Fused],
        &TrackerSettings::default(),
        &mut |_| {},
    )
    .expect("an evaluation");
    assert_eq!(scored.len(), 2);
    for (once, again) in scored.iter().zip(&harness) {
        assert_eq!(once.variant, again.variant);
        assert_eq!(
            once.scores.joints, again.scores.joints,
            "{:?}",
            once.variant
        );
        assert_eq!(once.scores.moments, again.scores.moments);
        assert_eq!(
            format!("{:?}", once.errors),
            format!("{:?}", again.errors),
            "the same curves (NaN where lost)"
        );
    }
    let head = scored[0].scores.group(REPORTED[2].1);
    assert!((11..=13).contains(&head.frames), "{} frames", head.frames);
}

#[test]
fn bone_lengths_held_from_the_t_pose_keep_the_wrists_on_the_dancer() {
    // CMU subject 5 has forearms of 13.8 cm where the default skeleton, scaled to the stature,
    // has 22 cm. Lengths refined moment by moment drifted with each moment's fit error (on the
    // harness's take of this clip, every sensor imperfection on: wrists 29 % within 10 cm, 99 %
    // with the lengths held). Measured here: 84 % within 5 cm, 100 % within 10 cm.
    let rig = Rig::preset("hex6").unwrap();
    let realism = Realism {
        miscalibration: false,
        ..Realism::FULL
    };
    let studio = studio(&rig, "05_18", realism, 2.0);
    let mut source = StudioFrames::new(&studio, &[Channel::Depth]);
    let runs = evaluate(
        &mut source,
        &rig,
        studio.truth(),
        &[Variant::Choreo],
        &TrackerSettings::default(),
        &mut |_| {},
    )
    .expect("an evaluation");
    let wrists = runs[0].scores.group(REPORTED[0].1);
    eprintln!(
        "wrists within 5/10 cm: {:.1} / {:.1} %",
        wrists.within_pct(0),
        wrists.within_pct(1)
    );
    assert!(
        wrists.within_pct(1) >= 90.0,
        "wrists within 10 cm {:.1} %",
        wrists.within_pct(1)
    );
}

#[test]
fn the_first_moments_teach_the_clothes_so_the_chest_gives_up_the_forearms_points() {
    // The studio's dancer wears skin on the head, forearms and hands, a red shirt and dark
    // trousers. The first moments after registration teach each capsule what it wears; from
    // then on a point of colours a capsule does not wear counts farther from it, so a forearm
    // on the chest keeps its points.
    let rig = Rig::preset("hex6").unwrap();
    let studio = studio(&rig, "05_18", Realism::IDEAL, 0.5);
    let mut source = StudioFrames::new(&studio, &[Channel::Depth, Channel::Colour])
        .last_colour_per_moment(&rig.sensors[rig.front].name);
    let settings = TrackerSettings {
        colour_cues: true,
        ..TrackerSettings::default()
    };
    let mut sync =
        MomentSync::with_channels(&rig, source.streams(), settings.moment_channels()).unwrap();
    let mut tracker = ChoreoTracker::new(rig.clone(), settings);
    let mut last = None;
    let mut track = |moment: DepthMoment, tracker: &mut ChoreoTracker| {
        tracker.track(&moment);
        last = Some(moment);
    };
    while let Some(frame) = source.next_frame().unwrap() {
        if let Some(moment) = sync.push(frame) {
            track(moment, &mut tracker);
        }
    }
    if let Some(moment) = sync.finish() {
        track(moment, &mut tracker);
    }
    let moment = last.expect("moments");
    assert!(!moment.colour.is_empty(), "moments carry colour");
    let model = tracker.model().expect("registered").clone();
    let root_m = tracker.pose().expect("tracking").root_m;
    let views = tracker.views(&moment, root_m.with_y(0.0));

    let truth = studio.truth();
    let front = &rig.sensors[rig.front].name;
    let times_s = &truth
        .streams
        .iter()
        .find(|s| s.sensor == *front && s.channel == "depth")
        .expect("the front depth stream")
        .capture_times_s;
    let joints_m = truth_at(truth, times_s[moment.front().sequence as usize]).expect("scored");
    use Joint::*;
    // Colour is there to tell the limbs from the torso: the chest (shirt) capsule is ruled out
    // for points on the true forearms and hands (skin), and rarely for points on the true chest.
    let chest = model
        .capsules
        .iter()
        .position(|c| (c.from, c.to) == (SpineMid, SpineShoulder))
        .expect("a chest capsule");
    let near = |p: Vec3, a: Joint, b: Joint, radius_m: f32| {
        let (a, b) = (joints_m[a.index()], joints_m[b.index()]);
        let t = ((p - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
        p.distance(a.lerp(b, t)) < radius_m
    };
    let forearms_and_hands = [(ElbowLeft, HandLeft), (ElbowRight, HandRight)];
    let (mut on_arms, mut arms_without_chest) = (0u32, 0u32);
    let (mut on_chest, mut chest_without_chest) = (0u32, 0u32);
    for view in &views {
        assert_eq!(
            view.allowed.len(),
            view.points_m.len(),
            "every point labelled"
        );
        for (i, &p) in view.points_m.iter().enumerate() {
            let chest_ruled_out = view.allowed(i) & (1 << chest) == 0;
            if forearms_and_hands.iter().any(|&(a, b)| near(p, a, b, 0.06)) {
                on_arms += 1;
                arms_without_chest += u32::from(chest_ruled_out);
            } else if near(p, SpineMid, SpineShoulder, 0.12) {
                on_chest += 1;
                chest_without_chest += u32::from(chest_ruled_out);
            }
        }
    }
    let share = |n: u32, of: u32| 100.0 * f64::from(n) / f64::from(of.max(1));
    eprintln!(
        "the chest ruled out for {arms_without_chest} of {on_arms} forearm and hand points, \
         {chest_without_chest} of {on_chest} chest points"
    );
    assert!(on_arms >= 100 && on_chest >= 100, "{on_arms}, {on_chest}");
    // Measured (ideal sensors): the chest ruled out for 280 of 311 forearm and hand points and
    // 144 of 487 chest points (the shirt's own shading and its collar).
    assert!(share(arms_without_chest, on_arms) >= 75.0);
    assert!(share(chest_without_chest, on_chest) <= 40.0);
}
