//! The rig and take view: the stage with every sensor's frustum and, while a take replays, the
//! point cloud back-projected from each depth image at the playhead and the tracked skeletons
//! chosen above it; under it the transport, the tracking error plot and every sensor's depth and
//! colour images side by side.

use std::sync::Arc;

use choreo_core::capture::geometry::{back_project, frustum_m};
use choreo_core::capture::rig::Rig;
use choreo_core::sensors::{Channel, FrameImage, SensorFrame};
use choreo_stage::{MarkerVertex, Markers};

use super::{CaptureTab, analysis, sensor_colours};
use crate::gui::tabs::TabContext;
use crate::gui::widgets::transport::transport_ui;
use crate::gui::workers::capture::ReplayFrames;
use crate::gui::workers::services::StageBackend;
use crate::stage_bridge;

/// How far the frusta are drawn, metres.
const FRUSTUM_RANGE_M: f32 = 1.2;

/// The cloud takes about this many depth pixels across each image (every pixel of a ToF sensor's
/// 176, every other of a Kinect's 512), so sensors of any resolution give similar clouds.
const CLOUD_COLUMNS: u32 = 256;

/// The capture volume the cloud is cropped to: the dancer's floor circle (metres from the stage
/// centre) above the floor, so the studio's walls and floor do not bury the dancer's points.
const CLOUD_RADIUS_M: f32 = 2.0;
const CLOUD_ABOVE_FLOOR_M: f32 = 0.04;

/// Depth shown from white (near) to black (far), millimetres.
const DEPTH_SHOWN_MM: (f32, f32) = (500.0, 6000.0);

/// One texture per stream, updated when its frame changes.
#[derive(Default)]
pub(super) struct Textures {
    shown: Vec<Option<(u64, egui::TextureHandle)>>,
}

/// The point cloud of the frames last shown, rebuilt when a depth frame changes.
#[derive(Default)]
pub(super) struct CloudCache {
    key: Vec<Option<u64>>,
    points: Arc<[MarkerVertex]>,
}

impl CaptureTab {
    pub(super) fn view_ui(&mut self, ui: &mut egui::Ui, ctx: &TabContext<'_>) {
        let frames = self.replayed_frames().cloned();
        let duration_s = frames.as_ref().map_or(0.0, |f| f.duration_s as f32);
        let clock_s = ui.input(|i| i.time);
        if self.playback.advance(clock_s, duration_s) {
            ui.ctx()
                .request_repaint_after(std::time::Duration::from_millis(33));
        }
        let rig = frames
            .as_ref()
            .map_or_else(|| self.rig.clone(), |f| f.rig.as_ref().clone());
        if frames.is_some() {
            ui.horizontal_wrapped(|ui| {
                ui.label("Show");
                ui.checkbox(&mut self.settings.show_cloud, "point cloud");
                self.analysis.skeleton_toggles_ui(ui, &rig);
            });
        }
        let images_h = if frames.is_some() { 170.0 } else { 0.0 };
        // The tracking report sits under the transport (the plot shares its time axis), in view
        // at 1280×800 whatever the left panel holds.
        let report_h = if self.analysis.has_scores() {
            analysis::REPORT_H + 8.0
        } else {
            0.0
        };
        let stage_h = (ui.available_height() - images_h - report_h - 40.0).max(200.0);
        let time_s = f64::from(self.playback.time_s);
        let mut lines = frusta(&rig);
        lines.extend(self.analysis.skeleton_lines(time_s, &rig));
        let points = match (&frames, &mut self.replaying) {
            (Some(frames), Some(replaying)) if self.settings.show_cloud => {
                replaying.cloud.points(frames)
            }
            _ => Arc::from(Vec::new()),
        };
        let markers = Markers {
            points,
            point_size_m: 0.015,
            lines: lines.into(),
        };
        let size = egui::vec2(ui.available_width(), stage_h);
        match ctx.services.stage_backend() {
            StageBackend::Wgpu => {
                stage_bridge::stage_sized_ui(
                    ui,
                    &mut self.settings.stage,
                    Vec::new(),
                    markers,
                    size,
                )
                .widget_info(|| egui::WidgetInfo::labeled(egui::Role::Canvas, true, "Rig view"));
            }
            StageBackend::Flat => {
                ui.allocate_ui(size, |ui| {
                    ui.centered_and_justified(|ui| {
                        ui.label("The rig view needs the 3D stage (wgpu).");
                    });
                });
            }
        }
        if let Some(frames) = frames {
            ui.horizontal(|ui| transport_ui(ui, &mut self.playback, duration_s));
            self.analysis.report_ui(ui, time_s);
            if let Some(replaying) = &mut self.replaying {
                images_ui(ui, &frames, &mut replaying.textures);
            }
        } else {
            ui.weak("Record a take, or pick one from the list, to replay it here.");
        }
    }
}

