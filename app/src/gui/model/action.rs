//! What the UI asks the app to do. `_ui` functions push [`AppAction`]s; the app carries them out
//! after the frame's UI, in one place.

use std::path::PathBuf;

use choreo_core::capture::rig::Rig;
use choreo_core::db::ClipId;
use choreo_core::skeleton::Joint;
use choreo_core::skeleton::retarget::SourcePoint;
use choreo_core::synth::SourceClip;

use super::edit::Edit;

/// Something the UI asked for.
#[derive(Clone, Debug)]
pub enum AppAction {
    Edit(Edit),
    Undo,
    Redo,
    NewProject,
    OpenExample,
    OpenDialog,
    Open(PathBuf),
    Save,
    SaveAsDialog,
    RecoverAutosave,
    DiscardAutosave,
    /// Pick BVH files or whole folders to import.
    ImportDialog(ImportPick),
    /// Import these BVH files and folders (what the import dialog picked) with the current
    /// [`ImportSettings`].
    Import(Vec<PathBuf>),
    /// What the joint-mapping dialog of a paused import asked for.
    Mapping(MapAction),
    /// Pick a glTF character file for dancer `dancer`.
    LoadCharacterDialog {
        dancer: usize,
    },
    /// Make the glTF file at `path` dancer `dancer`'s character (what the dialog picked).
    SetCharacterFile {
        dancer: usize,
        path: PathBuf,
    },
    /// Write the composed dance and its formation to this file: `.glb` (every dancer on its
    /// character) or else BVH (one file per dancer).
    ExportDanceTo(PathBuf),
    /// Export a database clip to BVH (desktop: save dialog; kiosk: the USB folder).
    ExportClip {
        clip_id: ClipId,
    },
    /// Export the composed dance (desktop: save dialog; kiosk: the USB folder).
    ExportDance,
    /// Adds a whole database clip at the end of the composition.
    AddToComposition {
        source: SourceClip,
    },
    /// Pick a rig file (TOML) for the Capture tab.
    OpenRigDialog,
    /// Save this rig to a file the user picks.
    SaveRigDialog {
        rig: Box<Rig>,
    },
    /// Writes the kiosk's operator settings to its config file.
    SaveKioskConfig,
    /// Shows the tab of this name.
    ShowTab(&'static str),
    ShowStart,
    ToggleTheme,
    OperatorPanel,
    Quit,
}

/// What an import dialog picks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImportPick {
    Files,
    Folder,
}

/// What the joint-mapping dialog asks for: it shows one file the automatic mapping is unsure of
/// while the import waits.
#[derive(Clone, Debug, PartialEq)]
pub enum MapAction {
    /// Sets one part of a canonical joint's source point.
    Choose {
        joint: Joint,
        part: PointPart,
        point: Option<SourcePoint>,
    },
    /// Import the file shown with the dialog's map.
    Import,
    /// Import the file shown and every file still waiting with the dialog's map.
    UseForRemaining,
    /// Leave the file shown out of the import.
    Skip,
    /// Pick a file to save the dialog's map to.
    SaveDialog,
    /// Write the dialog's map to this file (what the save dialog picked).
    SaveTo(PathBuf),
}

/// The two parts of a source point: the point, and optionally a second point it is halfway to
/// (the map syntax's `A+B`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PointPart {
    Point,
    HalfwayTo,
}

/// How imports are made, whichever menu or tab starts them (kept between runs).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct ImportSettings {
    /// Category identifier given to imported clips.
    pub category: String,
}

/// A message for the status bar.
#[derive(Clone, Debug, PartialEq)]
pub struct Message {
    pub text: String,
    pub is_error: bool,
}
