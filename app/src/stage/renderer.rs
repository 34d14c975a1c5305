//! `StageRenderer`: GPU resources of the stage and the per-frame prepare/paint.

use std::collections::BTreeMap;
use std::time::Instant;

use choreo_core::character::{JointTransform, SkinnedCharacter, mannequin};
use choreo_core::skeleton::Skeleton;
use glam::{Mat4, Vec3};
use wgpu::util::DeviceExt as _;

use super::gpu_types::{
    DancerInstance, FrameUniform, MAX_SPOT_LIGHTS, SceneryVertex, SkinnedVertex, SpotLight,
};
use super::pipelines::{
    DEPTH_FORMAT, Layouts, PassFormat, Pipelines, STAGE_COLOR_FORMAT, Winding, composite_pipeline,
};
use super::scenery::{Look, Scenery, StagePreset};
use super::{CharacterId, FloorGrid, OrbitCamera, StageOptions, StageScene, ViewId};

/// Edge of the floor's lighting cells (lit per vertex), in metres.
const FLOOR_CELL_M: f32 = 0.25;
/// Largest shadow map edge, in texels (fitted around the dancers, so 1024 gives about 5 mm).
const MAX_SHADOW_MAP_PX: u32 = 1024;

/// Views not prepared for this many frames are dropped with their textures.
const VIEW_MAX_IDLE_FRAMES: u64 = 3;

/// What the last [`StageRenderer::prepare`] did, for benchmarks and overlays.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PrepareStats {
    /// CPU time spent in `prepare` (posing, uploads, command recording), in seconds.
    pub cpu_s: f64,
    pub dancers: usize,
    pub skinning_matrices: usize,
}

/// A character's mesh on the GPU with the data to pose it.
struct GpuCharacter {
    character: SkinnedCharacter,
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
}

/// Index and vertex buffers of one triangle list.
struct GpuMesh {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
}

/// A stage preset's geometry on the GPU.
struct GpuScenery {
    look: Look,
    opaque: GpuMesh,
    glass: Option<GpuMesh>,
    /// The glass's vertices in world (m): the reflection is drawn only inside their screen box.
    glass_corners_m: Vec<Vec3>,
}

/// An offscreen colour + depth target, for an egui pass without depth.
struct OffscreenTarget {
    /// Multisampled colour, when MSAA is on.
    msaa_color: Option<wgpu::TextureView>,
    depth: wgpu::TextureView,
    /// The (resolved) image the composite samples.
    color: wgpu::TextureView,
    composite_group: wgpu::BindGroup,
}

/// One on-screen view's buffers, shadow map, optional offscreen target, and what to draw.
struct ViewResources {
    size_px: [u32; 2],
    frame: wgpu::Buffer,
    mirror_frame: wgpu::Buffer,
    frame_group: wgpu::BindGroup,
    mirror_frame_group: wgpu::BindGroup,
    shadow_frame_group: wgpu::BindGroup,
    shadow_map: wgpu::TextureView,
    dancers: DancerBuffers,
    offscreen: Option<OffscreenTarget>,
    preset: StagePreset,
    /// The mirror pass's scissor box in view pixels (x, y, width, height), when it runs (a mirror
    /// exists, the eye is in front of it and the glass is on screen).
    mirror_box_px: Option<[u32; 4]>,
    batches: Vec<DrawBatch>,
    last_frame: u64,
}

