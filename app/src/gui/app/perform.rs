//! Carrying out the actions the UI asked for: the one place where file dialogs, project files,
//! edits and undo happen.

use std::path::{Path, PathBuf};

use anyhow::Context as _;

use choreo_core::motion::Category;
use choreo_core::synth::{CharacterChoice, Dancer};

use super::kiosk::PinPurpose;
use super::{ChoreoApp, DialogPurpose, Screen, Theme, apply_theme};
use crate::gui::model::{AppAction, Edit, EditCommand, ImportPick, MapAction, ProjectSession};
use crate::gui::tabs::capture::CaptureTab;
use crate::gui::tabs::compose::ComposeTab;
use crate::gui::workers::jobs::Job;
use crate::gui::workers::project_io;

impl ChoreoApp {
    /// Carries out one action. This is where file dialogs, project files and edits happen.
    pub fn perform(&mut self, ctx: &egui::Context, action: AppAction) {
        let kiosk = self.kiosk.is_some();
        match action {
            AppAction::Edit(edit) => self.project.apply(edit),
            AppAction::Undo => {
                self.project.undo();
            }
            AppAction::Redo => {
                self.project.redo();
            }
            AppAction::NewProject => {
                self.replace_project(ProjectSession::default());
                self.screen = Screen::Tabs;
                self.state.tab = ComposeTab::NAME.to_owned();
            }
            AppAction::OpenExample => match self.options.example_project.clone() {
                Some(path) => self.open_project(ctx, path),
                None => self.notify(ctx, "No example project is installed", true),
            },
            AppAction::Open(path) => self.open_project(ctx, path),
            AppAction::RecoverAutosave => {
                let path = self.autosave.path().to_path_buf();
                self.open_project(ctx, path);
            }
            AppAction::DiscardAutosave => self.autosave.discard(),
            AppAction::Save => match self.project.file.clone() {
                Some(path) if path != self.autosave.path() => self.save_project(ctx, path),
                _ => self.perform(ctx, AppAction::SaveAsDialog),
            },
            AppAction::OpenDialog if !kiosk => {
                self.start_dialog(ctx, DialogPurpose::Open, |d| {
                    d.add_filter("Choreo project", &["choreo"])
                        .pick_file()
                        .map(|p| vec![p])
                });
            }
            AppAction::SaveAsDialog if !kiosk => {
                self.start_dialog(ctx, DialogPurpose::SaveAs, |d| {
                    d.add_filter("Choreo project", &["choreo"])
                        .set_file_name("dance.choreo")
                        .save_file()
                        .map(|p| vec![p])
                });
            }
            AppAction::Import(paths) => {
                let category = Category::parse(&self.state.import.category);
                self.services.start_import(ctx, paths, category);
            }
            AppAction::Mapping(MapAction::SaveDialog) if !kiosk => {
                let name = self
                    .services
                    .map_review()
                    .and_then(|r| r.draft())
                    .and_then(|d| d.subject.path.file_stem())
                    .map_or_else(|| "map".to_owned(), |s| s.to_string_lossy().into_owned());
                self.start_dialog(ctx, DialogPurpose::SaveMap, move |d| {
                    d.add_filter("Choreo retarget map", &["toml"])
                        .set_file_name(format!("{name}-map.toml"))
                        .save_file()
                        .map(|p| vec![p])
                });
            }
            AppAction::Mapping(MapAction::SaveTo(path)) => self.save_map(ctx, &path),
            AppAction::Mapping(action) => self.services.map_action(ctx, action),
            AppAction::LoadCharacterDialog { dancer } if !kiosk => {
                self.start_dialog(ctx, DialogPurpose::Character(dancer), |d| {
                    d.add_filter("glTF character", &["glb", "gltf"])
                        .pick_file()
                        .map(|p| vec![p])
                });
            }
            AppAction::OpenRigDialog if !kiosk => {
                self.start_dialog(ctx, DialogPurpose::OpenRig, |d| {
                    d.add_filter("Choreo rig", &["toml"])
                        .pick_file()
                        .map(|p| vec![p])
                });
            }
            AppAction::SaveRigDialog { rig } if !kiosk => {
                let name = format!("{}.toml", rig.name);
                self.start_dialog(ctx, DialogPurpose::SaveRig(rig), move |d| {
                    d.add_filter("Choreo rig", &["toml"])
                        .set_file_name(name)
                        .save_file()
                        .map(|p| vec![p])
                });
            }
            AppAction::SetCharacterFile { dancer, path } => {
                if let Some(current) = self.project.doc.formation.dancers().get(dancer) {
                    let changed = Dancer {
                        character: CharacterChoice::Gltf { path },
                        ..current.clone()
                    };
                    self.project.apply(Edit::done(EditCommand::SetDancer {
                        index: dancer,
                        dancer: changed,
                    }));
                }
            }
            AppAction::ExportDanceTo(path) => {
                self.services
                    .export_dance(ctx, self.project.doc.clone(), path);
            }
            AppAction::ImportDialog(pick) if !kiosk => {
                self.start_dialog(ctx, DialogPurpose::Import, move |d| match pick {
                    ImportPick::Files => d.add_filter("BVH motion", &["bvh"]).pick_files(),
                    ImportPick::Folder => d.pick_folders(),
                });
            }
            AppAction::ExportClip { clip_id } => match self.kiosk_export_dir() {
                Some(dir) => {
                    let path = dir.join(format!("{}.bvh", self.services.clip_name(clip_id)));
                    self.services.export_clip(ctx, clip_id, path);
                }
                None if !kiosk => {
                    let name = format!("{}.bvh", self.services.clip_name(clip_id));
                    self.start_dialog(ctx, DialogPurpose::ExportClip(clip_id), move |d| {
                        d.add_filter("BVH motion", &["bvh"])
                            .set_file_name(name)
                            .save_file()
                            .map(|p| vec![p])
                    });
                }
                None => self.notify(ctx, "Export is switched off on this kiosk", true),
            },
            AppAction::ExportDance => match self.kiosk_export_dir() {
                Some(dir) => {
                    let stamp = chrono_stamp();
                    self.services.export_dance(
                        ctx,
                        self.project.doc.clone(),
                        dir.join(format!("choreo-dance-{stamp}.bvh")),
                    );
                }
                None if !kiosk => {
                    self.start_dialog(ctx, DialogPurpose::ExportDance, |d| {
                        d.add_filter("BVH motion", &["bvh"])
                            .add_filter("glTF binary (animated character)", &["glb"])
                            .set_file_name("dance.bvh")
                            .save_file()
                            .map(|p| vec![p])
                    });
                }
                None => self.notify(ctx, "Export is switched off on this kiosk", true),
            },
            AppAction::AddToComposition { source } => {
                let start_s = self.project.doc.next_start_s();
                let out_s = source.duration_s;
                self.project.apply(Edit::done(EditCommand::AddClip {
                    source,
                    start_s,
                    in_s: 0.0,
                    out_s,
                }));
                self.notify(ctx, "Added to the composition", false);
            }
            AppAction::SaveKioskConfig => {
                if let Some(kiosk) = &self.kiosk {
                    let result = kiosk.config.save(&kiosk.config_path);
                    match result {
                        Ok(()) => self.notify(ctx, "Kiosk settings saved", false),
                        Err(err) => self.notify(ctx, format!("{err:#}"), true),
                    }
                }
            }
            AppAction::ShowTab(tab) => {
                if self.shown_tabs().any(|t| t.name() == tab) {
                    self.state.tab = tab.to_owned();
                    self.screen = Screen::Tabs;
                }
            }
            AppAction::ShowStart => self.screen = Screen::Start,
            AppAction::ToggleTheme => {
                self.state.theme = match self.state.theme {
                    Theme::Dark => Theme::Light,
                    Theme::Light => Theme::Dark,
                };
                apply_theme(ctx, self.state.theme);
            }
            AppAction::OperatorPanel => {
                if let Some(kiosk) = &mut self.kiosk {
                    kiosk.ask_pin(PinPurpose::OpenOperatorPanel);
                }
            }
            AppAction::Quit => match &mut self.kiosk {
                Some(kiosk) if !kiosk.quit_allowed => kiosk.ask_pin(PinPurpose::Quit),
                _ => ctx.send_viewport_cmd(egui::ViewportCommand::Close),
            },
            // File dialogs in kiosk mode are refused above by the guards.
            AppAction::OpenDialog
            | AppAction::SaveAsDialog
            | AppAction::ImportDialog(_)
            | AppAction::LoadCharacterDialog { .. }
            | AppAction::OpenRigDialog
            | AppAction::SaveRigDialog { .. } => {
                self.notify(ctx, "File dialogs are not available on this kiosk", true);
            }
        }
    }

