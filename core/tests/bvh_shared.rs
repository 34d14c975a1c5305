//! BVH import, export and retargeting on every shared clip (`../shared/data/mocap`).

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use choreo_core::io::bvh::{self, ImportOptions, ImportReport};
use choreo_core::motion::{Clip, ClipMeta, ik};
use choreo_core::shared_data;
use choreo_core::skeleton::JointPositions;
use glam::Vec3;
use rayon::prelude::*;

fn shared_bvh_files() -> Vec<PathBuf> {
    let dir = shared_data::locate().expect("shared data folder beside the repository");
    let files =
        choreo_core::io::bvh::files_under(&dir.join("mocap")).expect("readable mocap folder");
    assert!(
        files.len() >= 51,
        "expected the 51 shared clips, found {}",
        files.len()
    );
    files
}

/// Every shared clip imported with its folder's preset, in parallel, once for all tests here.
fn import_all() -> &'static [(PathBuf, Clip, ImportReport)] {
    static IMPORTED: OnceLock<Vec<(PathBuf, Clip, ImportReport)>> = OnceLock::new();
    IMPORTED.get_or_init(|| {
        shared_bvh_files()
            .into_par_iter()
            .map(|path| {
                let (clip, report) = bvh::import_file(
                    &path,
                    &choreo_core::db::sample::shared_file_preset(&path).options(),
                )
                .unwrap_or_else(|e| panic!("{e}"));
                (path, clip, report)
            })
            .collect()
    })
}

fn folder(path: &Path) -> &str {
    path.parent()
        .and_then(Path::file_name)
        .and_then(|n| n.to_str())
        .expect("a file inside a named folder")
}

#[test]
fn every_shared_clip_imports_and_round_trips_through_bvh() {
    let imported = import_all();
    assert!(imported.len() >= 51, "{} clips", imported.len());
    let worst_m = imported
        .par_iter()
        .map(|(path, clip, report)| {
            assert_eq!(clip.fps, 30.0, "{}", path.display());
            assert_eq!(report.frames_out, clip.frame_count());
            // Retargeting keeps the source's mapped joints within a few centimetres on average
            // (the canonical skeleton has no collarbones and a rigid pelvis).
            assert!(
                report.retarget_residual.mean_m < 0.02,
                "{}: {}",
                path.display(),
                report.retarget_residual.summary()
            );
            let text = bvh::write_clip(clip);
            let (again, _) = bvh::import_str(&text, "again", "memory", &ImportOptions::default())
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            assert_eq!(
                again.frame_count(),
                clip.frame_count(),
                "{}",
                path.display()
            );
            let mut worst = 0.0f32;
            for frame in 0..clip.frame_count() {
                let (a, b) = (clip.joint_positions(frame), again.joint_positions(frame));
                for (p, q) in a.iter().zip(&b) {
                    worst = worst.max(p.distance(*q));
                }
            }
            assert!(
                worst < 1e-4,
                "{}: round trip off by {worst} m",
                path.display()
            );
            worst
        })
        .reduce(|| 0.0, f32::max);
    println!(
        "BVH round trip: worst joint position error {:.4} mm",
        worst_m * 1e3
    );
}

#[test]
fn frame_counts_and_durations_match_the_files() {
    let mut checked = 0;
    for (path, clip, report) in import_all() {
        let text = std::fs::read_to_string(path).unwrap();
        let file = bvh::parse(&text).unwrap();
        let declared: usize = text
            .lines()
            .find_map(|l| l.strip_prefix("Frames:"))
            .and_then(|n| n.trim().parse().ok())
            .unwrap();
        assert_eq!(file.frame_count, declared, "{}", path.display());
        assert_eq!(report.frames_in_file, declared);
        let kept = declared - report.frames_skipped;
        assert_eq!(report.frames_at_source_fps, kept);
        // Resampled to 30 fps, the clip spans the source's kept frames to within one frame.
        let source_span_s = (kept - 1) as f32 / report.source_fps;
        let span_s = (clip.frame_count() - 1) as f32 / clip.fps;
        assert!(
            (0.0..1.0 / 30.0).contains(&(source_span_s - span_s)),
            "{}: {source_span_s} s vs {span_s} s",
            path.display()
        );
        let expected_skip = usize::from(folder(path) == "cmu-modern");
        assert_eq!(report.frames_skipped, expected_skip);
        // The folders' index.tsv list CMU's frame count and duration (s, 2 decimals) per file.
        if let Some((frames, duration_s)) = index_entry(path) {
            assert_eq!(file.frame_count, frames, "{}", path.display());
            assert!(
                (file.duration_s() - duration_s).abs() < 0.006,
                "{}: {} s vs {duration_s} s",
                path.display(),
                file.duration_s()
            );
            checked += 1;
        }
    }
    // All but cmu-salsa, which has no index.
    assert_eq!(checked, 23);
}

