//! Play/pause, scrub and speed controls shared by the clip preview and the composition preview.

use egui::{Response, Ui};
use serde::{Deserialize, Serialize};

/// Playback speeds offered in the speed menu.
pub const SPEEDS: [f32; 6] = [0.25, 0.5, 1.0, 1.5, 2.0, 4.0];

/// A playhead over a motion of some duration, driven by a clock.
///
/// Playback follows the clock it is given (egui's `input.time`: the wall clock in a window, the
/// simulated one in tests), not the frame rate: a 30.9 s dance takes 30.9 s however slowly the
/// app draws, and frames are dropped, never slowed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Playback {
    pub playing: bool,
    pub time_s: f32,
    pub speed: f32,
    /// The clock reading of the last advance while playing (`None` when paused, so resuming
    /// does not jump by the time spent paused).
    #[serde(skip)]
    last_clock_s: Option<f64>,
}

impl Default for Playback {
    fn default() -> Self {
        Self {
            playing: false,
            time_s: 0.0,
            speed: 1.0,
            last_clock_s: None,
        }
    }
}

impl Playback {
    /// Moves the playhead to clock reading `clock_s` (seconds) when playing, looping over
    /// `duration_s`. Returns true while playing (the caller then schedules the next frame).
    pub fn advance(&mut self, clock_s: f64, duration_s: f32) -> bool {
        if !self.playing || duration_s <= 0.0 {
            self.last_clock_s = None;
            self.time_s = self.time_s.clamp(0.0, duration_s.max(0.0));
            return false;
        }
        let elapsed_s = self
            .last_clock_s
            .map_or(0.0, |last| (clock_s - last).max(0.0));
        self.last_clock_s = Some(clock_s);
        let time_s = f64::from(self.time_s) + elapsed_s * f64::from(self.speed);
        self.time_s = time_s.rem_euclid(f64::from(duration_s)) as f32;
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
        // Room for the time field and the speed menu after the slider, as large as the style's
        // controls (touch-sized in a kiosk).
        let spacing = ui.spacing();
        let after_px = 4.5 * spacing.interact_size.x + 3.0 * spacing.item_spacing.x;
        let slider_width = (ui.available_width() - after_px).max(60.0);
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
            ..Playback::default()
        };
        assert!(playback.advance(10.0, 2.0));
        assert_eq!(
            playback.time_s, 1.5,
            "the first reading only starts the clock"
        );
        assert!(playback.advance(10.5, 2.0));
        assert!((playback.time_s - 0.5).abs() < 1e-6);
        assert_eq!(playback.frame(30.0, 10), 9);
        playback.playing = false;
        assert!(!playback.advance(11.0, 2.0));
        // Paused time does not count when playing resumes.
        playback.playing = true;
        playback.advance(100.0, 2.0);
        playback.advance(100.25, 2.0);
        assert!((playback.time_s - 1.0).abs() < 1e-6);
    }

    #[test]
    fn playback_follows_the_clock_at_any_frame_rate() {
        // The example project's 30.9 s dance, drawn at 8 fps and at 60 fps (with jitter): after
        // half its length of clock, both playheads are halfway.
        for fps in [8.0, 60.0] {
            let mut playback = Playback {
                playing: true,
                ..Playback::default()
            };
            let duration_s = 30.9;
            let mut clock_s = 1000.0;
            playback.advance(clock_s, duration_s);
            let frames = (fps * 15.45) as usize;
            for frame in 0..frames {
                let jitter_s = if frame % 3 == 0 { 0.004 } else { -0.002 };
                clock_s += 1.0 / fps + jitter_s;
                playback.advance(clock_s, duration_s);
            }
            let expected_s = (clock_s - 1000.0) as f32;
            assert!(
                (playback.time_s - expected_s).abs() < 1e-3,
                "{fps} fps: {} s after {expected_s} s",
                playback.time_s
            );
        }
    }
}