/// How the scene reaches egui's pass.
enum Output {
    /// egui's pass has a depth buffer: the scene is drawn straight into it in `paint`.
    Direct,
    /// It doesn't: the scene is drawn into an offscreen target in `prepare` and copied into
    /// egui's pass in `paint`.
    Offscreen { composite: wgpu::RenderPipeline },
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

/// Per-view storage buffers, grown by doubling.
struct DancerBuffers {
    matrices: wgpu::Buffer,
    matrix_capacity: usize,
    instances: wgpu::Buffer,
    instance_capacity: usize,
    group: wgpu::BindGroup,
}

/// A run of dancers sharing one character: one instanced draw.
#[derive(Clone, Copy, Debug)]
struct DrawBatch {
    character: usize,
    first_instance: u32,
    instance_count: u32,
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
    characters: Vec<GpuCharacter>,
    sceneries: BTreeMap<StagePreset, GpuScenery>,
    views: BTreeMap<ViewId, ViewResources>,
    /// This frame's draws, handed to the view being prepared.
    batches: Vec<DrawBatch>,
    /// Pose scratch for one dancer.
    world_from_joint: Vec<JointTransform>,
    /// Every posed dancer's joint positions this frame (for fitting the shadow map), in world (m).
    dancer_joints_m: Vec<Vec3>,
    matrices: Vec<Mat4>,
    instances: Vec<DancerInstance>,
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
        let (pass_format, output, encoding) = match egui_pass.depth_format {
            Some(depth) => (
                PassFormat {
                    color: egui_pass.color_format,
                    depth,
                    samples: egui_samples,
                },
                Output::Direct,
                if egui_pass.color_format.is_srgb() {
                    Encoding::Hardware
                } else {
                    Encoding::Shader
                },
            ),
            None => (
                PassFormat {
                    color: STAGE_COLOR_FORMAT,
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
                },
                Encoding::Hardware,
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
        let sceneries = StagePreset::ALL
            .into_iter()
            .map(|preset| (preset, upload_scenery(device, Scenery::build(preset))))
            .collect();
        let mut renderer = Self {
            options,
            layouts,
            pipelines,
            output,
            encoding,
            shadow_sampler,
            image_sampler,
            characters: Vec::new(),
            sceneries,
            views: BTreeMap::new(),
            batches: Vec::new(),
            world_from_joint: Vec::new(),
            dancer_joints_m: Vec::new(),
            matrices: Vec::new(),
            instances: Vec::new(),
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
        let mesh = &character.mesh;
        let vertices: Vec<SkinnedVertex> = (0..mesh.vertex_count())
            .map(|v| SkinnedVertex {
                position: mesh.positions[v].to_array(),
                normal: mesh.normals[v].to_array(),
                color: mesh.colors_linear[v].to_array(),
                joints: mesh.joint_indices[v],
                weights: mesh.joint_weights[v],
            })
            .collect();
        let label = format!("character {}", character.name);
        let gpu = GpuCharacter {
            vertices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(&label),
                contents: bytemuck::cast_slice(&vertices),
                usage: wgpu::BufferUsages::VERTEX,
            }),
            indices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(&label),
                contents: bytemuck::cast_slice(&mesh.indices),
                usage: wgpu::BufferUsages::INDEX,
            }),
            index_count: mesh.indices.len() as u32,
            character,
        };
        self.characters.push(gpu);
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
        self.pose_dancers(scene);
        let Some(scenery) = self.sceneries.get(&scene.preset) else {
            return;
        };
        let Some(resources) = self.views.get_mut(&view) else {
            return;
        };
        resources.last_frame = frame_number;
        resources.preset = scene.preset;
        std::mem::swap(&mut resources.batches, &mut self.batches);
        resources.dancers.upload(
            device,
            queue,
            &self.layouts.dancers,
            &self.matrices,
            &self.instances,
        );

