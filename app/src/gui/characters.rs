//! The characters dancers can be: the built-in mannequin, the shared RobotExpressive when the
//! shared data is there, and glTF files the user loaded. glTF files load on a worker thread and
//! are uploaded to the stage renderer on the UI thread; until then (or if loading failed) the
//! mannequin stands in.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::Context as _;
use choreo_core::synth::Character;

use super::jobs::Job;
use super::services::Message;
use choreo_stage::CharacterId;

/// The shared CC0 robot, relative to the shared data folder.
const ROBOT_RELATIVE: &str = "characters/RobotExpressive.glb";

/// Where one glTF character stands.
#[derive(Debug)]
enum Slot {
    Loading(Job<anyhow::Result<choreo_core::character::Character>>),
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
    /// A shelf that uploads to the stage registered in `render_state` (none: flat fallback).
    pub fn new(render_state: Option<egui_wgpu::RenderState>) -> Self {
        let robot_path = choreo_core::shared_data::locate()
            .map(|data| data.join(ROBOT_RELATIVE))
            .filter(|p| p.is_file());
        Self {
            render_state,
            robot_path,
            slots: BTreeMap::new(),
        }
    }

    /// The characters to offer, with their labels: the mannequin, the shared robot when found,
    /// and every glTF file seen this session.
    pub fn choices(&self) -> Vec<(String, Character)> {
        let mut choices = vec![(String::from("Mannequin"), Character::Mannequin)];
        let robot = self.robot_path.iter();
        let loaded = self
            .slots
            .keys()
            .filter(|p| Some(*p) != self.robot_path.as_ref());
        for path in robot.chain(loaded) {
            choices.push((
                label(&Character::Gltf { path: path.clone() }),
                Character::Gltf { path: path.clone() },
            ));
        }
        choices
    }

    /// The shared robot, when the shared data is there.
    pub fn robot(&self) -> Option<Character> {
        self.robot_path.clone().map(|path| Character::Gltf { path })
    }

    /// The stage id of `character`, starting its load on first use; the mannequin while it loads
    /// or if it failed.
    pub fn stage_id(&mut self, ctx: &egui::Context, character: &Character) -> CharacterId {
        let Character::Gltf { path } = character else {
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
    pub fn state(&self, character: &Character) -> CharacterState {
        match character {
            Character::Mannequin => CharacterState::Ready,
            Character::Gltf { path } => match self.slots.get(path) {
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
pub fn label(character: &Character) -> String {
    match character {
        Character::Mannequin => String::from("Mannequin"),
        Character::Gltf { path } => Path::new(path).file_stem().map_or_else(
            || path.display().to_string(),
            |s| s.to_string_lossy().into_owned(),
        ),
    }
}
