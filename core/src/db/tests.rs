//! Database tests on real SQLite files in temporary folders.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use glam::{Quat, Vec3};

use super::codec::ROTATION_ERROR_BOUND_RAD;
use super::schema::{APPLICATION_ID, SCHEMA_VERSION};
use super::store::FailPoint;
use super::*;
use crate::motion::features::{FEATURE_DIMS, PostureFeatures};
use crate::motion::{Category, Clip, ClipMeta};
use crate::skeleton::{JOINT_COUNT, Skeleton};

/// A clip whose every joint rotates differently over time (seeded, deterministic).
fn moving_clip(name: &str, seed: u32, frame_count: usize) -> Clip {
    let mut rotations = Vec::with_capacity(frame_count * JOINT_COUNT);
    let mut roots = Vec::with_capacity(frame_count);
    for frame in 0..frame_count {
        let t = frame as f32 / 30.0 + seed as f32;
        roots.push(Vec3::new(
            0.3 * t.sin(),
            0.95 + 0.05 * (2.0 * t).cos(),
            0.1 * t,
        ));
        for joint in 0..JOINT_COUNT {
            let phase = t * (0.5 + 0.13 * joint as f32) + joint as f32;
            rotations.push(Quat::from_euler(
                glam::EulerRot::ZYX,
                1.3 * phase.sin(),
                0.9 * (1.7 * phase).cos(),
                2.9 * (0.6 * phase).sin(),
            ));
        }
    }
    let meta = ClipMeta {
        name: name.to_owned(),
        category: Category::Modern,
        source: format!("synthetic seed {seed}"),
        licence: "CC0".to_owned(),
        notes: "made by the test".to_owned(),
    };
    Clip::new(meta, 30.0, Skeleton::default(), roots, rotations).unwrap()
}

fn new_db(dir: &tempfile::TempDir) -> (MotionDb, PathBuf) {
    let path = dir.path().join("motion.sqlite");
    (MotionDb::create(&path).unwrap(), path)
}

/// Every table's rows and the schema version, as text (blobs hashed): two equal dumps mean equal
/// database contents.
fn dump(db: &MotionDb) -> String {
    let conn = &db.conn;
    let mut out = String::new();
    let version: i32 = conn
        .pragma_query_value(None, "user_version", |r| r.get(0))
        .unwrap();
    out.push_str(&format!("user_version {version}\n"));
    for table in ["categories", "clips", "clip_frames", "clip_features"] {
        let mut stmt = conn
            .prepare(&format!("SELECT * FROM {table} ORDER BY rowid"))
            .unwrap();
        let columns = stmt.column_count();
        let mut rows = stmt.query([]).unwrap();
        while let Some(row) = rows.next().unwrap() {
            out.push_str(table);
            for i in 0..columns {
                let value = match row.get_ref(i).unwrap() {
                    rusqlite::types::ValueRef::Blob(b) => blake3::hash(b).to_hex().to_string(),
                    other => format!("{other:?}"),
                };
                out.push(' ');
                out.push_str(&value);
            }
            out.push('\n');
        }
    }
    out
}

/// Rotation angle between two unit quaternions, accurate for tiny angles (unlike `acos` of the
/// dot product in f32, whose resolution near 0 is about 7e-4 rad).
pub(super) fn angle_between(a: Quat, b: Quat) -> f32 {
    let [ax, ay, az, aw] = a.to_array().map(f64::from);
    let [bx, by, bz, bw] = b.to_array().map(f64::from);
    // Vector part of conj(a) * b.
    let x = aw * bx - ax * bw - ay * bz + az * by;
    let y = aw * by + ax * bz - ay * bw - az * bx;
    let z = aw * bz - ax * by + ay * bx - az * bw;
    (2.0 * (x * x + y * y + z * z).sqrt().min(1.0).asin()) as f32
}

/// Largest rotation and joint-position differences between two clips of equal length.
fn clip_errors(a: &Clip, b: &Clip) -> (f32, f32) {
    assert_eq!(a.frame_count(), b.frame_count(), "frame counts");
    let rotation_rad = a
        .local_rotations
        .iter()
        .zip(&b.local_rotations)
        .map(|(&x, &y)| angle_between(x, y))
        .fold(0.0, f32::max);
    let mut position_m = 0.0_f32;
    for frame in 0..a.frame_count() {
        let (pa, pb) = (a.joint_positions(frame), b.joint_positions(frame));
        for (x, y) in pa.iter().zip(&pb) {
            position_m = position_m.max(x.distance(*y));
        }
    }
    (rotation_rad, position_m)
}