        let look = &scenery.look;
        let aspect = size_px[0] as f32 / size_px[1] as f32;
        let light_clip_from_world = sun_clip_from_world(look, &self.dancer_joints_m);
        let frame = FrameInputs {
            camera: &scene.camera,
            aspect,
            look,
            grid: scene.grid,
            light_clip_from_world,
            encoding: self.encoding,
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
                scene.camera.clip_from_world(aspect),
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
        // The sun's shadow map: dancers only (the set receives but doesn't cast).
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("stage shadows"),
                color_attachments: &[],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &resources.shadow_map,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                ..wgpu::RenderPassDescriptor::default()
            });
            pass.set_pipeline(&self.pipelines.shadow);
            pass.set_bind_group(0, &resources.shadow_frame_group, &[]);
            pass.set_bind_group(1, &resources.dancers.group, &[]);
            draw_dancers(&mut pass, &self.characters, &resources.batches);
        }
        if let Some(target) = &resources.offscreen {
            let (color_view, resolve_target) = match &target.msaa_color {
                Some(msaa) => (msaa, Some(&target.color)),
                None => (&target.color, None),
            };
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("stage"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: color_view,
                    depth_slice: None,
                    resolve_target,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &target.depth,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Discard,
                    }),
                    stencil_ops: None,
                }),
                ..wgpu::RenderPassDescriptor::default()
            });
            let full = [0, 0, size_px[0], size_px[1]];
            self.record_scene(&mut pass, resources, DepthReset::No, [0, 0], full);
        }

        self.stats = PrepareStats {
            cpu_s: started.elapsed().as_secs_f64(),
            dancers: self.instances.len(),
            skinning_matrices: self.matrices.len(),
        };
    }

    /// Draws view `view` into egui's pass (inside the viewport egui set for the callback): the
    /// whole scene when egui's pass has depth, else the offscreen image. `viewport_origin_px` is
    /// the viewport's top-left corner and `clip_px` (x, y, width, height) egui's scissor, both in
    /// the target's pixels.
    pub fn paint(
        &self,
        view: ViewId,
        pass: &mut wgpu::RenderPass<'static>,
        viewport_origin_px: [i32; 2],
        clip_px: [u32; 4],
    ) {
        let Some(resources) = self.views.get(&view) else {
            return;
        };
        match (&self.output, &resources.offscreen) {
            (Output::Offscreen { composite }, Some(target)) => {
                pass.set_pipeline(composite);
                pass.set_bind_group(0, &target.composite_group, &[]);
                pass.draw(0..3, 0..1);
            }
            (Output::Direct, _) => self.record_scene(
                pass,
                resources,
                DepthReset::Yes,
                viewport_origin_px,
                clip_px,
            ),
            (Output::Offscreen { .. }, None) => {}
        }
    }

    /// The 3D scene of one view, front to back so hidden pixels fail the depth test before
    /// shading: (the reflection and the mirror glass,) dancers, floor, set, sky. The view's
    /// pixel (0, 0) is the target's `origin_px`; `clip_px` is the pass's scissor, restored after
    /// the reflection.
    fn record_scene(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        view: &ViewResources,
        reset: DepthReset,
        origin_px: [i32; 2],
        clip_px: [u32; 4],
    ) {
        let Some(scenery) = self.sceneries.get(&view.preset) else {
            return;
        };
        let pipelines = &self.pipelines;
        pass.set_bind_group(0, &view.frame_group, &[]);
        pass.set_bind_group(1, &view.dancers.group, &[]);
        if reset == DepthReset::Yes {
            pass.set_pipeline(&pipelines.depth_reset);
            pass.draw(0..3, 0..1);
        }
        if let Some(mirror_box) = view.mirror_box_px
            && let Some(glass) = &scenery.glass
        {
            let scissor = intersect_px(mirror_box, origin_px, clip_px);
            pass.set_scissor_rect(scissor[0], scissor[1], scissor[2], scissor[3]);
            pass.set_bind_group(0, &view.mirror_frame_group, &[]);
            pass.set_pipeline(pipelines.skinned.get(Winding::Mirrored));
            draw_dancers(pass, &self.characters, &view.batches);
            draw_set(pass, pipelines, scenery, Winding::Mirrored);
            pass.set_bind_group(0, &view.frame_group, &[]);
            pass.set_pipeline(&pipelines.glass);
            draw_mesh(pass, glass, 0..1);
            pass.set_scissor_rect(clip_px[0], clip_px[1], clip_px[2], clip_px[3]);
        }
        pass.set_pipeline(pipelines.skinned.get(Winding::Direct));
        draw_dancers(pass, &self.characters, &view.batches);
        draw_set(pass, pipelines, scenery, Winding::Direct);
        pass.set_pipeline(&pipelines.sky);
        pass.draw(0..3, 0..1);
    }

    /// Fills `matrices`, `instances` and `batches` from the scene's dancers, grouped by character.
    fn pose_dancers(&mut self, scene: &StageScene) {
        self.matrices.clear();
        self.instances.clear();
        self.batches.clear();
        self.dancer_joints_m.clear();
        let mut order: Vec<usize> = (0..scene.dancers.len())
            .filter(|&d| (scene.dancers[d].character.0 as usize) < self.characters.len())
            .collect();
        order.sort_by_key(|&d| scene.dancers[d].character);
        for &d in &order {
            let dancer = &scene.dancers[d];
            let character_index = dancer.character.0 as usize;
            let character = &self.characters[character_index].character;
            let joints = character.joint_count();
            self.world_from_joint
                .resize(joints, JointTransform::IDENTITY);
            let offset = self.matrices.len();
            self.matrices.resize(offset + joints, Mat4::IDENTITY);
            let posed = character
                .pose_joints(
                    &dancer.skeleton,
                    dancer.root_m,
                    &dancer.local_rotations,
                    &mut self.world_from_joint,
                )
                .and_then(|()| {
                    character
                        .skinning_matrices(&self.world_from_joint, &mut self.matrices[offset..])
                });
            if posed.is_err() {
                self.matrices.truncate(offset);
                continue;
            }
            self.dancer_joints_m
                .extend(self.world_from_joint.iter().map(|j| j.translation));
            let instance = self.instances.len() as u32;
            self.instances.push(DancerInstance {
                tint: [dancer.tint[0], dancer.tint[1], dancer.tint[2], 1.0],
                joint_offset: offset as u32,
                _pad: [0; 3],
            });
            match self.batches.last_mut() {
                Some(batch) if batch.character == character_index => batch.instance_count += 1,
                _ => self.batches.push(DrawBatch {
                    character: character_index,
                    first_instance: instance,
                    instance_count: 1,
                }),
            }
        }
    }

    fn create_view(&self, device: &wgpu::Device, size_px: [u32; 2]) -> ViewResources {
        let extent = wgpu::Extent3d {
            width: size_px[0],
            height: size_px[1],
            depth_or_array_layers: 1,
        };
        let texture = |label: &str, format, samples, usage| {
            device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size: extent,
                    mip_level_count: 1,
                    sample_count: samples,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage,
                    view_formats: &[],
                })
                .create_view(&wgpu::TextureViewDescriptor::default())
        };
        let samples = self.options.msaa_samples;
        let attachment = wgpu::TextureUsages::RENDER_ATTACHMENT;
        let sampled = attachment | wgpu::TextureUsages::TEXTURE_BINDING;
        let offscreen = matches!(self.output, Output::Offscreen { .. }).then(|| {
            let color = texture("stage image", STAGE_COLOR_FORMAT, 1, sampled);
            let composite_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("stage composite"),
                layout: &self.layouts.composite,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: wgpu::BindingResource::TextureView(&color),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::Sampler(&self.image_sampler),
                    },
                ],
            });
            OffscreenTarget {
                msaa_color: (samples > 1)
                    .then(|| texture("stage msaa", STAGE_COLOR_FORMAT, samples, attachment)),
                depth: texture("stage depth", DEPTH_FORMAT, samples, attachment),
                color,
                composite_group,
            }
        });
        // Shadow texels follow the view size: small previews get small maps.
        let shadow_size = size_px[0]
            .max(size_px[1])
            .next_power_of_two()
            .clamp(256, MAX_SHADOW_MAP_PX);
        let shadow_map = device
            .create_texture(&wgpu::TextureDescriptor {
                label: Some("stage shadow map"),
                size: wgpu::Extent3d {
                    width: shadow_size,
                    height: shadow_size,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: DEPTH_FORMAT,
                usage: sampled,
                view_formats: &[],
            })
            .create_view(&wgpu::TextureViewDescriptor::default());

        let uniform = |label: &str| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: size_of::<FrameUniform>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let frame = uniform("stage frame");
        let mirror_frame = uniform("stage mirror frame");
        let frame_group_for = |buffer: &wgpu::Buffer| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("stage frame"),
                layout: &self.layouts.frame,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: buffer.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::TextureView(&shadow_map),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: wgpu::BindingResource::Sampler(&self.shadow_sampler),
                    },
                ],
            })
        };
        let frame_group = frame_group_for(&frame);
        let mirror_frame_group = frame_group_for(&mirror_frame);
        let shadow_frame_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("stage shadow frame"),
            layout: &self.layouts.frame_shadow,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: frame.as_entire_binding(),
            }],
        });
        ViewResources {
            size_px,
            frame,
            mirror_frame,
            frame_group,
            mirror_frame_group,
            shadow_frame_group,
            shadow_map,
            dancers: DancerBuffers::new(device, &self.layouts.dancers, 256, 8),
            offscreen,
            preset: StagePreset::default(),
            mirror_box_px: None,
            batches: Vec::new(),
            last_frame: 0,
        }
    }
}

