//! Unification (eqs. 4–7) on simulated takes of a real clip: the static calibration brings every
//! depth sensor of a miscalibrated hex6 studio closer to its true pose than the rig file has it,
//! levels the front sensor on the floor it sees, and aligns every station's colour camera with
//! its depth sensor.

use std::path::Path;

use choreo_core::capture::rig::{AIM_M, Rig, RigidTransform};
use choreo_core::capture::studio::{Realism, Studio, StudioFrames, StudioOptions, Truth};
use choreo_core::capture::unify::{CalibrationSettings, Start, calibrate, pose_difference};
use choreo_core::db::{MotionDb, OpenMode};
use choreo_core::motion::Clip;
use choreo_core::sensors::Channel;

fn clip(name: &str) -> Clip {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../sample-db/choreo.sqlite");
    let db = MotionDb::open(&path, OpenMode::ReadOnly).expect("the sample database");
    let summary = db.find_clip(name).expect("a sample clip");
    db.load_clip(summary.clip_id).expect("its frames")
}

/// `front_from_sensor` as the studio truly placed the sensors.
fn true_front_from_sensor(truth: &Truth, rig: &Rig, sensor: usize) -> RigidTransform {
    let world_from = |i: usize| truth.sensors[i].world_from_sensor;
    world_from(rig.front).inverse().then(&world_from(sensor))
}

