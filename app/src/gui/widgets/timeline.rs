//! The timing editor: placed clips as blocks on one track, gaps drawn as blends, a scrubbing
//! playhead and an optional beat grid that drags snap to.

use egui::{Align2, Color32, CursorIcon, FontId, Pos2, Rect, Sense, Stroke, Ui, Vec2};

use choreo_core::synth::ClipPlacement;
use choreo_core::synth::project::MIN_CLIP_S;

use crate::gui::model::{Edit, EditCommand, EditPhase};

/// One placed clip as the timeline draws it.
#[derive(Clone, Debug, PartialEq)]
pub struct TimelineBlock {
    pub label: String,
    /// Where the block starts on the timeline.
    pub start_s: f32,
    /// The played part of the source clip: from `in_s` to `out_s` seconds into it.
    pub in_s: f32,
    pub out_s: f32,
    /// Length of the whole source clip (trimming cannot go past it).
    pub source_duration_s: f32,
}

impl TimelineBlock {
    /// How a project's placed clip is drawn.
    pub fn from_placement(placement: &ClipPlacement) -> Self {
        Self {
            label: placement.source.name.clone(),
            start_s: placement.start_s,
            in_s: placement.in_s(),
            out_s: placement.out_s(),
            source_duration_s: placement.source.duration_s,
        }
    }

    /// Where the block ends on the timeline.
    pub fn end_s(&self) -> f32 {
        self.start_s + (self.out_s - self.in_s)
    }
}

/// What the timeline shows.
#[derive(Clone, Debug)]
pub struct TimelineView<'a> {
    pub blocks: &'a [TimelineBlock],
    pub playhead_s: f32,
    /// Beat length in seconds; when set, a grid is drawn and drags snap to it.
    pub beat_s: Option<f32>,
    pub selected: Option<usize>,
}

/// What the user did besides editing.
#[derive(Debug)]
pub struct TimelineOutput {
    pub response: egui::Response,
    /// The playhead was clicked or dragged to this time.
    pub seek_s: Option<f32>,
    /// A block was clicked (selected).
    pub clicked: Option<usize>,
}

/// Which part of a block a drag holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Grip {
    Body,
    Head,
    Tail,
}

/// The block's timing when the drag began, and the last value sent.
#[derive(Clone, Copy, Debug, Default)]
struct DragMemory {
    start_s: f32,
    in_s: f32,
    out_s: f32,
    last: Option<(f32, f32, f32)>,
}

fn snap(time_s: f32, beat_s: Option<f32>) -> f32 {
    match beat_s {
        Some(beat) if beat > 0.0 => (time_s / beat).round() * beat,
        _ => time_s,
    }
}

