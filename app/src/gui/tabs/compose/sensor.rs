//! The posture panel's sensor view: the depth image with the tracked skeleton over it, what the
//! visitor should do next, and the "hold still to search" countdown. Each posture the visitor
//! holds is searched once; the mannequin stays one click away when there is no sensor.

use choreo_core::capture::live::{LiveSettings, LiveState};
use choreo_core::sensors::FixedPosture;
use choreo_core::skeleton::Joint;

use super::{ComposeTab, PostureKind};
use crate::gui::workers::live_sensor::{DepthPicture, LiveSensor, LiveView, SensorStatus};
use crate::live_posture::SensorSpec;

/// The sensor posture's state in the panel.
pub(super) struct SensorInput {
    worker: Option<LiveSensor>,
    /// The held postures, as a posture source (a new timestamp per hold).
    pub(super) source: FixedPosture,
    /// The last held posture number passed to the source.
    held_seen: u64,
    texture: Option<(u64, egui::TextureHandle)>,
}

impl Default for SensorInput {
    fn default() -> Self {
        Self {
            worker: None,
            source: FixedPosture::new("Sensor"),
            held_seen: 0,
            texture: None,
        }
    }
}

impl SensorInput {
    /// Starts or stops the sensor's thread with the choice of posture input, and takes in a
    /// newly held posture. Called every frame, whichever tab shows.
    pub(super) fn follow(
        &mut self,
        ctx: &egui::Context,
        wanted: Option<(&SensorSpec, &std::path::Path)>,
    ) {
        match wanted {
            None => self.worker = None,
            Some((spec, db_path)) if self.worker.is_none() => {
                self.worker = Some(LiveSensor::spawn(ctx, spec.clone(), db_path.to_path_buf()));
            }
            Some(_) => {}
        }
        if let Some(view) = self.worker.as_ref().map(LiveSensor::view)
            && let Some((number, joints)) = view.held
            && number != self.held_seen
        {
            self.held_seen = number;
            self.source.set(joints);
        }
    }
}

impl ComposeTab {
    /// What the sensor's thread shows now, while the sensor is the posture input.
    pub fn sensor_view(&self) -> Option<LiveView> {
        self.inputs.sensor.worker.as_ref().map(LiveSensor::view)
    }

    /// How many held postures the sensor has given the search.
    pub fn sensor_postures(&self) -> u64 {
        self.inputs.sensor.held_seen
    }

    /// The depth sensor the app was started with (`choreo --sensor`): offered as a posture
    /// input, and the input a kiosk starts on. Without one the saved choice falls back to the
    /// mannequin.
    pub fn set_sensor(&mut self, sensor: Option<SensorSpec>, kiosk: bool) {
        if sensor.is_some() && kiosk {
            self.settings.posture = PostureKind::Sensor;
        } else if sensor.is_none() && self.settings.posture == PostureKind::Sensor {
            self.settings.posture = PostureKind::Mannequin;
        }
        self.sensor_spec = sensor;
    }

    /// Whether the sensor sees somebody (an ended replay leaves its last visitor in view until
    /// it is replayed; a lost sensor sees nobody).
    pub(super) fn sensor_sees_visitor(&self) -> bool {
        self.sensor_view().is_some_and(|v| {
            matches!(v.status, SensorStatus::Streaming | SensorStatus::Ended)
                && matches!(
                    v.state,
                    Some(LiveState::AwaitingTPose | LiveState::Tracking)
                )
        })
    }

    pub(super) fn sensor_ui(&mut self, ui: &mut egui::Ui, kiosk: bool) {
        let Some(view) = self.inputs.sensor.worker.as_ref().map(LiveSensor::view) else {
            ui.spinner();
            return;
        };
        ui.label(
            egui::RichText::new(&view.sensor_name)
                .small()
                .color(ui.visuals().weak_text_color()),
        );
        match &view.status {
            SensorStatus::Opening => {
                ui.horizontal(|ui| {
                    ui.spinner();
                    ui.label("Opening the sensor…");
                });
                return;
            }
            SensorStatus::Failed(error) => {
                ui.colored_label(ui.visuals().error_fg_color, error);
                if ui.button("Use the mannequin").clicked() {
                    self.settings.posture = PostureKind::Mannequin;
                }
                return;
            }
            SensorStatus::Lost(why) => {
                ui.colored_label(ui.visuals().warn_fg_color, format!("Sensor lost: {why}"));
            }
            SensorStatus::Ended => {
                ui.horizontal(|ui| {
                    ui.label("The recorded visitor has ended.");
                    if ui.button("Replay again").clicked()
                        && let Some(worker) = &self.inputs.sensor.worker
                    {
                        worker.replay_again();
                    }
                });
            }
            SensorStatus::Streaming => {}
        }
        let width = ui.available_width();
        if let Some(picture) = &view.depth {
            let texture = self.inputs.sensor.depth_texture(ui.ctx(), picture);
            let aspect = picture.height_px as f32 / picture.width_px.max(1) as f32;
            // The search results below must stay in view.
            let height = (width * aspect).min(0.4 * ui.available_height()).max(120.0);
            let response = ui.add(
                egui::Image::new((texture.id(), egui::vec2(height / aspect, height)))
                    .alt_text("What the depth sensor sees, with the tracked skeleton"),
            );
            skeleton_over_ui(ui, response.rect, picture, &view);
        }
        prompt_ui(ui, &view, kiosk);
    }
}

