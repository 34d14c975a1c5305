//! Where the user's files live and what ships inside the binary — below both the command line
//! and the GUI, which both start from here.
//!
//! The data folder holds the motion library, autosave, UI state, kiosk settings and the installed
//! assets. The sample database, its example project and the RobotExpressive character are
//! embedded in the `choreo` binary (`include_bytes!`), so an installed binary started from any
//! folder has them: the library starts as a copy of the sample, and the example and the robot
//! are written into the data folder the first time they are needed. The embedded copies are
//! never changed.

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use choreo_core::db::{MotionDb, OpenMode};

/// Overrides the data folder (tests, portable installs).
pub const DATA_DIR_ENV: &str = "CHOREO_DATA_DIR";

/// The user's motion library inside the data folder.
pub const LIBRARY_FILE: &str = "library.sqlite";

/// The sample database in the repository, the source of the embedded copy.
pub const SAMPLE_DB_RELATIVE: &str = "sample-db/choreo.sqlite";

/// The sample database: all 51 real dance clips of the shared CMU motion capture.
pub const SAMPLE_DB: &[u8] = include_bytes!("../../sample-db/choreo.sqlite");

/// The example project over the sample database.
pub const EXAMPLE_PROJECT: &[u8] = include_bytes!("../../sample-db/example.choreo");

/// The CC0 RobotExpressive character (see `assets/characters/README.md`).
pub const ROBOT_CHARACTER: &[u8] = include_bytes!("../../assets/characters/RobotExpressive.glb");

/// The example project inside the data folder.
pub const EXAMPLE_FILE: &str = "example.choreo";

/// The robot character inside the data folder.
pub const ROBOT_FILE: &str = "characters/RobotExpressive.glb";

/// The data folder: `CHOREO_DATA_DIR`, else the platform's (`~/.local/share/choreo` on Linux).
pub fn data_dir() -> PathBuf {
    std::env::var_os(DATA_DIR_ENV)
        .filter(|dir| !dir.is_empty())
        .map(PathBuf::from)
        .or_else(|| eframe::storage_dir("choreo"))
        .unwrap_or_else(|| PathBuf::from(".choreo"))
}

/// The database a command or the app works on: `explicit` (`--db`/`CHOREO_DB`) if given, else
/// the user's library in the data folder.
pub fn db_path(explicit: Option<&Path>) -> anyhow::Result<PathBuf> {
    match explicit {
        Some(path) => Ok(path.to_path_buf()),
        None => library(&data_dir()),
    }
}

/// Opens a database for reading.
pub fn open_read_only(path: &Path) -> anyhow::Result<MotionDb> {
    MotionDb::open(path, OpenMode::ReadOnly)
        .with_context(|| format!("opening the motion database {}", path.display()))
}

/// The user's library in `data_dir`, made on first use as a copy of the embedded sample
/// database (checked by opening it before it takes the library's name).
pub fn library(data_dir: &Path) -> anyhow::Result<PathBuf> {
    let library = data_dir.join(LIBRARY_FILE);
    if library.exists() {
        return Ok(library);
    }
    install(&library, SAMPLE_DB, |written| {
        open_read_only(written)?
            .stats()
            .context("reading the copied sample database")?;
        Ok(())
    })
    .with_context(|| {
        format!(
            "starting the library {} from the sample database built into choreo",
            library.display()
        )
    })?;
    Ok(library)
}

/// The example project in `data_dir`, installed on first use. It stays as first installed: it
/// refers to the clips of the library that was copied from the same sample.
pub fn example_project(data_dir: &Path) -> anyhow::Result<PathBuf> {
    install_once(&data_dir.join(EXAMPLE_FILE), EXAMPLE_PROJECT)
}

/// The robot character in `data_dir`, installed on first use.
pub fn robot_character(data_dir: &Path) -> anyhow::Result<PathBuf> {
    install_once(&data_dir.join(ROBOT_FILE), ROBOT_CHARACTER)
}

/// `path`, written with `bytes` when missing (an existing file is the user's and is kept).
fn install_once(path: &Path, bytes: &[u8]) -> anyhow::Result<PathBuf> {
    if !path.exists() {
        install(path, bytes, |_| Ok(()))
            .with_context(|| format!("installing {}", path.display()))?;
    }
    Ok(path.to_path_buf())
}

/// Writes `bytes` to a temporary file beside `path`, runs `check` on it, then renames it into
/// place, so a crash or a failed check never leaves a half-written file under `path`.
pub fn install(
    path: &Path,
    bytes: &[u8],
    check: impl FnOnce(&Path) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    use std::io::Write as _;
    let folder = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or_else(|| Path::new("."));
    std::fs::create_dir_all(folder)
        .with_context(|| format!("creating the folder {}", folder.display()))?;
    let mut temp = tempfile::Builder::new()
        .prefix(".choreo-install-")
        .tempfile_in(folder)
        .with_context(|| format!("creating a file in {}", folder.display()))?;
    temp.write_all(bytes)
        .and_then(|()| temp.as_file().sync_all())
        .with_context(|| format!("writing {}", temp.path().display()))?;
    check(temp.path())?;
    temp.persist(path)
        .with_context(|| format!("moving the file into place as {}", path.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_new_data_folder_gets_the_sample_library_example_and_robot() {
        let dir = tempfile::tempdir().unwrap();
        let data = dir.path().join("fresh").join("choreo");
        let library = library(&data).unwrap();
        let db = open_read_only(&library).unwrap();
        assert_eq!(db.stats().unwrap().clip_count, 51);
        let example = example_project(&data).unwrap();
        let project = choreo_core::synth::project::load(&example, &db).unwrap();
        assert_eq!(project.clips.len(), 5);
        let robot = robot_character(&data).unwrap();
        let character = choreo_core::character::gltf_character::load(&robot).unwrap();
        assert!(character.joint_count() > 21);
        assert_eq!(std::fs::read(&example).unwrap(), EXAMPLE_PROJECT);
        // What is there is the user's: neither the library nor the example is replaced.
        std::fs::write(&example, "{}").unwrap();
        example_project(&data).unwrap();
        assert_eq!(std::fs::read(&example).unwrap(), b"{}");
        drop(db);
        std::fs::write(&library, "mine").unwrap();
        assert_eq!(super::library(&data).unwrap(), library);
        assert_eq!(std::fs::read(&library).unwrap(), b"mine");
        let leftovers = std::fs::read_dir(&data)
            .unwrap()
            .filter(|e| {
                e.as_ref()
                    .unwrap()
                    .file_name()
                    .to_string_lossy()
                    .starts_with(".choreo-install-")
            })
            .count();
        assert_eq!(leftovers, 0);
    }
}