/// Draws the timeline and pushes the edits the user makes (move, trim, remove) into `edits`.
pub fn timeline_ui(ui: &mut Ui, view: &TimelineView<'_>, edits: &mut Vec<Edit>) -> TimelineOutput {
    let ruler_h = 22.0;
    let track_h = (ui.spacing().interact_size.y * 2.4).max(44.0);
    let width = ui.available_width().max(200.0);
    let (rect, response) = ui.allocate_exact_size(
        Vec2::new(width, ruler_h + track_h + 18.0),
        Sense::click_and_drag(),
    );
    response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Canvas, true, "Timeline"));
    let end_s = view
        .blocks
        .iter()
        .map(TimelineBlock::end_s)
        .fold(0.0, f32::max);
    let visible_s = (end_s + 2.0).max(10.0);
    let px_per_s = rect.width() / visible_s;
    let x_of = |t: f32| rect.left() + t * px_per_s;
    let t_of = |x: f32| ((x - rect.left()) / px_per_s).max(0.0);
    let ruler = Rect::from_min_size(rect.min, Vec2::new(rect.width(), ruler_h));
    let track = Rect::from_min_size(
        Pos2::new(rect.left(), ruler.bottom()),
        Vec2::new(rect.width(), track_h),
    );
    let visuals = ui.visuals().clone();
    let painter = ui.painter().with_clip_rect(rect);
    painter.rect_filled(rect, 4.0, visuals.extreme_bg_color);

    // Ruler: a tick per second, labels every 2 s or so, beat grid lines across the track.
    let label_every = ((60.0 / px_per_s).ceil() as usize).max(1);
    for second in 0..=(visible_s as usize) {
        let x = x_of(second as f32);
        let major = second % label_every == 0;
        painter.vline(
            x,
            ruler.bottom() - if major { 8.0 } else { 4.0 }..=ruler.bottom(),
            Stroke::new(1.0, visuals.weak_text_color()),
        );
        if major {
            painter.text(
                Pos2::new(x + 2.0, ruler.top() + 2.0),
                Align2::LEFT_TOP,
                format!("{second} s"),
                FontId::proportional(11.0),
                visuals.weak_text_color(),
            );
        }
    }
    if let Some(beat) = view.beat_s.filter(|b| *b * px_per_s >= 4.0) {
        let beats = (visible_s / beat) as usize;
        for i in 0..=beats {
            let strong = i % 4 == 0;
            painter.vline(
                x_of(i as f32 * beat),
                track.y_range(),
                Stroke::new(
                    1.0,
                    visuals
                        .weak_text_color()
                        .gamma_multiply(if strong { 0.5 } else { 0.2 }),
                ),
            );
        }
    }

    // Gaps between consecutive blocks are blends (paper: the gap is the blend duration).
    let mut order: Vec<usize> = (0..view.blocks.len()).collect();
    order.sort_by(|&a, &b| view.blocks[a].start_s.total_cmp(&view.blocks[b].start_s));
    for pair in order.windows(2) {
        let (a, b) = (&view.blocks[pair[0]], &view.blocks[pair[1]]);
        let gap_s = b.start_s - a.end_s();
        let span = Rect::from_x_y_ranges(
            x_of(a.end_s().min(b.start_s))..=x_of(a.end_s().max(b.start_s)),
            track.y_range().shrink(track_h * 0.3),
        );
        let (fill, text) = if gap_s >= 0.0 {
            (
                Color32::from_rgba_unmultiplied(120, 200, 120, 70),
                format!("blend {gap_s:.1} s"),
            )
        } else {
            (
                Color32::from_rgba_unmultiplied(230, 90, 90, 90),
                format!("overlap {:.1} s", -gap_s),
            )
        };
        painter.rect_filled(span, 2.0, fill);
        painter.text(
            Pos2::new(span.center().x, track.bottom() + 2.0),
            Align2::CENTER_TOP,
            text,
            FontId::proportional(10.0),
            visuals.text_color(),
        );
    }

    let mut clicked = None;
    let edge_w = 7.0_f32.max(ui.spacing().interact_size.y * 0.25);
    let press_x = ui.input(|i| i.pointer.press_origin().map(|p| p.x));
    for (index, block) in view.blocks.iter().enumerate() {
        let block_rect = Rect::from_x_y_ranges(
            x_of(block.start_s)..=x_of(block.end_s()),
            track.y_range().shrink(4.0),
        );
        let hue = (index as f32 * 0.21).fract();
        let fill: Color32 = egui::ecolor::Hsva::new(hue, 0.45, 0.75, 1.0).into();
        let selected = view.selected == Some(index);
        painter.rect(
            block_rect,
            5.0,
            fill,
            Stroke::new(
                if selected { 2.5 } else { 1.0 },
                if selected {
                    visuals.selection.stroke.color
                } else {
                    Color32::from_black_alpha(120)
                },
            ),
            egui::StrokeKind::Inside,
        );
        painter.with_clip_rect(block_rect.shrink(3.0)).text(
            block_rect.left_center() + Vec2::new(edge_w + 2.0, 0.0),
            Align2::LEFT_CENTER,
            &block.label,
            FontId::proportional(13.0),
            Color32::BLACK,
        );

        let grips = [
            (Grip::Body, block_rect, CursorIcon::Grab, "Move"),
            (
                Grip::Head,
                Rect::from_x_y_ranges(
                    block_rect.left()..=block_rect.left() + edge_w,
                    block_rect.y_range(),
                ),
                CursorIcon::ResizeWest,
                "Trim start of",
            ),
            (
                Grip::Tail,
                Rect::from_x_y_ranges(
                    block_rect.right() - edge_w..=block_rect.right(),
                    block_rect.y_range(),
                ),
                CursorIcon::ResizeEast,
                "Trim end of",
            ),
        ];
        for (grip, grip_rect, cursor, verb) in grips {
            let id = response.id.with(("block", index, grip));
            let sense = if grip == Grip::Body {
                Sense::click_and_drag()
            } else {
                Sense::drag()
            };
            let handle = ui.interact(grip_rect, id, sense).on_hover_cursor(cursor);
            let label = format!("{verb} clip {}: {}", index + 1, block.label);
            handle.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Button, true, &label));
            if handle.clicked() {
                clicked = Some(index);
            }
            if grip == Grip::Body {
                handle.context_menu(|ui| {
                    if ui.button("Remove clip").clicked() {
                        edits.push(Edit::done(EditCommand::RemoveClip { index }));
                        ui.close();
                    }
                });
            }
            if handle.drag_started() {
                clicked = Some(index);
                ui.data_mut(|d| {
                    d.insert_temp(
                        id,
                        DragMemory {
                            start_s: block.start_s,
                            in_s: block.in_s,
                            out_s: block.out_s,
                            last: None,
                        },
                    );
                });
            }
            if handle.dragged() || handle.drag_stopped() {
                let mut memory: DragMemory = ui.data(|d| d.get_temp(id)).unwrap_or_default();
                let pointer_x = handle.interact_pointer_pos().map(|p| p.x);
                let value = match (pointer_x, press_x, handle.drag_stopped()) {
                    (Some(x), Some(origin), false) => {
                        let delta_s = (x - origin) / px_per_s;
                        Some(drag_timing(grip, &memory, block, delta_s, view.beat_s))
                    }
                    _ => memory.last,
                };
                if let Some((start_s, in_s, out_s)) = value {
                    memory.last = Some((start_s, in_s, out_s));
                    let command = if grip == Grip::Body {
                        EditCommand::MoveClip { index, start_s }
                    } else {
                        EditCommand::TrimClip {
                            index,
                            start_s,
                            in_s,
                            out_s,
                        }
                    };
                    edits.push(Edit {
                        command,
                        phase: if handle.drag_stopped() {
                            EditPhase::Done
                        } else {
                            EditPhase::Ongoing
                        },
                    });
                }
                ui.data_mut(|d| d.insert_temp(id, memory));
            }
        }
    }

    // Clicking or dragging on the ruler or empty track scrubs the playhead.
    let mut seek_s = None;
    if (response.clicked() || response.dragged())
        && let Some(pointer) = response.interact_pointer_pos()
    {
        seek_s = Some(t_of(pointer.x));
    }
    let playhead_x = x_of(view.playhead_s);
    painter.vline(
        playhead_x,
        rect.y_range(),
        Stroke::new(2.0, Color32::from_rgb(255, 70, 70)),
    );
    painter.add(egui::Shape::convex_polygon(
        vec![
            Pos2::new(playhead_x - 6.0, ruler.top()),
            Pos2::new(playhead_x + 6.0, ruler.top()),
            Pos2::new(playhead_x, ruler.top() + 8.0),
        ],
        Color32::from_rgb(255, 70, 70),
        Stroke::NONE,
    ));
    TimelineOutput {
        response,
        seek_s,
        clicked,
    }
}