/// (frames, duration_s) of a file in its folder's index.tsv, if the folder has one.
fn index_entry(path: &Path) -> Option<(usize, f64)> {
    let index = std::fs::read_to_string(path.with_file_name("index.tsv")).ok()?;
    let name = path.file_name()?.to_str()?;
    let header: Vec<&str> = index.lines().next()?.split('\t').collect();
    let column = |title: &str| header.iter().position(|h| *h == title);
    let (frames, duration) = (column("frames")?, column("duration_s")?);
    let row: Vec<&str> = index
        .lines()
        .map(|l| l.split('\t').collect::<Vec<_>>())
        .find(|r| r.first() == Some(&name))?;
    Some((
        row.get(frames)?.parse().ok()?,
        row.get(duration)?.parse().ok()?,
    ))
}

#[test]
fn parsed_files_write_back_value_for_value() {
    let files = shared_bvh_files();
    let count = files
        .par_iter()
        .map(|path| {
            let file = bvh::parse(&std::fs::read_to_string(path).unwrap()).unwrap();
            let again = bvh::parse(&bvh::to_text(&file)).unwrap();
            assert!(
                again == file,
                "{}: the written file parses differently",
                path.display()
            );
        })
        .count();
    assert_eq!(count, files.len());
}

#[test]
fn standing_heights_are_reported_and_rescaling_works() {
    let imported = import_all();
    let mut by_folder: std::collections::BTreeMap<&str, Vec<(f32, f32)>> = Default::default();
    for (path, clip, report) in imported {
        assert!(
            (clip.skeleton.standing_height_m() - report.standing_height_after_m).abs() < 1e-6,
            "{}",
            path.display()
        );
        assert!(
            clip.meta.notes.contains("standing height"),
            "{}",
            clip.meta.notes
        );
        by_folder.entry(folder(path)).or_default().push((
            report.standing_height_before_m,
            report.standing_height_after_m,
        ));
    }
    for (name, heights) in &by_folder {
        let (before, after): (Vec<f32>, Vec<f32>) = heights.iter().copied().unzip();
        let range = |v: &[f32]| {
            (
                v.iter().copied().fold(f32::INFINITY, f32::min),
                v.iter().copied().fold(0.0f32, f32::max),
            )
        };
        let ((b0, b1), (a0, a1)) = (range(&before), range(&after));
        println!("{name}: standing height {b0:.3}–{b1:.3} m as imported, {a0:.3}–{a1:.3} m stored");
        // Every body ends up at a plausible adult size.
        assert!(a0 > 1.45 && a1 < 1.9, "{name}: {a0}–{a1} m");
    }
    // cmu-salsa's bodies are about 0.7× adult size and are rescaled to 1.70 m.
    let (before, after) = by_folder["cmu-salsa"][0];
    assert!((1.2..1.45).contains(&before), "{before}");
    assert!((after - 1.7).abs() < 1e-3, "{after}");

    // Rescaling to a stated height scales bones and the root path alike.
    let (path, clip, report) = &imported[0];
    let options = ImportOptions {
        target_height_m: Some(1.55),
        ..choreo_core::db::sample::shared_file_preset(path).options()
    };
    let (small, small_report) = bvh::import_file(path, &options).unwrap();
    assert!((small_report.standing_height_after_m - 1.55).abs() < 1e-3);
    let ratio = 1.55 / report.standing_height_after_m;
    for (a, b) in small.root_positions_m.iter().zip(&clip.root_positions_m) {
        assert!(a.distance(*b * ratio) < 1e-4, "{a} vs {b}");
    }
}

