//! Kiosk mode (`choreo --kiosk`): a public installation. Fullscreen, large touch targets, an
//! attract loop when nobody is using it, a reset to the start screen after a while, no file
//! dialogs, and an operator PIN guarding quitting and the operator settings.

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use serde::{Deserialize, Serialize};

/// Operator settings, read from a JSON file (`kiosk.json` in the app's data folder unless given).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct KioskConfig {
    /// Digits the operator types to quit or change settings.
    pub operator_pin: String,
    /// Seconds without input before the attract loop starts.
    pub attract_after_s: f32,
    /// Seconds without input before the session is reset to the start screen.
    pub reset_after_s: f32,
    /// Whether visitors may export their dance at all.
    pub export_allowed: bool,
    /// Folder (a mounted USB stick) that exports go to; nothing is written anywhere else.
    pub usb_export_dir: Option<PathBuf>,
}

impl Default for KioskConfig {
    fn default() -> Self {
        Self {
            operator_pin: "2580".to_owned(),
            attract_after_s: 45.0,
            reset_after_s: 120.0,
            export_allowed: false,
            usb_export_dir: None,
        }
    }
}

impl KioskConfig {
    /// Reads the config; a missing file gives the defaults.
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        match std::fs::read_to_string(path) {
            Ok(text) => serde_json::from_str(&text)
                .with_context(|| format!("parsing kiosk config {path:?}")),
            Err(err) if err.kind() == std::io::ErrorKind::NotFound => Ok(Self::default()),
            Err(err) => Err(err).with_context(|| format!("reading kiosk config {path:?}")),
        }
    }

    /// Writes the config atomically (temporary file, then rename).
    pub fn save(&self, path: &Path) -> anyhow::Result<()> {
        let text = serde_json::to_string_pretty(self)?;
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {dir:?}"))?;
        }
        let tmp = path.with_extension("json.tmp");
        std::fs::write(&tmp, text).with_context(|| format!("writing {tmp:?}"))?;
        std::fs::rename(&tmp, path).with_context(|| format!("replacing {path:?}"))
    }

    /// The export folder, if the operator allows exports and the folder exists.
    pub fn export_dir(&self) -> Option<&Path> {
        self.usb_export_dir
            .as_deref()
            .filter(|dir| self.export_allowed && dir.is_dir())
    }
}

/// What the idle timer asks the app to do this frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IdleAction {
    None,
    /// Show the attract loop (once per idle period).
    StartAttract,
    /// Throw away the visitor's session and go back to the start screen (once per idle period).
    Reset,
}

/// Why the PIN pad is open.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PinPurpose {
    OpenOperatorPanel,
    Quit,
}

/// The PIN pad's state.
#[derive(Clone, Debug)]
pub struct PinPad {
    pub purpose: PinPurpose,
    pub digits: String,
    pub wrong: bool,
}

/// Runtime kiosk state: the config, the idle timer and the operator's dialogs.
#[derive(Debug)]
pub struct Kiosk {
    pub config: KioskConfig,
    pub config_path: PathBuf,
    last_input_s: f64,
    attract_shown: bool,
    reset_done: bool,
    pub attract: bool,
    pub pin_pad: Option<PinPad>,
    pub operator_panel: bool,
    /// Set once the operator entered the PIN to quit; the next close request goes through.
    pub quit_allowed: bool,
}

impl Kiosk {
    /// Kiosk state starting now (`now_s` on egui's clock).
    pub fn new(config: KioskConfig, config_path: PathBuf, now_s: f64) -> Self {
        Self {
            config,
            config_path,
            last_input_s: now_s,
            attract_shown: false,
            reset_done: false,
            attract: false,
            pin_pad: None,
            operator_panel: false,
            quit_allowed: false,
        }
    }

    /// Updates the idle timer; `had_input` says whether the visitor did anything this frame.
    /// Returns what the app should do and how long until the timer next needs a frame.
    pub fn tick(&mut self, now_s: f64, had_input: bool) -> (IdleAction, f64) {
        if had_input {
            self.last_input_s = now_s;
            self.attract_shown = false;
            self.reset_done = false;
            self.attract = false;
        }
        let idle_s = now_s - self.last_input_s;
        let attract_s = f64::from(self.config.attract_after_s.max(1.0));
        let reset_s = f64::from(self.config.reset_after_s.max(1.0));
        let action = if idle_s >= reset_s && !self.reset_done {
            self.reset_done = true;
            IdleAction::Reset
        } else if idle_s >= attract_s && !self.attract_shown {
            self.attract_shown = true;
            self.attract = true;
            IdleAction::StartAttract
        } else {
            IdleAction::None
        };
        let next = [attract_s, reset_s]
            .into_iter()
            .map(|t| t - idle_s)
            .filter(|t| *t > 0.0)
            .fold(f64::INFINITY, f64::min);
        (action, next)
    }