impl DancerBuffers {
    fn new(
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        matrix_capacity: usize,
        instance_capacity: usize,
    ) -> Self {
        let storage = |label: &str, size: usize| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: size as u64,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let matrices = storage(
            "stage skinning matrices",
            matrix_capacity * size_of::<Mat4>(),
        );
        let instances = storage(
            "stage dancers",
            instance_capacity * size_of::<DancerInstance>(),
        );
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("stage dancers"),
            layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: matrices.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: instances.as_entire_binding(),
                },
            ],
        });
        Self {
            matrices,
            matrix_capacity,
            instances,
            instance_capacity,
            group,
        }
    }

    /// Writes this frame's data, growing the buffers (and rebuilding the bind group) if needed.
    fn upload(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        layout: &wgpu::BindGroupLayout,
        matrices: &[Mat4],
        instances: &[DancerInstance],
    ) {
        if matrices.len() > self.matrix_capacity || instances.len() > self.instance_capacity {
            *self = Self::new(
                device,
                layout,
                matrices.len().next_power_of_two().max(self.matrix_capacity),
                instances
                    .len()
                    .next_power_of_two()
                    .max(self.instance_capacity),
            );
        }
        if !matrices.is_empty() {
            queue.write_buffer(&self.matrices, 0, bytemuck::cast_slice(matrices));
            queue.write_buffer(&self.instances, 0, bytemuck::cast_slice(instances));
        }
    }
}

