//! `choreo compose …`: bake a project and export it with its formation (`.glb` with every
//! dancer, or BVH per dancer), or build a project from a path and clips.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context as _, bail};
use choreo_core::db::MotionDb;
use choreo_core::synth::export::{self, DanceFormat};
use choreo_core::synth::project::{self, DEFAULT_STAGE};
use choreo_core::synth::quality::{Measured, Quality, naive_concatenation, velocity_jump_p95};
use choreo_core::synth::{
    Bake, Baker, CharacterChoice, Composition, EditCommand, FloorPath, PathParams, Project,
    SeamKind, SourceClip, Trim,
};
use clap::{Args, Subcommand};
use glam::Vec2;
use serde::Deserialize;

use super::Cli;

/// `choreo compose`: bake a project, or `choreo compose new` to make one.
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct ComposeArgs {
    #[command(subcommand)]
    pub command: Option<ComposeCommand>,
    /// The project file (.choreo) to bake.
    #[arg(required = true)]
    pub project: Option<PathBuf>,
    /// Where to write the dance: .glb (every dancer of the formation, an animated skinned
    /// character each) or .bvh (canonical skeleton; the other dancers beside it as
    /// NAME-dancer2.bvh, …).
    #[arg(long, required = true)]
    pub out: Option<PathBuf>,
    /// For .glb: a skinned glTF character for the lead dancer instead of the project's.
    #[arg(long, value_name = "GLB")]
    pub character: Option<PathBuf>,
    /// Also measure the dance against naive concatenation of the same clips.
    #[arg(long)]
    pub quality: bool,
}

/// `choreo compose` subcommands.
#[derive(Debug, Subcommand)]
pub enum ComposeCommand {
    /// Build a project from a drawn path and clips with start times.
    New(NewArgs),
}

/// Options of `choreo compose new`.
#[derive(Debug, Args)]
pub struct NewArgs {
    /// The drawn path: JSON `{"points_m": [[x, z], …]}` (floor metres; a bare array of points
    /// works too), optionally with `"scale_factor_per_m"` (S_f of eq. 12, default 0.41).
    #[arg(long, value_name = "JSON")]
    pub path: PathBuf,
    /// A clip and its start time, `CLIP@START_S` or `CLIP@START_S:IN_S-OUT_S` with a trim
    /// (source seconds); CLIP is a database id or name. Repeat for each clip.
    #[arg(long = "clip", value_name = "SPEC", required = true)]
    pub clips: Vec<String>,
    /// The project file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// The project's name [default: the output file's stem].
    #[arg(long)]
    pub name: Option<String>,
    /// The stage preset.
    #[arg(long, default_value = DEFAULT_STAGE)]
    pub stage: String,
}

/// Runs `choreo compose …`.
pub fn run(cli: &Cli, args: &ComposeArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let db_path = cli.db_path()?;
    let db = super::open_read_only(&db_path)?;
    match (&args.command, &args.project, &args.out) {
        (Some(ComposeCommand::New(new)), _, _) => create(&db, new, out),
        (None, Some(project), Some(target)) => bake(&db, project, target, args, out),
        _ => bail!("give a project and --out, or `choreo compose new`"),
    }
}

/// The drawn path file.
#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum PathFile {
    Object {
        points_m: Vec<[f32; 2]>,
        #[serde(default)]
        scale_factor_per_m: Option<f32>,
    },
    Points(Vec<[f32; 2]>),
}

/// Reads a drawn path file: the points and the fitting parameters.
pub fn read_path(path: &Path) -> anyhow::Result<(Vec<Vec2>, PathParams)> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let file: PathFile = serde_json::from_str(&text).with_context(|| {
        format!(
            "{}: expected {{\"points_m\": [[x, z], …]}} or [[x, z], …]",
            path.display()
        )
    })?;
    let (points, scale) = match file {
        PathFile::Object {
            points_m,
            scale_factor_per_m,
        } => (points_m, scale_factor_per_m),
        PathFile::Points(points) => (points, None),
    };
    let mut params = PathParams::default();
    if let Some(scale) = scale {
        params.scale_factor_per_m = scale;
    }
    let points: Vec<Vec2> = points.into_iter().map(Vec2::from_array).collect();
    // Fitted here too, so a path that cannot be fitted is named before anything is written.
    FloorPath::fit(&points, &params)
        .with_context(|| format!("fitting the path {}", path.display()))?;
    Ok((points, params))
}

/// One `--clip` value.
#[derive(Clone, Debug, PartialEq)]
pub struct ClipSpec {
    pub clip: String,
    pub start_s: f32,
    pub trim: Trim,
}

