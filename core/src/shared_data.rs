//! Locating the project's shared data folder (`../shared/data` beside the repository): the real
//! motion capture and characters that tests, benchmarks, demos and `choreo db build-sample` read.
//! It searches from this crate's source directory, which an installed binary does not have, so
//! product code (import, search, synthesis) never depends on it.

use std::path::{Path, PathBuf};

/// Environment variable that overrides the search.
pub const SHARED_DATA_ENV: &str = "CHOREO_SHARED_DATA";

/// The shared data folder: `$CHOREO_SHARED_DATA` if set, else the first `shared/data` folder (one
/// holding a `README.md`) found beside an ancestor of the current directory or of this crate's
/// source directory.
pub fn locate() -> Option<PathBuf> {
    if let Some(dir) = std::env::var_os(SHARED_DATA_ENV) {
        return Some(PathBuf::from(dir));
    }
    let cwd = std::env::current_dir().ok();
    let starts = cwd
        .iter()
        .map(PathBuf::as_path)
        .chain(std::iter::once(Path::new(env!("CARGO_MANIFEST_DIR"))));
    for start in starts {
        for ancestor in start.ancestors() {
            let candidate = ancestor.join("shared").join("data");
            if candidate.join("README.md").is_file() {
                return Some(candidate);
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    #[test]
    fn finds_the_real_mocap() {
        let dir = super::locate().expect("shared data folder beside the repository");
        let files = crate::io::bvh::files_under(&dir.join("mocap")).unwrap();
        assert!(
            files.len() >= 51,
            "expected the 51 shared dance clips, found {}",
            files.len()
        );
    }
}
