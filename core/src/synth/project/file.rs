//! Project files (`.choreo`): a composition saved as versioned JSON.
//!
//! ```json
//! {
//!   "format": "choreo-project",
//!   "version": 2,
//!   "name": "Along the river",
//!   "path": {
//!     "drawn_points_m": [[0.0, 0.0], [0.1, 0.4]],
//!     "control_points_m": [[0.0, 0.0], [0.3, 1.2], [1.0, 2.0], [1.5, 2.2]],
//!     "params": { "scale_factor_per_m": 0.41, "smoothing_window": 8, "sample_spacing_m": 0.05 }
//!   },
//!   "clips": [
//!     { "clip_id": 12, "content_hash": "9f3c…", "name": "05_06", "start_s": 0.0,
//!       "trim_in_s": 0.0, "trim_out_s": 7.0 }
//!   ],
//!   "stage": "studio",
//!   "dancers": [
//!     { "character": { "kind": "mannequin" }, "offset_m": [0.0, 0.0], "mirror": false, "delay_s": 0.0 },
//!     { "character": { "kind": "gltf", "path": "robot.glb" }, "offset_m": [1.2, -0.8],
//!       "mirror": true, "delay_s": 0.5 }
//!   ]
//! }
//! ```
//!
//! The first dancer is the lead; the others dance the same composition in formation (see
//! [`formation`](crate::synth::formation)). Version 1 files had a single `"character"`; they are
//! migrated on load to one lead dancer with that character. A glTF character inside the project's
//! folder is stored relative to it, so a folder moved with its characters keeps working.
//!
//! Points are floor `[x, z]` in metres. Clips are referenced by database id *and* content hash:
//! a clip whose id now holds other content (or nothing) is looked up by its hash, so a project
//! survives a rebuilt database; only when no clip has that content does loading fail, naming the
//! file and the clip. Files from a newer version are refused with both versions named. Saving
//! writes a temporary file in the same folder, syncs it and renames it over the target, so a
//! crash leaves either the old file or the new one, never half of one.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use glam::Vec2;
use serde::{Deserialize, Serialize};

use super::{ClipPlacement, Project, SourceClip};
use crate::db::{ClipId, DbError, MotionDb};
use crate::synth::composition::Trim;
use crate::synth::formation::{CharacterChoice, Dancer, Formation};
use crate::synth::path::{FloorPath, PathError, PathParams};

/// The `format` tag of project files.
pub const PROJECT_FORMAT: &str = "choreo-project";
/// The newest project file version this build reads and the one it writes.
pub const PROJECT_VERSION: u32 = 2;

/// Why a project could not be saved or loaded.
#[derive(Debug, thiserror::Error)]
pub enum ProjectError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: line {line}, column {column}: {message}")]
    Syntax {
        path: PathBuf,
        line: usize,
        column: usize,
        message: String,
    },
    #[error("{path}: not a Choreo project (format {found:?}, expected {PROJECT_FORMAT:?})")]
    NotAProject { path: PathBuf, found: String },
    #[error(
        "{path}: written by a newer Choreo (project version {version}; this build reads up to {PROJECT_VERSION}); update Choreo to open it"
    )]
    NewerVersion { path: PathBuf, version: u64 },
    #[error("{path}: {field}: {message}")]
    Field {
        path: PathBuf,
        field: String,
        message: String,
    },
    #[error(
        "{path}: clips[{index}] (\"{name}\", clip {clip_id}, content {content_hash}) is not in the database {database}: no clip has that content"
    )]
    MissingClip {
        path: PathBuf,
        index: usize,
        name: String,
        clip_id: i64,
        content_hash: String,
        database: PathBuf,
    },
    #[error("{path}: reading clips[{index}] from the database: {source}")]
    Database {
        path: PathBuf,
        index: usize,
        #[source]
        source: DbError,
    },
}

/// The file's contents, as written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProjectFile {
    pub format: String,
    pub version: u32,
    pub name: String,
    pub path: PathFile,
    pub clips: Vec<ClipEntry>,
    pub stage: String,
    /// The formation, lead first (never empty in a file this build wrote).
    pub dancers: Vec<Dancer>,
}