#[test]
fn create_sets_up_the_schema_and_refuses_existing_files() {
    let dir = tempfile::tempdir().unwrap();
    let (db, path) = new_db(&dir);
    let conn = &db.conn;
    let version: i32 = conn
        .pragma_query_value(None, "user_version", |r| r.get(0))
        .unwrap();
    let application_id: i32 = conn
        .pragma_query_value(None, "application_id", |r| r.get(0))
        .unwrap();
    let journal: String = conn
        .pragma_query_value(None, "journal_mode", |r| r.get(0))
        .unwrap();
    let foreign_keys: bool = conn
        .pragma_query_value(None, "foreign_keys", |r| r.get(0))
        .unwrap();
    assert_eq!(
        (version, application_id, journal.as_str(), foreign_keys),
        (SCHEMA_VERSION, APPLICATION_ID, "wal", true)
    );
    let categories: Vec<Category> = db
        .categories()
        .unwrap()
        .into_iter()
        .map(|c| c.category)
        .collect();
    assert_eq!(categories, Category::BUILT_IN.to_vec());
    let before = dump(&db);
    drop(db);
    let err = MotionDb::create(&path).unwrap_err();
    assert!(matches!(err, DbError::AlreadyExists { .. }), "{err}");
    // Reopening runs no migration again.
    let db = MotionDb::open(&path, OpenMode::ReadWrite).unwrap();
    assert_eq!(dump(&db), before);
}

#[test]
fn clips_round_trip_within_the_stated_bound() {
    let dir = tempfile::tempdir().unwrap();
    let (mut db, path) = new_db(&dir);
    let clip = moving_clip("spin", 1, 400);
    let clip_id = db.import_clip(&clip).unwrap().clip_id();
    drop(db);
    let db = MotionDb::open(&path, OpenMode::ReadOnly).unwrap();
    let loaded = db.load_clip(clip_id).unwrap();
    assert_eq!(loaded.meta, clip.meta);
    assert_eq!(loaded.fps, clip.fps);
    assert_eq!(loaded.skeleton, clip.skeleton);
    assert_eq!(
        loaded.root_positions_m, clip.root_positions_m,
        "roots are lossless"
    );
    let (rotation_rad, position_m) = clip_errors(&clip, &loaded);
    assert!(
        rotation_rad <= ROTATION_ERROR_BOUND_RAD,
        "{rotation_rad} rad"
    );
    assert!(position_m < 1e-3, "{position_m} m");
    let summary = db.clip_summary(clip_id).unwrap();
    assert_eq!(summary.frame_count, 400);
    assert!((summary.duration_s() - 400.0 / 30.0).abs() < 1e-4);
    assert!((summary.standing_height_m - clip.skeleton.standing_height_m()).abs() < 1e-6);
    assert_eq!(summary.content_hash_hex().len(), 64);
}

#[test]
fn duplicates_are_recognised_by_content() {
    let dir = tempfile::tempdir().unwrap();
    let (mut db, _) = new_db(&dir);
    let clip = moving_clip("a", 2, 90);
    let first = db.import_clip(&clip).unwrap();
    let ImportOutcome::Inserted(clip_id) = first else {
        panic!("first import must insert, got {first:?}");
    };
    let mut renamed = clip.clone();
    renamed.meta.name = "b".to_owned();
    renamed.meta.category = Category::Ballet;
    assert_eq!(
        db.import_clip(&renamed).unwrap(),
        ImportOutcome::Duplicate(clip_id)
    );
    let mut changed = clip;
    changed.root_positions_m[45].y += 0.01;
    assert!(matches!(
        db.import_clip(&changed).unwrap(),
        ImportOutcome::Inserted(_)
    ));
    assert_eq!(db.clips().unwrap().len(), 2);
}

