//! `choreo db …` run as a real process on temporary databases and the real shared clips.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use choreo_core::db::{MotionDb, OpenMode};

fn choreo(db: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_choreo"))
        .arg("--db")
        .arg(db)
        .args(args)
        .env_remove("CHOREO_DB")
        .output()
        .expect("the choreo binary runs")
}

fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

fn assert_success(output: &Output) {
    assert!(
        output.status.success(),
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        output.status,
        stdout(output),
        stderr(output)
    );
}

fn mocap(folder: &str) -> PathBuf {
    choreo_core::shared_data::locate()
        .expect("shared data folder")
        .join("mocap")
        .join(folder)
}

fn path_str(path: &Path) -> &str {
    path.to_str().expect("UTF-8 temp path")
}

#[test]
fn import_list_show_export_check_on_real_clips() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("choreo.sqlite");
    let charleston = mocap("cmu-charleston");

    let output = choreo(
        &db,
        &["db", "import", path_str(&charleston), "--category", "Swing"],
    );
    assert_success(&output);
    let text = stdout(&output);
    for name in ["93_04", "93_05", "93_08"] {
        assert!(
            text.lines()
                .any(|l| l.starts_with("imported") && l.contains(name)),
            "{text}"
        );
    }
    assert!(
        text.lines()
            .last()
            .unwrap()
            .starts_with("3 imported, 0 duplicates, 0 failed"),
        "{text}"
    );

    // The same files again are recognised by content.
    let output = choreo(
        &db,
        &["db", "import", path_str(&charleston), "--category", "other"],
    );
    assert_success(&output);
    assert!(
        stdout(&output).contains("0 imported, 3 duplicates, 0 failed"),
        "{}",
        stdout(&output)
    );

    let output = choreo(&db, &["db", "list"]);
    assert_success(&output);
    let text = stdout(&output);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 5, "header, 3 clips, total:\n{text}");
    assert!(
        lines[0].split_whitespace().eq([
            "ID", "NAME", "CATEGORY", "FRAMES", "DURATION", "FPS", "HEIGHT"
        ]),
        "{text}"
    );
    let opened = MotionDb::open(&db, OpenMode::ReadOnly).unwrap();
    for (line, clip) in lines[1..4].iter().zip(opened.clips().unwrap()) {
        let fields: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(fields[0], clip.clip_id.to_string(), "{line}");
        assert_eq!(fields[1], clip.name);
        assert_eq!(fields[2], "Swing");
        assert_eq!(fields[3], clip.frame_count.to_string());
        assert_eq!(fields[5], "30");
    }
    assert!(lines[4].starts_with("3 clips, "), "{text}");
    let output = choreo(&db, &["db", "list", "--category", "ballet"]);
    assert_success(&output);
    assert_eq!(stdout(&output).lines().count(), 2, "{}", stdout(&output));

    let output = choreo(&db, &["db", "show", "93_05"]);
    assert_success(&output);
    let text = stdout(&output);
    let clip = opened.find_clip("93_05").unwrap();
    assert!(
        text.starts_with(&format!("clip {}: 93_05\n", clip.clip_id)),
        "{text}"
    );
    assert!(text.contains("  category  Swing\n"), "{text}");
    assert!(
        text.contains(&format!("  frames    {} at 30 fps", clip.frame_count)),
        "{text}"
    );
    // 546 frames at 120 fps: 4.55 s.
    assert!(
        (clip.duration_s() - 4.55).abs() < 0.05,
        "{}",
        clip.duration_s()
    );
    assert!(text.contains("  height    1."), "{text}");
    assert!(text.contains("  notes\n    BVH: "), "{text}");

    let exported = dir.path().join("93_05 export.bvh");
    let output = choreo(&db, &["db", "export", "93_05", path_str(&exported)]);
    assert_success(&output);
    let (reimported, _) = choreo_core::io::bvh::import_file(
        &exported,
        &choreo_core::io::bvh::ImportOptions::default(),
    )
    .unwrap();
    let stored = opened.load_clip(clip.clip_id).unwrap();
    assert_eq!(reimported.frame_count(), stored.frame_count());
    let worst_m = (0..stored.frame_count())
        .flat_map(|f| {
            let (a, b) = (stored.joint_positions(f), reimported.joint_positions(f));
            (0..a.len()).map(move |j| a[j].distance(b[j]))
        })
        .fold(0.0_f32, f32::max);
    assert!(
        worst_m < 1e-3,
        "export → import moved a joint by {worst_m} m"
    );

    let output = choreo(&db, &["db", "check"]);
    assert_success(&output);
    assert!(
        stdout(&output).contains(": ok (3 clips, "),
        "{}",
        stdout(&output)
    );
}

