//! The bundled sample database: every BVH clip of the shared `mocap/` folders, imported with each
//! folder's preset ([`shared_folder_preset`]) at 30 fps and put in a category by a documented
//! per-folder rule.
//!
//! | folder | category |
//! |---|---|
//! | `cmu-salsa` | Latin |
//! | `cmu-modern` | Modern when CMU's description names movement outside the classical vocabulary ([`MODERN_MARKERS`]), else Ballet |
//! | `cmu-charleston` | the user category "Swing" (Charleston is a 1920s swing dance) |
//! | `cmu-chicken-dance` | Other (a party novelty dance) |
//! | any other folder | Other |
//!
//! The build is reproducible: files in path order, a fixed import time, sources named relative to
//! the shared folder, and a final VACUUM in rollback-journal mode, so rebuilding from the same data
//! gives the same content hashes and the same bytes.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::{DbError, ImportOutcome, MotionDb};
use crate::io::bvh::{self, BvhImportError, ImportPreset};
use crate::motion::Category;

/// Terms of the CMU Graphics Lab Motion Capture Database, with the acknowledgement it asks for.
pub const CMU_LICENCE: &str = "CMU Graphics Lab Motion Capture Database: free to use, may be \
    included in products, not to be resold as data, even converted. The data used in this project \
    was obtained from mocap.cs.cmu.edu. The database was created with funding from NSF EIA-0196217.";

/// Words in a `cmu-modern` description that mark a clip as modern dance rather than ballet:
/// expressive or folding arm work, back bends, torso rotation, floor-like and off-axis moves
/// belong to modern dance; pirouettes, arabesques, jetés, glissades and the like are classical.
pub const MODERN_MARKERS: [&str; 6] = [
    "expressive arms",
    "folding arms",
    "bending back",
    "upper body rotation",
    "cartwheel",
    "shifted-axis",
];

/// Import time stamped on every sample clip (2026-12-14 00:00:00 UTC) unless `SOURCE_DATE_EPOCH`
/// says otherwise, so rebuilds are byte-identical.
pub const SAMPLE_CREATED_UNIX_S: i64 = 1_797_206_400;

/// The import preset of each shared `mocap/` folder, from the data README:
///
/// | folder | preset | why |
/// |---|---|---|
/// | `cmu-modern` | [`ImportPreset::CmuAsfUnits`]: skip frame 0, units × 0.056444 | cgspeed prepends a T-pose; CMU ASF units |
/// | `cmu-salsa` | [`ImportPreset::Cmu60Fps`]: 60 fps, standing height 1.70 m | CMU's index says 60 fps (header 120); bodies about 0.7× adult size |
/// | `cmu-charleston`, `cmu-chicken-dance` | [`ImportPreset::Standard`] | metres, 120 fps, no T-pose frame |
///
/// Both salsa subjects (60, 61) share one skeleton, so rescaling both to one height keeps the
/// couple's relative size; 1.70 m is the typical adult the unit detection also assumes. Other
/// names get the standard preset.
pub fn shared_folder_preset(folder: &str) -> ImportPreset {
    match folder {
        "cmu-modern" => ImportPreset::CmuAsfUnits,
        "cmu-salsa" => ImportPreset::Cmu60Fps,
        _ => ImportPreset::Standard,
    }
}

/// The preset of a file under the shared data's `mocap/` folder, by its parent folder's name.
pub fn shared_file_preset(path: &Path) -> ImportPreset {
    let folder = path
        .parent()
        .and_then(Path::file_name)
        .and_then(std::ffi::OsStr::to_str)
        .unwrap_or("");
    shared_folder_preset(folder)
}

/// Why the sample database could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SampleError {
    #[error("listing {path}: {source}", path = path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: no BVH files found", path = path.display())]
    NoClips { path: PathBuf },
    #[error(transparent)]
    Bvh(#[from] BvhImportError),
    #[error("{path}: {source}", path = path.display())]
    Db { path: PathBuf, source: DbError },
    #[error("{path} has the same motion as clip {existing}", path = path.display())]
    Duplicate { path: PathBuf, existing: String },
}

