//! Malformed BVH: the bad corpus gives the expected line and kind, and mutated real files give
//! errors, never panics.

use std::path::{Path, PathBuf};

use choreo_core::io::bvh::{self, BvhErrorKind, BvhImportError, ImportOptions};
use choreo_core::shared_data;
use rand::rngs::StdRng;
use rand::{Rng as _, SeedableRng as _};

fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus/bad")
}

#[test]
fn bad_corpus_reports_line_and_kind() {
    use BvhErrorKind::*;
    let eof = |expected| UnexpectedEof { expected };
    let token = |expected, found: &str| UnexpectedToken {
        expected,
        found: found.to_owned(),
    };
    let number = |what, found: &str| BadNumber {
        what,
        found: found.to_owned(),
    };
    let in_joint = "CHANNELS, JOINT, End Site or }";
    let table: Vec<(&str, u32, BvhErrorKind)> = vec![
        ("empty.bvh", 1, eof("HIERARCHY")),
        (
            "no_hierarchy_keyword.bvh",
            1,
            token("HIERARCHY", "HIERACHY"),
        ),
        ("truncated_hierarchy.bvh", 9, eof(in_joint)),
        (
            "truncated_motion.bvh",
            19,
            FrameCount {
                expected: 2,
                found: 1,
            },
        ),
        (
            "short_frame.bvh",
            20,
            ValueCount {
                expected: 9,
                found: 8,
            },
        ),
        (
            "long_frame.bvh",
            19,
            ValueCount {
                expected: 9,
                found: 10,
            },
        ),
        ("nan_value.bvh", 20, number("a channel value", "nan")),
        ("inf_offset.bvh", 8, number("an OFFSET value", "inf")),
        ("word_value.bvh", 19, number("a channel value", "zero")),
        ("missing_motion.bvh", 15, MissingMotion),
        ("zero_frames.bvh", 17, NoFrames(0)),
        (
            "negative_frame_time.bvh",
            18,
            BadFrameTime("-0.033333".to_owned()),
        ),
        ("zero_frame_time.bvh", 18, BadFrameTime("0".to_owned())),
        (
            "unknown_channel.bvh",
            9,
            UnknownChannel("Wrotation".to_owned()),
        ),
        (
            "channel_count.bvh",
            9,
            ChannelCount {
                joint: "Chest".to_owned(),
                declared: 3,
                listed: 2,
            },
        ),
        (
            "extra_frame.bvh",
            21,
            FrameCount {
                expected: 2,
                found: 3,
            },
        ),
        ("no_root.bvh", 2, NoRoot),
        (
            "duplicate_end_site.bvh",
            14,
            DuplicateEndSite("Chest".to_owned()),
        ),
        (
            "huge_frame_count.bvh",
            17,
            TooLarge {
                frames: u64::MAX,
                channels: 9,
            },
        ),
        (
            "frame_count_word.bvh",
            17,
            number("the frame count", "many"),
        ),
        ("missing_joint_name.bvh", 6, MissingName("JOINT")),
        ("unbalanced_brace.bvh", 11, token(in_joint, "{")),
    ];
    let mut files: Vec<String> = std::fs::read_dir(corpus_dir())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    let mut listed: Vec<String> = table.iter().map(|(f, ..)| (*f).to_owned()).collect();
    listed.sort();
    assert_eq!(
        files, listed,
        "every corpus file has a row, every row a file"
    );
    for (name, line, kind) in table {
        let path = corpus_dir().join(name);
        let err = bvh::import_file(&path, &ImportOptions::default()).unwrap_err();
        let BvhImportError::Parse { path: at, error } = &err else {
            panic!("{name}: expected a parse error, got {err}");
        };
        assert_eq!(at, &path);
        assert_eq!((error.line, &error.kind), (line, &kind), "{name}: {err}");
        assert_eq!(err.line(), Some(line));
        assert!(
            err.to_string().ends_with(&format!("line {line}: {kind}")),
            "{err}"
        );
    }
}