#[test]
fn bad_files_are_listed_and_the_rest_imported() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("choreo.sqlite");
    let folder = dir.path().join("takes");
    std::fs::create_dir(&folder).unwrap();
    std::fs::copy(
        mocap("cmu-chicken-dance").join("19_15.bvh"),
        folder.join("good.bvh"),
    )
    .unwrap();
    let text = std::fs::read_to_string(mocap("cmu-charleston").join("93_04.bvh")).unwrap();
    // Cut the file in the middle of a frame line.
    std::fs::write(folder.join("truncated.bvh"), &text[..text.len() / 2]).unwrap();
    std::fs::write(folder.join("empty.bvh"), "").unwrap();

    let output = choreo(
        &db,
        &["db", "import", path_str(&folder), "--category", "other"],
    );
    assert!(
        !output.status.success(),
        "a failed file makes the exit status non-zero"
    );
    let out = stdout(&output);
    assert!(
        out.contains("imported ") && out.contains("good.bvh"),
        "{out}"
    );
    let failed: Vec<&str> = out.lines().filter(|l| l.starts_with("failed")).collect();
    assert_eq!(failed.len(), 2, "{out}");
    assert!(
        failed
            .iter()
            .any(|l| l.contains("truncated.bvh") && l.contains("line")),
        "{out}"
    );
    assert!(failed.iter().any(|l| l.contains("empty.bvh")), "{out}");
    assert!(out.contains("1 imported, 0 duplicates, 2 failed"), "{out}");
    assert!(
        stderr(&output).contains("2 files could not be imported"),
        "{}",
        stderr(&output)
    );
    let opened = MotionDb::open(&db, OpenMode::ReadOnly).unwrap();
    assert_eq!(opened.clips().unwrap().len(), 1);
    assert!(opened.check().unwrap().is_ok());
}

#[test]
fn refused_databases_are_named_and_left_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let newer = dir.path().join("from the future.sqlite");
    write_newer_db(&newer);
    let garbage = dir.path().join("garbage.sqlite");
    std::fs::write(&garbage, b"definitely not SQLite\n".repeat(20)).unwrap();
    for (path, words) in [(&newer, "newer"), (&garbage, "not a SQLite database")] {
        let before = std::fs::read(path).unwrap();
        for args in [&["db", "list"][..], &["db", "check"], &[]] {
            let output = choreo(path, args);
            assert!(!output.status.success(), "{args:?} on {path:?}");
            let err = stderr(&output);
            assert!(
                err.contains(&path.display().to_string()) && err.contains(words),
                "{err}"
            );
        }
        let import = choreo(
            path,
            &[
                "db",
                "import",
                path_str(&mocap("cmu-charleston")),
                "--category",
                "x",
            ],
        );
        assert!(!import.status.success());
        assert_eq!(
            std::fs::read(path).unwrap(),
            before,
            "{path:?} was modified"
        );
    }
}

/// Writes a Choreo database whose schema version is newer than this build's.
fn write_newer_db(path: &Path) {
    MotionDb::create(path)
        .and_then(MotionDb::finish_for_distribution)
        .expect("a new database");
    // `PRAGMA user_version` lives in the header at offset 60, big-endian.
    let mut bytes = std::fs::read(path).expect("the new database");
    let version = u32::from_be_bytes([bytes[60], bytes[61], bytes[62], bytes[63]]) + 1;
    bytes[60..64].copy_from_slice(&version.to_be_bytes());
    std::fs::write(path, bytes).expect("writing the database");
}

#[test]
fn no_subcommand_prints_a_session_summary() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("choreo.sqlite");
    let output = choreo(
        &db,
        &[
            "db",
            "import",
            path_str(&mocap("cmu-chicken-dance")),
            "--category",
            "party",
        ],
    );
    assert_success(&output);
    let output = choreo(&db, &[]);
    assert_success(&output);
    let text = stdout(&output);
    assert!(
        text.starts_with(&format!(
            "Choreo motion database {}\n  1 clips, ",
            db.display()
        )),
        "{text}"
    );
    assert!(text.contains("by category: party 1"), "{text}");
    for command in ["import", "list", "show", "export", "check", "build-sample"] {
        assert!(
            text.contains(&format!("choreo db {command}")),
            "{command}: {text}"
        );
    }
}

