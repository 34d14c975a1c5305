//! A baked dance written for other tools, with its whole formation: `.glb` holds every dancer as
//! an animated, skinned armature in one scene (each its own skin and keyframe track); BVH, which
//! has one skeleton a file, gets one file per dancer. Each dancer's motion is
//! [`Dancer::dance`](super::formation::Dancer::dance) of the baked clip — mirrored, offset and
//! delayed as the app's stage shows it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::character::{CharacterError, SkinnedCharacter, gltf_character, mannequin};
use crate::io::{bvh, gltf};
use crate::motion::Clip;
use crate::synth::formation::{CharacterChoice, Formation};

/// The file formats a dance exports to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DanceFormat {
    /// glTF binary: every dancer on its character, in one file.
    Glb,
    /// BVH on the canonical skeleton, one file per dancer.
    Bvh,
}

impl DanceFormat {
    /// The format a file name asks for, by its extension (`.glb`, `.bvh`, any case).
    pub fn from_path(path: &Path) -> Option<Self> {
        let extension = path.extension()?.to_str()?.to_ascii_lowercase();
        match extension.as_str() {
            "glb" => Some(Self::Glb),
            "bvh" => Some(Self::Bvh),
            _ => None,
        }
    }
}

/// Why a dance could not be exported.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("{0}: the file must end in .glb or .bvh")]
    Format(PathBuf),
    #[error("loading the character {path}: {source}")]
    Character {
        path: PathBuf,
        #[source]
        source: CharacterError,
    },
    #[error("building the mannequin: {0}")]
    Mannequin(#[source] CharacterError),
    #[error("writing {path}: {source}")]
    Gltf {
        path: PathBuf,
        #[source]
        source: gltf::GltfExportError,
    },
    #[error("writing {path}: {source}")]
    Bvh {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// What an export wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct ExportedDance {
    /// The files written, the lead's first.
    pub files: Vec<PathBuf>,
    /// Each dancer's character name, in formation order.
    pub characters: Vec<String>,
}

/// The files a BVH export of `dancer_count` dancers writes for `out`: the lead's is `out`
/// itself, the others' are numbered beside it (`dance.bvh`, `dance-dancer2.bvh`, …).
pub fn bvh_files(out: &Path, dancer_count: usize) -> Vec<PathBuf> {
    let stem = out.file_stem().map_or_else(
        || String::from("dance"),
        |s| s.to_string_lossy().into_owned(),
    );
    (0..dancer_count)
        .map(|k| match k {
            0 => out.to_path_buf(),
            _ => out.with_file_name(format!("{stem}-dancer{}.bvh", k + 1)),
        })
        .collect()
}

/// Writes `dance` (a baked composition) performed by `formation` to `out`, in the format its
/// extension names.
pub fn export_dance(
    dance: &Clip,
    formation: &Formation,
    out: &Path,
) -> Result<ExportedDance, ExportError> {
    let format = DanceFormat::from_path(out).ok_or_else(|| ExportError::Format(out.into()))?;
    let clips: Vec<Clip> = formation.dancers().iter().map(|d| d.dance(dance)).collect();
    match format {
        DanceFormat::Bvh => {
            let files = bvh_files(out, clips.len());
            for (clip, file) in clips.iter().zip(&files) {
                bvh::write_file(file, clip).map_err(|source| ExportError::Bvh {
                    path: file.clone(),
                    source,
                })?;
            }
            Ok(ExportedDance {
                files,
                characters: vec![String::from("canonical skeleton"); clips.len()],
            })
        }
        DanceFormat::Glb => {
            let characters = characters_for(formation, &clips)?;
            let names: Vec<String> = (1..=clips.len())
                .map(|k| match k {
                    1 => String::from("lead"),
                    _ => format!("dancer {k}"),
                })
                .collect();
            let dancers: Vec<gltf::GltfDancer<'_>> = clips
                .iter()
                .zip(&characters)
                .zip(&names)
                .map(|((clip, character), name)| gltf::GltfDancer {
                    name,
                    clip,
                    character,
                })
                .collect();
            gltf::write_glb(out, &dance.meta.name, &dancers).map_err(|source| {
                ExportError::Gltf {
                    path: out.to_path_buf(),
                    source,
                }
            })?;
            Ok(ExportedDance {
                files: vec![out.to_path_buf()],
                characters: characters.iter().map(|c| c.name.clone()).collect(),
            })
        }
    }
}

/// Each dancer's skinned character: the mannequin built for its clip's skeleton, or its glTF
/// file (each file loaded once).
fn characters_for(
    formation: &Formation,
    clips: &[Clip],
) -> Result<Vec<SkinnedCharacter>, ExportError> {
    let mut loaded: BTreeMap<&Path, SkinnedCharacter> = BTreeMap::new();
    formation
        .dancers()
        .iter()
        .zip(clips)
        .map(|(dancer, clip)| match &dancer.character {
            CharacterChoice::Mannequin => {
                mannequin::mannequin(&clip.skeleton).map_err(ExportError::Mannequin)
            }
            CharacterChoice::Gltf { path } => {
                if let std::collections::btree_map::Entry::Vacant(slot) =
                    loaded.entry(path.as_path())
                {
                    let character =
                        gltf_character::load(path).map_err(|source| ExportError::Character {
                            path: path.clone(),
                            source,
                        })?;
                    slot.insert(character);
                }
                Ok(loaded[path.as_path()].clone())
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::formation::Dancer;
    use crate::synth::test_clips::shared_clip;

    #[test]
    fn a_formation_exports_every_dancer() {
        let dance = shared_clip("cmu-charleston/93_04.bvh").1;
        let mut formation = Formation::default();
        formation.add(CharacterChoice::Mannequin);
        formation.add(CharacterChoice::Mannequin);
        let mirrored = Dancer {
            mirror: true,
            ..formation.dancers()[1].clone()
        };
        formation.set(1, mirrored);
        let dir = tempfile::tempdir().unwrap();
        let bvh_out = dir.path().join("dance.bvh");
        let written = export_dance(&dance, &formation, &bvh_out).unwrap();
        assert_eq!(written.files, bvh_files(&bvh_out, 3));
        assert_eq!(
            written.files[2].file_name().unwrap().to_str(),
            Some("dance-dancer3.bvh")
        );
        // Each BVH reads back as that dancer's motion: the mirrored one stands at its offset.
        let (second, _) =
            bvh::import_file(&written.files[1], &bvh::ImportOptions::default()).unwrap();
        let expected = formation.dancers()[1].place_joints_m(&dance.joint_positions(0));
        let root_error_m = (second.root_positions_m[0]
            - expected[crate::skeleton::Joint::SpineBase.index()])
        .length();
        assert!(root_error_m < 0.01, "{root_error_m} m");

        let glb_out = dir.path().join("dance.glb");
        let written = export_dance(&dance, &formation, &glb_out).unwrap();
        assert_eq!(written.characters.len(), 3);
        let (document, _, _) = ::gltf::import(&glb_out).unwrap();
        assert_eq!(document.skins().count(), 3);
        let error = export_dance(&dance, &formation, &dir.path().join("dance.fbx")).unwrap_err();
        assert!(
            error.to_string().ends_with("must end in .glb or .bvh"),
            "{error}"
        );
    }
}
