//! Figures for the notes, printed rather than asserted (timings vary by machine):
//! `cargo test --release -p choreo_core --test bvh_measure -- --ignored --nocapture`.

use std::collections::BTreeMap;
use std::time::Instant;

use choreo_core::io::bvh::{self, ImportOptions};
use choreo_core::shared_data;
use rayon::prelude::*;

#[test]
#[ignore = "prints import timings and residuals; run in release"]
fn import_all_shared_clips_and_report() {
    let dir = shared_data::locate().expect("shared data folder beside the repository");
    let files =
        choreo_core::io::bvh::files_under(&dir.join("mocap")).expect("readable mocap folder");
    let bytes: u64 = files
        .iter()
        .map(|f| std::fs::metadata(f).map_or(0, |m| m.len()))
        .sum();

    // Parse only, serial: the tokenizer's speed.
    let start = Instant::now();
    let mut values = 0usize;
    for path in &files {
        let text = std::fs::read_to_string(path).expect("readable file");
        values += bvh::parse(&text).expect("valid BVH").motion.len();
    }
    let parse_s = start.elapsed().as_secs_f64();

    // Full import (parse, retarget IK, resample), serial then parallel.
    let import = |path: &std::path::PathBuf| {
        bvh::import_file(
            path,
            &choreo_core::db::sample::shared_file_preset(path).options(),
        )
        .expect("importable clip")
    };
    let start = Instant::now();
    let serial: Vec<_> = files.iter().map(import).collect();
    let serial_s = start.elapsed().as_secs_f64();
    let start = Instant::now();
    let parallel: Vec<_> = files.par_iter().map(import).collect();
    let parallel_s = start.elapsed().as_secs_f64();
    assert_eq!(serial.len(), parallel.len());
    let frames_in: usize = serial.iter().map(|(_, r)| r.frames_in_file).sum();

    println!(
        "{} files, {:.1} MB, {} values, {} source frames",
        files.len(),
        bytes as f64 / 1e6,
        values,
        frames_in
    );
    println!(
        "parse only: {parse_s:.3} s ({:.0} MB/s); import serial {serial_s:.3} s ({:.0} frames/s), parallel ({} threads) {parallel_s:.3} s ({:.2}× serial)",
        bytes as f64 / 1e6 / parse_s,
        frames_in as f64 / serial_s,
        rayon::current_num_threads(),
        serial_s / parallel_s
    );

    let mut folders: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    for (i, path) in files.iter().enumerate() {
        let folder = path
            .parent()
            .and_then(|p| p.file_name())
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        folders.entry(folder).or_default().push(i);
    }
    println!(
        "folder | clips | height imported (m) | height stored (m) | retarget mean (mm) | retarget max (mm) | round trip max (mm)"
    );
    for (folder, indices) in &folders {
        let (mut h0, mut h1, mut s0, mut s1) = (f32::MAX, 0.0f32, f32::MAX, 0.0f32);
        let (mut mean_sum, mut max_m, mut trip_m) = (0.0f32, 0.0f32, 0.0f32);
        for &i in indices {
            let (clip, report) = &serial[i];
            h0 = h0.min(report.standing_height_before_m);
            h1 = h1.max(report.standing_height_before_m);
            s0 = s0.min(report.standing_height_after_m);
            s1 = s1.max(report.standing_height_after_m);
            mean_sum += report.retarget_residual.mean_m;
            max_m = max_m.max(report.retarget_residual.max_m);
            let (again, _) = bvh::import_str(
                &bvh::write_clip(clip),
                "again",
                "memory",
                &ImportOptions::default(),
            )
            .expect("export imports");
            for frame in 0..clip.frame_count() {
                for (a, b) in clip
                    .joint_positions(frame)
                    .iter()
                    .zip(&again.joint_positions(frame))
                {
                    trip_m = trip_m.max(a.distance(*b));
                }
            }
        }
        println!(
            "{folder} | {} | {h0:.3}–{h1:.3} | {s0:.3}–{s1:.3} | {:.1} | {:.1} | {:.4}",
            indices.len(),
            mean_sum / indices.len() as f32 * 1e3,
            max_m * 1e3,
            trip_m * 1e3
        );
        // Frame-to-frame turn of each local rotation at 30 fps: Euler wraps in the source would
        // show as near-360° spins; what is left are the source's own one-frame flips.
        let mut turns_deg: Vec<f32> = indices
            .iter()
            .flat_map(|&i| {
                let clip = &serial[i].0;
                (1..clip.frame_count()).flat_map(move |f| {
                    clip.pose(f)
                        .iter()
                        .zip(clip.pose(f - 1))
                        .map(|(a, b)| a.angle_between(*b).to_degrees())
                })
            })
            .collect();
        turns_deg.sort_by(f32::total_cmp);
        let at = |q: f64| turns_deg[((turns_deg.len() - 1) as f64 * q) as usize];
        println!(
            "  local rotation turn per 30 fps frame: median {:.2}°, 99.9 % {:.1}°, max {:.1}°",
            at(0.5),
            at(0.999),
            at(1.0)
        );
        let (_, first) = &serial[indices[0]];
        let per_joint: Vec<String> = choreo_core::skeleton::Joint::ALL
            .iter()
            .map(|j| {
                format!(
                    "{j} {:.0}",
                    first.retarget_residual.per_joint_mean_m[j.index()] * 1e3
                )
            })
            .collect();
        println!(
            "  first clip per-joint retarget mean (mm): {}",
            per_joint.join(", ")
        );
        println!(
            "  notes:\n    {}",
            first_notes(&serial[indices[0]].0.meta.notes)
        );
    }
}

fn first_notes(notes: &str) -> String {
    notes.lines().collect::<Vec<_>>().join("\n    ")
}