/// One clip of the sample database.
#[derive(Clone, Debug, PartialEq)]
pub struct SampleClip {
    /// The BVH file relative to the shared data folder, e.g. `mocap/cmu-modern/05_02.bvh`.
    pub source: String,
    pub name: String,
    pub category: Category,
    pub frame_count: usize,
    pub fps: f32,
}

/// Builds the sample database at `out` from `shared_dir/mocap`, replacing `out` only once the new
/// database is complete. `progress` is told each file before it is imported.
pub fn build_sample(
    shared_dir: &Path,
    out: &Path,
    created_unix_s: i64,
    progress: &mut dyn FnMut(usize, usize, &Path),
) -> Result<Vec<SampleClip>, SampleError> {
    let mocap = shared_dir.join("mocap");
    let files = bvh::files_under(&mocap).map_err(|source| SampleError::Io {
        path: mocap.clone(),
        source,
    })?;
    if files.is_empty() {
        return Err(SampleError::NoClips { path: mocap });
    }
    let partial = out.with_extension("sqlite.partial");
    for stale in [
        partial.clone(),
        side_file(&partial, "-wal"),
        side_file(&partial, "-shm"),
    ] {
        std::fs::remove_file(stale).ok();
    }
    let db_error = |source| SampleError::Db {
        path: partial.clone(),
        source,
    };
    let mut db = MotionDb::create(&partial).map_err(db_error)?;
    db.set_fixed_created_time(Some(created_unix_s));
    let mut descriptions = BTreeMap::new();
    let mut clips = Vec::with_capacity(files.len());
    for (done, path) in files.iter().enumerate() {
        progress(done, files.len(), path);
        let folder = path
            .parent()
            .and_then(Path::file_name)
            .map_or_else(String::new, |f| f.to_string_lossy().into_owned());
        if !descriptions.contains_key(&folder) {
            let index = path.with_file_name("index.tsv");
            descriptions.insert(folder.clone(), read_index(&index));
        }
        let file_name = path
            .file_name()
            .map_or_else(String::new, |f| f.to_string_lossy().into_owned());
        let entry = descriptions
            .get(&folder)
            .and_then(|index| index.get(&file_name));
        let (mut clip, _) = bvh::import_file(path, &shared_folder_preset(&folder).options())?;
        let stem = path
            .file_stem()
            .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
        let trial = entry.map_or_else(
            || stem.trim_end_matches("_scaled").to_owned(),
            |e| e.trial.clone(),
        );
        let description = entry.map(|e| e.description.as_str());
        let (category, rule) = sample_category(&folder, description);
        let relative = path
            .strip_prefix(shared_dir)
            .unwrap_or(path)
            .to_string_lossy()
            .replace('\\', "/");
        let mut notes = Vec::new();
        if let Some(description) = description {
            notes.push(format!("CMU description: {description}"));
        }
        if let Some(partner) = salsa_partner(&folder, &trial) {
            notes.push(format!(
                "couple dance: {partner} is the partner's clip, recorded together"
            ));
        }
        notes.push(format!("category: {rule}"));
        notes.push(format!(
            "imported by `choreo db build-sample` with the {folder} preset"
        ));
        notes.push(clip.meta.notes.clone());
        clip.meta.name = trial;
        clip.meta.category = category.clone();
        clip.meta.source = format!("{relative} (shared data)");
        clip.meta.licence = CMU_LICENCE.to_owned();
        clip.meta.notes = notes.join("\n");
        match db.import_clip(&clip).map_err(db_error)? {
            ImportOutcome::Inserted(_) => {}
            ImportOutcome::Duplicate(existing) => {
                return Err(SampleError::Duplicate {
                    path: path.clone(),
                    existing: existing.to_string(),
                });
            }
        }
        clips.push(SampleClip {
            source: relative,
            name: clip.meta.name.clone(),
            category,
            frame_count: clip.frame_count(),
            fps: clip.fps,
        });
    }
    db.finish_for_distribution().map_err(db_error)?;
    std::fs::rename(&partial, out).map_err(|source| SampleError::Io {
        path: out.to_path_buf(),
        source,
    })?;
    Ok(clips)
}