    /// Writes the mapping dialog's map to `path` (`docs/retarget-maps.md`).
    fn save_map(&mut self, ctx: &egui::Context, path: &Path) {
        let Some(draft) = self.services.map_review().and_then(|r| r.draft()) else {
            return;
        };
        let result = match draft.map_file_text(path) {
            Ok(text) => crate::user_data::install(path, text.as_bytes(), |_| Ok(()))
                .with_context(|| format!("writing the map file {}", path.display())),
            Err(missing) => Err(anyhow::anyhow!(
                "the map is not complete: {} have no point",
                missing
                    .iter()
                    .map(|j| j.name())
                    .collect::<Vec<_>>()
                    .join(", ")
            )),
        };
        match result {
            Ok(()) => self.notify(ctx, format!("Saved the map {}", path.display()), false),
            Err(err) => self.notify(ctx, format!("{err:#}"), true),
        }
    }

    /// Makes `project` the open one; every tab forgets the view state of the old.
    pub(super) fn replace_project(&mut self, project: ProjectSession) {
        self.project = project;
        for tab in &mut self.tabs {
            tab.project_replaced();
        }
    }

    fn kiosk_export_dir(&self) -> Option<PathBuf> {
        self.kiosk
            .as_ref()
            .and_then(|k| k.config.export_dir().map(Path::to_path_buf))
    }