/// The drawn path and its fitted control points.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PathFile {
    pub drawn_points_m: Vec<[f32; 2]>,
    pub control_points_m: Vec<[f32; 2]>,
    pub params: PathParams,
}

/// One placed clip.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClipEntry {
    pub clip_id: i64,
    /// Content hash (hex) of the clip as the database reported it.
    pub content_hash: String,
    /// The clip's name when saved (shown in errors; the database's name wins on load).
    pub name: String,
    pub start_s: f32,
    #[serde(default)]
    pub trim_in_s: f32,
    #[serde(default)]
    pub trim_out_s: Option<f32>,
}

fn points(values: &[Vec2]) -> Vec<[f32; 2]> {
    values.iter().map(|p| p.to_array()).collect()
}

impl ProjectFile {
    /// The file contents of a project to be saved at `file` (glTF characters inside its folder
    /// are stored relative to it). A project without a drawn path is saved with the default
    /// straight path it is shown on.
    pub fn from_project(project: &Project, file: &Path) -> Result<Self, ProjectError> {
        let path = project.floor_path().map_err(|e| ProjectError::Field {
            path: file.to_path_buf(),
            field: String::from("path"),
            message: e.to_string(),
        })?;
        let folder = file.parent();
        Ok(Self {
            format: String::from(PROJECT_FORMAT),
            version: PROJECT_VERSION,
            name: project.name.clone(),
            path: PathFile {
                drawn_points_m: points(path.drawn_points_m()),
                control_points_m: points(path.control_points_m()),
                params: *path.params(),
            },
            clips: project
                .clips
                .iter()
                .map(|p| ClipEntry {
                    clip_id: p.source.clip_ref.clip_id.0,
                    content_hash: p.source.clip_ref.content_hash.clone(),
                    name: p.source.name.clone(),
                    start_s: p.start_s,
                    trim_in_s: p.trim.in_s,
                    trim_out_s: p.trim.out_s,
                })
                .collect(),
            stage: project.stage.clone(),
            dancers: project
                .formation
                .dancers()
                .iter()
                .map(|d| Dancer {
                    character: relative_character(&d.character, folder),
                    ..d.clone()
                })
                .collect(),
        })
    }