impl SensorInput {
    /// The depth image as a texture, uploaded only when it changed.
    fn depth_texture(
        &mut self,
        ctx: &egui::Context,
        picture: &DepthPicture,
    ) -> egui::TextureHandle {
        if let Some((revision, texture)) = &self.texture
            && *revision == picture.revision
        {
            return texture.clone();
        }
        let image = depth_image(picture);
        let texture = match self.texture.take() {
            Some((_, mut texture)) => {
                texture.set(image, egui::TextureOptions::LINEAR);
                texture
            }
            None => ctx.load_texture("sensor depth", image, egui::TextureOptions::LINEAR),
        };
        self.texture = Some((picture.revision, texture.clone()));
        texture
    }
}

/// Depth as grey: near is bright, no return is black.
fn depth_image(picture: &DepthPicture) -> egui::ColorImage {
    const NEAR_MM: f32 = 500.0;
    const FAR_MM: f32 = 5000.0;
    let pixels = picture
        .depth_mm
        .iter()
        .map(|&d| {
            if d == 0 {
                return egui::Color32::BLACK;
            }
            let t = ((f32::from(d) - NEAR_MM) / (FAR_MM - NEAR_MM)).clamp(0.0, 1.0);
            let grey = (235.0 - 200.0 * t) as u8;
            egui::Color32::from_gray(grey)
        })
        .collect();
    egui::ColorImage::new(
        [picture.width_px as usize, picture.height_px as usize],
        pixels,
    )
}

/// The tracked bones over the depth image, each coloured by its joints' confidence.
fn skeleton_over_ui(ui: &egui::Ui, rect: egui::Rect, picture: &DepthPicture, view: &LiveView) {
    let Some(joints_px) = &view.joints_px else {
        return;
    };
    let scale = rect.width() / picture.width_px.max(1) as f32;
    let at = |p: [f32; 2]| rect.min + egui::vec2(p[0], p[1]) * scale;
    let painter = ui.painter_at(rect);
    for joint in Joint::ALL {
        let Some(parent) = joint.parent() else {
            continue;
        };
        let (Some(a), Some(b)) = (joints_px[joint.index()], joints_px[parent.index()]) else {
            continue;
        };
        let confidence = view.confidence[joint.index()].min(view.confidence[parent.index()]);
        let colour = egui::Color32::from_rgb(
            (255.0 * (1.0 - confidence)) as u8,
            (80.0 + 175.0 * confidence) as u8,
            60,
        );
        painter.line_segment([at(a), at(b)], egui::Stroke::new(3.0, colour));
    }
    if let Some(head) = joints_px[Joint::Head.index()] {
        painter.circle_stroke(at(head), 6.0, egui::Stroke::new(2.0, egui::Color32::WHITE));
    }
}

/// What the visitor should do next, and the hold countdown.
fn prompt_ui(ui: &mut egui::Ui, view: &LiveView, kiosk: bool) {
    // A replay that ended or a sensor that was lost sees nobody: the last frame's "hold still"
    // would be stale.
    if view.status != SensorStatus::Streaming {
        return;
    }
    let size = if kiosk { 22.0 } else { 15.0 };
    let text = |t: &str| egui::RichText::new(t).size(size).strong();
    match view.state {
        None | Some(LiveState::NoVisitor) => {
            ui.label(text("Step in front of the screen"));
        }
        Some(LiveState::AwaitingTPose) => {
            ui.label(text("Hold your arms out to the sides, like a T, to start"));
        }
        Some(LiveState::Tracking) => {
            ui.horizontal(|ui| {
                countdown_ui(ui, view.hold_progress, if kiosk { 48.0 } else { 32.0 });
                let hold_s = LiveSettings::default().hold_s;
                let left_s = ((1.0 - view.hold_progress) as f64 * hold_s).ceil();
                if view.hold_progress >= 1.0 {
                    ui.label(text("Searched: strike another pose"));
                } else if view.hold_progress > 0.0 {
                    ui.label(text(&format!("Hold still… {left_s:.0}")));
                } else {
                    ui.label(text("Strike a pose and hold still to search"));
                }
            });
        }
    }
    ui.label(
        egui::RichText::new(format!("tracking at {:.0} fps", view.fps))
            .small()
            .color(ui.visuals().weak_text_color()),
    );
}

/// A ring that fills as the hold goes on.
fn countdown_ui(ui: &mut egui::Ui, progress: f32, diameter: f32) {
    let (rect, _) = ui.allocate_exact_size(egui::vec2(diameter, diameter), egui::Sense::hover());
    let painter = ui.painter_at(rect.expand(2.0));
    let radius = 0.5 * diameter - 3.0;
    let centre = rect.center();
    painter.circle_stroke(
        centre,
        radius,
        egui::Stroke::new(4.0, ui.visuals().widgets.inactive.bg_fill),
    );
    if progress > 0.0 {
        let steps = 48;
        let points: Vec<egui::Pos2> = (0..=steps)
            .map(|i| {
                let angle = -std::f32::consts::FRAC_PI_2
                    + std::f32::consts::TAU * progress * i as f32 / steps as f32;
                centre + radius * egui::vec2(angle.cos(), angle.sin())
            })
            .collect();
        painter.add(egui::Shape::line(
            points,
            egui::Stroke::new(4.0, egui::Color32::from_rgb(90, 220, 120)),
        ));
    }
}
