//! Play/pause, scrub and speed controls shared by the clip preview and the composition preview.

use egui::{Response, Ui};
use serde::{Deserialize, Serialize};

/// Playback speeds offered in the speed menu.
pub const SPEEDS: [f32; 6] = [0.25, 0.5, 1.0, 1.5, 2.0, 4.0];

/// A playhead over a motion of some duration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Playback {
    pub playing: bool,
    pub time_s: f32,
    pub speed: f32,
}

impl Default for Playback {
    fn default() -> Self {
        Self {
            playing: false,
            time_s: 0.0,
            speed: 1.0,
        }
    }
}

impl Playback {
    /// Advances the playhead by `dt_s` of wall time when playing, looping over `duration_s`.
    /// Returns true when the playhead moved (the caller then schedules the next frame).
    pub fn advance(&mut self, dt_s: f32, duration_s: f32) -> bool {
        if !self.playing || duration_s <= 0.0 {
            self.time_s = self.time_s.clamp(0.0, duration_s.max(0.0));
            return false;
        }
        self.time_s = (self.time_s + dt_s * self.speed).rem_euclid(duration_s);
        true
    }

    /// The frame under the playhead at `fps`, clamped to `frame_count`.
    pub fn frame(&self, fps: f32, frame_count: usize) -> usize {
        ((self.time_s * fps) as usize).min(frame_count.saturating_sub(1))
    }
}

/// Play/pause button, time slider and speed menu. Scrubbing pauses nothing; it just moves the
/// playhead.
pub fn transport_ui(ui: &mut Ui, playback: &mut Playback, duration_s: f32) -> Response {
    ui.horizontal(|ui| {
        let label = if playback.playing { "Pause" } else { "Play" };
        if ui.button(label).clicked() {
            playback.playing = !playback.playing;
        }
        let slider_width = (ui.available_width() - 190.0).max(60.0);
        ui.spacing_mut().slider_width = slider_width;
        ui.add(
            egui::Slider::new(&mut playback.time_s, 0.0..=duration_s.max(0.01))
                .text("s")
                .fixed_decimals(2),
        )
        .on_hover_text("Scrub");
        egui::ComboBox::from_label("Speed")
            .width(64.0)
            .selected_text(format!("{}×", playback.speed))
            .show_ui(ui, |ui| {
                for speed in SPEEDS {
                    ui.selectable_value(&mut playback.speed, speed, format!("{speed}×"));
                }
            });
    })
    .response
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn advance_loops_and_respects_speed() {
        let mut playback = Playback {
            playing: true,
            time_s: 1.5,
            speed: 2.0,
        };
        assert!(playback.advance(0.5, 2.0));
        assert!((playback.time_s - 0.5).abs() < 1e-6);
        assert_eq!(playback.frame(30.0, 10), 9);
        playback.playing = false;
        assert!(!playback.advance(0.5, 2.0));
    }
}