/// The category of a shared clip and the rule that gave it, for the clip's notes.
pub fn sample_category(folder: &str, description: Option<&str>) -> (Category, String) {
    match folder {
        "cmu-salsa" => (Category::Latin, "Latin (salsa)".to_owned()),
        "cmu-modern" => {
            let description = description.unwrap_or("").to_lowercase();
            match MODERN_MARKERS.iter().find(|m| description.contains(*m)) {
                Some(marker) => (
                    Category::Modern,
                    format!(
                        "Modern: the description names \"{marker}\", outside the classical vocabulary"
                    ),
                ),
                None => (
                    Category::Ballet,
                    "Ballet: the description names only classical steps".to_owned(),
                ),
            }
        }
        "cmu-charleston" => (
            Category::User("Swing".to_owned()),
            "Swing (user category): the Charleston is a 1920s swing dance".to_owned(),
        ),
        "cmu-chicken-dance" => (
            Category::Other,
            "Other: the chicken dance is a party novelty dance".to_owned(),
        ),
        _ => (
            Category::Other,
            format!("Other: no rule for folder {folder}"),
        ),
    }
}

/// The other partner's trial of a salsa couple dance (subjects 60 and 61 dance together).
fn salsa_partner(folder: &str, trial: &str) -> Option<String> {
    if folder != "cmu-salsa" {
        return None;
    }
    let (subject, take) = trial.split_once('_')?;
    let partner = match subject {
        "60" => "61",
        "61" => "60",
        _ => return None,
    };
    Some(format!("{partner}_{take}"))
}

/// One row of a shared folder's `index.tsv`.
#[derive(Clone, Debug, PartialEq, Eq)]
struct IndexEntry {
    trial: String,
    description: String,
}

/// `index.tsv` rows by file name; a missing or unreadable index gives no rows.
fn read_index(path: &Path) -> BTreeMap<String, IndexEntry> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return BTreeMap::new();
    };
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split('\t').collect();
    let column = |name: &str| header.iter().position(|h| *h == name);
    let (Some(file), Some(trial), Some(description)) = (
        column("file"),
        column("cmu_trial"),
        column("cmu_description"),
    ) else {
        return BTreeMap::new();
    };
    lines
        .filter_map(|line| {
            let fields: Vec<&str> = line.split('\t').collect();
            Some((
                (*fields.get(file)?).to_owned(),
                IndexEntry {
                    trial: (*fields.get(trial)?).to_owned(),
                    description: (*fields.get(description)?).to_owned(),
                },
            ))
        })
        .collect()
}

fn side_file(path: &Path, suffix: &str) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(suffix);
    PathBuf::from(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn modern_folder_splits_into_ballet_and_modern_by_description() {
        let shared = crate::shared_data::locate().expect("shared data");
        let index = read_index(&shared.join("mocap/cmu-modern/index.tsv"));
        assert_eq!(index.len(), 19, "19 modern clips are listed");
        let modern: Vec<&str> = index
            .values()
            .filter(|e| sample_category("cmu-modern", Some(&e.description)).0 == Category::Modern)
            .map(|e| e.trial.as_str())
            .collect();
        assert_eq!(
            modern,
            [
                "05_02", "05_03", "05_04", "05_06", "05_07", "05_12", "05_18", "05_19", "05_20"
            ]
        );
        assert_eq!(
            salsa_partner("cmu-salsa", "61_07").as_deref(),
            Some("60_07")
        );
        assert_eq!(salsa_partner("cmu-modern", "05_02"), None);
    }
}
