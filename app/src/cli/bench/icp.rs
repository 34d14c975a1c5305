//! `choreo bench icp`: Choreo's ICP against Open3D's point-to-point ICP on the same clouds.
//!
//! A simulated hex6 take (full realism, miscalibration on) gives, at moments spread over it, the
//! voxel clouds of the front sensor and its two neighbours, each in its own sensor's frame. Every
//! (neighbour, front) pair at a moment is one problem, started from the rig file's pose and scored
//! against the studio's true `front_from_sensor`. Choreo runs twice: with Open3D's settings
//! (pairing nearest samples within one distance, no normal test) and with its defaults (distance
//! stages, normals, pairing with the surface). Open3D 0.1x's `registration_icp` runs in a Python
//! subprocess on the same points, distance, start and iteration cap; the report gives each one's
//! median time per problem and mean error, and the ratios.

use std::io::Write;
use std::time::Instant;

use anyhow::{Context as _, bail};
use choreo_core::capture::rig::{Rig, RigidTransform};
use choreo_core::capture::studio::{Realism, Studio, StudioFrames, StudioOptions};
use choreo_core::capture::unify::{
    CalibrationSettings, Cloud, IcpPair, IcpSettings, TargetPoint, collect_clouds, icp,
    pose_difference,
};
use choreo_core::sensors::Channel;
use clap::Args;
use glam::Mat4;

use super::{median, threads_and_load};
use crate::cli::Cli;

/// Options of `choreo bench icp`.
#[derive(Debug, Args)]
pub struct IcpBenchArgs {
    /// The database clip the dancer performs.
    #[arg(long, default_value = "93_04")]
    pub clip: String,
    /// Seconds of the clip (after a 0.6 s T-pose).
    #[arg(long, default_value_t = 1.5)]
    pub seconds: f64,
    /// Moments used (each gives two problems).
    #[arg(long, default_value_t = 12)]
    pub moments: usize,
    /// Timed repetitions of each problem (the median is reported).
    #[arg(long, default_value_t = 7)]
    pub repeats: usize,
    /// Correspondence distance of the single-distance runs, metres.
    #[arg(long, default_value_t = 0.05)]
    pub distance: f32,
    /// Iteration cap of the single-distance runs.
    #[arg(long, default_value_t = 30)]
    pub iterations: usize,
    /// Seed of the studio (noise and miscalibration).
    #[arg(long, default_value_t = 3)]
    pub seed: u64,
    /// Python interpreter with open3d and numpy (`pip install open3d`).
    #[arg(long, default_value = "python3")]
    pub python: String,
    /// Skip the Open3D comparison.
    #[arg(long)]
    pub skip_open3d: bool,
}

/// One registration problem.
struct Problem {
    /// The neighbour's index in the rig.
    sensor: usize,
    source: Cloud,
    target: Cloud,
    start: RigidTransform,
    truth: RigidTransform,
}

/// One method's figures over every problem.
struct Figures {
    median_ms: f64,
    translation_cm: f64,
    rotation_deg: f64,
}

/// Runs `choreo bench icp`.
pub fn run(cli: &Cli, args: &IcpBenchArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let problems = problems(cli, args)?;
    if problems.is_empty() {
        bail!("the take gave no moment in which the front sensor and a neighbour see the dancer");
    }
    let points: usize = problems.iter().map(|p| p.source.len()).sum();
    writeln!(
        out,
        "{} problems (tof2 and tof6 onto tof1 at {} moments of {}), {:.0} source points each on average",
        problems.len(),
        problems.len() / 2,
        args.clip,
        points as f64 / problems.len() as f64
    )?;
    writeln!(out, "{}", threads_and_load())?;
    let start = mean_error(problems.iter().map(|p| p.start), &problems);
    writeln!(
        out,
        "  rig file (the start)                   error {:5.2} cm {:5.2}°",
        start.0, start.1
    )?;
    let open3d_like = IcpSettings {
        stages_m: vec![args.distance],
        max_iterations: args.iterations,
        normal_min_cos: None,
        target_point: TargetPoint::Sample,
        converged_m: 1e-6,
        converged_rad: 1e-6,
        coarse_stride: 1,
    };
    let single = choreo_figures(&problems, &open3d_like, args.repeats);
    print_figures(out, "Choreo, Open3D's settings", &single)?;
    let defaults = choreo_figures(&problems, &IcpSettings::default(), args.repeats);
    print_figures(out, "Choreo, its defaults", &defaults)?;
    let joint = choreo_joint_figures(&problems, &IcpSettings::default());
    print_figures(out, "Choreo, defaults, all moments at once", &joint)?;
    if args.skip_open3d {
        writeln!(out, "  Open3D: skipped")?;
        return Ok(());
    }
    match open3d_figures(&problems, args) {
        Ok(open3d) => {
            print_figures(out, "Open3D point-to-point", &open3d)?;
            writeln!(
                out,
                "  time Choreo / Open3D: {:.2} (Open3D's settings), {:.2} (defaults); \
                 error Choreo / Open3D: {:.2} cm / {:.2} cm = {:.2} and {:.2}° / {:.2}° = {:.2} \
                 (Open3D's settings)",
                single.median_ms / open3d.median_ms,
                defaults.median_ms / open3d.median_ms,
                single.translation_cm,
                open3d.translation_cm,
                single.translation_cm / open3d.translation_cm,
                single.rotation_deg,
                open3d.rotation_deg,
                single.rotation_deg / open3d.rotation_deg,
            )?;
        }
        Err(error) => writeln!(out, "  Open3D: not measured ({error:#})")?,
    }
    Ok(())
}

