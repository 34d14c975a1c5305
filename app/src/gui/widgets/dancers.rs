//! The dancers panel: who dances the composition and where. One row per dancer (character,
//! floor offset, mirror, canon delay), the lead first; add and remove dancers.

use choreo_core::synth::{CharacterChoice, Dancer, MAX_DANCERS};

use crate::gui::model::{Edit, EditCommand, EditPhase};
use crate::gui::workers::characters::{self, CharacterState};

/// What the panel shows.
pub struct DancersView<'a> {
    pub dancers: &'a [Dancer],
    /// Characters to offer, with labels.
    pub choices: &'a [(String, CharacterChoice)],
    /// Load state of each dancer's character, in dancer order.
    pub states: &'a [CharacterState],
    /// Offer "Load glTF character…" (not in kiosk mode: no file dialogs).
    pub file_dialogs: bool,
    /// Height the dancers' rows may take; more rows scroll (touch-sized rows of eight dancers
    /// would push the timing editor off a kiosk's screen).
    pub rows_max_h: f32,
}

/// What the user asked for besides edits.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DancersOutput {
    /// Open a file dialog to load a glTF character for this dancer.
    pub load_character_for: Option<usize>,
}

/// Height the panel's rows need for `dancers` (and the column headings) in `ui`'s style, in
/// points; the title row is one more.
pub fn dancers_rows_height(ui: &egui::Ui, dancers: usize) -> f32 {
    let spacing = ui.spacing();
    let heading_h = ui.text_style_height(&egui::TextStyle::Body) + ROW_GAP_PX;
    heading_h + (spacing.interact_size.y + ROW_GAP_PX) * dancers as f32
}

/// Vertical gap between the panel's rows.
const ROW_GAP_PX: f32 = 2.0;

/// Draws the panel; pushes edits (drags of offsets and delays are `Ongoing` until released, so
/// undo records one step per drag).
pub fn dancers_ui(
    ui: &mut egui::Ui,
    view: &DancersView<'_>,
    edits: &mut Vec<Edit>,
) -> DancersOutput {
    let mut output = DancersOutput::default();
    ui.horizontal(|ui| {
        ui.strong("Dancers");
        ui.weak(format!("{} of {MAX_DANCERS}", view.dancers.len()));
        let mut add = ui.add_enabled(
            view.dancers.len() < MAX_DANCERS,
            egui::Button::new("Add dancer"),
        );
        if view.dancers.len() >= MAX_DANCERS {
            add = add.on_disabled_hover_text(format!("At most {MAX_DANCERS} dancers"));
        }
        if add.clicked() {
            // A new dancer starts as the last one's character.
            let character = view
                .dancers
                .last()
                .map_or(CharacterChoice::Mannequin, |d| d.character.clone());
            edits.push(Edit::done(EditCommand::AddDancer { character }));
        }
    });
    egui::ScrollArea::vertical()
        .id_salt("dancers rows")
        .max_height(view.rows_max_h)
        .show(ui, |ui| {
            egui::Grid::new("dancers")
                .num_columns(7)
                .spacing([10.0, ROW_GAP_PX])
                .show(ui, |ui| {
                    for header in ["", "Character", "x m", "z m", "Mirror", "Canon delay", ""] {
                        ui.weak(header);
                    }
                    ui.end_row();
                    for (index, dancer) in view.dancers.iter().enumerate() {
                        let state = view
                            .states
                            .get(index)
                            .cloned()
                            .unwrap_or(CharacterState::Ready);
                        row_ui(ui, view, index, dancer, &state, edits, &mut output);
                        ui.end_row();
                    }
                });
        });
    output
}