/// Parses `CLIP@START_S` or `CLIP@START_S:IN_S-OUT_S`.
pub fn parse_clip_spec(text: &str) -> anyhow::Result<ClipSpec> {
    let Some((clip, timing)) = text.rsplit_once('@') else {
        bail!("{text:?}: expected CLIP@START_S, e.g. 05_06@2.5 or 05_06@2.5:0-4");
    };
    let (start, trim) = match timing.split_once(':') {
        Some((start, trim)) => (start, Some(trim)),
        None => (timing, None),
    };
    let number = |s: &str, what: &str| -> anyhow::Result<f32> {
        let value: f32 = s
            .trim()
            .parse()
            .with_context(|| format!("{text:?}: {what} {s:?} is not a number of seconds"))?;
        if !value.is_finite() {
            bail!("{text:?}: {what} must be finite");
        }
        Ok(value)
    };
    let start_s = number(start, "start")?;
    let trim = match trim {
        None => Trim::default(),
        Some(trim) => {
            let Some((in_s, out_s)) = trim.split_once('-') else {
                bail!("{text:?}: expected a trim IN_S-OUT_S after ':'");
            };
            Trim {
                in_s: number(in_s, "trim in")?,
                out_s: Some(number(out_s, "trim out")?),
            }
        }
    };
    if clip.trim().is_empty() {
        bail!("{text:?}: no clip before '@'");
    }
    Ok(ClipSpec {
        clip: clip.trim().to_owned(),
        start_s,
        trim,
    })
}

fn create(db: &MotionDb, args: &NewArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let (drawn_points_m, path_params) = read_path(&args.path)?;
    let name = args.name.clone().unwrap_or_else(|| {
        args.out.file_stem().map_or_else(
            || String::from("dance"),
            |s| s.to_string_lossy().into_owned(),
        )
    });
    let mut project = Project {
        name,
        stage: args.stage.clone(),
        path_params,
        ..Project::default()
    };
    project.apply(EditCommand::SetPath { drawn_points_m });
    for text in &args.clips {
        let spec = parse_clip_spec(text)?;
        let summary = db
            .find_clip(&spec.clip)
            .with_context(|| format!("finding clip {:?} in {}", spec.clip, db.path().display()))?;
        let source = SourceClip::from_summary(&summary);
        project.clips.push(project::ClipPlacement {
            source,
            start_s: spec.start_s,
            trim: spec.trim,
        });
    }
    let (_, composition) = composition_of(db, &project)
        .with_context(|| format!("composing {}", args.out.display()))?;
    composition
        .validate()
        .with_context(|| format!("composing {}", args.out.display()))?;
    project::save(&args.out, &project).with_context(|| format!("saving {}", args.out.display()))?;
    writeln!(out, "wrote {}", args.out.display())?;
    summary(&project, &composition, out)
}

/// The project's composition, with its clips loaded from `db`.
fn composition_of(db: &MotionDb, project: &Project) -> anyhow::Result<(Baker, Composition)> {
    let clips = project
        .load_clips(db)
        .with_context(|| format!("loading the project's clips from {}", db.path().display()))?;
    Ok((Baker::new(), project.composition(&clips)?))
}

/// Opens a project file and bakes it from scratch, as the app's bake worker does.
pub fn bake_project(
    db: &MotionDb,
    project_path: &Path,
) -> anyhow::Result<(Project, Composition, Baker, Bake)> {
    let project = project::load(project_path, db)
        .with_context(|| format!("opening the project {}", project_path.display()))?;
    let (mut baker, composition) = composition_of(db, &project)?;
    let bake = baker
        .bake(&composition)
        .with_context(|| format!("composing {}", project_path.display()))?
        .clone();
    Ok((project, composition, baker, bake))
}

fn bake(
    db: &MotionDb,
    project_path: &Path,
    target: &Path,
    args: &ComposeArgs,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    if DanceFormat::from_path(target).is_none() {
        bail!("{}: the output must end in .bvh or .glb", target.display());
    }
    let started = Instant::now();
    let (project, composition, mut baker, bake) = bake_project(db, project_path)?;
    let bake_s = started.elapsed().as_secs_f64();
    summary(&project, &composition, out)?;
    let pins = bake.pin_report();
    writeln!(
        out,
        "baked {} frames in {:.1} ms; feet pinned on {} foot-frames ({} out of reach)",
        bake.clip.frame_count(),
        bake_s * 1e3,
        pins.pinned,
        pins.unreached
    )?;
    let formation = match &args.character {
        Some(path) => project
            .formation
            .clone()
            .with_lead_character(CharacterChoice::Gltf { path: path.clone() }),
        None => project.formation.clone(),
    };
    let written = export::export_dance(&bake.clip, &formation, target)?;
    for (k, (dancer, character)) in formation
        .dancers()
        .iter()
        .zip(&written.characters)
        .enumerate()
    {
        writeln!(
            out,
            "dancer {}: {character}, offset ({:.2}, {:.2}) m{}{}",
            k + 1,
            dancer.offset_m.x,
            dancer.offset_m.y,
            if dancer.mirror { ", mirrored" } else { "" },
            if dancer.delay_s > 0.0 {
                format!(", {:.2} s later", dancer.delay_s)
            } else {
                String::new()
            }
        )?;
    }
    for file in &written.files {
        writeln!(out, "wrote {}", file.display())?;
    }
    if args.quality {
        let analyses = baker.analyses(&composition);
        let p95 = velocity_jump_p95(composition.clips().iter().map(|p| p.clip.as_ref()));
        let path = composition.path();
        let ours = Measured::from_bake(&bake, &composition).quality(path, p95);
        let naive = naive_concatenation(&composition, &analyses)?.quality(path, p95);
        quality_table(&[("naive concatenation", &naive), ("Choreo", &ours)], out)?;
    }
    Ok(())
}