#[test]
fn a_failure_between_inserts_leaves_the_database_as_before() {
    let dir = tempfile::tempdir().unwrap();
    let (mut db, path) = new_db(&dir);
    db.import_clip(&moving_clip("kept", 3, 60)).unwrap();
    let before = dump(&db);
    let mut user_clip = moving_clip("new", 4, 120);
    user_clip.meta.category = Category::User("Tango".to_owned());
    for point in [
        FailPoint::AfterClipRow,
        FailPoint::AfterFrames,
        FailPoint::BeforeCommit,
    ] {
        db.fail_hook = Some(Box::new(move |at| {
            if at == point {
                Err(DbError::Injected(at))
            } else {
                Ok(())
            }
        }));
        let err = db.import_clip(&user_clip).unwrap_err();
        assert!(matches!(err, DbError::Injected(p) if p == point), "{err}");
        assert_eq!(dump(&db), before, "after failing at {point:?}");
    }
    db.fail_hook = None;
    drop(db);
    let mut db = MotionDb::open(&path, OpenMode::ReadWrite).unwrap();
    assert_eq!(dump(&db), before);
    assert!(db.check().unwrap().is_ok());
    assert!(matches!(
        db.import_clip(&user_clip).unwrap(),
        ImportOutcome::Inserted(_)
    ));
}

#[test]
fn a_full_disk_leaves_the_database_as_before() {
    let dir = tempfile::tempdir().unwrap();
    let (mut db, _) = new_db(&dir);
    db.import_clip(&moving_clip("kept", 5, 60)).unwrap();
    let before = dump(&db);
    // SQLite reports SQLITE_FULL when the file would grow past max_page_count, as on a full disk.
    let pages: i64 = db
        .conn
        .pragma_query_value(None, "page_count", |r| r.get(0))
        .unwrap();
    db.conn
        .pragma_update(None, "max_page_count", pages + 3)
        .unwrap();
    let err = db.import_clip(&moving_clip("big", 6, 3000)).unwrap_err();
    let DbError::Sqlite(sqlite) = &err else {
        panic!("expected a SQLite error, got {err}");
    };
    assert_eq!(
        sqlite.sqlite_error_code(),
        Some(rusqlite::ErrorCode::DiskFull)
    );
    assert_eq!(dump(&db), before);
    assert!(db.check().unwrap().is_ok());
}

const KILL_CHILD_DB_ENV: &str = "CHOREO_TEST_KILL_CHILD_DB";
const KILL_CHILD_MARKER_ENV: &str = "CHOREO_TEST_KILL_CHILD_MARKER";

/// The child half of [`a_killed_import_leaves_the_last_commit`]: when run by it, imports a large
/// clip and stops forever between the frame and feature inserts, after telling the parent.
#[test]
fn kill_child_writer() {
    let (Some(db_path), Some(marker)) = (
        std::env::var_os(KILL_CHILD_DB_ENV),
        std::env::var_os(KILL_CHILD_MARKER_ENV),
    ) else {
        return;
    };
    let mut db = MotionDb::open(Path::new(&db_path), OpenMode::ReadWrite).unwrap();
    // A tiny page cache makes SQLite spill the uncommitted frames into the WAL file.
    db.conn.pragma_update(None, "cache_size", 8).unwrap();
    db.fail_hook = Some(Box::new(move |at| {
        if at == FailPoint::AfterFrames {
            std::fs::write(&marker, b"inside the transaction").unwrap();
            loop {
                std::thread::sleep(std::time::Duration::from_secs(1));
            }
        }
        Ok(())
    }));
    db.import_clip(&moving_clip("doomed", 7, 4000)).unwrap();
    unreachable!("the parent kills this process before the import commits");
}