    fn start_dialog(
        &mut self,
        ctx: &egui::Context,
        purpose: DialogPurpose,
        show: impl FnOnce(rfd::FileDialog) -> Option<Vec<PathBuf>> + Send + 'static,
    ) {
        if self.dialog.is_some() {
            return;
        }
        // rfd's dialogs block; on a worker thread the window keeps drawing meanwhile.
        let job = Job::spawn("file-dialog", ctx, move || show(rfd::FileDialog::new()));
        self.dialog = Some((purpose, job));
    }

    fn open_project(&mut self, ctx: &egui::Context, path: PathBuf) {
        let services = self.services.catalog();
        self.project_job = Some(Job::spawn("open-project", ctx, move || {
            let doc = project_io::load(&path, &services)?;
            Ok((path, doc))
        }));
    }

    fn save_project(&mut self, ctx: &egui::Context, path: PathBuf) {
        match project_io::save(&path, &self.project.doc) {
            Ok(()) => {
                self.project.file = Some(path.clone());
                self.project.saved_revision = self.project.revision;
                self.autosave.discard();
                self.remember_recent(&path);
                self.notify(ctx, format!("Saved {}", path.display()), false);
            }
            Err(err) => self.notify(ctx, format!("{err:#}"), true),
        }
    }

    /// Polls background work: file dialogs, project loads, services.
    pub(super) fn poll_jobs(&mut self, ctx: &egui::Context) {
        for message in self.services.poll(ctx) {
            self.notify(ctx, message.text, message.is_error);
        }
        if let Some((_, job)) = &mut self.dialog
            && let Some(picked) = job.poll()
        {
            let purpose = self.dialog.take().map(|(p, _)| p);
            if let (Some(purpose), Some(paths)) = (purpose, picked) {
                self.dialog_finished(ctx, purpose, paths);
            }
        }
        if let Some(job) = &mut self.project_job
            && let Some(result) = job.poll()
        {
            self.project_job = None;
            match result {
                Ok((path, doc)) => {
                    let recovered = path == self.autosave.path();
                    // The installed example opens untitled, so Save asks where to keep changes
                    // instead of writing over it.
                    let example = self.options.example_project.as_ref() == Some(&path);
                    self.replace_project(ProjectSession::from_doc(
                        doc,
                        (!recovered && !example).then(|| path.clone()),
                    ));
                    if recovered {
                        // Recovered work is unsaved until the user saves it somewhere.
                        self.project.saved_revision = 0;
                        self.notify(ctx, "Recovered the unsaved composition", false);
                    } else if !example {
                        self.remember_recent(&path);
                    }
                    self.screen = Screen::Tabs;
                    self.state.tab = ComposeTab::NAME.to_owned();
                }
                Err(err) => self.notify(ctx, format!("{err:#}"), true),
            }
        }
    }

    fn dialog_finished(
        &mut self,
        ctx: &egui::Context,
        purpose: DialogPurpose,
        paths: Vec<PathBuf>,
    ) {
        let Some(first) = paths.first().cloned() else {
            return;
        };
        // A picked path becomes the same action a test or a drop would perform.
        let action = match purpose {
            DialogPurpose::Open => AppAction::Open(first),
            DialogPurpose::SaveAs => {
                self.save_project(ctx, first.with_extension("choreo"));
                return;
            }
            DialogPurpose::Import => AppAction::Import(paths),
            DialogPurpose::ExportClip(clip_id) => {
                self.services.export_clip(ctx, clip_id, first);
                return;
            }
            DialogPurpose::ExportDance => AppAction::ExportDanceTo(first),
            DialogPurpose::Character(dancer) => AppAction::SetCharacterFile {
                dancer,
                path: first,
            },
            DialogPurpose::OpenRig => {
                match choreo_core::capture::rig::Rig::load(&first) {
                    Ok(rig) => {
                        if let Some(capture) = self.tab_mut::<CaptureTab>() {
                            capture.set_rig(rig);
                        }
                    }
                    Err(err) => self.notify(ctx, err.to_string(), true),
                }
                return;
            }
            DialogPurpose::SaveMap => {
                AppAction::Mapping(MapAction::SaveTo(first.with_extension("toml")))
            }
            DialogPurpose::SaveRig(rig) => {
                let path = first.with_extension("toml");
                match rig.save(&path) {
                    Ok(()) => self.notify(ctx, format!("Saved {}", path.display()), false),
                    Err(err) => self.notify(ctx, err.to_string(), true),
                }
                return;
            }
        };
        self.perform(ctx, action);
    }
}

/// A filesystem-safe timestamp for export file names (seconds since the Unix epoch).
fn chrono_stamp() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}
