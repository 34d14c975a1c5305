//! The paper's tracker (eqs. 1–3) on simulated takes of a real clip from the shared data.

use choreo_core::capture::eval::{REPORTED, Variant, channels, evaluate};
use choreo_core::capture::rig::Rig;
use choreo_core::capture::studio::{Realism, Studio, StudioFrames, StudioOptions};
use choreo_core::capture::track::{
    DepthMoment, MomentChannels, MomentSync, PaperSettings, PaperTracker, TrackerSettings,
};
use choreo_core::db::sample::shared_file_preset;
use choreo_core::io::bvh;
use choreo_core::motion::Clip;
use choreo_core::sensors::{Channel, FrameSource};

/// A CMU clip of the shared data, imported as the sample database does.
fn shared_clip(relative: &str) -> Clip {
    let path = choreo_core::shared_data::locate()
        .expect("the shared data folder")
        .join("mocap")
        .join(relative);
    bvh::import_file(&path, &shared_file_preset(&path).options())
        .unwrap_or_else(|e| panic!("{e}"))
        .0
}

/// A take of 93_04 after a T-pose of `registration_s`.
fn studio(rig: &Rig, realism: Realism, registration_s: f64, seconds: f64) -> Studio {
    let options = StudioOptions {
        realism,
        duration_s: seconds,
        registration_s,
        ..StudioOptions::default()
    };
    Studio::new(rig, &shared_clip("cmu-charleston/93_04.bvh"), options).expect("a studio")
}

/// Every moment of `studio` with the channels asked for.
fn moments(studio: &Studio, rig: &Rig, moment_channels: MomentChannels) -> Vec<DepthMoment> {
    let mut source = StudioFrames::new(studio, &[Channel::Depth, Channel::Colour]);
    let mut sync = MomentSync::with_channels(rig, source.streams(), moment_channels)
        .expect("the front sensor's depth");
    let mut moments = Vec::new();
    while let Some(frame) = source.next_frame().expect("a studio frame") {
        moments.extend(sync.push(frame));
    }
    moments.extend(sync.finish());
    moments
}

#[test]
fn moments_carry_each_stations_colour_frames_only_when_asked() {
    let rig = Rig::preset("hex6").unwrap();
    // Clocks, jitter and latencies as hardware has them; no image errors (they cost rendering
    // time and do not move frames).
    let realism = Realism {
        timing: true,
        ..Realism::IDEAL
    };
    let studio = studio(&rig, realism, 0.0, 0.3);
    assert!(
        moments(&studio, &rig, MomentChannels::Depth)
            .iter()
            .all(|m| m.colour.is_empty())
    );
    let moments = moments(&studio, &rig, MomentChannels::DepthAndColour);
    assert!((8..=10).contains(&moments.len()), "{}", moments.len());
    let rgb1 = rig.sensors.iter().position(|s| s.name == "rgb1").unwrap();
    // Past the first moment, each 120 fps camera gives about four frames per 30 fps moment,
    // all of them arrived by the front depth frame's arrival.
    for moment in &moments[1..] {
        let front_ns = moment.front().host_time_ns;
        let frames: Vec<_> = moment.colour.iter().filter(|f| f.sensor == rgb1).collect();
        assert!((3..=5).contains(&frames.len()), "{} frames", frames.len());
        assert!(frames.iter().all(|f| f.host_time_ns <= front_ns));
        assert!(
            frames
                .windows(2)
                .all(|w| w[0].sequence + 1 == w[1].sequence)
        );
    }
    // Every colour frame of rgb1 goes to exactly one moment.
    let given: usize = moments
        .iter()
        .map(|m| m.colour.iter().filter(|f| f.sensor == rgb1).count())
        .sum();
    let last_ns = moments.last().unwrap().front().host_time_ns;
    let arrived = studio
        .jobs()
        .iter()
        .filter(|j| studio.streams()[j.stream].sensor == "rgb1" && j.host_time_ns <= last_ns)
        .count();
    assert_eq!(given, arrived);
}