#[test]
fn a_killed_import_leaves_the_last_commit() {
    let dir = tempfile::tempdir().unwrap();
    let (mut db, path) = new_db(&dir);
    db.import_clip(&moving_clip("one", 8, 60)).unwrap();
    db.import_clip(&moving_clip("two", 9, 60)).unwrap();
    let before = dump(&db);
    drop(db);
    let marker = dir.path().join("child-is-inside");
    let mut child = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "db::tests::kill_child_writer",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(KILL_CHILD_DB_ENV, &path)
        .env(KILL_CHILD_MARKER_ENV, &marker)
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while !marker.exists() {
        assert!(
            start.elapsed().as_secs() < 120,
            "child never reached the fail point"
        );
        if let Some(status) = child.try_wait().unwrap() {
            panic!("child exited early: {status}");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let wal = PathBuf::from(format!("{}-wal", path.display()));
    let wal_bytes = std::fs::metadata(&wal).map(|m| m.len()).unwrap_or(0);
    assert!(
        wal_bytes > 100_000,
        "uncommitted frames spilled into the WAL ({wal_bytes} bytes)"
    );
    child.kill().unwrap();
    child.wait().unwrap();
    let db = MotionDb::open(&path, OpenMode::ReadWrite).unwrap();
    assert_eq!(dump(&db), before);
    let report = db.check().unwrap();
    assert!(report.is_ok(), "{:?}", report.problems);
    assert_eq!(report.clips_checked, 2);
}

/// Hash of the file's bytes and whether SQLite's side files exist.
fn file_state(path: &Path) -> (String, bool, bool) {
    let side = |suffix: &str| PathBuf::from(format!("{}{suffix}", path.display())).exists();
    let hash = blake3::hash(&std::fs::read(path).unwrap())
        .to_hex()
        .to_string();
    (hash, side("-wal"), side("-shm"))
}

#[test]
fn a_newer_database_is_refused_and_left_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let (mut db, path) = new_db(&dir);
    db.import_clip(&moving_clip("future", 10, 30)).unwrap();
    db.conn
        .pragma_update(None, "user_version", SCHEMA_VERSION + 1)
        .unwrap();
    db.conn
        .pragma_update(None, "journal_mode", "DELETE")
        .unwrap();
    drop(db);
    let before = file_state(&path);
    for mode in [OpenMode::ReadWrite, OpenMode::ReadOnly] {
        let err = MotionDb::open(&path, mode).unwrap_err();
        assert!(
            matches!(err, DbError::NewerVersion { found, .. } if found == SCHEMA_VERSION + 1),
            "{err}"
        );
        let message = err.to_string();
        assert!(
            message.contains(&path.display().to_string()) && message.contains("newer"),
            "{message}"
        );
        assert_eq!(file_state(&path), before, "{mode:?} open changed the file");
    }
    let err = MotionDb::open_or_create(&path).unwrap_err();
    assert!(matches!(err, DbError::NewerVersion { .. }), "{err}");
    assert_eq!(file_state(&path), before);
}

#[test]
fn damaged_and_foreign_files_are_refused_and_left_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let (mut db, good) = new_db(&dir);
    db.import_clip(&moving_clip("x", 11, 200)).unwrap();
    db.conn
        .pragma_update(None, "journal_mode", "DELETE")
        .unwrap();
    drop(db);
    let good_bytes = std::fs::read(&good).unwrap();

    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("empty.sqlite", Vec::new()),
        (
            "text.sqlite",
            b"not a database at all, just some text\n".repeat(50),
        ),
        ("bvh.sqlite", b"HIERARCHY\nROOT Hips\n{\n".to_vec()),
        // A real header followed by garbage pages.
        ("garbled.sqlite", {
            let mut bytes = good_bytes.clone();
            for b in &mut bytes[100..] {
                *b = b.wrapping_mul(31).wrapping_add(7);
            }
            bytes
        }),
        // The header says more pages than the file holds.
        (
            "truncated.sqlite",
            good_bytes[..good_bytes.len() / 3].to_vec(),
        ),
    ];
    for (name, bytes) in cases {
        let path = dir.path().join(name);
        std::fs::write(&path, &bytes).unwrap();
        for mode in [OpenMode::ReadWrite, OpenMode::ReadOnly] {
            let before = file_state(&path);
            match MotionDb::open(&path, mode) {
                Err(err) => {
                    assert!(
                        matches!(
                            err,
                            DbError::NotSqlite { .. }
                                | DbError::Corrupt { .. }
                                | DbError::ForeignDatabase { .. }
                        ),
                        "{name}: {err}"
                    );
                    assert!(err.to_string().contains(name), "{name}: {err}");
                }
                // A truncated file whose first pages survive may open; `check` must then fail.
                Ok(db) => {
                    let report = db.check();
                    assert!(
                        report.as_ref().map_or(true, |r| !r.is_ok()),
                        "{name} {mode:?} passed check"
                    );
                }
            }
            assert_eq!(
                file_state(&path),
                before,
                "{name} {mode:?} changed the file"
            );
        }
    }

    // Another application's SQLite database.
    let foreign = dir.path().join("foreign.sqlite");
    {
        let conn = rusqlite::Connection::open(&foreign).unwrap();
        conn.execute_batch("CREATE TABLE notes (body TEXT); INSERT INTO notes VALUES ('hi');")
            .unwrap();
    }
    let before = file_state(&foreign);
    let err = MotionDb::open(&foreign, OpenMode::ReadWrite).unwrap_err();
    assert!(matches!(err, DbError::ForeignDatabase { .. }), "{err}");
    assert_eq!(file_state(&foreign), before);
    let missing = dir.path().join("missing.sqlite");
    let err = MotionDb::open(&missing, OpenMode::ReadOnly).unwrap_err();
    assert!(matches!(err, DbError::Io { .. }), "{err}");
    assert!(!missing.exists());
}