fn row_ui(
    ui: &mut egui::Ui,
    view: &DancersView<'_>,
    index: usize,
    dancer: &Dancer,
    state: &CharacterState,
    edits: &mut Vec<Edit>,
    output: &mut DancersOutput,
) {
    let set = |dancer: Dancer, phase: EditPhase| Edit {
        command: EditCommand::SetDancer { index, dancer },
        phase,
    };
    ui.label(if index == 0 {
        String::from("1 lead")
    } else {
        format!("{}", index + 1)
    });

    ui.horizontal(|ui| {
        let mut character = dancer.character.clone();
        let combo = egui::ComboBox::from_id_salt(("dancer character", index))
            .selected_text(characters::label(&character))
            .width(150.0)
            .show_ui(ui, |ui| {
                for (label, choice) in view.choices {
                    ui.selectable_value(&mut character, choice.clone(), label);
                }
                if view.file_dialogs && ui.button("Load glTF character…").clicked() {
                    output.load_character_for = Some(index);
                }
            });
        combo.response.widget_info(|| {
            egui::WidgetInfo::labeled(
                egui::Role::ComboBox,
                true,
                format!("Character of dancer {}", index + 1),
            )
        });
        if character != dancer.character {
            edits.push(set(
                Dancer {
                    character,
                    ..dancer.clone()
                },
                EditPhase::Done,
            ));
        }
        match state {
            CharacterState::Ready => {}
            CharacterState::Loading => {
                ui.spinner();
            }
            CharacterState::Failed(err) => {
                ui.colored_label(ui.visuals().error_fg_color, "failed")
                    .on_hover_text(err);
            }
        }
    });

    for (axis, component) in [("x", 0), ("z", 1)] {
        let mut offset = dancer.offset_m;
        let response = ui
            .add(
                egui::DragValue::new(&mut offset[component])
                    .speed(0.02)
                    .range(-8.0..=8.0)
                    .fixed_decimals(2)
                    .update_while_editing(false),
            )
            .on_hover_text(format!("Offset on the floor along {axis}, metres"));
        response.widget_info(|| {
            egui::WidgetInfo::labeled(
                egui::Role::SpinButton,
                true,
                format!("Dancer {} {axis} offset", index + 1),
            )
        });
        if let Some(phase) = drag_phase(&response) {
            edits.push(set(
                Dancer {
                    offset_m: offset,
                    ..dancer.clone()
                },
                phase,
            ));
        }
    }

    let mut mirrored = dancer.mirror;
    let response = ui
        .checkbox(&mut mirrored, "")
        .on_hover_text("Dance the mirror image");
    response.widget_info(|| {
        egui::WidgetInfo::selected(
            egui::Role::CheckBox,
            true,
            mirrored,
            format!("Mirror dancer {}", index + 1),
        )
    });
    if response.changed() {
        edits.push(set(
            Dancer {
                mirror: mirrored,
                ..dancer.clone()
            },
            EditPhase::Done,
        ));
    }

    let mut delay_s = dancer.delay_s;
    let response = ui
        .add(
            egui::DragValue::new(&mut delay_s)
                .speed(0.02)
                .range(0.0..=10.0)
                .fixed_decimals(2)
                .suffix(" s")
                .update_while_editing(false),
        )
        .on_hover_text("Canon: start this much later than the lead");
    response.widget_info(|| {
        egui::WidgetInfo::labeled(
            egui::Role::SpinButton,
            true,
            format!("Dancer {} delay", index + 1),
        )
    });
    if let Some(phase) = drag_phase(&response) {
        edits.push(set(
            Dancer {
                delay_s,
                ..dancer.clone()
            },
            phase,
        ));
    }

    if index > 0 {
        let response = ui
            .button("Remove")
            .on_hover_text("Take this dancer off stage");
        response.widget_info(|| {
            egui::WidgetInfo::labeled(
                egui::Role::Button,
                true,
                format!("Remove dancer {}", index + 1),
            )
        });
        if response.clicked() {
            edits.push(Edit::done(EditCommand::RemoveDancer { index }));
        }
    } else {
        ui.label("");
    }
}

/// The phase of an edit from a drag value: ongoing while dragged, done when released or typed.
fn drag_phase(response: &egui::Response) -> Option<EditPhase> {
    if response.drag_stopped() {
        Some(EditPhase::Done)
    } else if response.changed() {
        Some(if response.dragged() {
            EditPhase::Ongoing
        } else {
            EditPhase::Done
        })
    } else {
        None
    }
}
