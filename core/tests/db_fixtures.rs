//! Databases written by earlier versions keep opening: `fixtures/motion-db-v<N>.sqlite` is a
//! database as schema version N wrote it (v1: CMU 93_04 imported by `choreo db import --category
//! Swing`, then switched to rollback-journal mode so it is a single file). A migration that
//! breaks opening or reading one fails here.

use std::path::Path;

use choreo_core::db::{MotionDb, OpenMode};
use choreo_core::motion::Category;

#[test]
fn the_version_1_database_opens_reads_and_upgrades() {
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/motion-db-v1.sqlite");
    // Work on a copy: opening read-write upgrades and switches to WAL.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("old.sqlite");
    std::fs::copy(&fixture, &path).unwrap();
    for mode in [OpenMode::ReadOnly, OpenMode::ReadWrite] {
        let db = MotionDb::open(&path, mode).unwrap();
        let clips = db.clips().unwrap();
        assert_eq!(clips.len(), 1, "{mode:?}");
        let clip = &clips[0];
        assert_eq!(
            (
                clip.name.as_str(),
                &clip.category,
                clip.frame_count,
                clip.fps
            ),
            ("93_04", &Category::User("Swing".to_owned()), 127, 30.0)
        );
        let loaded = db.load_clip(clip.clip_id).unwrap();
        assert_eq!(loaded.frame_count(), 127);
        assert_eq!(db.feature_columns().unwrap().len(), 1);
        let report = db.check().unwrap();
        assert!(report.is_ok(), "{mode:?}: {:?}", report.problems);
    }
}
