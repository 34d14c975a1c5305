//! `choreo capture calibrate TAKE`: the static calibration of a session (paper eqs. 4–7). Every
//! depth sensor's `front_from_sensor` is estimated once from a take of the dancer, printed as a
//! correction against the take's rig file, and with `--out` written as a corrected rig file.
//! Each station's colour camera is aligned with its depth sensor from the same take (for the
//! colour cues of Choreo's tracker).
//! A simulated take's truth, when present, is only read to report how far each pose was from it.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context as _;
use choreo_core::capture::rig::{AIM_M, Rig, RigidTransform};
use choreo_core::capture::take::{TRUTH_FILE, TakeReplay, read_truth};
use choreo_core::capture::unify::{
    Calibration, CalibrationSettings, ColourAlignment, calibrate, pose_difference,
};
use choreo_core::sensors::Channel;
use clap::Args;
use glam::Vec2;

/// Options of `choreo capture calibrate`.
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// The take folder (the dancer moving in view of every sensor; a T-pose helps).
    pub take: PathBuf,
    /// Write the corrected rig to this file (TOML, docs/rig-format.md): the front sensor as the
    /// take's rig file has it, every other depth sensor placed by its estimate.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Moments used, spread evenly over the take.
    #[arg(long, default_value_t = 40)]
    pub moments: usize,
}

/// Runs `choreo capture calibrate`.
pub fn run(args: &CalibrateArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    // Colour is read to align the stations' colour cameras with their depth sensors.
    let mut replay = TakeReplay::open(&args.take)
        .with_context(|| format!("opening the take {}", args.take.display()))?;
    let rig = replay.rig().clone();
    writeln!(
        out,
        "Calibrating {} against its front sensor {}, from {}",
        rig.name,
        rig.sensors.get(rig.front).map_or("?", |s| s.name.as_str()),
        args.take.display()
    )?;
    let settings = CalibrationSettings {
        max_moments: args.moments.max(1),
        ..CalibrationSettings::default()
    };
    let started = Instant::now();
    let calibration = calibrate(&mut replay, &rig, &settings, &mut |_| {})
        .with_context(|| format!("calibrating from {}", args.take.display()))?;
    writeln!(
        out,
        "{} moments read, {} used{}; {:.1} s",
        calibration.moments_read,
        calibration.moments_used,
        calibration
            .landmark_moment
            .map(|m| format!(", head-and-hands plane from moment {m}"))
            .unwrap_or_default(),
        started.elapsed().as_secs_f64()
    )?;
    report(&calibration, &rig, &args.take, out)?;
    if let Some(path) = &args.out {
        calibration
            .corrected_rig(&rig)
            .save(path)
            .with_context(|| format!("writing {}", path.display()))?;
        writeln!(out, "Wrote {}", path.display())?;
    }
    Ok(())
}