#[test]
fn error_messages_read_well() {
    let path = corpus_dir().join("short_frame.bvh");
    let err = bvh::import_file(&path, &ImportOptions::default()).unwrap_err();
    assert_eq!(
        err.to_string(),
        format!("{path:?}, line 20: expected 9 values, found 8")
    );
    let missing = corpus_dir().join("no_such_file.bvh");
    let err = bvh::import_file(&missing, &ImportOptions::default()).unwrap_err();
    assert_eq!(err.path(), missing);
    assert!(matches!(err, BvhImportError::Io { .. }), "{err}");
}

/// A real file cut to its hierarchy and first `frames` frames (the `Frames:` line adjusted).
fn cut(text: &str, frames: usize) -> String {
    let mut out = String::new();
    let mut lines = text.lines();
    for line in lines.by_ref() {
        if line.starts_with("Frames:") {
            out.push_str(&format!("Frames: {frames}\n"));
            break;
        }
        out.push_str(line);
        out.push('\n');
    }
    for line in lines.take(frames + 1) {
        out.push_str(line);
        out.push('\n');
    }
    out
}

/// One random corruption of BVH text.
fn mutate(text: &str, rng: &mut StdRng) -> String {
    let bytes = text.as_bytes();
    if bytes.is_empty() {
        return "HIERARCHY".to_owned();
    }
    let at = rng.random_range(0..bytes.len());
    let tokens: Vec<(usize, usize)> = {
        let mut spans = Vec::new();
        let mut start = None;
        for (i, b) in bytes.iter().enumerate() {
            match (b.is_ascii_whitespace(), start) {
                (false, None) => start = Some(i),
                (true, Some(s)) => {
                    spans.push((s, i));
                    start = None;
                }
                _ => {}
            }
        }
        spans
    };
    if tokens.is_empty() {
        return String::new();
    }
    let (s, e) = tokens[rng.random_range(0..tokens.len())];
    let mut out = bytes.to_vec();
    match rng.random_range(0..7) {
        0 => out.truncate(at),
        1 => out[at] = rng.random_range(0x20..0x7f),
        2 => {
            out.drain(s..e);
        }
        3 => {
            let junk = [
                "nan", "inf", "-inf", "1e999", "-", ".", "e5", "NaN", "{", "}",
            ];
            out.splice(s..e, junk[rng.random_range(0..junk.len())].bytes());
        }
        4 => out.insert(at, b'\n'),
        5 => out[at] = b"\t\r{}-.e0"[rng.random_range(0..8)],
        _ => {
            let copy = out[s..e].to_vec();
            out.splice(s..s, copy.into_iter().chain([b' ']));
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

#[test]
fn mutated_real_files_give_errors_not_panics() {
    let dir = shared_data::locate().expect("shared data folder beside the repository");
    let sources = [
        "mocap/cmu-modern/05_02.bvh",
        "mocap/cmu-salsa/60_01_scaled.bvh",
        "mocap/cmu-charleston/93_04.bvh",
        "mocap/cmu-chicken-dance/19_15.bvh",
    ];
    let mut rng = StdRng::seed_from_u64(0x00b5_eed5);
    let (mut runs, mut errors) = (0usize, 0usize);
    for source in sources {
        let text = cut(&std::fs::read_to_string(dir.join(source)).unwrap(), 12);
        bvh::import_str(&text, "cut", source, &ImportOptions::default())
            .unwrap_or_else(|e| panic!("{source} cut to 12 frames: {e}"));
        let line_count = text.lines().count() as u32 + 1;
        for _ in 0..300 {
            let mut mutated = mutate(&text, &mut rng);
            for _ in 0..rng.random_range(0..3) {
                mutated = mutate(&mutated, &mut rng);
            }
            runs += 1;
            match bvh::import_str(&mutated, "mutated", source, &ImportOptions::default()) {
                Ok((clip, _)) => clip.validate().unwrap(),
                Err(bvh::ImportStrError::Parse(e)) => {
                    errors += 1;
                    assert!((1..=line_count + 1).contains(&e.line), "{e}");
                }
                Err(bvh::ImportStrError::Convert(_)) => errors += 1,
            }
        }
    }
    // Most corruptions of a strict format are caught (flipping a digit is not).
    assert!(errors * 2 > runs, "{errors} errors in {runs} runs");
}
