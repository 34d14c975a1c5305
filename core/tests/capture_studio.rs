//! The synthetic studio on a real clip of the sample database: the images put the dancer where
//! the truth says, the realism switches do what they claim, and the same seed gives the same take.

use std::path::Path;

use choreo_core::capture::rig::{Rig, RigidTransform, Sensor};
use choreo_core::capture::studio::realism::axial_sigma_mm;
use choreo_core::capture::studio::{Costume, FrameJob, Realism, Studio, StudioOptions, Truth};
use choreo_core::db::{MotionDb, OpenMode};
use choreo_core::motion::Clip;
use choreo_core::sensors::{Channel, FrameImage, SensorFrame};
use choreo_core::skeleton::Joint;
use glam::Vec3;

fn clip(name: &str) -> Clip {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../sample-db/choreo.sqlite");
    let db = MotionDb::open(&path, OpenMode::ReadOnly).expect("the sample database");
    let summary = db.find_clip(name).expect("a sample clip");
    db.load_clip(summary.clip_id).expect("its frames")
}

fn studio(rig: &str, realism: Realism, seconds: f64) -> (Rig, Studio) {
    let rig = Rig::preset(rig).expect("a preset");
    let options = StudioOptions {
        realism,
        duration_s: seconds,
        ..StudioOptions::default()
    };
    let studio = Studio::new(&rig, &clip("93_04"), options).expect("a studio");
    (rig, studio)
}

fn first_job(studio: &Studio, sensor: &str, channel: Channel) -> FrameJob {
    let stream = studio
        .streams()
        .iter()
        .position(|s| s.sensor == sensor && s.channel == channel)
        .expect("the stream");
    *studio
        .jobs()
        .iter()
        .find(|j| j.stream == stream)
        .expect("a frame of the stream")
}

fn depth(frame: &SensorFrame) -> &[u16] {
    match &frame.image {
        FrameImage::Depth(d) => d,
        FrameImage::Colour(_) => panic!("a colour frame"),
    }
}

fn rgb_at(frame: &SensorFrame, (u, v): (f32, f32)) -> [u8; 3] {
    let FrameImage::Colour(rgb) = &frame.image else {
        panic!("a depth frame");
    };
    let i = 3 * (v.round() as usize * frame.width_px as usize + u.round() as usize);
    [rgb[i], rgb[i + 1], rgb[i + 2]]
}

/// Where a world point lands in a sensor's camera for `channel`, and its camera depth.
fn project(
    sensor: &Sensor,
    world_from_sensor: &RigidTransform,
    channel: Channel,
    point: Vec3,
) -> (f32, f32, f32) {
    let intrinsics = match channel {
        Channel::Depth => sensor.depth.expect("a depth camera"),
        Channel::Colour => sensor.colour.expect("a colour camera"),
    };
    let camera_from_world = world_from_sensor
        .then(&sensor.sensor_from_camera(channel))
        .inverse();
    let in_camera = camera_from_world.transform_point(point);
    let (u, v) = intrinsics
        .project(in_camera)
        .expect("in front of the camera");
    (u, v, in_camera.z)
}

fn truth_joint(truth: &Truth, time_s: f64, joint: Joint) -> Vec3 {
    let frame = (time_s * f64::from(truth.clip_fps)).round() as usize;
    truth.joint_positions_m[frame][joint.index()]
}

