//! Takes on disk: a simulated take of a real clip replays losslessly through the frame source,
//! and truncated, corrupted or newer takes are read as far as they can be with errors that name
//! the file, the frame and the byte offset.

use std::path::{Path, PathBuf};

use choreo_core::capture::rig::Rig;
use choreo_core::capture::studio::{Realism, Studio, StudioOptions};
use choreo_core::capture::take::stream::{Damage, HEADER_BYTES, StreamReader};
use choreo_core::capture::take::{
    CheckDepth, TakeError, TakeReplay, check_take, read_truth, record_simulated_take, repair_take,
};
use choreo_core::db::{MotionDb, OpenMode};
use choreo_core::sensors::{Channel, FrameSource, SensorFrame};

fn simulated(rig: &str, realism: Realism, seconds: f64) -> (Rig, Studio) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../sample-db/choreo.sqlite");
    let db = MotionDb::open(&path, OpenMode::ReadOnly).expect("the sample database");
    let clip = db
        .load_clip(db.find_clip("93_04").expect("a sample clip").clip_id)
        .expect("its frames");
    let rig = Rig::preset(rig).expect("a preset");
    let options = StudioOptions {
        realism,
        duration_s: seconds,
        ..StudioOptions::default()
    };
    let studio = Studio::new(&rig, &clip, options).expect("a studio");
    (rig, studio)
}

fn record(rig: &Rig, studio: &Studio, dir: &Path) {
    let mut calls = 0;
    let stats = record_simulated_take(studio, rig, dir, &mut |done, total| {
        calls += 1;
        assert!(done <= total);
    })
    .expect("the take records");
    assert!(calls > 0);
    assert_eq!(stats.frames.iter().sum::<u64>(), studio.jobs().len() as u64);
}

fn replay_all(dir: &Path) -> Result<Vec<SensorFrame>, TakeError> {
    let mut replay = TakeReplay::open(dir)?;
    let mut frames = Vec::new();
    while let Some(frame) = replay.next_take_frame()? {
        frames.push(frame);
    }
    Ok(frames)
}

fn stream_file(dir: &Path, name: &str) -> PathBuf {
    dir.join("streams").join(name)
}

#[test]
fn a_take_replays_every_frame_losslessly_in_arrival_order() {
    let (rig, studio) = simulated("hex6", Realism::FULL, 0.25);
    let dir = tempfile::tempdir().unwrap();
    let take = dir.path().join("take");
    record(&rig, &studio, &take);

    let mut replay = TakeReplay::open(&take).unwrap();
    assert_eq!(replay.streams(), studio.streams());
    assert_eq!(replay.rig().sensors.len(), rig.sensors.len());
    let source: &mut dyn FrameSource = &mut replay;
    let mut frames = Vec::new();
    while let Some(frame) = source.next_frame().unwrap() {
        frames.push(frame);
    }
    assert_eq!(frames.len(), studio.jobs().len());
    assert!(
        frames
            .windows(2)
            .all(|w| w[0].host_time_ns <= w[1].host_time_ns)
    );
    // Lossless: every frame is the studio's, bit for bit.
    for (frame, job) in frames.iter().zip(studio.jobs()).step_by(5) {
        assert_eq!(frame, &studio.render(job));
    }
    // Depth alone: the colour streams are skipped, the depth frames are the same.
    let mut depth_only = TakeReplay::open(&take)
        .unwrap()
        .only_channels(&[Channel::Depth]);
    let mut depth_frames = Vec::new();
    while let Some(frame) = depth_only.next_frame().unwrap() {
        depth_frames.push(frame);
    }
    let expected: Vec<&SensorFrame> = frames
        .iter()
        .filter(|f| f.image.channel() == Channel::Depth)
        .collect();
    assert!(!expected.is_empty() && expected.len() < frames.len());
    assert_eq!(depth_frames.iter().collect::<Vec<_>>(), expected);
    // The rig in the take is the nominal one; the truth file holds the true poses apart.
    let truth = read_truth(&take).unwrap();
    assert!(
        truth.joint_positions_m == studio.truth().joint_positions_m,
        "joints round trip"
    );
    for (read, made) in truth.streams.iter().zip(&studio.truth().streams) {
        assert_eq!(read.capture_times_s.len(), made.capture_times_s.len());
        let worst = read
            .capture_times_s
            .iter()
            .zip(&made.capture_times_s)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-12, "capture times round trip to {worst} s");
    }
    assert_ne!(
        truth.sensors[0].world_from_sensor,
        rig.sensors[0].world_from_sensor
    );
    assert_eq!(
        Rig::load(&take.join("rig.toml")).unwrap().sensors[0].world_from_sensor,
        rig.sensors[0].world_from_sensor
    );
    let check = check_take(&take, CheckDepth::Decode).unwrap();
    assert!(check.is_clean() && check.has_truth);
    assert_eq!(check.streams[1].frames, 30, "rgb1 at 120 fps for 0.25 s");
    // A take folder is never overwritten.
    let err = record_simulated_take(&studio, &rig, &take, &mut |_, _| {}).unwrap_err();
    assert!(matches!(err, TakeError::Exists { .. }), "{err}");
}