/// Gaussian noise of `sigma_m` on every coordinate, seeded.
fn noisy(positions: &[JointPositions], sigma_m: f32, seed: u64) -> Vec<JointPositions> {
    use rand::SeedableRng as _;
    use rand_distr::Distribution as _;
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let normal = rand_distr::Normal::new(0.0, sigma_m).expect("a valid sigma");
    positions
        .iter()
        .map(|frame| {
            frame.map(|p| {
                p + Vec3::new(
                    normal.sample(&mut rng),
                    normal.sample(&mut rng),
                    normal.sample(&mut rng),
                )
            })
        })
        .collect()
}

fn mean_distance(a: &[JointPositions], b: &[JointPositions]) -> f32 {
    let (sum, n) = a
        .iter()
        .zip(b)
        .flat_map(|(p, q)| p.iter().zip(q).map(|(x, y)| x.distance(*y)))
        .fold((0.0f64, 0usize), |(s, n), d| (s + f64::from(d), n + 1));
    (sum / n.max(1) as f64) as f32
}

#[test]
fn ik_reproduces_real_motion_exactly_and_under_noise() {
    let imported = import_all();
    let mut exact_worst = 0.0f32;
    let (mut noisy_sum, mut noisy_count, mut noisy_worst_mean) = (0.0f64, 0usize, 0.0f32);
    for (path, clip, _) in imported.iter().step_by(5) {
        let clean = clip.all_joint_positions();
        let (solved, residual) =
            ik::solve_clip(ClipMeta::default(), clip.fps, &clean, None).unwrap();
        assert!(
            residual.max_m < 1e-5,
            "{}: {}",
            path.display(),
            residual.summary()
        );
        exact_worst = exact_worst.max(residual.max_m);
        for (a, b) in solved
            .skeleton
            .bone_lengths_m
            .iter()
            .zip(&clip.skeleton.bone_lengths_m)
        {
            assert!((a - b).abs() < 1e-5, "{}: bone {a} vs {b}", path.display());
        }
        // 2 cm of noise per coordinate (3.5 cm per joint on average), as from a depth sensor.
        let noisy_positions = noisy(&clean, 0.02, 42);
        let (from_noise, _) =
            ik::solve_clip(ClipMeta::default(), clip.fps, &noisy_positions, None).unwrap();
        let against_clean = ik::IkResidual::measure(&from_noise, &clean);
        let input_error_m = mean_distance(&noisy_positions, &clean);
        println!(
            "{}: noise {:.1} mm, IK vs clean {}",
            path.display(),
            input_error_m * 1e3,
            against_clean.summary()
        );
        // IK filters nothing over time, but fixed bone lengths and the pelvis fit keep it from
        // adding error: the solved joints stay within the noise of the input (≈ 32 mm).
        assert!(
            against_clean.mean_m < 1.05 * input_error_m,
            "{}: {} with input noise {input_error_m} m",
            path.display(),
            against_clean.summary()
        );
        noisy_sum += f64::from(against_clean.mean_m);
        noisy_count += 1;
        noisy_worst_mean = noisy_worst_mean.max(against_clean.mean_m);
        // Long bones come out within a centimetre; noise inflates short ones (a bone of length l
        // between points with per-axis noise σ measures about √(l² + 6σ²)).
        for (a, b) in from_noise
            .skeleton
            .bone_lengths_m
            .iter()
            .zip(&clip.skeleton.bone_lengths_m)
        {
            if *b > 0.2 {
                assert!((a - b).abs() < 0.01, "{}: bone {a} vs {b}", path.display());
            }
        }
    }
    println!(
        "IK: exact positions reproduced within {:.4} mm; 2 cm noise → mean error {:.1} mm (worst clip {:.1} mm) over {noisy_count} clips",
        exact_worst * 1e3,
        noisy_sum / noisy_count as f64 * 1e3,
        noisy_worst_mean * 1e3
    );
}
