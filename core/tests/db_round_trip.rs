//! Every shared clip through the database: import → load reproduces it within the stated bound.

use choreo_core::db::codec::ROTATION_ERROR_BOUND_RAD;
use choreo_core::db::{ImportOutcome, MotionDb, OpenMode};
use choreo_core::io::bvh;
use glam::Quat;

/// Rotation angle between unit quaternions, accurate for tiny angles.
fn angle_between(a: Quat, b: Quat) -> f64 {
    let [ax, ay, az, aw] = a.to_array().map(f64::from);
    let [bx, by, bz, bw] = b.to_array().map(f64::from);
    let x = aw * bx - ax * bw - ay * bz + az * by;
    let y = aw * by + ax * bz - ay * bw - az * bx;
    let z = aw * bz - ax * by + ay * bx - az * bw;
    2.0 * (x * x + y * y + z * z).sqrt().min(1.0).asin()
}

#[test]
fn every_shared_clip_round_trips_within_the_bound() {
    let shared = choreo_core::shared_data::locate().expect("shared data folder");
    let files = choreo_core::io::bvh::files_under(&shared.join("mocap")).unwrap();
    assert!(files.len() >= 51, "{} shared clips", files.len());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("round-trip.sqlite");
    let mut db = MotionDb::create(&path).unwrap();
    let mut originals = Vec::new();
    for file in &files {
        let (clip, _) = bvh::import_file(
            file,
            &choreo_core::db::sample::shared_file_preset(file).options(),
        )
        .unwrap();
        let ImportOutcome::Inserted(clip_id) = db.import_clip(&clip).unwrap() else {
            panic!("{file:?} is a duplicate");
        };
        originals.push((clip_id, clip));
    }
    drop(db);
    let db = MotionDb::open(&path, OpenMode::ReadOnly).unwrap();
    let (mut worst_rad, mut worst_m, mut frames) = (0.0_f64, 0.0_f32, 0);
    for (clip_id, original) in &originals {
        let loaded = db.load_clip(*clip_id).unwrap();
        assert_eq!(loaded.meta, original.meta);
        assert_eq!(loaded.root_positions_m, original.root_positions_m);
        for (a, b) in original.local_rotations.iter().zip(&loaded.local_rotations) {
            worst_rad = worst_rad.max(angle_between(*a, *b));
        }
        for frame in 0..original.frame_count() {
            let (a, b) = (
                original.joint_positions(frame),
                loaded.joint_positions(frame),
            );
            for (x, y) in a.iter().zip(&b) {
                worst_m = worst_m.max(x.distance(*y));
            }
        }
        frames += original.frame_count();
    }
    println!(
        "{} clips, {frames} frames: worst rotation error {worst_rad:.3e} rad, worst joint error {:.3} mm",
        originals.len(),
        worst_m * 1000.0
    );
    assert!(
        worst_rad <= f64::from(ROTATION_ERROR_BOUND_RAD),
        "{worst_rad} rad"
    );
    assert!(worst_m < 1e-3, "{worst_m} m");
}