    /// Reads and checks a project file (format, version, field values) without resolving clips.
    pub fn load(path: &Path) -> Result<Self, ProjectError> {
        let text = std::fs::read_to_string(path).map_err(|source| ProjectError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parses project JSON; `path` names the file in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self, ProjectError> {
        let syntax = |error: serde_json::Error| ProjectError::Syntax {
            path: path.to_path_buf(),
            line: error.line(),
            column: error.column(),
            message: error.to_string(),
        };
        // Format and version first: a newer file may not fit this build's structs at all.
        let value: serde_json::Value = serde_json::from_str(text).map_err(syntax)?;
        let format = value.get("format").and_then(|f| f.as_str()).unwrap_or("");
        if format != PROJECT_FORMAT {
            return Err(ProjectError::NotAProject {
                path: path.to_path_buf(),
                found: format.to_owned(),
            });
        }
        let version = value.get("version").and_then(serde_json::Value::as_u64);
        match version {
            Some(v) if v > u64::from(PROJECT_VERSION) => {
                return Err(ProjectError::NewerVersion {
                    path: path.to_path_buf(),
                    version: v,
                });
            }
            Some(_) => {}
            None => {
                return Err(ProjectError::Field {
                    path: path.to_path_buf(),
                    field: String::from("version"),
                    message: String::from("missing or not a whole number"),
                });
            }
        }
        let version = version.unwrap_or_default();
        let file: Self = if version == u64::from(PROJECT_VERSION) {
            // Parsed from the text, so errors carry a line and column.
            serde_json::from_str(text).map_err(syntax)?
        } else {
            serde_json::from_value(migrate(value, version)).map_err(|e| ProjectError::Field {
                path: path.to_path_buf(),
                field: format!("(version {version} file)"),
                message: e.to_string(),
            })?
        };
        file.check(path)?;
        Ok(file)
    }

    /// Field-level checks serde cannot do: finite numbers, enough control points.
    fn check(&self, path: &Path) -> Result<(), ProjectError> {
        let field = |field: String, message: &str| ProjectError::Field {
            path: path.to_path_buf(),
            field,
            message: message.to_owned(),
        };
        for (name, list) in [
            ("path.drawn_points_m", &self.path.drawn_points_m),
            ("path.control_points_m", &self.path.control_points_m),
        ] {
            if let Some(i) = list.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
                return Err(field(format!("{name}[{i}]"), "not a finite point"));
            }
        }
        if self.path.control_points_m.len() < 4 {
            return Err(field(
                String::from("path.control_points_m"),
                "a cubic B-spline needs at least 4 control points",
            ));
        }
        if self.dancers.is_empty() {
            return Err(field(
                String::from("dancers"),
                "needs at least the lead dancer",
            ));
        }
        for (i, dancer) in self.dancers.iter().enumerate() {
            if !(dancer.offset_m.is_finite() && dancer.delay_s.is_finite()) {
                return Err(field(
                    format!("dancers[{i}]"),
                    "an offset or delay is not finite",
                ));
            }
        }
        for (i, clip) in self.clips.iter().enumerate() {
            let finite = clip.start_s.is_finite()
                && clip.trim_in_s.is_finite()
                && clip.trim_out_s.is_none_or(f32::is_finite);
            if !finite {
                return Err(field(format!("clips[{i}]"), "a time is not finite"));
            }
        }
        Ok(())
    }

    /// The fitted path.
    pub fn floor_path(&self) -> Result<FloorPath, PathError> {
        let to_vec = |list: &[[f32; 2]]| list.iter().map(|&p| Vec2::from_array(p)).collect();
        FloorPath::from_control_points(
            to_vec(&self.path.drawn_points_m),
            to_vec(&self.path.control_points_m),
            &self.path.params,
        )
    }

    /// Builds the project, looking up each clip with `lookup(index, entry)`; `file` names the
    /// project in errors and anchors relative character paths.
    pub fn resolve(
        &self,
        file: &Path,
        mut lookup: impl FnMut(usize, &ClipEntry) -> Result<SourceClip, ProjectError>,
    ) -> Result<Project, ProjectError> {
        let field = |field: &str, message: String| ProjectError::Field {
            path: file.to_path_buf(),
            field: field.to_owned(),
            message,
        };
        let path = self
            .floor_path()
            .map_err(|e| field("path", e.to_string()))?;
        let folder = file.parent().unwrap_or_else(|| Path::new("."));
        let dancers = self
            .dancers
            .iter()
            .map(|d| Dancer {
                character: match &d.character {
                    CharacterChoice::Gltf { path } => CharacterChoice::Gltf {
                        path: folder.join(path),
                    },
                    CharacterChoice::Mannequin => CharacterChoice::Mannequin,
                },
                ..d.clone()
            })
            .collect::<Vec<_>>();
        let formation =
            Formation::try_from(dancers).map_err(|e| field("dancers", e.to_string()))?;
        let clips = self
            .clips
            .iter()
            .enumerate()
            .map(|(index, entry)| {
                Ok(ClipPlacement {
                    source: lookup(index, entry)?,
                    start_s: entry.start_s,
                    trim: Trim {
                        in_s: entry.trim_in_s,
                        out_s: entry.trim_out_s,
                    },
                })
            })
            .collect::<Result<_, ProjectError>>()?;
        Ok(Project {
            name: self.name.clone(),
            stage: self.stage.clone(),
            drawn_points_m: path.drawn_points_m().to_vec(),
            control_points_m: path.control_points_m().to_vec(),
            path_params: *path.params(),
            clips,
            formation,
        })
    }

    /// Builds the project with clips from a motion database: by id when the id still holds the
    /// same content, else by content hash; fails naming the clip when neither finds it.
    pub fn resolve_in(&self, file: &Path, db: &MotionDb) -> Result<Project, ProjectError> {
        let mut listing = None;
        self.resolve(file, |index, entry| {
            let database_error = |source| ProjectError::Database {
                path: file.to_path_buf(),
                index,
                source,
            };
            let by_id = db
                .clip_summary(ClipId(entry.clip_id))
                .ok()
                .filter(|s| s.content_hash_hex() == entry.content_hash);
            let summary = match by_id {
                Some(summary) => summary,
                None => {
                    if listing.is_none() {
                        listing = Some(db.clips().map_err(database_error)?);
                    }
                    let found = listing
                        .iter()
                        .flatten()
                        .find(|s| s.content_hash_hex() == entry.content_hash)
                        .cloned();
                    found.ok_or_else(|| ProjectError::MissingClip {
                        path: file.to_path_buf(),
                        index,
                        name: entry.name.clone(),
                        clip_id: entry.clip_id,
                        content_hash: entry.content_hash.clone(),
                        database: db.path().to_path_buf(),
                    })?
                }
            };
            Ok(SourceClip::from_summary(&summary))
        })
    }

    /// Writes the file atomically: a temporary file in the same folder, fsync, rename.
    pub fn save(&self, path: &Path) -> Result<(), ProjectError> {
        let io = |source| ProjectError::Io {
            path: path.to_path_buf(),
            source,
        };
        let folder = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let pretty =
            serde_json::to_string_pretty(self).map_err(|e| io(std::io::Error::other(e)))?;
        let mut text = compact_pairs(&pretty);
        text.push('\n');
        let mut temp = tempfile::Builder::new()
            .prefix(".choreo-save-")
            .tempfile_in(&folder)
            .map_err(io)?;
        temp.write_all(text.as_bytes()).map_err(io)?;
        temp.as_file().sync_all().map_err(io)?;
        temp.persist(path).map_err(|e| io(e.error))?;
        // The rename itself is durable once the folder is synced (where the OS allows opening
        // folders; elsewhere the rename is still atomic).
        if let Ok(dir) = std::fs::File::open(&folder) {
            dir.sync_all().ok();
        }
        Ok(())
    }
}

/// Brings the JSON of a file of `version` up to [`PROJECT_VERSION`], one step per version.
fn migrate(mut value: serde_json::Value, version: u64) -> serde_json::Value {
    if version < 2
        && let Some(object) = value.as_object_mut()
    {
        // Version 1 had one character; it becomes the lead of a formation of one.
        let character = object
            .remove("character")
            .unwrap_or_else(|| serde_json::json!({ "kind": "mannequin" }));
        object.insert(
            String::from("dancers"),
            serde_json::json!([{ "character": character }]),
        );
        object.insert(String::from("version"), serde_json::json!(2));
    }
    value
}

/// Puts `[x, z]` pairs on one line: pretty JSON gives every number its own line, which makes a
/// drawn path of hundreds of points unreadable.
fn compact_pairs(pretty: &str) -> String {
    let lines: Vec<&str> = pretty.lines().collect();
    let is_number = |line: &str| line.trim().trim_end_matches(',').parse::<f64>().is_ok();
    let mut out = String::with_capacity(pretty.len());
    let mut i = 0;
    while i < lines.len() {
        let pair = i + 3 < lines.len()
            && lines[i].trim_end().ends_with('[')
            && is_number(lines[i + 1])
            && is_number(lines[i + 2])
            && lines[i + 3].trim().trim_end_matches(',') == "]";
        if pair {
            out.push_str(lines[i]);
            out.push_str(lines[i + 1].trim());
            out.push(' ');
            out.push_str(lines[i + 2].trim());
            out.push_str(lines[i + 3].trim());
            i += 4;
        } else {
            out.push_str(lines[i]);
            i += 1;
        }
        out.push('\n');
    }
    out.pop();
    out
}

/// A glTF character relative to `folder` when it lies inside it; otherwise as given.
fn relative_character(character: &CharacterChoice, folder: Option<&Path>) -> CharacterChoice {
    match character {
        CharacterChoice::Gltf { path } => CharacterChoice::Gltf {
            path: folder
                .filter(|f| !f.as_os_str().is_empty())
                .and_then(|f| path.strip_prefix(f).ok())
                .map_or_else(|| path.clone(), Path::to_path_buf),
        },
        CharacterChoice::Mannequin => CharacterChoice::Mannequin,
    }
}

/// Saves a project as a project file (atomically).
pub fn save(path: &Path, project: &Project) -> Result<(), ProjectError> {
    ProjectFile::from_project(project, path)?.save(path)
}

/// Loads a project file, resolving its clips in a motion database.
pub fn load(path: &Path, db: &MotionDb) -> Result<Project, ProjectError> {
    ProjectFile::load(path)?.resolve_in(path, db)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::composition::ClipRef;
    use crate::synth::project::EditCommand;

    fn source(clip_id: i64, hash: &str) -> SourceClip {
        SourceClip {
            clip_ref: ClipRef {
                clip_id: ClipId(clip_id),
                content_hash: hash.to_owned(),
            },
            name: format!("clip {clip_id}"),
            duration_s: 2.0,
        }
    }

    /// A project with a drawn path, a trimmed clip and a glTF lead, saved in `folder`.
    fn project(folder: &Path) -> Project {
        let mut project = Project {
            name: String::from("round trip"),
            stage: String::from("studio"),
            ..Project::default()
        };
        project.apply(EditCommand::SetPath {
            drawn_points_m: (0..50)
                .map(|k| Vec2::new(0.1 * k as f32, 0.02 * (k * k) as f32))
                .collect(),
        });
        project.apply(EditCommand::AddClip {
            source: source(7, "ab12"),
            start_s: 1.5,
            in_s: 0.25,
            out_s: 1.75,
        });
        project.formation = Formation::solo(CharacterChoice::Gltf {
            path: folder.join("robot.glb"),
        });
        project
    }

    #[test]
    fn save_then_load_round_trips() {
        let dir = tempfile::tempdir().unwrap();
        let mut project = project(dir.path());
        let moved = project.control_points_m[2] + Vec2::new(0.2, -0.1);
        project.apply(EditCommand::MoveControlPoint {
            index: 2,
            to_m: moved,
        });
        let file = dir.path().join("dance.choreo");
        save(&file, &project).unwrap();
        // Saving over an existing file replaces it and leaves no temporary files behind.
        save(&file, &project).unwrap();
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(names.len(), 1);
        let loaded = ProjectFile::load(&file).unwrap();
        // The character is stored relative to the project's folder.
        assert_eq!(
            loaded.dancers[0].character,
            CharacterChoice::Gltf {
                path: PathBuf::from("robot.glb")
            }
        );
        let back = loaded
            .resolve(&file, |index, entry| {
                assert_eq!(entry.name, project.clips[index].source.name);
                Ok(project.clips[index].source.clone())
            })
            .unwrap();
        assert_eq!(back, project);
        assert_eq!(
            back.floor_path().unwrap().length_m(),
            project.floor_path().unwrap().length_m()
        );
    }

    #[test]
    fn newer_versions_and_bad_fields_are_refused_clearly() {
        let file = Path::new("dance.choreo");
        let project = project(Path::new("."));
        let text =
            serde_json::to_string(&ProjectFile::from_project(&project, file).unwrap()).unwrap();
        let newer = text.replace("\"version\":2", "\"version\":7");
        let error = ProjectFile::parse(&newer, file).unwrap_err().to_string();
        assert_eq!(
            error,
            "dance.choreo: written by a newer Choreo (project version 7; this build reads up to 2); update Choreo to open it"
        );
        let error = ProjectFile::parse(
            "{\"format\": \"choreo-project\",\n \"version\": 2,\n oops",
            file,
        )
        .unwrap_err()
        .to_string();
        assert!(
            error.starts_with("dance.choreo: line 3, column 2:"),
            "{error}"
        );
        let error = ProjectFile::parse("{\"format\": \"something\"}", file)
            .unwrap_err()
            .to_string();
        assert!(error.contains("not a Choreo project"), "{error}");
        let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
        value["path"]["control_points_m"] = serde_json::json!([[0.0, 0.0], [1.0, 1.0]]);
        let error = ProjectFile::parse(&value.to_string(), file)
            .unwrap_err()
            .to_string();
        assert_eq!(
            error,
            "dance.choreo: path.control_points_m: a cubic B-spline needs at least 4 control points"
        );
    }

    #[test]
    fn version_1_files_load_as_a_formation_of_one() {
        let file = Path::new("old.choreo");
        let project = project(Path::new("."));
        let mut value =
            serde_json::to_value(ProjectFile::from_project(&project, file).unwrap()).unwrap();
        let object = value.as_object_mut().unwrap();
        object.remove("dancers");
        object.insert(String::from("version"), serde_json::json!(1));
        object.insert(
            String::from("character"),
            serde_json::json!({ "kind": "gltf", "path": "robot.glb" }),
        );
        let loaded = ProjectFile::parse(&value.to_string(), file).unwrap();
        assert_eq!(loaded.version, PROJECT_VERSION);
        let robot = CharacterChoice::Gltf {
            path: PathBuf::from("robot.glb"),
        };
        assert_eq!(loaded.dancers, vec![Dancer::lead(robot)]);
        // A formation survives a save and load; bad numbers name the dancer.
        let mut formation = ProjectFile::from_project(&project, file).unwrap();
        formation.dancers.push(Dancer {
            character: CharacterChoice::Mannequin,
            offset_m: Vec2::new(1.2, -0.8),
            mirror: true,
            delay_s: 0.5,
        });
        let dir = tempfile::tempdir().unwrap();
        let saved = dir.path().join("formation.choreo");
        formation.save(&saved).unwrap();
        assert_eq!(ProjectFile::load(&saved).unwrap(), formation);
        let text = std::fs::read_to_string(&saved).unwrap();
        assert!(text.contains("\"offset_m\": [1.2, -0.8]"), "{text}");
        let bad = text.replace("\"delay_s\": 0.5", "\"delay_s\": 1e99");
        let error = ProjectFile::parse(&bad, file).unwrap_err().to_string();
        assert_eq!(
            error,
            "old.choreo: dancers[1]: an offset or delay is not finite"
        );
    }

    #[test]
    fn missing_clips_name_the_file_and_the_clip() {
        let shared = crate::shared_data::locate().unwrap();
        let dir = tempfile::tempdir().unwrap();
        let db_path = dir.path().join("tiny.sqlite");
        let mut db = MotionDb::create(&db_path).unwrap();
        let bvh = shared.join("mocap/cmu-charleston/93_04.bvh");
        let (clip, _) = crate::io::bvh::import_file(
            &bvh,
            &crate::db::sample::shared_file_preset(&bvh).options(),
        )
        .unwrap();
        let imported = db.import_clip(&clip).unwrap().clip_id();
        let summary = db.clip_summary(imported).unwrap();
        let project_file = dir.path().join("dance.choreo");
        let mut file = ProjectFile::from_project(&project(dir.path()), &project_file).unwrap();
        // The right content under a stale id resolves by hash; unknown content fails clearly.
        file.clips[0].clip_id = 999;
        file.clips[0].content_hash = summary.content_hash_hex();
        let project = file.resolve_in(&project_file, &db).unwrap();
        assert_eq!(project.clips[0].source, SourceClip::from_summary(&summary));
        assert_eq!(project.clips[0].source.name, "93_04");
        let clips = project.load_clips(&db).unwrap();
        let composition = project.composition(&clips).unwrap();
        assert_eq!(composition.clips()[0].clip.meta.name, "93_04");
        file.clips[0].content_hash = String::from("00ff");
        file.clips[0].name = String::from("lost dance");
        let error = file.resolve_in(&project_file, &db).unwrap_err().to_string();
        assert_eq!(
            error,
            format!(
                "{}: clips[0] (\"lost dance\", clip 999, content 00ff) is not in the database {}: no clip has that content",
                project_file.display(),
                db_path.display()
            )
        );
    }
}