fn upload_mesh(
    device: &wgpu::Device,
    label: &str,
    vertices: &[SceneryVertex],
    indices: &[u32],
) -> GpuMesh {
    GpuMesh {
        vertices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: bytemuck::cast_slice(vertices),
            usage: wgpu::BufferUsages::VERTEX,
        }),
        indices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: bytemuck::cast_slice(indices),
            usage: wgpu::BufferUsages::INDEX,
        }),
        index_count: indices.len() as u32,
    }
}

fn upload_scenery(device: &wgpu::Device, scenery: Scenery) -> GpuScenery {
    let opaque = upload_mesh(
        device,
        "stage set",
        &scenery.opaque.vertices,
        &scenery.opaque.indices,
    );
    let glass = (!scenery.glass.indices.is_empty()).then(|| {
        upload_mesh(
            device,
            "stage mirror glass",
            &scenery.glass.vertices,
            &scenery.glass.indices,
        )
    });
    GpuScenery {
        look: scenery.look,
        opaque,
        glass,
        glass_corners_m: scenery
            .glass
            .vertices
            .iter()
            .map(|v| Vec3::from_array(v.position))
            .collect(),
    }
}

/// The floor, then the set behind it.
fn draw_set(
    pass: &mut wgpu::RenderPass<'_>,
    pipelines: &Pipelines,
    scenery: &GpuScenery,
    winding: Winding,
) {
    let [cells_x, cells_z] = floor_cells(&scenery.look);
    pass.set_pipeline(pipelines.floor.get(winding));
    pass.draw(0..6 * cells_x * cells_z, 0..1);
    pass.set_pipeline(pipelines.scenery.get(winding));
    draw_mesh(pass, &scenery.opaque, 0..1);
}

/// The pixel box (x, y, width, height) of a viewport `size_px` covering `points_m` as seen
/// through `clip_from_world`; the whole viewport if a point is behind the eye, `None` if the box
/// is empty or off screen.
fn screen_box_px(points_m: &[Vec3], clip_from_world: Mat4, size_px: [u32; 2]) -> Option<[u32; 4]> {
    let (mut min, mut max) = (
        glam::Vec2::splat(f32::INFINITY),
        glam::Vec2::splat(f32::NEG_INFINITY),
    );
    for &point in points_m {
        let clip = clip_from_world * point.extend(1.0);
        if clip.w <= 1e-4 {
            return Some([0, 0, size_px[0], size_px[1]]);
        }
        let ndc = glam::Vec2::new(clip.x, clip.y) / clip.w;
        min = min.min(ndc);
        max = max.max(ndc);
    }
    // NDC y points up, pixel rows down; one pixel of margin for rasterisation rounding.
    let size = glam::Vec2::new(size_px[0] as f32, size_px[1] as f32);
    let to_px =
        |x: f32, y: f32| glam::Vec2::new((x * 0.5 + 0.5) * size.x, (0.5 - y * 0.5) * size.y);
    let top_left = (to_px(min.x, max.y) - 1.0).max(glam::Vec2::ZERO).floor();
    let bottom_right = (to_px(max.x, min.y) + 1.0).min(size).ceil();
    let extent = bottom_right - top_left;
    (extent.x >= 1.0 && extent.y >= 1.0).then_some([
        top_left.x as u32,
        top_left.y as u32,
        extent.x as u32,
        extent.y as u32,
    ])
}

