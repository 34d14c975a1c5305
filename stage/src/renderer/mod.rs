//! `StageRenderer`: the stage's GPU state and its per-frame `prepare` and `paint`, which call on
//! one submodule per job, so each can be read (and changed) alone:
//!
//! - `meshes`: characters' and sets' meshes on the GPU, uploaded once;
//! - `posing`: dancer poses to vertices skinned on the CPU and one draw per dancer;
//! - `uniforms`: a view's frame uniform (camera, sun, the preset's look);
//! - `view`: each view's targets, shadow map and buffers;
//! - `passes`: the shadow pass, the mirror's reflection pass, the offscreen pass and the scene
//!   that and egui's pass share.

mod meshes;
mod passes;
mod posing;
mod uniforms;
mod view;

use std::collections::BTreeMap;
use std::time::Instant;

use choreo_core::character::{SkinnedCharacter, mannequin};
use choreo_core::skeleton::Skeleton;

use self::meshes::{GpuCharacter, GpuScenery};
use self::passes::{DepthReset, screen_box_px};
use self::posing::PosedDancers;
use self::uniforms::{FrameInputs, sun_projection_from_world};
use self::view::{VIEW_MAX_IDLE_FRAMES, ViewResources};
use crate::pipelines::{DEPTH_FORMAT, Layouts, PassFormat, Pipelines, composite_pipeline};
use crate::scenery::{Scenery, StagePreset};
use crate::{CharacterId, StageOptions, StageScene, ViewId};

/// What the last [`StageRenderer::prepare`] did, for benchmarks and overlays.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PrepareStats {
    /// CPU time spent in `prepare` (posing, uploads, command recording), in seconds.
    pub cpu_s: f64,
    pub dancers: usize,
    /// Vertices skinned on the CPU, all dancers together.
    pub skinned_vertices: usize,
}

/// How the scene reaches egui's pass.
enum Output {
    /// egui's pass has a depth buffer: the scene is drawn straight into it in `paint`.
    Direct,
    /// It doesn't: the scene is drawn into an offscreen target in `prepare` and copied into
    /// egui's pass in `paint`. The target has egui's format, so the copy is a plain copy
    /// (decoding and encoding sRGB again cost per pixel on software rasterisers).
    Offscreen {
        composite: wgpu::RenderPipeline,
        color_format: wgpu::TextureFormat,
    },
}

/// Where colours are sRGB-encoded on the way into the target.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Encoding {
    /// An sRGB target: the hardware encodes.
    Hardware,
    /// A non-sRGB target (egui's preference): the shaders encode.
    Shader,
}

/// egui's render pass, which every pipeline drawing into it must match.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EguiPass {
    /// egui's target format (`RenderState::target_format`).
    pub color_format: wgpu::TextureFormat,
    /// egui's depth buffer (eframe's `NativeOptions::depth_buffer`), if any.
    pub depth_format: Option<wgpu::TextureFormat>,
    /// egui's MSAA samples (eframe's `NativeOptions::multisampling`, 1 when off).
    pub msaa_samples: u32,
}

impl EguiPass {
    /// A single-sampled pass without depth: egui's default.
    pub fn color_only(color_format: wgpu::TextureFormat) -> Self {
        Self {
            color_format,
            depth_format: None,
            msaa_samples: 1,
        }
    }
}
/// The 3D stage's GPU state: pipelines, characters, sets, and per-view targets.
pub struct StageRenderer {
    options: StageOptions,
    layouts: Layouts,
    /// Pipelines for egui's pass (direct output) or for the offscreen target.
    pipelines: Pipelines,
    output: Output,
    encoding: Encoding,
    shadow_sampler: wgpu::Sampler,
    image_sampler: wgpu::Sampler,
    /// Filters the reflection image up to the view's pixels.
    reflection_sampler: wgpu::Sampler,
    characters: Vec<GpuCharacter>,
    sceneries: BTreeMap<StagePreset, GpuScenery>,
    views: BTreeMap<ViewId, ViewResources>,
    /// This frame's posed dancers; their draws are handed to the view being prepared.
    posed: PosedDancers,
    stats: PrepareStats,
}