/// One line for the front sensor's levelling and one per other depth sensor: the correction, the
/// fit, and for a simulated take the error against the truth before and after.
fn report(
    calibration: &Calibration,
    rig: &Rig,
    take: &Path,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    let truth = take
        .join(TRUTH_FILE)
        .exists()
        .then(|| read_truth(take))
        .transpose()?;
    let true_world_from = |i: usize| -> Option<RigidTransform> {
        let name = &rig.sensors.get(i)?.name;
        truth
            .as_ref()?
            .sensors
            .iter()
            .find(|s| &s.name == name)
            .map(|s| s.world_from_sensor)
    };
    let true_front_from = |sensor: usize| -> Option<RigidTransform> {
        Some(
            true_world_from(rig.front)?
                .inverse()
                .then(&true_world_from(sensor)?),
        )
    };
    let front_name = rig.sensors.get(rig.front).map_or("?", |x| x.name.as_str());
    match calibration.levelling {
        Some(levelling) => {
            let nominal = rig.sensors[rig.front].world_from_sensor;
            let levelled = levelling.then(&nominal);
            let (lift_m, tilt_rad) = pose_difference(&nominal, &levelled);
            write!(
                out,
                "  {front_name:<8} levelled on its floor: moved {:.2} cm {:.2}°",
                lift_m * 100.0,
                tilt_rad.to_degrees()
            )?;
            if let Some(truth) = true_world_from(rig.front) {
                vs_truth(out, (&nominal, &levelled), &truth, "levelled")?;
            }
            writeln!(out)?;
        }
        None => writeln!(
            out,
            "  {front_name:<8} not levelled: too little floor in view"
        )?,
    }
    if let Some(placement) = calibration.placement {
        let (shift_m, turn_rad) = pose_difference(&RigidTransform::IDENTITY, &placement);
        write!(
            out,
            "  rig      placed on the stage by every sensor's rig-file pose: turned {:.2}°, shifted {:.2} cm",
            turn_rad.to_degrees(),
            shift_m * 100.0
        )?;
        // Where the stage centre, as the front sensor truly sees it, lands through the front
        // sensor's pose before and after the placement.
        if let Some(truth) = true_world_from(rig.front) {
            let placed = calibration.corrected_rig(rig).sensors[rig.front].world_from_sensor;
            let unplaced = placement.inverse().then(&placed);
            let in_front = truth.inverse().transform_point(AIM_M);
            let off_cm =
                |pose: &RigidTransform| 100.0 * pose.transform_point(in_front).distance(AIM_M);
            write!(
                out,
                "; vs truth, the stage centre: levelled {:.2} cm off, placed {:.2} cm",
                off_cm(&unplaced),
                off_cm(&placed)
            )?;
        }
        writeln!(out)?;
    }
    for s in &calibration.sensors {
        let name = rig.sensors.get(s.sensor).map_or("?", |x| x.name.as_str());
        let Some(fit) = s.fit else {
            writeln!(out, "  {name:<8} {}", s.start.name())?;
            continue;
        };
        let (t_m, r_rad) = s.correction();
        write!(
            out,
            "  {name:<8} correction {:5.2} cm {:5.2}°; from the {}, {} moments, {} pairs ({:.0} % overlap), residual {:.2} cm",
            t_m * 100.0,
            r_rad.to_degrees(),
            s.start.name(),
            s.moments,
            fit.pairs,
            fit.overlap_ratio * 100.0,
            fit.rms_m * 100.0,
        )?;
        if s.levelled {
            write!(out, ", levelled on its floor")?;
        }
        if let Some(truth) = true_front_from(s.sensor) {
            let poses = (&s.nominal_front_from_sensor, &s.front_from_sensor);
            vs_truth(out, poses, &truth, "calibrated")?;
        }
        writeln!(out)?;
    }
    // A colour camera's frame from its station's depth camera, as the truth has them.
    let true_camera_from_depth = |a: &ColourAlignment| -> Option<RigidTransform> {
        let camera = rig.sensors.get(a.camera_sensor)?;
        if a.camera_sensor == a.station {
            let name = &camera.name;
            return truth
                .as_ref()?
                .sensors
                .iter()
                .find(|s| &s.name == name)?
                .colour_from_depth;
        }
        let world_from_camera =
            true_world_from(a.camera_sensor)?.then(&camera.sensor_from_camera(Channel::Colour));
        Some(
            world_from_camera
                .inverse()
                .then(&true_world_from(a.station)?),
        )
    };
    for a in &calibration.colour {
        let name = |i: usize| rig.sensors.get(i).map_or("?", |x| x.name.as_str());
        let (_, turn_rad) = pose_difference(&a.nominal_camera_from_depth, &a.camera_from_depth);
        write!(
            out,
            "  {:<8} aligned with {}: turned {:.2}° (its image {:+.1}, {:+.1} px off), {} moments",
            name(a.camera_sensor),
            name(a.station),
            turn_rad.to_degrees(),
            a.shift_px.x,
            a.shift_px.y,
            a.moments,
        )?;
        if let (Some(truth), Some(world_from_depth), Some(intrinsics)) = (
            true_camera_from_depth(a),
            true_world_from(a.station),
            rig.sensors.get(a.camera_sensor).and_then(|c| c.colour),
        ) {
            // Where the stage centre, as the depth sensor truly sees it, lands in the image.
            let in_depth = world_from_depth.inverse().transform_point(AIM_M);
            let pixel = |camera_from_depth: &RigidTransform| {
                intrinsics
                    .project(camera_from_depth.transform_point(in_depth))
                    .map(|(u, v)| Vec2::new(u, v))
            };
            if let (Some(t), Some(n), Some(e)) = (
                pixel(&truth),
                pixel(&a.nominal_camera_from_depth),
                pixel(&a.camera_from_depth),
            ) {
                write!(
                    out,
                    "; vs truth at the stage centre: rig file {:.1} px, aligned {:.1} px",
                    n.distance(t),
                    e.distance(t)
                )?;
            }
        }
        writeln!(out)?;
    }
    Ok(())
}

/// "; vs truth: …": how far the rig file's pose and the estimate (`poses`) are from the truth.
fn vs_truth(
    out: &mut dyn Write,
    poses: (&RigidTransform, &RigidTransform),
    truth: &RigidTransform,
    estimate: &str,
) -> std::io::Result<()> {
    let (t0, r0) = pose_difference(poses.0, truth);
    let (t1, r1) = pose_difference(poses.1, truth);
    write!(
        out,
        "; vs truth: rig file {:.2} cm {:.2}°, {estimate} {:.2} cm {:.2}°",
        t0 * 100.0,
        r0.to_degrees(),
        t1 * 100.0,
        r1.to_degrees()
    )
}
