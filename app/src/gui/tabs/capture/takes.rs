//! Recording simulated takes (a database clip performed in the synthetic studio on the rig, with
//! a progress bar) and the takes of the data folder, each opened for replay with a click.

use std::path::PathBuf;

use choreo_core::capture::studio::Realism;
use choreo_core::db::ClipId;

use super::{CaptureTab, Recording, Replaying, replay};
use crate::gui::tabs::TabContext;
use crate::gui::workers::capture::{RecordRequest, ReplayWorker, list_takes, record_take};
use crate::gui::workers::jobs::{Job, Progress};

impl CaptureTab {
    pub(super) fn record_ui(&mut self, ui: &mut egui::Ui, ctx: &TabContext<'_>) {
        ui.heading("Record a simulated take");
        let clips = ctx.services.clips().to_vec();
        let clip_id = self
            .record_clip
            .or_else(|| clips.first().map(|c| c.clip_id));
        let clip_name = clip_id
            .and_then(|id| clips.iter().find(|c| c.clip_id == id))
            .map_or_else(|| String::from("—"), |c| c.name.clone());
        let mut picked = clip_id;
        egui::ComboBox::from_label("clip")
            .selected_text(clip_name.clone())
            .height(300.0)
            .show_ui(ui, |ui| {
                for clip in &clips {
                    ui.selectable_value(&mut picked, Some(clip.clip_id), &clip.name);
                }
            });
        self.record_clip = picked;
        ui.horizontal(|ui| {
            ui.add(
                egui::DragValue::new(&mut self.settings.take_s)
                    .range(0.5..=30.0)
                    .speed(0.1)
                    .suffix(" s"),
            );
            ui.add(
                egui::DragValue::new(&mut self.settings.registration_s)
                    .range(0.0..=5.0)
                    .speed(0.1)
                    .prefix("T-pose ")
                    .suffix(" s"),
            )
            .on_hover_text("The dancer first holds a T-pose facing the front sensor: the tracker registers the body from it");
            ui.checkbox(&mut self.settings.full_realism, "Full sensor realism")
                .on_hover_text(
                    "Depth noise, flying pixels, missing returns, interference, low light, colour \
                     noise, motion blur, clock jitter and a slightly wrong calibration",
                );
        });
        if let Some(recording) = &self.recording {
            let (done, total) = recording.progress.counts();
            ui.add(
                egui::ProgressBar::new(recording.progress.ratio())
                    .text(format!("Rendering frame {done} of {total}")),
            );
            return;
        }
        let record = ui.add_enabled(picked.is_some(), egui::Button::new("Record take"));
        if record.clicked()
            && let Some(clip_id) = picked
        {
            self.start_recording(ui.ctx(), ctx, clip_id, &clip_name);
        }
    }

    fn start_recording(
        &mut self,
        egui_ctx: &egui::Context,
        ctx: &TabContext<'_>,
        clip_id: ClipId,
        clip_name: &str,
    ) {
        // Numbered takes of the clip on the rig: the first free `<clip>-<rig>-<n>`.
        let takes_dir = Self::takes_dir(ctx.data_dir);
        let out = (1..)
            .map(|n| takes_dir.join(format!("{clip_name}-{}-{n}", self.rig.name)))
            .find(|dir| !dir.exists())
            .unwrap_or_else(|| takes_dir.join(clip_name));
        let request = RecordRequest {
            db_path: ctx.services.catalog().db_path.clone(),
            clip_id,
            rig: self.rig.clone(),
            duration_s: self.settings.take_s,
            registration_s: self.settings.registration_s,
            realism: if self.settings.full_realism {
                Realism::FULL
            } else {
                Realism::IDEAL
            },
            seed: 1,
            out,
        };
        let progress = Progress::default();
        let worker_progress = progress.clone();
        let job = Job::spawn("record-take", egui_ctx, move || {
            record_take(&request, &worker_progress)
        });
        self.recording = Some(Recording { progress, job });
        self.error = None;
    }

    pub(super) fn takes_ui(&mut self, ui: &mut egui::Ui, ctx: &TabContext<'_>) {
        ui.horizontal(|ui| {
            ui.heading("Takes");
            if ui.button("Refresh").clicked() {
                self.takes = None;
            }
        });
        let takes = self
            .takes
            .get_or_insert_with(|| list_takes(&Self::takes_dir(ctx.data_dir)));
        if takes.is_empty() {
            ui.weak("No takes yet: record one above.");
        }
        let mut open = None;
        for take in takes.iter() {
            let shown = self.replaying.as_ref().is_some_and(|r| r.dir == take.dir);
            let text = match &take.meta {
                Ok(meta) => format!(
                    "{}\n{} · {:.1} s · {} streams · {}",
                    take.name,
                    meta.source.clip,
                    meta.source.duration_s,
                    meta.streams.len(),
                    meta.source.realism
                ),
                Err(err) => format!("{}\n{err}", take.name),
            };
            if ui.selectable_label(shown, text).clicked() {
                open = Some(take.dir.clone());
            }
        }
        if let Some(dir) = open {
            self.open_take(ui.ctx(), dir);
        }
        if let Some(err) = &self.error {
            ui.colored_label(ui.visuals().error_fg_color, err);
        }
    }

    /// Starts replaying the take in `dir` from its beginning.
    pub fn open_take(&mut self, egui_ctx: &egui::Context, dir: PathBuf) {
        match ReplayWorker::spawn(egui_ctx, dir.clone()) {
            Ok(worker) => {
                self.replaying = Some(Replaying {
                    dir,
                    worker,
                    frames: None,
                    asked_s: None,
                    textures: replay::Textures::default(),
                    cloud: replay::CloudCache::default(),
                });
                self.playback = crate::gui::widgets::transport::Playback::default();
                self.analysis = super::analysis::Analysis::default();
                self.error = None;
            }
            Err(err) => self.error = Some(format!("{err:#}")),
        }
    }

    /// Collects finished recordings and replayed frames; asks for the frames under the playhead.
    pub(super) fn poll(&mut self, egui_ctx: &egui::Context) {
        if let Some(recording) = &mut self.recording
            && let Some(result) = recording.job.poll()
        {
            self.recording = None;
            self.takes = None;
            match result {
                Ok(dir) => self.open_take(egui_ctx, dir),
                Err(err) => self.error = Some(format!("{err:#}")),
            }
        }
        let time_s = f64::from(self.playback.time_s);
        if let Some(replaying) = &mut self.replaying {
            if let Some(result) = replaying.worker.poll() {
                match result {
                    Ok(frames) => replaying.frames = Some(std::sync::Arc::new(frames)),
                    Err(err) => self.error = Some(format!("{err:#}")),
                }
            }
            if replaying.asked_s != Some(time_s) {
                replaying.worker.request(time_s);
                replaying.asked_s = Some(time_s);
            }
        }
    }
}
