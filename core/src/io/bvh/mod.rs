//! BVH motion capture files: parse ([`parse`]), convert to canonical clips ([`convert`]), write.
//!
//! `parse.rs` yields a raw [`BvhFile`] as written (names, channel order, units); `convert.rs`
//! maps it onto the canonical skeleton as `options.rs` says ([`ImportOptions`], [`ImportPreset`]),
//! with `pose.rs`'s source forward kinematics and, for skeletons no preset knows, `automap.rs`'s
//! map from names and shape; `report.rs` records what it did; `trial.rs` tries a map the user is
//! choosing (the app's mapping dialog); `write.rs` exports canonical clips. Import names the file
//! in its errors; parse errors carry the line ("line 214: expected 69 values, found 68").

mod automap;
mod convert;
mod error;
mod options;
mod parse;
mod pose;
mod report;
mod trial;
mod write;

use std::path::{Path, PathBuf};

pub use automap::{AUTO_MAP_NAME, AutoMap, AutoMapError, CONFIDENT_RATIO, auto_map};
pub use convert::{convert, propose_map};
pub use error::{BvhError, BvhErrorKind, BvhImportError, ConvertError};
pub use options::{
    CMU_ASF_METRES_PER_UNIT, ImportOptions, ImportPreset, TYPICAL_HEIGHT_M, Units, UnknownPreset,
    UpAxis,
};
pub use parse::{BvhFile, BvhJoint, Channel, parse};
pub use report::ImportReport;
pub use trial::{
    MapProposal, MapTrial, TRIAL_FRAMES, complete_map, point_choices, propose_points, try_map,
};
pub use write::{ExportOptions, from_clip, to_text, write_clip, write_file, write_to};

use crate::motion::{Clip, ClipMeta};

/// Reads and parses a BVH file; errors name the file (and the line, for parse errors).
pub fn read_file(path: &Path) -> Result<BvhFile, BvhImportError> {
    let bytes = std::fs::read(path).map_err(|source| BvhImportError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let text = std::str::from_utf8(&bytes).map_err(|e| BvhImportError::NotText {
        path: path.to_path_buf(),
        byte_offset: e.valid_up_to(),
    })?;
    parse(text).map_err(|error| BvhImportError::Parse {
        path: path.to_path_buf(),
        error,
    })
}

/// Imports a BVH file as a canonical clip.
///
/// The clip is named after the file stem, its `source` is the path and its `notes` describe what
/// import did ([`ImportReport::notes`]).
pub fn import_file(
    path: &Path,
    options: &ImportOptions,
) -> Result<(Clip, ImportReport), BvhImportError> {
    import_parsed(path, &read_file(path)?, options)
}

/// Imports the already parsed `file` read from `path`, as [`import_file`] does.
pub fn import_parsed(
    path: &Path,
    file: &BvhFile,
    options: &ImportOptions,
) -> Result<(Clip, ImportReport), BvhImportError> {
    let name = path
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    convert_named(file, &name, &path.display().to_string(), options).map_err(|error| {
        BvhImportError::Convert {
            path: path.to_path_buf(),
            error,
        }
    })
}

/// Converts `file` to a clip named `name` from `source`, with the report as its notes.
fn convert_named(
    file: &BvhFile,
    name: &str,
    source: &str,
    options: &ImportOptions,
) -> Result<(Clip, ImportReport), ConvertError> {
    let meta = ClipMeta {
        name: name.to_owned(),
        source: source.to_owned(),
        ..ClipMeta::default()
    };
    let (mut clip, report) = convert(file, meta, options)?;
    clip.meta.notes = report.notes();
    Ok((clip, report))
}

/// Why [`import_str`] failed.
#[derive(Debug, PartialEq, thiserror::Error)]
pub enum ImportStrError {
    #[error(transparent)]
    Parse(#[from] BvhError),
    #[error(transparent)]
    Convert(#[from] ConvertError),
}

/// Imports BVH text as a canonical clip named `name`, from `source` (for `ClipMeta`).
pub fn import_str(
    text: &str,
    name: &str,
    source: &str,
    options: &ImportOptions,
) -> Result<(Clip, ImportReport), ImportStrError> {
    Ok(convert_named(&parse(text)?, name, source, options)?)
}

/// All `.bvh` files under `dir` (any depth), sorted by path: what importing a folder imports.
pub fn files_under(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir)? {
            let path = entry?.path();
            if path.is_dir() {
                stack.push(path);
            } else if path
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("bvh"))
            {
                out.push(path);
            }
        }
    }
    out.sort();
    Ok(out)
}