fn print_figures(out: &mut dyn Write, label: &str, figures: &Figures) -> anyhow::Result<()> {
    writeln!(
        out,
        "  {label:<38} error {:5.2} cm {:5.2}°, median {:.3} ms per problem",
        figures.translation_cm, figures.rotation_deg, figures.median_ms
    )?;
    Ok(())
}

/// The problems of a simulated take.
fn problems(cli: &Cli, args: &IcpBenchArgs) -> anyhow::Result<Vec<Problem>> {
    let rig = Rig::preset("hex6").context("the hex6 preset")?;
    let db_path = cli.db_path()?;
    let db = super::super::open_read_only(&db_path)?;
    let summary = db
        .find_clip(&args.clip)
        .with_context(|| format!("{:?} is not a clip in {}", args.clip, db_path.display()))?;
    let clip = db.load_clip(summary.clip_id)?;
    let options = StudioOptions {
        realism: Realism::FULL,
        seed: args.seed,
        duration_s: args.seconds,
        registration_s: 0.6,
        ..StudioOptions::default()
    };
    let studio = Studio::new(&rig, &clip, options)?;
    let mut frames = StudioFrames::new(&studio, &[Channel::Depth]);
    let moments = collect_clouds(
        &mut frames,
        &rig,
        &CalibrationSettings::default(),
        &mut |_| {},
    )?;
    let index = |name: &str| rig.sensors.iter().position(|s| s.name == name);
    let (Some(front), Some(left), Some(right)) = (index("tof1"), index("tof2"), index("tof6"))
    else {
        bail!("hex6 has no tof1, tof2 and tof6");
    };
    let truth = studio.truth();
    let world_from = |i: usize, sensors_of_truth: bool| {
        if sensors_of_truth {
            truth.sensors[i].world_from_sensor
        } else {
            rig.sensors[i].world_from_sensor
        }
    };
    let count = args.moments.clamp(1, moments.len().max(1));
    let mut problems = Vec::new();
    for k in 0..count {
        let Some(moment) = moments.get(k * moments.len() / count) else {
            continue;
        };
        let Some(Some(target)) = moment.clouds.get(front) else {
            continue;
        };
        for sensor in [left, right] {
            if let Some(Some(source)) = moment.clouds.get(sensor) {
                problems.push(Problem {
                    sensor,
                    source: source.clone(),
                    target: target.clone(),
                    start: world_from(front, false)
                        .inverse()
                        .then(&world_from(sensor, false)),
                    truth: world_from(front, true)
                        .inverse()
                        .then(&world_from(sensor, true)),
                });
            }
        }
    }
    Ok(problems)
}

/// Mean translation (cm) and rotation (degrees) error of `estimates` against the problems' truth.
fn mean_error(estimates: impl Iterator<Item = RigidTransform>, problems: &[Problem]) -> (f64, f64) {
    let (mut t, mut r) = (0.0, 0.0);
    for (estimate, problem) in estimates.zip(problems) {
        let (t_m, r_rad) = pose_difference(&estimate, &problem.truth);
        t += f64::from(t_m) * 100.0;
        r += f64::from(r_rad).to_degrees();
    }
    let n = problems.len().max(1) as f64;
    (t / n, r / n)
}

fn choreo_figures(problems: &[Problem], settings: &IcpSettings, repeats: usize) -> Figures {
    let mut times_ms = Vec::new();
    let mut estimates = Vec::new();
    for problem in problems {
        let pairs = [IcpPair {
            source: &problem.source,
            target: &problem.target,
        }];
        let mut estimate = problem.start;
        for _ in 0..repeats.max(1) {
            let started = Instant::now();
            estimate = icp(&pairs, problem.start, settings).target_from_source;
            times_ms.push(started.elapsed().as_secs_f64() * 1e3);
        }
        estimates.push(estimate);
    }
    let (translation_cm, rotation_deg) = mean_error(estimates.into_iter(), problems);
    Figures {
        median_ms: median(&mut times_ms),
        translation_cm,
        rotation_deg,
    }
}

