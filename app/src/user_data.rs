//! Where the user's own files live: the motion library, autosave, recent projects, kiosk
//! settings. The bundled sample database is never written to; the library starts as a copy of it.

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use choreo_core::db::{MotionDb, OpenMode};

/// Overrides the data folder (tests, portable installs).
pub const DATA_DIR_ENV: &str = "CHOREO_DATA_DIR";

/// The user's motion library inside the data folder.
pub const LIBRARY_FILE: &str = "library.sqlite";

/// The bundled sample database, relative to the repository (or installation) root.
pub const SAMPLE_DB_RELATIVE: &str = "sample-db/choreo.sqlite";

/// The data folder: `CHOREO_DATA_DIR`, else the platform's (`~/.local/share/choreo` on Linux).
pub fn data_dir() -> PathBuf {
    std::env::var_os(DATA_DIR_ENV)
        .filter(|dir| !dir.is_empty())
        .map(PathBuf::from)
        .or_else(|| eframe::storage_dir("choreo"))
        .unwrap_or_else(|| PathBuf::from(".choreo"))
}

/// The user's library in `data_dir`, made on first use: a copy of the bundled sample database
/// where one is found, else an empty database.
pub fn library(data_dir: &Path) -> anyhow::Result<PathBuf> {
    let library = data_dir.join(LIBRARY_FILE);
    if library.exists() {
        return Ok(library);
    }
    std::fs::create_dir_all(data_dir)
        .with_context(|| format!("creating the data folder {}", data_dir.display()))?;
    match bundled_sample_db_path() {
        Some(sample) => MotionDb::open(&sample, OpenMode::ReadOnly)
            .and_then(|db| db.copy_to(&library))
            .with_context(|| {
                format!(
                    "starting the library {} from the sample database {}",
                    library.display(),
                    sample.display()
                )
            })?,
        None => drop(
            MotionDb::create(&library)
                .with_context(|| format!("creating the library {}", library.display()))?,
        ),
    }
    Ok(library)
}

/// The bundled sample database: `sample-db/choreo.sqlite` in the current directory or one of its
/// ancestors, else beside the executable or one of its ancestors.
pub fn bundled_sample_db_path() -> Option<PathBuf> {
    let cwd = std::env::current_dir().ok();
    let exe = std::env::current_exe().ok();
    let starts = cwd.iter().chain(exe.iter()).map(PathBuf::as_path);
    for start in starts {
        for ancestor in start.ancestors() {
            let candidate = ancestor.join(SAMPLE_DB_RELATIVE);
            if candidate.is_file() {
                return Some(candidate);
            }
        }
    }
    None
}