/// The part of `view_box` (x, y, width, height in view pixels; the view starts at `origin_px` in
/// the target) inside `clip` (target pixels); zero-sized if they don't meet.
fn intersect_px(view_box: [u32; 4], origin_px: [i32; 2], clip: [u32; 4]) -> [u32; 4] {
    let [x, y, w, h] = view_box.map(i64::from);
    let (x, y) = (x + i64::from(origin_px[0]), y + i64::from(origin_px[1]));
    let [cx, cy, cw, ch] = clip.map(i64::from);
    // Even an empty overlap stays inside the clip (wgpu refuses scissors outside the target).
    let (x0, y0) = (x.clamp(cx, cx + cw), y.clamp(cy, cy + ch));
    let (x1, y1) = ((x + w).min(cx + cw).max(x0), (y + h).min(cy + ch).max(y0));
    [x0, y0, x1 - x0, y1 - y0].map(|v| v as u32)
}

/// Lighting cells of the floor along x and z.
fn floor_cells(look: &Look) -> [u32; 2] {
    let [min_x, min_z, max_x, max_z] = look.floor_rect_m;
    [max_x - min_x, max_z - min_z]
        .map(|extent_m| (extent_m / FLOOR_CELL_M).ceil().clamp(1.0, 512.0) as u32)
}

fn draw_mesh(pass: &mut wgpu::RenderPass<'_>, mesh: &GpuMesh, instances: std::ops::Range<u32>) {
    pass.set_vertex_buffer(0, mesh.vertices.slice(..));
    pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
    pass.draw_indexed(0..mesh.index_count, 0, instances);
}

fn draw_dancers(
    pass: &mut wgpu::RenderPass<'_>,
    characters: &[GpuCharacter],
    batches: &[DrawBatch],
) {
    for batch in batches {
        let character = &characters[batch.character];
        pass.set_vertex_buffer(0, character.vertices.slice(..));
        pass.set_index_buffer(character.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(
            0..character.index_count,
            0,
            batch.first_instance..batch.first_instance + batch.instance_count,
        );
    }
}

/// The sun's orthographic `clip_from_world`, fitted around the dancers' joints (they are the only
/// shadow casters) so the map's texels are spent where shadows are.
fn sun_clip_from_world(look: &Look, joints_m: &[Vec3]) -> Mat4 {
    let (lo, hi) = if joints_m.is_empty() {
        (Vec3::splat(-1.0), Vec3::splat(1.0))
    } else {
        joints_m
            .iter()
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &p| {
                (lo.min(p), hi.max(p))
            })
    };
    let centre = 0.5 * (lo + hi);
    // Joints sit inside the body: pad by a limb's thickness and a hand's reach.
    let radius_m = 0.5 * lo.distance(hi) + 0.6;
    let sun = look.sun_direction;
    let up = if sun.y.abs() > 0.99 { Vec3::Z } else { Vec3::Y };
    let distance_m = 60.0;
    let light_from_world =
        glam::camera::rh::view::look_at_mat4(centre + sun * distance_m, centre, up);
    let clip_from_light = glam::camera::rh::proj::directx::orthographic(
        -radius_m,
        radius_m,
        -radius_m,
        radius_m,
        distance_m - radius_m - 1.0,
        // Far enough to reach receivers (the floor) well below and behind the dancers.
        distance_m + radius_m + 40.0,
    );
    clip_from_light * light_from_world
}

/// What a view's frame uniform is made of.
struct FrameInputs<'a> {
    camera: &'a OrbitCamera,
    aspect: f32,
    look: &'a Look,
    grid: FloorGrid,
    light_clip_from_world: Mat4,
    encoding: Encoding,
}

/// Whether the scene first resets depth inside its viewport (in egui's shared pass).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum DepthReset {
    Yes,
    No,
}