#[test]
fn damaged_takes_replay_to_the_damage_and_repair() {
    let (rig, studio) = simulated("hex6", Realism::IDEAL, 0.2);
    let dir = tempfile::tempdir().unwrap();
    let take = dir.path().join("take");
    record(&rig, &studio, &take);
    let whole = replay_all(&take).unwrap().len();

    // A recording killed mid-frame: the last record of tof1's depth is cut in half.
    let tof1 = stream_file(&take, "tof1.depth.frames");
    let bytes = std::fs::read(&tof1).unwrap();
    std::fs::write(&tof1, &bytes[..bytes.len() - 100]).unwrap();
    let frames = replay_all(&take).unwrap();
    assert_eq!(
        frames.len(),
        whole - 1,
        "replays up to the last complete frame"
    );
    let check = check_take(&take, CheckDepth::Decode).unwrap();
    assert!(!check.is_clean() && check.replays());
    assert!(matches!(
        check.streams[0].damage[..],
        [Damage::TornTail { .. }]
    ));
    let repairs = repair_take(&take).unwrap();
    assert_eq!(repairs.len(), 1);
    assert!(check_take(&take, CheckDepth::Decode).unwrap().is_clean());
    assert_eq!(replay_all(&take).unwrap().len(), whole - 1);

    // A flipped byte inside rgb1's third frame: replay names the file, frame and offset.
    let rgb1 = stream_file(&take, "rgb1.colour.frames");
    let mut reader = StreamReader::open(&rgb1).unwrap();
    let offsets: Vec<u64> =
        std::iter::from_fn(|| reader.next_record().unwrap().and_then(Result::ok))
            .map(|record| record.offset)
            .collect();
    assert_eq!(offsets[0], HEADER_BYTES);
    let mut bytes = std::fs::read(&rgb1).unwrap();
    bytes[offsets[2] as usize + 100] ^= 0x40;
    std::fs::write(&rgb1, &bytes).unwrap();
    let err = replay_all(&take).unwrap_err().to_string();
    assert!(
        err.contains("rgb1.colour.frames")
            && err.contains(&format!("frame 2 at byte {}", offsets[2]))
            && err.contains("checksum"),
        "{err}"
    );
    let check = check_take(&take, CheckDepth::Decode).unwrap();
    assert!(!check.replays());
    assert_eq!(
        check.streams[1].frames,
        24 - 1,
        "the other frames are found past the damage"
    );
    repair_take(&take).unwrap();
    assert_eq!(replay_all(&take).unwrap().len(), whole - 2);

    // A take from a newer Choreo is refused naming both versions.
    let meta = take.join("take.toml");
    let text = std::fs::read_to_string(&meta).unwrap();
    std::fs::write(&meta, text.replace("version = 1", "version = 9")).unwrap();
    let err = TakeReplay::open(&take).err().unwrap().to_string();
    assert!(
        err.contains("take.toml") && err.contains("version 9") && err.contains("version 1"),
        "{err}"
    );
    // A stream file that is not one.
    std::fs::write(&meta, text).unwrap();
    std::fs::write(&tof1, b"hello").unwrap();
    let err = TakeReplay::open(&take).err().unwrap().to_string();
    assert!(
        err.contains("tof1.depth.frames") && err.contains("header"),
        "{err}"
    );
}
