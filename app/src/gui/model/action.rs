//! What the UI asks the app to do. `_ui` functions push [`AppAction`]s; the app carries them out
//! after the frame's UI, in one place.

use std::path::PathBuf;

use choreo_core::capture::rig::Rig;
use choreo_core::db::ClipId;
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