impl StageRenderer {
    /// Creates the stage for an egui pass without depth (egui's default) in `target_format`;
    /// the mannequin is registered as [`CharacterId::MANNEQUIN`].
    pub fn new(device: &wgpu::Device, target_format: wgpu::TextureFormat) -> anyhow::Result<Self> {
        Self::for_egui_pass(
            device,
            EguiPass::color_only(target_format),
            StageOptions::default(),
        )
    }

    /// Creates the stage for egui's pass as configured. With a depth buffer the scene is drawn
    /// straight into egui's pass (its MSAA applies; `options.msaa_samples` is ignored); without
    /// one it is drawn offscreen (with `options.msaa_samples`) and copied in.
    pub fn for_egui_pass(
        device: &wgpu::Device,
        egui_pass: EguiPass,
        options: StageOptions,
    ) -> anyhow::Result<Self> {
        let options = StageOptions {
            msaa_samples: if options.msaa_samples >= 4 { 4 } else { 1 },
        };
        let layouts = Layouts::new(device);
        let egui_samples = egui_pass.msaa_samples.max(1);
        let encoding = if egui_pass.color_format.is_srgb() {
            Encoding::Hardware
        } else {
            Encoding::Shader
        };
        let (pass_format, output) = match egui_pass.depth_format {
            Some(depth) => (
                PassFormat {
                    color: egui_pass.color_format,
                    depth,
                    samples: egui_samples,
                },
                Output::Direct,
            ),
            None => (
                PassFormat {
                    color: egui_pass.color_format,
                    depth: DEPTH_FORMAT,
                    samples: options.msaa_samples,
                },
                Output::Offscreen {
                    composite: composite_pipeline(
                        device,
                        &layouts,
                        egui_pass.color_format,
                        egui_samples,
                    )?,
                    color_format: egui_pass.color_format,
                },
            ),
        };
        let pipelines = Pipelines::new(device, &layouts, pass_format)?;
        let shadow_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("stage shadow"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            compare: Some(wgpu::CompareFunction::LessEqual),
            ..wgpu::SamplerDescriptor::default()
        });
        // The composite maps image pixels 1:1 onto the viewport.
        let image_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("stage image"),
            ..wgpu::SamplerDescriptor::default()
        });
        let reflection_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("stage reflection"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..wgpu::SamplerDescriptor::default()
        });
        let sceneries = StagePreset::ALL
            .into_iter()
            .map(|preset| (preset, GpuScenery::upload(device, Scenery::build(preset))))
            .collect();
        let mut renderer = Self {
            options,
            layouts,
            pipelines,
            output,
            encoding,
            shadow_sampler,
            image_sampler,
            reflection_sampler,
            characters: Vec::new(),
            sceneries,
            views: BTreeMap::new(),
            posed: PosedDancers::default(),
            stats: PrepareStats::default(),
        };
        let mannequin = mannequin::mannequin(&Skeleton::default())?;
        renderer.add_character(device, mannequin);
        Ok(renderer)
    }

    /// Uploads a character; dancers refer to it by the returned id.
    pub fn add_character(
        &mut self,
        device: &wgpu::Device,
        character: SkinnedCharacter,
    ) -> CharacterId {
        self.characters
            .push(GpuCharacter::upload(device, character));
        CharacterId(self.characters.len() as u32 - 1)
    }

    /// The registered character with this id.
    pub fn character(&self, id: CharacterId) -> Option<&SkinnedCharacter> {
        self.characters.get(id.0 as usize).map(|c| &c.character)
    }

    /// What the last `prepare` did.
    pub fn last_prepare(&self) -> PrepareStats {
        self.stats
    }

    /// Poses the dancers, uploads this frame's data and records the sun's shadow pass of view
    /// `view` into `encoder` (and, for an egui pass without depth, the whole 3D pass into the
    /// view's offscreen target). `frame_number` increases by one per displayed frame; views not
    /// prepared for a few frames are freed. Dancers naming unknown characters are skipped.
    pub fn prepare(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        view: ViewId,
        frame_number: u64,
        scene: &StageScene,
    ) {
        let started = Instant::now();
        self.views
            .retain(|_, v| v.last_frame + VIEW_MAX_IDLE_FRAMES >= frame_number);
        let size_px = [scene.viewport_px[0].max(1), scene.viewport_px[1].max(1)];
        if self.views.get(&view).is_none_or(|v| v.size_px != size_px) {
            let resources = self.create_view(device, size_px);
            self.views.insert(view, resources);
        }
        self.posed.pose(&self.characters, &scene.dancers);
        let Some(scenery) = self.sceneries.get(&scene.preset) else {
            return;
        };
        let Some(resources) = self.views.get_mut(&view) else {
            return;
        };
        resources.last_frame = frame_number;
        resources.preset = scene.preset;
        std::mem::swap(&mut resources.dancer_draws, &mut self.posed.draws);
        resources
            .dancer_vertices
            .write(device, queue, bytemuck::cast_slice(&self.posed.vertices));
        resources.markers.upload(device, queue, &scene.markers);

        let look = &scenery.look;
        let aspect = size_px[0] as f32 / size_px[1] as f32;
        let light_projection_from_world = sun_projection_from_world(look, &self.posed.joints_m);
        let frame = FrameInputs {
            camera: &scene.camera,
            aspect,
            look,
            grid: scene.grid,
            light_projection_from_world,
            encoding: self.encoding,
            marker_point_width_m: scene.markers.point_size_m,
        };
        queue.write_buffer(
            &resources.frame,
            0,
            bytemuck::bytes_of(&frame.uniform(None)),
        );
        let mirror_z_m = look
            .mirror_z_m
            .filter(|&z| scene.camera.eye_m().z > z && scenery.glass.is_some());
        // The reflection only shows through the glass: drawing it inside the glass's screen box
        // alone saves filling most of the view twice (the studio's cost on software rasterisers).
        resources.mirror_box_px = mirror_z_m.and_then(|_| {
            screen_box_px(
                &scenery.glass_corners_m,
                scene.camera.projection_from_world(aspect),
                size_px,
            )
        });
        if let Some(z) = mirror_z_m.filter(|_| resources.mirror_box_px.is_some()) {
            queue.write_buffer(
                &resources.mirror_frame,
                0,
                bytemuck::bytes_of(&frame.uniform(Some(z))),
            );
        }

        let Some(resources) = self.views.get(&view) else {
            return;
        };
        self.record_shadow_pass(encoder, resources);
        if let Some(mirror_box_px) = resources.mirror_box_px {
            self.record_reflection_pass(encoder, resources, scenery, mirror_box_px);
        }
        if let Some(target) = &resources.offscreen {
            self.record_offscreen_pass(encoder, resources, target);
        }

        self.stats = PrepareStats {
            cpu_s: started.elapsed().as_secs_f64(),
            dancers: resources.dancer_draws.len(),
            skinned_vertices: self.posed.vertices.len(),
        };
    }

    /// Draws view `view` into egui's pass (inside the viewport egui set for the callback): the
    /// whole scene when egui's pass has depth, else the offscreen image.
    pub fn paint(&self, view: ViewId, pass: &mut wgpu::RenderPass<'static>) {
        let Some(resources) = self.views.get(&view) else {
            return;
        };
        match (&self.output, &resources.offscreen) {
            (Output::Offscreen { composite, .. }, Some(target)) => {
                pass.set_pipeline(composite);
                pass.set_bind_group(0, &target.composite_group, &[]);
                pass.draw(0..3, 0..1);
            }
            (Output::Direct, _) => self.record_scene(pass, resources, DepthReset::Yes),
            (Output::Offscreen { .. }, None) => {}
        }
    }
}
