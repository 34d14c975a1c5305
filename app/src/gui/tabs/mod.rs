//! The app's tabs. Each is a struct implementing [`Tab`]; [`TabId`] lists them in order, so a
//! Capture tab slots in as one more variant and one more struct.

pub mod compose;
pub mod library;

use serde::{Deserialize, Serialize};

use super::AppAction;
use super::project::ProjectSession;
use super::services::Services;

/// Which tab is showing.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum TabId {
    #[default]
    Library,
    Compose,
}

impl TabId {
    /// All tabs in display order.
    pub const ALL: [Self; 2] = [Self::Library, Self::Compose];

    /// The tab's title; also its persistence key.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Library => "Library",
            Self::Compose => "Compose",
        }
    }
}

/// What a tab may touch while drawing. Tabs read the project and the services, and ask for
/// changes by pushing [`AppAction`]s; the app performs them after the frame's UI.
pub struct TabContext<'a> {
    pub services: &'a mut Services,
    pub project: &'a ProjectSession,
    pub actions: &'a mut Vec<AppAction>,
    /// Kiosk mode: no file dialogs, big targets.
    pub kiosk: bool,
    /// Kiosk mode: the operator allows exports to the USB folder.
    pub export_allowed: bool,
    /// Previews hold still unless the user presses play.
    pub reduce_motion: bool,
}

/// One tab of the main window.
pub trait Tab {
    /// Which tab this is.
    fn id(&self) -> TabId;

    /// Draws the tab into the central area.
    fn ui(&mut self, ui: &mut egui::Ui, ctx: &mut TabContext<'_>);
}