#[test]
fn read_only_mode_refuses_writes_and_never_modifies_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let (mut db, path) = new_db(&dir);
    let clip_id = db
        .import_clip(&moving_clip("ro", 12, 50))
        .unwrap()
        .clip_id();
    drop(db);
    let before = file_state(&path);
    let mut db = MotionDb::open(&path, OpenMode::ReadOnly).unwrap();
    assert_eq!(db.mode(), OpenMode::ReadOnly);
    assert_eq!(db.clips().unwrap().len(), 1);
    db.load_clip(clip_id).unwrap();
    assert!(db.check().unwrap().is_ok());
    let errors = [
        db.import_clip(&moving_clip("more", 13, 10)).unwrap_err(),
        db.delete_clip(clip_id).unwrap_err(),
        db.set_category(clip_id, &Category::Ballet).unwrap_err(),
        db.import_files_with(
            std::slice::from_ref(&path),
            &Category::Other,
            &|_| unreachable!("nothing is read in read-only mode"),
            &mut |_| {},
            &AtomicBool::new(false),
        )
        .unwrap_err(),
    ];
    for err in errors {
        assert!(matches!(err, DbError::ReadOnly { .. }), "{err}");
    }
    // Even SQL that bypasses the API cannot write.
    assert!(db.conn.execute("DELETE FROM clips", []).is_err());
    drop(db);
    // A read-only reader of a WAL database leaves SQLite's (empty) side files, never a change.
    assert_eq!(file_state(&path).0, before.0);
    let wal = PathBuf::from(format!("{}-wal", path.display()));
    assert_eq!(std::fs::metadata(&wal).map_or(0, |m| m.len()), 0);
}

#[test]
fn stored_features_match_features_of_the_loaded_clip() {
    let dir = tempfile::tempdir().unwrap();
    let (mut db, _) = new_db(&dir);
    let a = db.import_clip(&moving_clip("a", 14, 77)).unwrap().clip_id();
    let mut ballet = moving_clip("b", 15, 31);
    ballet.skeleton = Skeleton::default().scaled(0.8);
    ballet.meta.category = Category::Ballet;
    let b = db.import_clip(&ballet).unwrap().clip_id();
    let all = db.feature_columns().unwrap();
    // Clips order: ballet before modern.
    assert_eq!(
        all.iter().map(|f| f.clip_id).collect::<Vec<_>>(),
        vec![b, a]
    );
    for stored in all {
        let clip = db.load_clip(stored.clip_id).unwrap();
        assert_eq!(stored.category, clip.meta.category);
        assert_eq!(stored.frame_count as usize, clip.frame_count());
        assert_eq!(stored.fps, clip.fps);
        assert_eq!(stored.columns.len(), FEATURE_DIMS * clip.frame_count());
        let height_m = clip.skeleton.standing_height_m();
        for frame in 0..clip.frame_count() {
            let expected =
                PostureFeatures::from_positions(&clip.joint_positions(frame), height_m).to_array();
            for (dim, value) in expected.into_iter().enumerate() {
                let got = stored.column(dim)[frame];
                assert!(
                    (got - value).abs() <= FEATURE_TOLERANCE,
                    "clip {} frame {frame} dim {dim}: {got} vs {value}",
                    stored.clip_id
                );
            }
        }
        assert_eq!(db.clip_features(stored.clip_id).unwrap(), stored);
    }
}