#[test]
fn a_killed_import_leaves_only_whole_clips() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("choreo.sqlite");
    let salsa = mocap("cmu-salsa");
    let mut child = Command::new(env!("CARGO_BIN_EXE_choreo"))
        .arg("--db")
        .arg(&db)
        .args(["db", "import", path_str(&salsa), "--category", "latin"])
        // One reader thread: clips arrive two at a time however many cores this machine has.
        .env("RAYON_NUM_THREADS", "1")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Kill it once a few clips are in, while it is busy with the next.
    let start = std::time::Instant::now();
    loop {
        assert!(start.elapsed().as_secs() < 300, "import made no progress");
        if let Some(status) = child.try_wait().unwrap() {
            panic!("import finished before it could be killed: {status}");
        }
        let committed = MotionDb::open(&db, OpenMode::ReadOnly)
            .and_then(|d| d.clips())
            .map_or(0, |c| c.len());
        if committed >= 3 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(25));
    }
    child.kill().unwrap();
    child.wait().unwrap();

    let opened = MotionDb::open(&db, OpenMode::ReadWrite).unwrap();
    let report = opened.check().unwrap();
    assert!(report.is_ok(), "{:?}", report.problems);
    let kept = opened.clips().unwrap().len();
    assert!((3..28).contains(&kept), "{kept} clips survived");
    drop(opened);
    // Importing again completes the folder, recognising what was already there.
    let output = choreo(
        &db,
        &["db", "import", path_str(&salsa), "--category", "latin"],
    );
    assert_success(&output);
    assert!(
        stdout(&output).contains(&format!(
            "{} imported, {kept} duplicates, 0 failed",
            28 - kept
        )),
        "{}",
        stdout(&output)
    );
}

#[test]
fn the_library_starts_as_the_sample_and_choreo_db_overrides_it() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace root");
    let sample = root.join("sample-db/choreo.sqlite");
    let before = std::fs::read(&sample).unwrap();
    let data = tempfile::tempdir().unwrap();
    let library = data.path().join("choreo-data").join("library.sqlite");
    // From a folder far from the checkout (a new user's home), without --db: the user's
    // library, which starts as a copy of the sample built into the binary, and takes the edits.
    let home = tempfile::tempdir().unwrap();
    let without_db = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_choreo"))
            .args(args)
            .current_dir(home.path())
            .env_remove("CHOREO_DB")
            .env("CHOREO_DATA_DIR", data.path().join("choreo-data"))
            .output()
            .unwrap()
    };
    let output = without_db(&["db", "list", "--category", "latin"]);
    assert_success(&output);
    let text = stdout(&output);
    assert!(
        text.lines().last().unwrap().starts_with("28 clips, "),
        "{text}"
    );
    assert!(text.contains("60_01") && text.contains("61_15"), "{text}");
    assert!(library.is_file(), "the library was not made");

    assert_success(&without_db(&["db", "delete", "93_04"]));
    let output = without_db(&["db", "list"]);
    assert_success(&output);
    let text = stdout(&output);
    assert!(
        text.lines().last().unwrap().starts_with("50 clips, ") && !text.contains("93_04"),
        "{text}"
    );
    assert_eq!(
        std::fs::read(&sample).unwrap(),
        before,
        "the sample database was written to"
    );

    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("mine.sqlite");
    let chicken = mocap("cmu-chicken-dance");
    assert_success(&choreo(
        &db,
        &["db", "import", path_str(&chicken), "--category", "party"],
    ));
    let output = Command::new(env!("CARGO_BIN_EXE_choreo"))
        .args(["db", "list"])
        .current_dir(root)
        .env("CHOREO_DB", &db)
        .env("CHOREO_DATA_DIR", data.path().join("choreo-data"))
        .output()
        .unwrap();
    assert_success(&output);
    let text = stdout(&output);
    assert!(
        text.lines().last().unwrap().starts_with("1 clip, "),
        "{text}"
    );
}

