//! `choreo search` run as a real process on the committed sample database.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn sample_db() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../sample-db/choreo.sqlite")
}

fn choreo(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_choreo"))
        .arg("--db")
        .arg(sample_db())
        .args(args)
        .env_remove("CHOREO_DB")
        .output()
        .expect("the choreo binary runs")
}

fn success(output: &Output) -> String {
    let stdout = String::from_utf8_lossy(&output.stdout).into_owned();
    assert!(
        output.status.success(),
        "exit {:?}\nstdout:\n{stdout}\nstderr:\n{}",
        output.status,
        String::from_utf8_lossy(&output.stderr)
    );
    stdout
}

fn hits(args: &[&str]) -> Vec<serde_json::Value> {
    let mut all = args.to_vec();
    all.push("--json");
    let text = success(&choreo(&all));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}: {text}"))
}

fn clip_and_start(hit: &serde_json::Value) -> (String, u64) {
    (
        hit["clip"].as_str().expect("a clip name").to_owned(),
        hit["start_frame"].as_u64().expect("a start frame"),
    )
}

#[test]
fn a_clip_frame_finds_its_own_window_first() {
    let found = hits(&["search", "--from", "05_06:120"]);
    assert_eq!(found.len(), 10);
    // The window whose centre (start + 29 for the 3-frame taper in a 60-frame window) is frame 120.
    assert_eq!(clip_and_start(&found[0]), ("05_06".to_owned(), 91));
    assert!(found[0]["similarity_pct"].as_f64().unwrap() > 80.0);
    let scores: Vec<f64> = found.iter().map(|h| h["score"].as_f64().unwrap()).collect();
    assert!(
        scores.windows(2).all(|w| w[0] <= w[1]),
        "best first: {scores:?}"
    );
}

#[test]
fn a_written_pose_file_searches_like_the_frame_it_came_from() {
    let dir = tempfile::tempdir().unwrap();
    let pose = dir.path().join("pose.json");
    let pose_str = pose.to_str().unwrap();
    let text = success(&choreo(&[
        "search",
        "--from",
        "60_03:400",
        "--write-pose",
        pose_str,
    ]));
    assert!(
        text.contains("wrote the posture of 60_03 frame 400"),
        "{text}"
    );
    let from_file = hits(&["search", "--pose", pose_str, "--top", "3"]);
    let from_frame = hits(&["search", "--from", "60_03:400", "--top", "3"]);
    assert_eq!(
        clip_and_start(&from_file[0]),
        clip_and_start(&from_frame[0])
    );
    assert_eq!(clip_and_start(&from_file[0]), ("60_03".to_owned(), 371));

    // The example pose shipped in assets/ is a real frame of the sample database.
    let shipped =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/poses/05_06-frame-120.json");
    let shipped = hits(&["search", "--pose", shipped.to_str().unwrap()]);
    assert_eq!(clip_and_start(&shipped[0]), ("05_06".to_owned(), 91));
}

#[test]
fn sequences_categories_and_the_table() {
    let found = hits(&[
        "search",
        "--from",
        "60_01:300",
        "--sequence",
        "60",
        "--top",
        "5",
    ]);
    assert_eq!(clip_and_start(&found[0]), ("60_01".to_owned(), 300));
    assert!(found[0]["score"].as_f64().unwrap().abs() < 1e-4);
    assert_eq!(found[0]["window_frames"].as_u64(), Some(60));

    let ballet = hits(&[
        "search",
        "--from",
        "05_06:120",
        "--category",
        "ballet",
        "--mirror",
    ]);
    assert!(!ballet.is_empty());
    assert!(
        ballet.iter().all(|h| h["category"] == "ballet"),
        "{ballet:?}"
    );

    let table = success(&choreo(&[
        "search",
        "--from",
        "05_06:120",
        "--top",
        "3",
        "--no-align",
    ]));
    let lines: Vec<&str> = table.lines().collect();
    assert!(lines[0].starts_with("rank"), "{table}");
    assert!(
        lines[1].contains("05_06") && lines[1].contains("3.03–5.03 s"),
        "{table}"
    );
    assert!(table.contains("51 clips"), "{table}");
}

#[test]
fn bad_input_is_reported_with_the_field_or_clip() {
    let dir = tempfile::tempdir().unwrap();
    let pose = dir.path().join("bad.json");
    let shipped =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/poses/05_06-frame-120.json");
    let text = std::fs::read_to_string(shipped).unwrap();
    let (head, tail) = text.split_once("\"HandLeft\": [").unwrap();
    let broken = format!("{head}\"HandLeft\": [\"left\", {tail}");
    std::fs::write(&pose, broken).unwrap();
    let output = choreo(&["search", "--pose", pose.to_str().unwrap()]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("joints.HandLeft"), "{stderr}");

    let output = choreo(&["search", "--from", "05_06:100000"]);
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("out of range"));
    let output = choreo(&["search", "--from", "no-such-clip:3"]);
    assert!(!output.status.success());
}