#[test]
fn calibration_brings_every_miscalibrated_sensor_closer_to_the_truth() {
    let rig = Rig::preset("hex6").unwrap();
    let options = StudioOptions {
        realism: Realism::FULL,
        duration_s: 1.5,
        registration_s: 0.6,
        seed: 3,
        ..StudioOptions::default()
    };
    let studio = Studio::new(&rig, &clip("93_04"), options).expect("a studio");
    assert!(studio.options().realism.miscalibration);
    let truth = studio.truth();
    // Colour too, for the colour cameras' alignment: the last frame before each depth moment.
    let mut source = StudioFrames::new(&studio, &[Channel::Depth, Channel::Colour])
        .last_colour_per_moment(&rig.sensors[rig.front].name);
    let settings = CalibrationSettings::default();
    let calibration = calibrate(&mut source, &rig, &settings, &mut |_| {}).expect("a calibration");
    assert_eq!(calibration.sensors.len(), 6, "the six ToF sensors");
    assert_eq!(calibration.sensors[0].start, Start::Reference);
    assert!(
        calibration.landmark_moment.is_some(),
        "the T-pose spreads the arms"
    );
    let (mut before_cm, mut after_cm, mut before_deg, mut after_deg) = (0.0, 0.0, 0.0, 0.0);
    for s in &calibration.sensors[1..] {
        let truth = true_front_from_sensor(truth, &rig, s.sensor);
        let (t0, r0) = pose_difference(&s.nominal_front_from_sensor, &truth);
        let (t1, r1) = pose_difference(&s.front_from_sensor, &truth);
        let fit = s.fit.expect("every sensor fitted");
        eprintln!(
            "{}: before {:.2} cm {:.2}°, after {:.2} cm {:.2}°; start {}, {} moments, {} pairs ({:.0} %), rms {:.2} cm",
            rig.sensors[s.sensor].name,
            t0 * 100.0,
            r0.to_degrees(),
            t1 * 100.0,
            r1.to_degrees(),
            s.start.name(),
            s.moments,
            fit.pairs,
            fit.overlap_ratio * 100.0,
            fit.rms_m * 100.0
        );
        before_cm += t0 * 100.0;
        after_cm += t1 * 100.0;
        before_deg += r0.to_degrees();
        after_deg += r1.to_degrees();
        // Every sensor moves toward the truth, in translation and in rotation.
        assert!(t1 < t0, "{}: {t1} m vs the rig file's {t0} m", s.sensor);
        assert!(r1 < r0, "{}: {r1} rad vs the rig file's {r0} rad", s.sensor);
        // Measured (seed 3, full realism): 0.6–0.8 cm to the surface.
        assert!(fit.rms_m < 0.015, "rms {}", fit.rms_m);
    }
    // Measured (seed 3): before 6.5 cm 1.55°, after 1.5 cm 0.31° on average (ICP alone, before
    // every sensor was levelled on its floor: 2.5 cm 0.59°).
    eprintln!(
        "mean: before {:.2} cm {:.2}°, after {:.2} cm {:.2}°",
        before_cm / 5.0,
        before_deg / 5.0,
        after_cm / 5.0,
        after_deg / 5.0
    );
    assert!(after_deg / 5.0 < 0.45, "mean {:.2}°", after_deg / 5.0);
    // The front sensor is levelled on the floor it sees: a point on the floor at the dancer's
    // feet lies nearer y = 0 through the levelled pose than through the rig file's.
    let levelling = calibration
        .levelling
        .expect("the floor in the front sensor's view");
    let believed = rig.sensors[rig.front].world_from_sensor;
    let levelled = levelling.then(&believed);
    let true_front = truth.sensors[rig.front].world_from_sensor;
    let floor_height_cm = |pose: &RigidTransform, x_m: f32, z_m: f32| {
        let in_sensor = true_front
            .inverse()
            .transform_point(glam::Vec3::new(x_m, 0.0, z_m));
        100.0 * pose.transform_point(in_sensor).y.abs()
    };
    for (x_m, z_m) in [(0.0, 0.0), (0.8, -0.5), (-0.8, 0.5)] {
        let (before, after) = (
            floor_height_cm(&believed, x_m, z_m),
            floor_height_cm(&levelled, x_m, z_m),
        );
        eprintln!("floor at ({x_m}, {z_m}): {before:.2} cm off, levelled {after:.2} cm");
        // Measured (seed 3): 1.4–2.6 cm off before, 0.04–0.2 cm after.
        assert!(
            before > 1.0,
            "the simulated front sensor is off by {before:.2} cm"
        );
        assert!(after < 0.5, "{after:.2} cm off after levelling");
    }
    // The whole rig is then placed on the stage by every sensor's rig-file pose: the stage
    // centre, as the front sensor truly sees it, lands nearer the stage centre than through the
    // front sensor's levelled pose alone, whose yaw error the floor cannot see.
    let placement = calibration
        .placement
        .expect("six sensors to place the rig by");
    let placed = placement.then(&levelled);
    let in_front = true_front.inverse().transform_point(AIM_M);
    let off_cm = |pose: &RigidTransform| 100.0 * pose.transform_point(in_front).distance(AIM_M);
    eprintln!(
        "the stage centre: levelled {:.2} cm off, placed {:.2} cm",
        off_cm(&levelled),
        off_cm(&placed)
    );
    // Measured (seed 3): 3.2 cm off levelled, 1.1 cm placed.
    assert!(off_cm(&placed) < 0.6 * off_cm(&levelled));
    // The corrected rig places the front sensor so and the others by the estimates.
    let corrected = calibration.corrected_rig(&rig);
    assert_eq!(corrected.sensors[rig.front].world_from_sensor, placed);
    let s = &calibration.sensors[1];
    let (t, r) = pose_difference(
        &corrected.sensors[s.sensor].world_from_sensor,
        &placed.then(&s.front_from_sensor),
    );
    assert!(t < 1e-6 && r < 1e-4);
    // Every other sensor is levelled on its own floor too: the true floor around the dancer, as
    // each sensor truly sees it, lies near y = 0 through the corrected rig. Measured (seed 3):
    // up to 14.8 cm off through the rig file, at most 0.36 cm calibrated.
    for s in &calibration.sensors[1..] {
        assert!(s.levelled, "{} levelled", rig.sensors[s.sensor].name);
        let true_world_from_sensor = truth.sensors[s.sensor].world_from_sensor;
        let rig_file = levelled.then(&s.nominal_front_from_sensor);
        for (x_m, z_m) in [(0.0, 0.0), (1.0, -0.6), (-1.0, 0.6), (0.6, 1.0)] {
            let in_sensor = true_world_from_sensor
                .inverse()
                .transform_point(glam::Vec3::new(x_m, 0.0, z_m));
            let height_cm = |pose: &RigidTransform| 100.0 * pose.transform_point(in_sensor).y;
            let after = height_cm(&corrected.sensors[s.sensor].world_from_sensor);
            eprintln!(
                "{} floor at ({x_m}, {z_m}): rig file {:.2} cm, calibrated {after:.2} cm",
                rig.sensors[s.sensor].name,
                height_cm(&rig_file)
            );
            assert!(after.abs() < 1.0, "{after:.2} cm off the floor");
        }
    }

    // Every station's colour camera: where the stage centre, as its depth sensor truly sees it,
    // lands in the colour image, through the rig file's poses and through the alignment.
    assert_eq!(calibration.colour.len(), 6, "one colour camera per station");
    let (mut before_px, mut after_px) = (0.0, 0.0);
    for a in &calibration.colour {
        let world_from = |i: usize| truth.sensors[i].world_from_sensor;
        let true_camera_from_depth = world_from(a.camera_sensor)
            .inverse()
            .then(&world_from(a.station));
        let in_depth = world_from(a.station).inverse().transform_point(AIM_M);
        let intrinsics = rig.sensors[a.camera_sensor]
            .colour
            .expect("a colour camera");
        let pixel = |camera_from_depth: &RigidTransform| {
            let (u, v) = intrinsics
                .project(camera_from_depth.transform_point(in_depth))
                .expect("the stage centre in view");
            glam::Vec2::new(u, v)
        };
        let truth_px = pixel(&true_camera_from_depth);
        let before = pixel(&a.nominal_camera_from_depth).distance(truth_px);
        let after = pixel(&a.camera_from_depth).distance(truth_px);
        eprintln!(
            "{} with {}: the rig file {before:.1} px off, aligned {after:.1} px, {} moments",
            rig.sensors[a.camera_sensor].name, rig.sensors[a.station].name, a.moments
        );
        before_px += before / 6.0;
        after_px += after / 6.0;
        assert!(
            after < before,
            "{after:.1} px off after the alignment, {before:.1} before"
        );
    }
    eprintln!("mean: the rig file {before_px:.1} px off, aligned {after_px:.1} px");
    // Measured (seed 3, 1.5 s of dance): 5.7–21.0 px through the rig file, 1.4–7.0 px aligned
    // (mean 12.5 → 3.4); the back camera, facing the front sensor's interference, is the worst.
    assert!(after_px < 0.4 * before_px);
    // The corrected rig places each colour camera by its alignment, from its corrected station.
    let a = &calibration.colour[1];
    let placed = corrected.sensors[a.camera_sensor]
        .world_from_sensor
        .inverse()
        .then(&corrected.sensors[a.station].world_from_sensor);
    let (t, r) = pose_difference(&placed, &a.camera_from_depth);
    assert!(t < 1e-5 && r < 1e-4);
}