/// New (start, in, out) of a block dragged by `delta_s` from where the drag began.
fn drag_timing(
    grip: Grip,
    origin: &DragMemory,
    block: &TimelineBlock,
    delta_s: f32,
    beat_s: Option<f32>,
) -> (f32, f32, f32) {
    match grip {
        Grip::Body => (
            snap(origin.start_s + delta_s, beat_s).max(0.0),
            origin.in_s,
            origin.out_s,
        ),
        Grip::Head => {
            // Trimming the head keeps the remaining frames where they were on the timeline.
            let start_s = snap(origin.start_s + delta_s, beat_s).max(origin.start_s - origin.in_s);
            let in_s =
                (origin.in_s + (start_s - origin.start_s)).clamp(0.0, origin.out_s - MIN_CLIP_S);
            (origin.start_s + (in_s - origin.in_s), in_s, origin.out_s)
        }
        Grip::Tail => {
            let end_s = snap(
                origin.start_s + (origin.out_s - origin.in_s) + delta_s,
                beat_s,
            );
            let out_s = (origin.in_s + end_s - origin.start_s)
                .clamp(origin.in_s + MIN_CLIP_S, block.source_duration_s);
            (origin.start_s, origin.in_s, out_s)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trims_stay_inside_the_source_and_snap_to_beats() {
        let block = TimelineBlock {
            label: "a".to_owned(),
            start_s: 2.0,
            in_s: 0.0,
            out_s: 4.0,
            source_duration_s: 5.0,
        };
        let origin = DragMemory {
            start_s: 2.0,
            in_s: 0.0,
            out_s: 4.0,
            last: None,
        };
        let (start, in_s, out) = drag_timing(Grip::Head, &origin, &block, -1.0, None);
        assert_eq!(
            (start, in_s, out),
            (2.0, 0.0, 4.0),
            "cannot trim before the clip starts"
        );
        let (start, in_s, _) = drag_timing(Grip::Head, &origin, &block, 1.1, Some(0.5));
        assert!((start - 3.0).abs() < 1e-6 && (in_s - 1.0).abs() < 1e-6);
        let (_, _, out) = drag_timing(Grip::Tail, &origin, &block, 3.0, None);
        assert_eq!(out, 5.0);
        let (start, _, _) = drag_timing(Grip::Body, &origin, &block, 0.7, Some(0.5));
        assert!((start - 2.5).abs() < 1e-6);
    }
}
