//! Every change to a project is an [`EditCommand`], applied in one place ([`Project::apply`]) so
//! an editor's undo, autosave and re-baking see all of them, and a command from a widget drawn
//! before the list changed (a stale index) does nothing.

use glam::Vec2;

use super::{ClipPlacement, MIN_CLIP_S, Project, SourceClip};
use crate::synth::composition::Trim;
use crate::synth::formation::{CharacterChoice, Dancer};
use crate::synth::path::FloorPath;

/// One change to a project. Clip indices refer to [`Project::clips`].
#[derive(Clone, Debug, PartialEq)]
pub enum EditCommand {
    /// Places the part `in_s..out_s` of a database clip at `start_s` on the timeline.
    AddClip {
        source: SourceClip,
        start_s: f32,
        in_s: f32,
        out_s: f32,
    },
    /// Moves a placed clip on the timeline.
    MoveClip { index: usize, start_s: f32 },
    /// Changes which part of the source clip plays (`in_s..out_s`) and where it starts.
    TrimClip {
        index: usize,
        start_s: f32,
        in_s: f32,
        out_s: f32,
    },
    /// Takes a clip out of the project.
    RemoveClip { index: usize },
    /// Replaces the drawn path with a new stroke (floor x–z, metres); the spline is refitted.
    SetPath { drawn_points_m: Vec<Vec2> },
    /// Drags one spline control point.
    MoveControlPoint { index: usize, to_m: Vec2 },
    /// Removes the drawn path (clips then follow the default straight line).
    ClearPath,
    /// Shows the dance on another stage set (a stage preset key).
    SetStage { stage: String },
    /// Adds a dancer in the next formation place (up to `MAX_DANCERS`).
    AddDancer { character: CharacterChoice },
    /// Takes a dancer off stage (never the lead, index 0).
    RemoveDancer { index: usize },
    /// Changes a dancer's character, place, mirroring or canon delay.
    SetDancer { index: usize, dancer: Dancer },
}

/// `in_s..out_s` kept inside a source of `duration_s`, at least [`MIN_CLIP_S`] long.
fn clamped_trim(duration_s: f32, in_s: f32, out_s: f32) -> Trim {
    let in_s = in_s.clamp(0.0, (duration_s - MIN_CLIP_S).max(0.0));
    let out_s = out_s.clamp(in_s + MIN_CLIP_S, duration_s.max(in_s + MIN_CLIP_S));
    Trim {
        in_s,
        out_s: Some(out_s),
    }
}

impl Project {
    /// Applies one command. Out-of-range indices and non-finite numbers are ignored.
    pub fn apply(&mut self, command: EditCommand) {
        match command {
            EditCommand::AddClip {
                source,
                start_s,
                in_s,
                out_s,
            } => {
                let trim = clamped_trim(source.duration_s, in_s, out_s);
                self.clips.push(ClipPlacement {
                    source,
                    start_s: start_s.max(0.0),
                    trim,
                });
            }
            EditCommand::MoveClip { index, start_s } => {
                if let Some(placed) = self.clips.get_mut(index) {
                    placed.start_s = start_s.max(0.0);
                }
            }
            EditCommand::TrimClip {
                index,
                start_s,
                in_s,
                out_s,
            } => {
                if let Some(placed) = self.clips.get_mut(index) {
                    placed.trim = clamped_trim(placed.source.duration_s, in_s, out_s);
                    placed.start_s = start_s.max(0.0);
                }
            }
            EditCommand::RemoveClip { index } => {
                if index < self.clips.len() {
                    self.clips.remove(index);
                }
            }
            EditCommand::SetPath { drawn_points_m } => {
                // A stroke too short to fit leaves the default path in place.
                self.control_points_m = FloorPath::fit(&drawn_points_m, &self.path_params)
                    .map(|path| path.control_points_m().to_vec())
                    .unwrap_or_default();
                self.drawn_points_m = drawn_points_m;
            }
            EditCommand::MoveControlPoint { index, to_m } => {
                if let Some(point) = self.control_points_m.get_mut(index)
                    && to_m.is_finite()
                {
                    *point = to_m;
                }
            }
            EditCommand::ClearPath => {
                self.drawn_points_m.clear();
                self.control_points_m.clear();
            }
            EditCommand::SetStage { stage } => self.stage = stage,
            EditCommand::AddDancer { character } => {
                self.formation.add(character);
            }
            EditCommand::RemoveDancer { index } => {
                self.formation.remove(index);
            }
            EditCommand::SetDancer { index, dancer } => {
                self.formation.set(index, dancer);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::db::ClipId;
    use crate::synth::composition::ClipRef;

    fn source(duration_s: f32) -> SourceClip {
        SourceClip {
            clip_ref: ClipRef {
                clip_id: ClipId(1),
                content_hash: String::from("ab"),
            },
            name: String::from("a"),
            duration_s,
        }
    }

    #[test]
    fn trims_stay_inside_the_source_and_stale_indices_do_nothing() {
        let mut project = Project::default();
        project.apply(EditCommand::AddClip {
            source: source(4.0),
            start_s: -1.0,
            in_s: 0.0,
            out_s: 9.0,
        });
        assert_eq!(project.clips[0].start_s, 0.0);
        assert_eq!(project.clips[0].out_s(), 4.0);
        project.apply(EditCommand::TrimClip {
            index: 0,
            start_s: 2.0,
            in_s: 3.99,
            out_s: 1.0,
        });
        let placed = &project.clips[0];
        assert!(placed.out_s() - placed.in_s() >= MIN_CLIP_S - 1e-6);
        assert!(placed.out_s() <= 4.0 + 1e-6);
        assert_eq!(placed.start_s, 2.0);
        let before = project.clone();
        project.apply(EditCommand::RemoveClip { index: 5 });
        project.apply(EditCommand::MoveControlPoint {
            index: 0,
            to_m: Vec2::ONE,
        });
        project.apply(EditCommand::RemoveDancer { index: 0 });
        assert_eq!(project, before);
        assert!((project.next_start_s() - (project.duration_s() + 0.5)).abs() < 1e-6);
    }

    #[test]
    fn a_drawn_stroke_is_fitted_and_cleared() {
        let mut project = Project::default();
        let default_length_m = project.floor_path().unwrap().length_m();
        let drawn_points_m: Vec<Vec2> = (0..40)
            .map(|k| Vec2::new(0.1 * k as f32, (0.2 * k as f32).sin()))
            .collect();
        project.apply(EditCommand::SetPath { drawn_points_m });
        assert!(project.control_points_m.len() >= 4);
        let drawn = project.floor_path().unwrap();
        assert_eq!(
            drawn.control_points_m(),
            project.control_points_m.as_slice()
        );
        project.apply(EditCommand::ClearPath);
        assert_eq!(project.floor_path().unwrap().length_m(), default_length_m);
    }
}