#[test]
fn stations_pair_each_tof_sensor_with_the_rgb_camera_above_it() {
    let rig = Rig::preset("hex6").unwrap();
    let tracker = PaperTracker::new(
        rig.clone(),
        &TrackerSettings::default(),
        PaperSettings::default(),
    );
    let stations = tracker.stations();
    assert_eq!(stations.len(), 6);
    for (depth, colour) in stations {
        let (depth, colour) = (&rig.sensors[depth], &rig.sensors[colour.unwrap()]);
        assert_eq!(depth.name.replace("tof", "rgb"), colour.name);
    }
    // A Kinect is its own station.
    let kinect = Rig::preset("kinect1").unwrap();
    let tracker = PaperTracker::new(
        kinect,
        &TrackerSettings::default(),
        PaperSettings::default(),
    );
    assert_eq!(tracker.stations(), vec![(0, Some(0))]);
}

#[test]
fn the_same_seed_tracks_the_same_and_another_seed_differs() {
    let rig = Rig::preset("hex6").unwrap();
    let studio = studio(&rig, Realism::IDEAL, 0.2, 0.1);
    let moments = moments(&studio, &rig, MomentChannels::DepthAndColour);
    let track = |seed| {
        let settings = PaperSettings {
            particles: 60,
            seed,
            ..PaperSettings::default()
        };
        let mut tracker = PaperTracker::new(rig.clone(), &TrackerSettings::default(), settings);
        moments
            .iter()
            .map(|m| tracker.track(m))
            .filter(|stations| !stations.is_empty())
            .collect::<Vec<_>>()
    };
    let first = track(1);
    assert!(first.len() + 1 >= moments.len(), "registered at once");
    assert!(first.iter().all(|stations| stations.len() == 6));
    assert_eq!(first, track(1));
    assert_ne!(first.last(), track(2).last());
}

#[test]
fn the_paper_tracker_follows_a_real_clip_and_beats_the_naive_average() {
    let rig = Rig::preset("hex6").unwrap();
    let studio = studio(&rig, Realism::IDEAL, 0.5, 0.6);
    let variants = [Variant::Paper, Variant::Average];
    let mut source = StudioFrames::new(&studio, &channels(&variants, &TrackerSettings::default()));
    let runs = evaluate(
        &mut source,
        &rig,
        studio.truth(),
        &variants,
        &TrackerSettings::default(),
        &mut |_| {},
    )
    .expect("an evaluation");
    let (paper, average) = (&runs[0].scores, &runs[1].scores);
    let head = paper.group(REPORTED[2].1);
    assert!((17..=19).contains(&head.frames), "{} frames", head.frames);
    assert_eq!(head.tracked, head.frames, "never lost");
    eprintln!(
        "paper: head {:.0} %, wrist {:.0} %, ankle {:.0} %, MPJPE {:.1} cm; average MPJPE {:.1} cm",
        head.within_pct(1),
        paper.group(REPORTED[0].1).within_pct(1),
        paper.group(REPORTED[1].1).within_pct(1),
        paper.mpjpe_m() * 100.0,
        average.mpjpe_m() * 100.0
    );
    // Measured: head 100 %, wrists 97 %, ankles 61 % within 10 cm; MPJPE 7.8 cm (average of
    // per-sensor Choreo fits: 11.7 cm).
    assert!(head.within_pct(1) >= 90.0, "head {}", head.within_pct(1));
    let wrist = paper.group(REPORTED[0].1).within_pct(1);
    assert!(wrist >= 75.0, "wrist {wrist}");
    assert!(paper.mpjpe_m() < 0.10, "MPJPE {}", paper.mpjpe_m());
    assert!(
        paper.mpjpe_m() < average.mpjpe_m(),
        "paper {} vs average {}",
        paper.mpjpe_m(),
        average.mpjpe_m()
    );
}