impl FrameInputs<'_> {
    /// The frame uniform; `mirror_z_m` reflects the camera through the plane z = value.
    fn uniform(&self, mirror_z_m: Option<f32>) -> FrameUniform {
        let Self {
            camera,
            aspect,
            look,
            grid,
            light_clip_from_world,
            encoding,
        } = self;
        let reflection = mirror_z_m.map_or(Mat4::IDENTITY, |z| {
            Mat4::from_translation(Vec3::new(0.0, 0.0, 2.0 * z))
                * Mat4::from_scale(Vec3::new(1.0, 1.0, -1.0))
        });
        let clip_from_world = camera.clip_from_world(*aspect) * reflection;
        // Seen in the mirror, objects are viewed from the reflected eye (highlights, fog).
        let eye = reflection.transform_point3(camera.eye_m());
        let mut spots = [SpotLight::default(); MAX_SPOT_LIGHTS];
        let spot_count = look.spots.len().min(MAX_SPOT_LIGHTS);
        spots[..spot_count].copy_from_slice(&look.spots[..spot_count]);
        let [cells_x, cells_z] = floor_cells(look);
        let grid_opacity = match grid {
            FloorGrid::Shown => look.grid_opacity,
            FloorGrid::Hidden => 0.0,
        };
        let encode_in_shader = match encoding {
            Encoding::Hardware => 0.0,
            Encoding::Shader => 1.0,
        };
        FrameUniform {
            clip_from_world: clip_from_world.to_cols_array_2d(),
            world_from_clip: clip_from_world.inverse().to_cols_array_2d(),
            light_clip_from_world: light_clip_from_world.to_cols_array_2d(),
            eye_world: eye.extend(1.0).to_array(),
            sun_direction: look.sun_direction.extend(look.shadow_strength).to_array(),
            sun_color: look.sun_rgb.extend(look.exposure).to_array(),
            sky_color: look.sky_rgb.extend(0.0).to_array(),
            ground_color: look.ground_rgb.extend(0.0).to_array(),
            horizon_color: look.horizon_rgb.extend(look.fog_per_m).to_array(),
            floor_a: look
                .floor_a
                .extend(look.floor_pattern as u32 as f32)
                .to_array(),
            floor_b: look.floor_b.extend(look.board_width_m).to_array(),
            floor_rect: look.floor_rect_m,
            grid: [
                look.grid_spacing_m,
                grid_opacity,
                look.floor_gloss,
                spot_count as f32,
            ],
            params: [
                look.sun_disc,
                encode_in_shader,
                cells_x as f32,
                cells_z as f32,
            ],
            spots,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mirror_box_covers_the_glass_on_screen_and_stays_inside_the_clip() {
        let camera = OrbitCamera::default();
        let size_px = [800, 500];
        let clip_from_world = camera.clip_from_world(1.6);
        // A glass pane on the back wall: on screen, narrower and lower than the whole view.
        let glass = [
            Vec3::new(-2.0, 0.2, -5.0),
            Vec3::new(2.0, 0.2, -5.0),
            Vec3::new(2.0, 2.5, -5.0),
            Vec3::new(-2.0, 2.5, -5.0),
        ];
        let [x, y, w, h] = screen_box_px(&glass, clip_from_world, size_px).unwrap();
        assert!(
            x > 0 && y > 0 && x + w < 800 && y + h < 500,
            "{x} {y} {w} {h}"
        );
        // Behind the camera: off screen.
        let behind = glass.map(|p| Vec3::new(p.x, p.y, 30.0));
        assert_eq!(
            screen_box_px(&behind, clip_from_world, size_px),
            Some([0, 0, 800, 500])
        );
        let beside = glass.map(|p| p + Vec3::new(40.0, 0.0, 0.0));
        assert_eq!(screen_box_px(&beside, clip_from_world, size_px), None);
        // A view partly left of the target, clipped by egui's scissor.
        assert_eq!(
            intersect_px([0, 0, 100, 50], [-40, 10], [0, 0, 1280, 800]),
            [0, 10, 60, 50]
        );
        assert_eq!(
            intersect_px([0, 0, 100, 50], [500, 500], [0, 0, 100, 100]),
            [100, 100, 0, 0]
        );
    }
}