/// Clips, seams, path and formation of a project.
fn summary(
    project: &Project,
    composition: &Composition,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    writeln!(
        out,
        "{}: {} clips, {:.1} s, path {:.1} m with {} control points, stage {}, {} dancer(s)",
        composition.name,
        composition.clips().len(),
        composition.duration_s(),
        composition.path().length_m(),
        composition.path().control_points_m().len(),
        project.stage,
        project.formation.dancers().len()
    )?;
    let seams = composition.seams();
    for (index, placed) in composition.clips().iter().enumerate() {
        let frames = placed.source_frames();
        let seam = index
            .checked_sub(1)
            .and_then(|k| seams.get(k))
            .map(|s| match s.kind {
                SeamKind::Gap => format!("blend {:.2} s over a gap", s.blend_duration_s()),
                SeamKind::Overlap => format!("blend {:.2} s over an overlap", s.blend_duration_s()),
                SeamKind::Cut => String::from("cut"),
            })
            .unwrap_or_default();
        writeln!(
            out,
            "  {:>6.2}–{:>6.2} s  {:<16} clip {:<4} source {:.2}–{:.2} s  {}",
            placed.start_s,
            placed.end_s(),
            placed.clip.meta.name,
            placed.clip_ref.clip_id,
            frames.start as f32 / placed.clip.fps,
            frames.end as f32 / placed.clip.fps,
            seam
        )?;
    }
    Ok(())
}

/// The quality table (path adherence, seam continuity, foot skate).
pub fn quality_table(rows: &[(&str, &Quality)], out: &mut dyn Write) -> anyhow::Result<()> {
    writeln!(
        out,
        "{:<24} {:>10} {:>10} {:>10} {:>10} {:>12}",
        "", "path mean", "path max", "seam mean", "seam max", "skate"
    )?;
    writeln!(
        out,
        "{:<24} {:>10} {:>10} {:>10} {:>10} {:>12}",
        "", "m", "m", "× p95", "× p95", "cm/contact"
    )?;
    for (name, q) in rows {
        writeln!(
            out,
            "{:<24} {:>10.3} {:>10.3} {:>10.2} {:>10.2} {:>12.2}",
            name,
            q.path_distance_mean_m,
            q.path_distance_max_m,
            q.seam_jump_ratio_mean(),
            q.seam_jump_ratio_max(),
            q.skate_cm_per_contact
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clip_specs_parse() {
        assert_eq!(
            parse_clip_spec("05_06@2.5").unwrap(),
            ClipSpec {
                clip: String::from("05_06"),
                start_s: 2.5,
                trim: Trim::default()
            }
        );
        assert_eq!(
            parse_clip_spec("a@b@1:0.5-3").unwrap(),
            ClipSpec {
                clip: String::from("a@b"),
                start_s: 1.0,
                trim: Trim {
                    in_s: 0.5,
                    out_s: Some(3.0)
                }
            }
        );
        for bad in ["05_06", "05_06@x", "@1", "05_06@1:2", "05_06@nan"] {
            assert!(parse_clip_spec(bad).is_err(), "{bad}");
        }
    }
}

#[cfg(test)]
mod example_tests {
    use super::*;
    use choreo_core::io::bvh;
    use clap::Parser as _;

    /// The shipped example project bakes from the shipped sample database, to both formats.
    #[test]
    fn the_example_project_composes_to_bvh_and_glb() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let project = root.join("sample-db/example.choreo");
        let db = root.join(crate::user_data::SAMPLE_DB_RELATIVE);
        let dir = tempfile::tempdir().unwrap();
        for name in ["dance.bvh", "dance.glb"] {
            let target = dir.path().join(name);
            let cli = Cli::parse_from([
                "choreo",
                "--db",
                db.to_str().unwrap(),
                "compose",
                project.to_str().unwrap(),
                "--out",
                target.to_str().unwrap(),
                "--quality",
            ]);
            let mut out = Vec::new();
            super::super::run(&cli, &mut out).unwrap_or_else(|e| {
                panic!(
                    "{e:#} (after rebuilding the sample database, run sample-db/make-example.sh)"
                )
            });
            let report = String::from_utf8(out).unwrap();
            assert!(report.contains("5 clips"), "{report}");
            assert!(report.contains("naive concatenation"), "{report}");
            assert!(std::fs::metadata(&target).unwrap().len() > 10_000);
        }
        let (clip, _) = bvh::import_file(
            &dir.path().join("dance.bvh"),
            &bvh::ImportOptions::default(),
        )
        .unwrap();
        assert!(
            (clip.duration_s() - 30.9).abs() < 0.1,
            "{}",
            clip.duration_s()
        );
    }
}