#[test]
fn clips_can_be_recategorised_and_deleted() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("choreo.sqlite");
    let charleston = mocap("cmu-charleston");
    assert_success(&choreo(
        &db,
        &["db", "import", path_str(&charleston), "--category", "other"],
    ));
    let output = choreo(&db, &["db", "set-category", "93_08", "Lindy Hop"]);
    assert_success(&output);
    assert!(
        stdout(&output).ends_with(": Other → Lindy Hop\n"),
        "{}",
        stdout(&output)
    );
    let output = choreo(&db, &["db", "list", "--category", "lindy hop"]);
    assert_success(&output);
    assert!(stdout(&output).contains("93_08"), "{}", stdout(&output));
    let output = choreo(&db, &["db", "delete", "93_04"]);
    assert_success(&output);
    assert!(
        stdout(&output).starts_with("deleted clip "),
        "{}",
        stdout(&output)
    );
    let output = choreo(&db, &["db", "show", "93_04"]);
    assert!(!output.status.success());
    assert!(
        stderr(&output).contains("no clip named or numbered \"93_04\""),
        "{}",
        stderr(&output)
    );
    let opened = MotionDb::open(&db, OpenMode::ReadOnly).unwrap();
    assert_eq!(opened.clips().unwrap().len(), 2);
    assert!(opened.check().unwrap().is_ok());
}

#[test]
fn a_named_preset_sets_the_import_options() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("choreo.sqlite");
    let files = choreo_core::io::bvh::files_under(&mocap("cmu-modern")).unwrap();
    let file = &files[0];
    let name = file.file_stem().unwrap().to_str().unwrap();

    let output = choreo(
        &db,
        &[
            "db",
            "import",
            path_str(file),
            "--category",
            "modern",
            "--preset",
            "cmu-asf-units",
        ],
    );
    assert_success(&output);
    let output = choreo(&db, &["db", "show", name]);
    assert_success(&output);
    let text = stdout(&output);
    assert!(text.contains("skipped 1 leading frame(s)"), "{text}");
    assert!(text.contains("0.05644"), "ASF units stated: {text}");

    let output = choreo(
        &db,
        &[
            "db",
            "import",
            path_str(file),
            "--category",
            "modern",
            "--preset",
            "cmu-modern",
        ],
    );
    assert!(!output.status.success());
    assert!(
        stderr(&output).contains("unknown import preset"),
        "{}",
        stderr(&output)
    );
}

#[test]
fn a_map_is_proposed_written_edited_and_used() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("choreo.sqlite");
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../core/tests/fixtures/conventions/unreal-mannequin.bvh");
    let map = dir.path().join("mannequin.toml");
    let output = choreo(
        &db,
        &["db", "map", path_str(&fixture), "--out", path_str(&map)],
    );
    assert_success(&output);
    let text = stdout(&output);
    assert!(text.contains("automatic, confidence"), "{text}");
    assert!(text.contains("HipLeft        thigh_l"), "{text}");
    assert!(text.contains("retarget residual: mean"), "{text}");
    assert!(!db.exists(), "mapping writes no database");
    let written = std::fs::read_to_string(&map).unwrap();
    assert!(written.contains("KneeRight = \"calf_r\""), "{written}");

    // An edited map is what import follows: here the toe goes to the foot's End Site.
    std::fs::write(
        &map,
        written.replace("FootLeft = \"ball_l\"", "FootLeft = \"ball_l/end\""),
    )
    .unwrap();
    let import = |db: &Path| {
        choreo(
            db,
            &[
                "db",
                "import",
                path_str(&fixture),
                "--category",
                "modern",
                "--map",
                path_str(&map),
            ],
        )
    };
    assert_success(&import(&db));
    let output = choreo(&db, &["db", "show", "unreal-mannequin"]);
    let text = stdout(&output);
    assert!(text.contains("retarget map mannequin"), "{text}");
    assert!(!text.contains("automatic mapping"), "{text}");

    // A bad map is refused naming the file and the field, and nothing is imported.
    std::fs::write(&map, written.replace("HandLeft =", "Paw =")).unwrap();
    let fresh = dir.path().join("fresh.sqlite");
    let output = import(&fresh);
    assert!(!output.status.success());
    let message = stderr(&output);
    assert!(message.contains("mannequin.toml"), "{message}");
    assert!(message.contains("joints.Paw"), "{message}");
    assert!(!fresh.exists(), "nothing written: {message}");
}