/// Each sensor's frustum (both cameras of an RGB-D pair share a position) as line segments.
fn frusta(rig: &Rig) -> Vec<MarkerVertex> {
    let mut lines = Vec::new();
    for (sensor, color) in rig.sensors.iter().zip(sensor_colours(rig)) {
        let vertex = |position_m| MarkerVertex { position_m, color };
        for (channel, intrinsics) in sensor.channels() {
            let world_from_camera = sensor
                .world_from_sensor
                .then(&sensor.sensor_from_camera(channel));
            let (corners, centre) = frustum_m(&intrinsics, &world_from_camera, FRUSTUM_RANGE_M);
            for k in 0..4 {
                lines.extend([vertex(centre), vertex(corners[k])]);
                lines.extend([vertex(corners[k]), vertex(corners[(k + 1) % 4])]);
            }
        }
    }
    lines
}

impl CloudCache {
    /// The world points of every depth frame in `frames`, tinted by sensor.
    fn points(&mut self, frames: &ReplayFrames) -> Arc<[MarkerVertex]> {
        let key: Vec<Option<u64>> = frames
            .frames
            .iter()
            .map(|f| {
                f.as_ref()
                    .filter(|f| f.image.channel() == Channel::Depth)
                    .map(|f| f.sequence)
            })
            .collect();
        if key != self.key {
            self.points = cloud(frames).into();
            self.key = key;
        }
        Arc::clone(&self.points)
    }
}

fn cloud(frames: &ReplayFrames) -> Vec<MarkerVertex> {
    let colours = sensor_colours(&frames.rig);
    let mut points = Vec::new();
    for (info, frame) in frames.streams.iter().zip(&frames.frames) {
        let Some(frame) = frame else {
            continue;
        };
        let FrameImage::Depth(depth_mm) = &frame.image else {
            continue;
        };
        let Some((index, sensor)) = frames
            .rig
            .sensors
            .iter()
            .enumerate()
            .find(|(_, s)| s.name == info.sensor)
        else {
            continue;
        };
        let Some(intrinsics) = sensor.depth else {
            continue;
        };
        let world_from_camera = sensor
            .world_from_sensor
            .then(&sensor.sensor_from_camera(Channel::Depth));
        let color = colours[index];
        points.extend(
            back_project(
                depth_mm,
                &intrinsics,
                &world_from_camera,
                intrinsics.width_px.div_ceil(CLOUD_COLUMNS) as usize,
            )
            .into_iter()
            .filter(|p| {
                p.y > CLOUD_ABOVE_FLOOR_M && glam::Vec2::new(p.x, p.z).length() < CLOUD_RADIUS_M
            })
            .map(|position_m| MarkerVertex { position_m, color }),
        );
    }
    points
}

/// Every stream's latest image, sensors side by side.
fn images_ui(ui: &mut egui::Ui, frames: &ReplayFrames, textures: &mut Textures) {
    textures.shown.resize_with(frames.streams.len(), || None);
    egui::ScrollArea::horizontal().show(ui, |ui| {
        ui.horizontal(|ui| {
            for (index, (info, frame)) in frames.streams.iter().zip(&frames.frames).enumerate() {
                ui.vertical(|ui| {
                    ui.small(format!("{} {}", info.sensor, info.channel.name()));
                    let height = 140.0;
                    let width = height * info.width_px as f32 / info.height_px.max(1) as f32;
                    match frame {
                        Some(frame) => {
                            let texture = texture_of(ui.ctx(), &mut textures.shown[index], frame);
                            ui.add(
                                egui::Image::new(&texture)
                                    .fit_to_exact_size(egui::vec2(width, height)),
                            )
                            .widget_info(|| {
                                egui::WidgetInfo::labeled(
                                    egui::Role::Image,
                                    true,
                                    format!("{} {} image", info.sensor, info.channel.name()),
                                )
                            });
                        }
                        None => {
                            ui.allocate_exact_size(egui::vec2(width, height), egui::Sense::hover());
                        }
                    }
                });
            }
        });
    });
}

/// The texture of `frame`, uploaded when it is not the one already shown.
fn texture_of(
    ctx: &egui::Context,
    shown: &mut Option<(u64, egui::TextureHandle)>,
    frame: &SensorFrame,
) -> egui::TextureHandle {
    if let Some((sequence, texture)) = shown
        && *sequence == frame.sequence
    {
        return texture.clone();
    }
    let size = [frame.width_px as usize, frame.height_px as usize];
    let image = match &frame.image {
        FrameImage::Colour(rgb) => egui::ColorImage::from_rgb(size, rgb),
        FrameImage::Depth(depth_mm) => {
            let (near, far) = DEPTH_SHOWN_MM;
            let gray: Vec<u8> = depth_mm
                .iter()
                .map(|&d| {
                    if d == 0 {
                        0
                    } else {
                        let t = ((f32::from(d) - near) / (far - near)).clamp(0.0, 1.0);
                        (255.0 * (1.0 - t)).round() as u8
                    }
                })
                .collect();
            egui::ColorImage::from_gray(size, &gray)
        }
    };
    let texture = ctx.load_texture(
        format!("take stream {}", frame.stream),
        image,
        egui::TextureOptions::LINEAR,
    );
    *shown = Some((frame.sequence, texture.clone()));
    texture
}
