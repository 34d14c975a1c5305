//! BVH motion capture files: parse ([`parse`]), convert to canonical clips ([`convert`]), write.
//!
//! `parse.rs` yields a raw [`BvhFile`] as written (names, channel order, units); `convert.rs`
//! maps it onto the canonical skeleton; `write.rs` exports canonical clips. Import names the file
//! in its errors; parse errors carry the line ("line 214: expected 69 values, found 68").

mod convert;
mod error;
mod parse;
mod write;

use std::path::Path;

pub use convert::{
    CMU_ASF_METRES_PER_UNIT, ImportOptions, ImportReport, TYPICAL_HEIGHT_M, Units, UpAxis, convert,
};
pub use error::{BvhError, BvhErrorKind, BvhImportError, ConvertError};
pub use parse::{BvhFile, BvhJoint, Channel, parse};
pub use write::{ExportOptions, from_clip, to_text, write_clip, write_file, write_to};

use crate::motion::{Clip, ClipMeta};

/// Imports a BVH file as a canonical clip.
///
/// The clip is named after the file stem, its `source` is the path and its `notes` describe what
/// import did ([`ImportReport::notes`]).
pub fn import_file(
    path: &Path,
    options: &ImportOptions,
) -> Result<(Clip, ImportReport), BvhImportError> {
    let bytes = std::fs::read(path).map_err(|source| BvhImportError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let text = std::str::from_utf8(&bytes).map_err(|e| BvhImportError::NotText {
        path: path.to_path_buf(),
        byte_offset: e.valid_up_to(),
    })?;
    let name = path
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    import_str(text, &name, &path.display().to_string(), options).map_err(|error| match error {
        ImportStrError::Parse(error) => BvhImportError::Parse {
            path: path.to_path_buf(),
            error,
        },
        ImportStrError::Convert(error) => BvhImportError::Convert {
            path: path.to_path_buf(),
            error,
        },
    })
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
    let file = parse(text)?;
    let meta = ClipMeta {
        name: name.to_owned(),
        source: source.to_owned(),
        ..ClipMeta::default()
    };
    let (mut clip, report) = convert(&file, meta, options)?;
    clip.meta.notes = report.notes();
    Ok((clip, report))
}