#[test]
fn clips_are_found_by_id_or_name() {
    let dir = tempfile::tempdir().unwrap();
    let (mut db, _) = new_db(&dir);
    let salsa = db
        .import_clip(&moving_clip("Salsa 1", 16, 20))
        .unwrap()
        .clip_id();
    let twin_a = db
        .import_clip(&moving_clip("twin", 17, 20))
        .unwrap()
        .clip_id();
    let twin_b = db
        .import_clip(&moving_clip("twin", 18, 20))
        .unwrap()
        .clip_id();
    assert_eq!(db.find_clip(&salsa.to_string()).unwrap().clip_id, salsa);
    assert_eq!(db.find_clip(&format!("#{salsa}")).unwrap().clip_id, salsa);
    assert_eq!(db.find_clip("Salsa 1").unwrap().clip_id, salsa);
    assert_eq!(db.find_clip("salsa 1").unwrap().clip_id, salsa);
    let err = db.find_clip("twin").unwrap_err();
    assert!(
        matches!(&err, DbError::AmbiguousName { clip_ids, .. } if *clip_ids == vec![twin_a, twin_b]),
        "{err}"
    );
    assert!(matches!(
        db.find_clip("nope").unwrap_err(),
        DbError::NoClipNamed(_)
    ));
    assert!(matches!(
        db.load_clip(ClipId(999)).unwrap_err(),
        DbError::NoSuchClip(ClipId(999))
    ));
}

#[test]
fn categories_follow_clips_and_deletes_cascade() {
    let dir = tempfile::tempdir().unwrap();
    let (mut db, _) = new_db(&dir);
    let a = db.import_clip(&moving_clip("a", 19, 20)).unwrap().clip_id();
    let b = db.import_clip(&moving_clip("b", 20, 20)).unwrap().clip_id();
    db.set_category(a, &Category::User("Swing".to_owned()))
        .unwrap();
    // User category keys are matched ignoring case.
    db.set_category(b, &Category::User("swing".to_owned()))
        .unwrap();
    let counts: Vec<(String, u32)> = db
        .categories()
        .unwrap()
        .into_iter()
        .map(|c| (c.category.label().to_owned(), c.clip_count))
        .collect();
    assert_eq!(
        counts.last().unwrap(),
        &("Swing".to_owned(), 2),
        "{counts:?}"
    );
    assert_eq!(db.clip_summary(b).unwrap().category.label(), "Swing");
    db.delete_clip(a).unwrap();
    db.delete_clip(b).unwrap();
    assert!(matches!(
        db.delete_clip(b).unwrap_err(),
        DbError::NoSuchClip(_)
    ));
    assert_eq!(db.categories().unwrap().len(), Category::BUILT_IN.len());
    let orphans: i64 = db
        .conn
        .query_row(
            "SELECT (SELECT count(*) FROM clip_frames) + (SELECT count(*) FROM clip_features)",
            [],
            |r| r.get(0),
        )
        .unwrap();
    assert_eq!(orphans, 0, "frames and features go with their clip");
}

#[test]
fn check_finds_tampered_blobs() {
    let dir = tempfile::tempdir().unwrap();
    let (mut db, _) = new_db(&dir);
    let a = db.import_clip(&moving_clip("a", 21, 40)).unwrap().clip_id();
    let b = db.import_clip(&moving_clip("b", 22, 40)).unwrap().clip_id();
    let report = db.check().unwrap();
    assert!(report.is_ok(), "{:?}", report.problems);
    assert_eq!((report.clips_checked, report.frames_checked), (2, 80));
    db.conn
        .execute(
            "UPDATE clip_frames SET frames = zeroblob(length(frames)) WHERE clip_id = ?1",
            [a.0],
        )
        .unwrap();
    db.conn
        .execute(
            "UPDATE clips SET standing_height_m = 1.0 WHERE clip_id = ?1",
            [b.0],
        )
        .unwrap();
    db.conn
        .execute(
            "UPDATE clip_features SET columns = x'00' WHERE clip_id = ?1",
            [b.0],
        )
        .unwrap();
    let problems = db.check().unwrap().problems;
    assert!(
        problems
            .iter()
            .any(|p| p.starts_with(&format!("clip {a}: content hash"))),
        "{problems:?}"
    );
    assert!(
        problems
            .iter()
            .any(|p| p.starts_with(&format!("clip {b}:")) && p.contains("bytes")),
        "{problems:?}"
    );
    assert!(
        problems
            .iter()
            .any(|p| p.starts_with(&format!("clip {b}: standing height"))),
        "{problems:?}"
    );
}

