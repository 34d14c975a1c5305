//! BVH import, export and retargeting on every shared clip (`../shared/data/mocap`).

use std::path::{Path, PathBuf};

use choreo_core::io::bvh::{self, ImportOptions, ImportReport};
use choreo_core::motion::Clip;
use choreo_core::shared_data;
use rayon::prelude::*;

fn shared_bvh_files() -> Vec<PathBuf> {
    let dir = shared_data::locate().expect("shared data folder beside the repository");
    let files = shared_data::bvh_files_under(&dir.join("mocap")).expect("readable mocap folder");
    assert!(
        files.len() >= 51,
        "expected the 51 shared clips, found {}",
        files.len()
    );
    files
}

/// Every shared clip imported with its folder's preset, in parallel.
fn import_all() -> Vec<(PathBuf, Clip, ImportReport)> {
    shared_bvh_files()
        .into_par_iter()
        .map(|path| {
            let (clip, report) = bvh::import_file(&path, &ImportOptions::for_shared_file(&path))
                .unwrap_or_else(|e| panic!("{e}"));
            (path, clip, report)
        })
        .collect()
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
    for (path, clip, report) in import_all() {
        let text = std::fs::read_to_string(&path).unwrap();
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
        let expected_skip = usize::from(folder(&path) == "cmu-modern");
        assert_eq!(report.frames_skipped, expected_skip);
    }
}
