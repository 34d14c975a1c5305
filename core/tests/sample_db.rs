//! The committed sample database (`sample-db/choreo.sqlite`) against the shared data it was built
//! from.

use std::path::{Path, PathBuf};

use choreo_core::db::sample::{SAMPLE_CREATED_UNIX_S, build_sample};
use choreo_core::db::{MotionDb, OpenMode};
use choreo_core::motion::Category;

fn sample_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../sample-db/choreo.sqlite")
}

fn shared() -> PathBuf {
    choreo_core::shared_data::locate().expect("shared data folder")
}

#[test]
fn the_sample_holds_every_shared_clip_and_passes_check() {
    let path = sample_path();
    let before = std::fs::read(&path).unwrap();
    let db = MotionDb::open(&path, OpenMode::ReadOnly).unwrap();
    let report = db.check().unwrap();
    assert!(report.is_ok(), "{:?}", report.problems);
    let shared = shared();
    let files = choreo_core::io::bvh::files_under(&shared.join("mocap")).unwrap();
    assert!(files.len() >= 51, "{} shared clips", files.len());
    let clips = db.clips().unwrap();
    assert_eq!(clips.len(), files.len(), "one clip per shared file");
    for file in &files {
        let relative = file
            .strip_prefix(&shared)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        let clip = clips
            .iter()
            .find(|c| c.source == format!("{relative} (shared data)"))
            .unwrap_or_else(|| panic!("{relative} is not in the sample"));
        let text = std::fs::read_to_string(file).unwrap();
        let bvh = choreo_core::io::bvh::parse(&text).unwrap();
        let folder = file
            .parent()
            .unwrap()
            .file_name()
            .unwrap()
            .to_str()
            .unwrap();
        // The presets: salsa really runs at 60 fps, modern's frame 0 is a T-pose.
        let (frames, fps) = match folder {
            "cmu-salsa" => (bvh.frame_count, 60.0),
            "cmu-modern" => (bvh.frame_count - 1, bvh.fps()),
            _ => (bvh.frame_count, bvh.fps()),
        };
        let source_duration_s = frames as f64 / fps;
        assert_eq!(clip.fps, 30.0, "{relative}");
        assert!(
            (f64::from(clip.duration_s()) - source_duration_s).abs() <= 1.0 / 30.0 + 1e-6,
            "{relative}: {} s stored, {source_duration_s} s in the file",
            clip.duration_s()
        );
        assert!(
            (1.45..2.0).contains(&clip.standing_height_m),
            "{relative}: standing height {} m",
            clip.standing_height_m
        );
        assert!(clip.licence.contains("NSF EIA-0196217"), "{relative}");
        assert!(
            clip.notes.contains("category: "),
            "{relative}: {}",
            clip.notes
        );
    }
    let counts: Vec<(String, u32)> = db
        .categories()
        .unwrap()
        .into_iter()
        .filter(|c| c.clip_count > 0)
        .map(|c| (c.category.label().to_owned(), c.clip_count))
        .collect();
    let expected = [
        ("Ballet", 10),
        ("Modern", 9),
        ("Latin", 28),
        ("Other", 1),
        ("Swing", 3),
    ];
    assert_eq!(
        counts,
        expected.map(|(l, n)| (l.to_owned(), n)).to_vec(),
        "clips per category"
    );
    assert!(
        db.clips()
            .unwrap()
            .iter()
            .any(|c| c.category == Category::User("Swing".to_owned()))
    );
    let features = db.feature_columns().unwrap();
    assert_eq!(features.len(), files.len());
    drop(db);
    assert_eq!(
        std::fs::read(&path).unwrap(),
        before,
        "reading changed the sample"
    );
}

#[test]
fn rebuilding_the_sample_reproduces_its_clips() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("choreo.sqlite");
    let built = build_sample(&shared(), &out, SAMPLE_CREATED_UNIX_S, &mut |_, _, _| {}).unwrap();
    let rebuilt = MotionDb::open(&out, OpenMode::ReadOnly).unwrap();
    let committed = MotionDb::open(&sample_path(), OpenMode::ReadOnly).unwrap();
    let key = |db: &MotionDb| -> Vec<(String, String, u32, String)> {
        db.clips()
            .unwrap()
            .into_iter()
            .map(|c| {
                let hash = c.content_hash_hex();
                (c.name, c.category.as_str().to_owned(), c.frame_count, hash)
            })
            .collect()
    };
    assert_eq!(built.len(), rebuilt.clips().unwrap().len());
    assert_eq!(
        key(&rebuilt),
        key(&committed),
        "the committed sample is stale: run `choreo db build-sample`"
    );
}