#[test]
fn file_imports_go_on_past_bad_files_and_stop_when_cancelled() {
    let dir = tempfile::tempdir().unwrap();
    let (mut db, _) = new_db(&dir);
    let folder = dir.path().join("takes");
    std::fs::create_dir(&folder).unwrap();
    for name in ["a.bvh", "b.bvh", "bad.bvh", "c.BVH", "ignored.txt"] {
        std::fs::write(folder.join(name), name).unwrap();
    }
    let extra = dir.path().join("extra.bvh");
    std::fs::write(&extra, "a.bvh").unwrap();
    // The test loader makes a clip from the file's text: "a.bvh" twice gives a duplicate.
    let load = |path: &Path| -> Result<Clip, ImportFileError> {
        let text = std::fs::read_to_string(path).map_err(|e| ImportFileError::Read(e.into()))?;
        if text.starts_with("bad") {
            return Err(ImportFileError::Read("line 3: expected a number".into()));
        }
        let seed = text.bytes().map(u32::from).sum();
        Ok(moving_clip(&text, seed, 15))
    };
    let mut seen = Vec::new();
    let report = db
        .import_files_with(
            &[folder.clone(), extra.clone()],
            &Category::Latin,
            &load,
            &mut |p| seen.push((p.done, p.total)),
            &AtomicBool::new(false),
        )
        .unwrap();
    assert_eq!(seen, (1..=5).map(|i| (i, 5)).collect::<Vec<_>>());
    let names = |files: &[ImportedFile]| -> Vec<String> {
        files
            .iter()
            .map(|f| f.path.file_name().unwrap().to_string_lossy().into_owned())
            .collect()
    };
    assert_eq!(names(&report.imported), ["a.bvh", "b.bvh", "c.BVH"]);
    assert_eq!(names(&report.duplicates), ["extra.bvh"]);
    assert_eq!(report.duplicates[0].clip_id, report.imported[0].clip_id);
    assert_eq!(report.skipped.len(), 1);
    assert_eq!(report.skipped[0].path, folder.join("bad.bvh"));
    assert_eq!(
        report.skipped[0].error.to_string(),
        "line 3: expected a number"
    );
    assert!(!report.cancelled);
    assert!(
        db.clips()
            .unwrap()
            .iter()
            .all(|c| c.category == Category::Latin)
    );

    let cancel = AtomicBool::new(false);
    let report = db
        .import_files_with(
            &[folder],
            &Category::Other,
            &load,
            &mut |p| {
                if p.done == 1 {
                    cancel.store(true, std::sync::atomic::Ordering::Relaxed);
                }
            },
            &cancel,
        )
        .unwrap();
    assert!(report.cancelled);
    assert_eq!(
        report.duplicates.len(),
        1,
        "only a was stored before the cancel"
    );
}

#[test]
fn a_read_only_database_copies_whole_and_never_over_an_existing_file() {
    let dir = tempfile::tempdir().unwrap();
    let (mut db, path) = new_db(&dir);
    for (seed, name) in [(1, "first"), (2, "second")] {
        db.import_clip(&moving_clip(name, seed, 90)).unwrap();
    }
    drop(db);
    let source = MotionDb::open(&path, OpenMode::ReadOnly).unwrap();
    let copy_path = dir.path().join("library.sqlite");
    source.copy_to(&copy_path).unwrap();
    let mut copy = MotionDb::open(&copy_path, OpenMode::ReadWrite).unwrap();
    assert_eq!(dump(&copy), dump(&source));
    // The copy is a database of its own: writing to it leaves the source as it was.
    let first = copy.find_clip("first").unwrap().clip_id;
    copy.delete_clip(first).unwrap();
    assert_eq!(copy.clips().unwrap().len(), 1);
    assert_eq!(source.clips().unwrap().len(), 2);
    let error = source.copy_to(&copy_path).unwrap_err();
    assert!(matches!(error, DbError::AlreadyExists { .. }), "{error}");
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|name| name.contains(".partial-"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}