#[test]
fn ideal_depth_shows_the_body_just_in_front_of_its_joints() {
    let (rig, studio) = studio("hex6", Realism::IDEAL, 1.0);
    let truth = studio.truth();
    let mut checked = 0;
    for job in studio.jobs().iter().filter(|j| j.sequence % 6 == 0) {
        let info = &studio.streams()[job.stream];
        if info.channel != Channel::Depth {
            continue;
        }
        let sensor = rig.sensor(&info.sensor).unwrap();
        let frame = studio.render(job);
        // Ideal timing: frame k is captured at k / rate.
        let time_s = job.sequence as f64 / f64::from(info.rate_hz);
        let chest = truth_joint(truth, time_s, Joint::SpineMid);
        let (u, v, z_m) = project(sensor, &sensor.world_from_sensor, Channel::Depth, chest);
        let pixel = v.round() as usize * frame.width_px as usize + u.round() as usize;
        let seen_m = f32::from(depth(&frame)[pixel]) / 1000.0;
        // The torso's surface lies 5–25 cm in front of the spine (the chest or the back).
        assert!(
            seen_m < z_m - 0.03 && seen_m > z_m - 0.3,
            "{}: chest at {z_m} m, depth {seen_m} m",
            info.sensor
        );
        checked += 1;
    }
    assert!(checked >= 6 * 5, "{checked} depth frames checked");
}

#[test]
fn the_same_seed_gives_the_same_frames() {
    let (_, a) = studio("hex6", Realism::FULL, 0.2);
    let (_, b) = studio("hex6", Realism::FULL, 0.2);
    assert_eq!(a.jobs(), b.jobs());
    assert_eq!(a.truth(), b.truth());
    for job in a.jobs().iter().step_by(7).take(5) {
        assert_eq!(a.render(job), b.render(job));
    }
    let rig = Rig::preset("hex6").unwrap();
    let options = StudioOptions {
        seed: 2,
        duration_s: 0.2,
        ..StudioOptions::default()
    };
    let c = Studio::new(&rig, &clip("93_04"), options).unwrap();
    let job = first_job(&a, "tof1", Channel::Depth);
    let other = first_job(&c, "tof1", Channel::Depth);
    assert_ne!(depth(&a.render(&job)), depth(&c.render(&other)));
    assert_ne!(
        a.truth().sensors,
        c.truth().sensors,
        "another seed miscalibrates differently"
    );
}

#[test]
fn axial_noise_follows_the_fankhauser_model() {
    let (_, ideal) = studio("kinect1", Realism::IDEAL, 0.1);
    let (_, noisy) = studio("kinect1", Realism::parse("ideal,depth_noise").unwrap(), 0.1);
    let job = first_job(&ideal, "kinect", Channel::Depth);
    let clean = ideal.render(&job);
    let noisy_frame = noisy.render(&job);
    let width = clean.width_px as usize;
    let (clean, noisy_depth) = (depth(&clean), depth(&noisy_frame));
    // Smooth pixels only (no edge within two pixels), in units of σ_z at normal incidence.
    let mut ratios: Vec<f32> = Vec::new();
    for (i, (&c, &n)) in clean.iter().zip(noisy_depth).enumerate() {
        let smooth = [1, 2, width, 2 * width].iter().all(|&d| {
            i >= d
                && i + d < clean.len()
                && clean[i - d].abs_diff(c) < 30
                && clean[i + d].abs_diff(c) < 30
        });
        if c > 0 && smooth {
            let z_m = f32::from(c) / 1000.0;
            ratios.push((f32::from(n) - f32::from(c)).abs() / axial_sigma_mm(z_m, 0.0));
        }
    }
    assert!(ratios.len() > clean.len() / 2);
    ratios.sort_by(f32::total_cmp);
    let median = ratios[ratios.len() / 2];
    // |N(0, 1)| has median 0.674; steeper surfaces (the floor) raise it, rounding to mm blurs it.
    assert!(
        (0.55..1.4).contains(&median),
        "median |noise| / σ_z(z, 0) = {median}"
    );
}

#[test]
fn missing_returns_and_interference_make_holes() {
    let zeros = |studio: &Studio, sensor: &str| {
        let frame = studio.render(&first_job(studio, sensor, Channel::Depth));
        depth(&frame).iter().filter(|&&d| d == 0).count() as f64 / depth(&frame).len() as f64
    };
    let (_, ideal) = studio("kinect1", Realism::IDEAL, 0.1);
    let (_, missing) = studio(
        "kinect1",
        Realism::parse("ideal,missing_returns").unwrap(),
        0.1,
    );
    let (ideal_share, missing_share) = (zeros(&ideal, "kinect"), zeros(&missing, "kinect"));
    assert!(ideal_share < 0.001, "ideal holes {ideal_share}");
    // The dark shoes and the grazing floor far away.
    assert!(missing_share > ideal_share + 0.002, "{missing_share}");
    // tof1 faces tof4 across the hexagon.
    let (_, jammed) = studio("hex6", Realism::parse("ideal,interference").unwrap(), 0.1);
    let share = zeros(&jammed, "tof1");
    assert!(share > 0.02, "interference holes {share}");
}