/// One fit per neighbour over all its moments at once (how calibration uses ICP); the error is
/// counted once per problem, like the others, and the time per problem.
fn choreo_joint_figures(problems: &[Problem], settings: &IcpSettings) -> Figures {
    let started = Instant::now();
    let mut estimates = vec![RigidTransform::IDENTITY; problems.len()];
    let mut sensors: Vec<usize> = problems.iter().map(|p| p.sensor).collect();
    sensors.sort_unstable();
    sensors.dedup();
    for sensor in sensors {
        let members: Vec<usize> = (0..problems.len())
            .filter(|&i| problems[i].sensor == sensor)
            .collect();
        let Some(&first) = members.first() else {
            continue;
        };
        let pairs: Vec<IcpPair<'_>> = members
            .iter()
            .map(|&i| IcpPair {
                source: &problems[i].source,
                target: &problems[i].target,
            })
            .collect();
        let fit = icp(&pairs, problems[first].start, settings).target_from_source;
        for &i in &members {
            estimates[i] = fit;
        }
    }
    let median_ms = started.elapsed().as_secs_f64() * 1e3 / problems.len().max(1) as f64;
    let (translation_cm, rotation_deg) = mean_error(estimates.into_iter(), problems);
    Figures {
        median_ms,
        translation_cm,
        rotation_deg,
    }
}

const OPEN3D_SCRIPT: &str = r#"
import sys, time
import numpy as np
import open3d as o3d
path, distance, iterations, repeats = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
data = np.fromfile(path, dtype="<f4")
at = 0
def take(n):
    global at
    out = data[at:at + n]
    at += n
    return out
count = int(take(1)[0])
times = []
for i in range(count):
    ns, nt = int(take(1)[0]), int(take(1)[0])
    source = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(take(3 * ns).reshape(ns, 3).astype(np.float64)))
    target = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(take(3 * nt).reshape(nt, 3).astype(np.float64)))
    start = take(16).reshape(4, 4).astype(np.float64)
    truth = take(16).reshape(4, 4).astype(np.float64)
    method = o3d.pipelines.registration.TransformationEstimationPointToPoint()
    criteria = o3d.pipelines.registration.ICPConvergenceCriteria(
        relative_fitness=1e-9, relative_rmse=1e-9, max_iteration=iterations)
    for _ in range(repeats):
        t = time.perf_counter()
        result = o3d.pipelines.registration.registration_icp(source, target, distance, start, method, criteria)
        times.append(time.perf_counter() - t)
    m = result.transformation
    dt = np.linalg.norm(m[:3, 3] - truth[:3, 3])
    c = (np.trace(truth[:3, :3].T @ m[:3, :3]) - 1.0) / 2.0
    angle = np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))
    print("problem", i, dt * 100.0, angle)
print("open3d_ms", float(np.median(times)) * 1e3, "version", o3d.__version__)
"#;

/// Open3D's point-to-point ICP on the problems, in a Python subprocess.
fn open3d_figures(problems: &[Problem], args: &IcpBenchArgs) -> anyhow::Result<Figures> {
    let dir = tempfile::tempdir().context("creating a temporary folder")?;
    let mut floats: Vec<f32> = vec![problems.len() as f32];
    let matrix = |t: &RigidTransform| {
        // Row-major for numpy.
        Mat4::from_rotation_translation(t.rotation, t.translation_m)
            .transpose()
            .to_cols_array()
    };
    for problem in problems {
        floats.push(problem.source.len() as f32);
        floats.push(problem.target.len() as f32);
        for cloud in [&problem.source, &problem.target] {
            floats.extend(cloud.points_m.iter().flat_map(|p| p.to_array()));
        }
        floats.extend(matrix(&problem.start));
        floats.extend(matrix(&problem.truth));
    }
    let path = dir.path().join("clouds.f32");
    let bytes: Vec<u8> = floats.iter().flat_map(|f| f.to_le_bytes()).collect();
    std::fs::write(&path, bytes).context("writing the clouds for Open3D")?;
    let (distance, iterations, repeats) = (
        args.distance.to_string(),
        args.iterations.to_string(),
        args.repeats.max(1).to_string(),
    );
    let stdout = super::run_python(
        &args.python,
        dir.path(),
        "open3d_icp.py",
        OPEN3D_SCRIPT,
        &[
            path.as_os_str(),
            distance.as_ref(),
            iterations.as_ref(),
            repeats.as_ref(),
        ],
    )?;
    let (mut t, mut r, mut n) = (0.0, 0.0, 0usize);
    let mut median_ms = None;
    for line in stdout.lines() {
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            ["problem", _, dt, angle] => {
                t += dt.parse::<f64>().unwrap_or(f64::NAN);
                r += angle.parse::<f64>().unwrap_or(f64::NAN);
                n += 1;
            }
            ["open3d_ms", ms, ..] => median_ms = ms.parse().ok(),
            _ => {}
        }
    }
    let median_ms = median_ms.with_context(|| format!("unexpected Open3D output {stdout:?}"))?;
    if n != problems.len() {
        bail!("Open3D answered {n} of {} problems", problems.len());
    }
    Ok(Figures {
        median_ms,
        translation_cm: t / n as f64,
        rotation_deg: r / n as f64,
    })
}
