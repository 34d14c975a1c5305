//! The app's tabs. Each is one type implementing [`Tab`], and [`all_tabs`] is the one list the
//! app draws, persists and polls them from (in the spirit of egui's demo `Demo`/`View`), so a new
//! tab is one file and one entry there. Above widgets and workers, below the app.

pub mod capture;
pub mod compose;
pub mod library;

use std::any::Any;

use crate::gui::model::{AppAction, ImportSettings, ProjectSession};
use crate::gui::workers::services::Services;

/// What a tab may touch while drawing. Tabs read the project and the services, and ask for
/// changes by pushing [`AppAction`]s; the app performs them after the frame's UI.
pub struct TabContext<'a> {
    pub services: &'a mut Services,
    pub project: &'a ProjectSession,
    pub actions: &'a mut Vec<AppAction>,
    /// How imports are made (the Library tab edits it).
    pub import: &'a mut ImportSettings,
    /// The app's data folder (takes are recorded under it).
    pub data_dir: &'a std::path::Path,
    /// Kiosk mode: no file dialogs, big targets.
    pub kiosk: bool,
    /// Kiosk mode: the operator allows exports to the USB folder.
    pub export_allowed: bool,
    /// Previews hold still unless the user presses play.
    pub reduce_motion: bool,
}

/// One tab of the main window.
pub trait Tab: Any {
    /// The tab's title; also its persistence key and the name [`AppAction::ShowTab`] uses.
    fn name(&self) -> &'static str;

    /// Draws the tab into the central area.
    fn ui(&mut self, ui: &mut egui::Ui, ctx: &mut TabContext<'_>);

    /// Background work after every frame's UI (also while another tab shows).
    fn after_frame(
        &mut self,
        _ctx: &egui::Context,
        _services: &Services,
        _project: &ProjectSession,
    ) {
    }

    /// A project was opened or started: forget view state tied to the previous one.
    fn project_replaced(&mut self) {}

    /// Whether the tab still waits for work it started (a search, a bake) for `project`.
    fn busy(&self, _project: &ProjectSession) -> bool {
        false
    }

    /// Whether a public kiosk shows the tab (operators' tools stay off it).
    fn for_kiosk(&self) -> bool {
        true
    }

    /// Writes the tab's settings to eframe's storage (read back by its constructor).
    fn save(&self, _storage: &mut dyn eframe::Storage) {}

    /// Whether a visitor stands in front of the sensor this tab tracks (the kiosk counts that
    /// as use: no attract loop while somebody is there).
    fn visitor_present(&self) -> bool {
        false
    }
}

impl dyn Tab {
    /// The tab as its concrete type.
    pub fn downcast_ref<T: Tab>(&self) -> Option<&T> {
        (self as &dyn Any).downcast_ref()
    }

    /// The tab as its concrete type, mutably.
    pub fn downcast_mut<T: Tab>(&mut self) -> Option<&mut T> {
        (self as &mut dyn Any).downcast_mut()
    }
}

/// Every tab, in display order, with its settings from `storage`.
pub fn all_tabs(storage: Option<&dyn eframe::Storage>) -> Vec<Box<dyn Tab>> {
    vec![
        Box::new(library::LibraryTab::new(storage)),
        Box::new(compose::ComposeTab::new(storage)),
        Box::new(capture::CaptureTab::new(storage)),
    ]
}

/// The settings a tab saved under its name, or the defaults.
pub fn load_settings<T: serde::de::DeserializeOwned + Default>(
    storage: Option<&dyn eframe::Storage>,
    name: &str,
) -> T {
    storage
        .and_then(|s| eframe::get_value(s, &settings_key(name)))
        .unwrap_or_default()
}

/// The storage key of a tab's settings.
pub fn settings_key(name: &str) -> String {
    format!("tab:{name}")
}
