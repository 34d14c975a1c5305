//! The characters dancers can be: the built-in mannequin, the RobotExpressive that ships with
//! Choreo, and glTF files the user loaded. glTF files load on a worker thread and
//! are uploaded to the stage renderer on the UI thread; until then (or if loading failed) the
//! mannequin stands in.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::Context as _;
use choreo_core::synth::CharacterChoice;

use super::jobs::Job;
use crate::gui::model::Message;
use choreo_stage::CharacterId;

/// Where one glTF character stands.
#[derive(Debug)]
enum Slot {
    Loading(Job<anyhow::Result<choreo_core::character::SkinnedCharacter>>),
    Ready(CharacterId),
    Failed(String),
}

/// How a character is doing, for the UI.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum CharacterState {
    Ready,
    Loading,
    /// Loading failed; the mannequin is shown instead.
    Failed(String),
}

/// Characters known to this session and their stage ids.
pub struct CharacterShelf {
    render_state: Option<egui_wgpu::RenderState>,
    robot_path: Option<PathBuf>,
    /// glTF characters by file, in the order first asked for.
    slots: BTreeMap<PathBuf, Slot>,
}

impl CharacterShelf {
    /// A shelf that uploads to the stage registered in `render_state` (none: flat fallback) and
    /// offers the robot character file at `robot_path` when there is one.
    pub fn new(render_state: Option<egui_wgpu::RenderState>, robot_path: Option<PathBuf>) -> Self {
        Self {
            render_state,
            robot_path,
            slots: BTreeMap::new(),
        }
    }

    /// The characters to offer, with their labels: the mannequin, the robot, and every glTF
    /// file seen this session.
    pub fn choices(&self) -> Vec<(String, CharacterChoice)> {
        let mut choices = vec![(String::from("Mannequin"), CharacterChoice::Mannequin)];
        let robot = self.robot_path.iter();
        let loaded = self
            .slots
            .keys()
            .filter(|p| Some(*p) != self.robot_path.as_ref());
        for path in robot.chain(loaded) {
            choices.push((
                label(&CharacterChoice::Gltf { path: path.clone() }),
                CharacterChoice::Gltf { path: path.clone() },
            ));
        }
        choices
    }

    /// The robot that ships with Choreo, when its file could be installed.
    pub fn robot(&self) -> Option<CharacterChoice> {
        self.robot_path
            .clone()
            .map(|path| CharacterChoice::Gltf { path })
    }

    /// The stage id of `character`, starting its load on first use; the mannequin while it loads
    /// or if it failed.
    pub fn stage_id(&mut self, ctx: &egui::Context, character: &CharacterChoice) -> CharacterId {
        let CharacterChoice::Gltf { path } = character else {
            return CharacterId::MANNEQUIN;
        };
        match self.slots.get(path) {
            Some(Slot::Ready(id)) => *id,
            Some(Slot::Loading(_) | Slot::Failed(_)) => CharacterId::MANNEQUIN,
            None => {
                let file = path.clone();
                let job = Job::spawn("load-character", ctx, move || {
                    choreo_core::character::gltf_character::load(&file)
                        .with_context(|| format!("loading the character {}", file.display()))
                });
                self.slots.insert(path.clone(), Slot::Loading(job));
                CharacterId::MANNEQUIN
            }
        }
    }

    /// How `character` is doing (without starting a load).
    pub fn state(&self, character: &CharacterChoice) -> CharacterState {
        match character {
            CharacterChoice::Mannequin => CharacterState::Ready,
            CharacterChoice::Gltf { path } => match self.slots.get(path) {
                Some(Slot::Ready(_)) => CharacterState::Ready,
                Some(Slot::Failed(err)) => CharacterState::Failed(err.clone()),
                Some(Slot::Loading(_)) | None => CharacterState::Loading,
            },
        }
    }

    /// Uploads characters that finished loading; returns messages for failures.
    pub fn poll(&mut self) -> Vec<Message> {
        let mut messages = Vec::new();
        for slot in self.slots.values_mut() {
            let Slot::Loading(job) = slot else {
                continue;
            };
            let Some(result) = job.poll() else {
                continue;
            };
            let uploaded = result.and_then(|character| {
                let render_state = self
                    .render_state
                    .as_ref()
                    .context("the 3D stage is off, so only the mannequin can be shown")?;
                crate::stage_bridge::add_character(render_state, character)
                    .context("the 3D stage is not registered")
            });
            *slot = match uploaded {
                Ok(id) => Slot::Ready(id),
                Err(err) => {
                    let text = format!("{err:#}");
                    messages.push(Message {
                        text: text.clone(),
                        is_error: true,
                    });
                    Slot::Failed(text)
                }
            };
        }
        messages
    }

    /// Whether any character is still loading.
    pub fn is_loading(&self) -> bool {
        self.slots.values().any(|s| matches!(s, Slot::Loading(_)))
    }
}

/// A short name for a character: "Mannequin" or the glTF file's stem.
pub fn label(character: &CharacterChoice) -> String {
    match character {
        CharacterChoice::Mannequin => String::from("Mannequin"),
        CharacterChoice::Gltf { path } => Path::new(path).file_stem().map_or_else(
            || path.display().to_string(),
            |s| s.to_string_lossy().into_owned(),
        ),
    }
}