#[test]
fn frame_rates_clocks_and_low_light() {
    let (_, full) = studio("kinect1", Realism::FULL, 1.0);
    let count = |studio: &Studio, channel: Channel| {
        let stream = studio
            .streams()
            .iter()
            .position(|s| s.channel == channel)
            .unwrap();
        studio.jobs().iter().filter(|j| j.stream == stream).count()
    };
    // Low light halves the Kinect's colour rate; depth stays at 30 fps.
    assert_eq!(count(&full, Channel::Depth), 30);
    assert_eq!(count(&full, Channel::Colour), 15);
    let (_, ideal) = studio("kinect1", Realism::IDEAL, 1.0);
    assert_eq!(count(&ideal, Channel::Colour), 30);
    let host: Vec<i64> = full.jobs().iter().map(|j| j.host_time_ns).collect();
    assert!(host.windows(2).all(|w| w[0] <= w[1]), "arrival order");
    // The device clock is the sensor's own: offset from the host's by its boot time.
    let job = full.jobs()[0];
    assert!((job.device_time_ns - job.host_time_ns).abs() > 500_000_000);
    for stream in &full.truth().streams {
        let expected = if stream.channel == "depth" { 30 } else { 15 };
        assert_eq!(stream.capture_times_s.len(), expected);
    }
    // hex6: 120 fps RGB against 30 fps ToF.
    let (_, hex) = studio("hex6", Realism::IDEAL, 0.5);
    let tof = hex.jobs().iter().filter(|j| j.stream == 0).count();
    let rgb = hex.jobs().iter().filter(|j| j.stream == 1).count();
    assert_eq!((tof, rgb), (15, 60));
}

#[test]
fn colour_shows_the_clothes_the_walls_and_the_costume() {
    let rig = Rig::preset("hex6").unwrap();
    let sensor = rig.sensor("rgb1").unwrap();
    let render = |costume: Costume| {
        let options = StudioOptions {
            realism: Realism::IDEAL,
            costume,
            duration_s: 0.1,
            ..StudioOptions::default()
        };
        let studio = Studio::new(&rig, &clip("93_04"), options).unwrap();
        let frame = studio.render(&first_job(&studio, "rgb1", Channel::Colour));
        (frame, studio.truth().clone())
    };
    let (frame, truth) = render(Costume::None);
    let at = |joint: Joint| {
        let p = truth_joint(&truth, 0.0, joint);
        let (u, v, _) = project(sensor, &sensor.world_from_sensor, Channel::Colour, p);
        (u, v)
    };
    let chest = {
        let (a, b) = (at(Joint::SpineMid), at(Joint::SpineShoulder));
        (0.5 * (a.0 + b.0), 0.5 * (a.1 + b.1))
    };
    let [r, g, b] = rgb_at(&frame, chest);
    assert!(
        r > g.saturating_add(40) && r > b.saturating_add(40),
        "shirt {r} {g} {b}"
    );
    let [r, _, b] = rgb_at(&frame, (2.0, 2.0));
    assert!(b > r, "wall or ceiling in the corner: {r} {b}");
    let knee = at(Joint::KneeLeft);
    let [r, g, b] = rgb_at(&frame, knee);
    assert!(b > r, "trousers {r} {g} {b}");
    let (skirted, _) = render(Costume::LongSkirt);
    let [r, g, b] = rgb_at(&skirted, knee);
    assert!(r > g + 30 && b > g + 30, "skirt over the knee {r} {g} {b}");
}