    /// Opens the PIN pad for `purpose`.
    pub fn ask_pin(&mut self, purpose: PinPurpose) {
        self.pin_pad = Some(PinPad {
            purpose,
            digits: String::new(),
            wrong: false,
        });
    }

    /// Checks the typed digits; on success closes the pad and returns its purpose.
    pub fn submit_pin(&mut self) -> Option<PinPurpose> {
        let pad = self.pin_pad.as_mut()?;
        if pad.digits == self.config.operator_pin {
            let purpose = pad.purpose;
            self.pin_pad = None;
            Some(purpose)
        } else {
            pad.digits.clear();
            pad.wrong = true;
            None
        }
    }
}

/// Whether this frame's input counts as a visitor doing something.
pub fn had_user_input(input: &egui::InputState) -> bool {
    input.events.iter().any(|event| {
        matches!(
            event,
            egui::Event::PointerButton { .. }
                | egui::Event::Touch { .. }
                | egui::Event::Key { .. }
                | egui::Event::Text(_)
                | egui::Event::MouseWheel { .. }
        )
    }) || input.pointer.is_moving()
}

/// Big, touch-friendly spacing and text for kiosk screens.
pub fn apply_touch_style(ctx: &egui::Context) {
    ctx.global_style_mut(|style| {
        style.spacing.interact_size = egui::vec2(64.0, 44.0);
        style.spacing.button_padding = egui::vec2(18.0, 12.0);
        style.spacing.item_spacing = egui::vec2(14.0, 12.0);
        // Check boxes and radio buttons a finger can hit.
        style.spacing.icon_width = 30.0;
        style.spacing.icon_width_inner = 18.0;
        style.spacing.icon_spacing = 10.0;
        for font in style.text_styles.values_mut() {
            font.size *= 1.35;
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn idle_timer_attracts_then_resets_once_per_idle_period() {
        let config = KioskConfig {
            attract_after_s: 10.0,
            reset_after_s: 30.0,
            ..KioskConfig::default()
        };
        let mut kiosk = Kiosk::new(config, PathBuf::from("kiosk.json"), 0.0);
        assert_eq!(kiosk.tick(5.0, false).0, IdleAction::None);
        assert_eq!(kiosk.tick(10.5, false).0, IdleAction::StartAttract);
        assert!(kiosk.attract);
        assert_eq!(kiosk.tick(11.0, false).0, IdleAction::None);
        let (action, next) = kiosk.tick(20.0, false);
        assert_eq!(action, IdleAction::None);
        assert!((next - 10.0).abs() < 1e-9);
        assert_eq!(kiosk.tick(31.0, false).0, IdleAction::Reset);
        assert_eq!(kiosk.tick(40.0, false).0, IdleAction::None);
        assert_eq!(kiosk.tick(41.0, true).0, IdleAction::None);
        assert!(!kiosk.attract);
    }

    #[test]
    fn pin_guards_the_operator_actions() {
        let mut kiosk = Kiosk::new(KioskConfig::default(), PathBuf::from("kiosk.json"), 0.0);
        kiosk.ask_pin(PinPurpose::Quit);
        kiosk.pin_pad.as_mut().unwrap().digits = "1111".to_owned();
        assert_eq!(kiosk.submit_pin(), None);
        assert!(kiosk.pin_pad.as_ref().unwrap().wrong);
        kiosk.pin_pad.as_mut().unwrap().digits = "2580".to_owned();
        assert_eq!(kiosk.submit_pin(), Some(PinPurpose::Quit));
        assert!(kiosk.pin_pad.is_none());
    }

    #[test]
    fn config_round_trips_and_missing_file_gives_defaults() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("kiosk.json");
        assert_eq!(KioskConfig::load(&path).unwrap(), KioskConfig::default());
        let config = KioskConfig {
            export_allowed: true,
            usb_export_dir: Some(dir.path().to_path_buf()),
            ..KioskConfig::default()
        };
        config.save(&path).unwrap();
        let loaded = KioskConfig::load(&path).unwrap();
        assert_eq!(loaded, config);
        assert_eq!(loaded.export_dir(), Some(dir.path()));
    }
}
