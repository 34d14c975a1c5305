//! Bind group layouts and render pipelines of the stage, one per shader entry point and winding.

use super::gpu_types::{FrameUniform, GpuMarker, PosedVertex, SceneryVertex};
use super::shaders;

/// Colour format of the mirror's reflection image (linear shading, sRGB storage).
pub const STAGE_COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
/// Depth format of the offscreen stage and of the sun's shadow map.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// The attachments of the mirror's reflection image (single-sampled: the glass filters it).
pub(super) const REFLECTION_PASS: PassFormat = PassFormat {
    color: STAGE_COLOR_FORMAT,
    depth: DEPTH_FORMAT,
    samples: 1,
};

/// The attachments of the pass the 3D scene is drawn in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct PassFormat {
    pub color: wgpu::TextureFormat,
    pub depth: wgpu::TextureFormat,
    pub samples: u32,
}

/// The stage's bind group layouts.
pub(super) struct Layouts {
    /// Group 0 of the main passes: frame uniform, shadow map, comparison sampler.
    pub frame: wgpu::BindGroupLayout,
    /// Group 0 of the shadow pass: the frame uniform only (the shadow map is being written).
    pub frame_shadow: wgpu::BindGroupLayout,
    /// An image and its sampler: the composite's stage image, the glass's reflection.
    pub image: wgpu::BindGroupLayout,
}

/// Which way round front faces wind: reflected geometry (the reflection pass) flips it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Winding {
    Direct,
    Mirrored,
}

impl Winding {
    fn front_face(self) -> wgpu::FrontFace {
        match self {
            Self::Direct => wgpu::FrontFace::Ccw,
            Self::Mirrored => wgpu::FrontFace::Cw,
        }
    }
}

/// The pipelines of the dancers and the set, for one pass and winding.
pub(super) struct ScenePipelines {
    pub skinned: wgpu::RenderPipeline,
    pub floor: wgpu::RenderPipeline,
    pub scenery: wgpu::RenderPipeline,
}

/// The pipelines of the 3D scene, for one pass format.
pub(super) struct Pipelines {
    pub sky: wgpu::RenderPipeline,
    pub depth_reset: wgpu::RenderPipeline,
    /// The dancers and the set in the view's pass.
    pub direct: ScenePipelines,
    /// The same mirrored, into the reflection image (`REFLECTION_PASS`).
    pub reflected: ScenePipelines,
    /// The mirror glass over the reflection image.
    pub glass: wgpu::RenderPipeline,
    pub shadow: wgpu::RenderPipeline,
    /// Marker points (instanced squares) and lines.
    pub marker_points: wgpu::RenderPipeline,
    pub marker_lines: wgpu::RenderPipeline,
}

fn uniform_entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
    size: usize,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: wgpu::BufferSize::new(size as u64),
        },
        count: None,
    }
}

impl Layouts {
    pub fn new(device: &wgpu::Device) -> Self {
        let frame_size = size_of::<FrameUniform>();
        let both = wgpu::ShaderStages::VERTEX_FRAGMENT;
        let frame = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("stage frame"),
            entries: &[
                uniform_entry(0, both, frame_size),
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Depth,
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Comparison),
                    count: None,
                },
            ],
        });
        let frame_shadow = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("stage shadow frame"),
            entries: &[uniform_entry(0, wgpu::ShaderStages::VERTEX, frame_size)],
        });
        let image = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("stage image"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        Self {
            frame,
            frame_shadow,
            image,
        }
    }
}

/// What differs between the stage's pipelines.
struct PipelineSpec<'a> {
    label: &'a str,
    module: &'a wgpu::ShaderModule,
    vertex_entry: &'a str,
    fragment_entry: Option<&'a str>,
    buffers: &'a [Option<wgpu::VertexBufferLayout<'static>>],
    layouts: &'a [&'a wgpu::BindGroupLayout],
    /// `None` for depth-only passes.
    color: Option<wgpu::ColorTargetState>,
    depth: Option<wgpu::DepthStencilState>,
    cull: Option<wgpu::Face>,
    winding: Winding,
    samples: u32,
    topology: wgpu::PrimitiveTopology,
}

fn pipeline(device: &wgpu::Device, spec: &PipelineSpec<'_>) -> wgpu::RenderPipeline {
    let layouts: Vec<Option<&wgpu::BindGroupLayout>> =
        spec.layouts.iter().map(|l| Some(*l)).collect();
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(spec.label),
        bind_group_layouts: &layouts,
        immediate_size: 0,
    });
    let targets = [spec.color.clone()];
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(spec.label),
        layout: Some(&layout),
        vertex: wgpu::VertexState {
            module: spec.module,
            entry_point: Some(spec.vertex_entry),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            buffers: spec.buffers,
        },
        primitive: wgpu::PrimitiveState {
            topology: spec.topology,
            cull_mode: spec.cull,
            front_face: spec.winding.front_face(),
            ..wgpu::PrimitiveState::default()
        },
        depth_stencil: spec.depth.clone(),
        multisample: wgpu::MultisampleState {
            count: spec.samples,
            ..wgpu::MultisampleState::default()
        },
        fragment: spec.fragment_entry.map(|entry| wgpu::FragmentState {
            module: spec.module,
            entry_point: Some(entry),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            targets: if spec.color.is_some() { &targets } else { &[] },
        }),
        multiview_mask: None,
        cache: None,
    })
}

fn depth_state(
    format: wgpu::TextureFormat,
    write: bool,
    compare: wgpu::CompareFunction,
) -> wgpu::DepthStencilState {
    wgpu::DepthStencilState {
        format,
        depth_write_enabled: Some(write),
        depth_compare: Some(compare),
        stencil: wgpu::StencilState::default(),
        bias: wgpu::DepthBiasState::default(),
    }
}

impl Pipelines {
    /// The scene's pipelines for a pass with these attachments.
    pub fn new(device: &wgpu::Device, layouts: &Layouts, pass: PassFormat) -> anyhow::Result<Self> {
        let sky_module = shaders::module(device, "sky.wgsl")?;
        let floor_module = shaders::module(device, "floor.wgsl")?;
        let scenery_module = shaders::module(device, "scenery.wgsl")?;
        let skinned_module = shaders::module(device, "skinned.wgsl")?;

        let target = |blend, write_mask| {
            Some(wgpu::ColorTargetState {
                format: pass.color,
                blend,
                write_mask,
            })
        };
        let opaque = target(None, wgpu::ColorWrites::ALL);
        let frame = [&layouts.frame];
        let scenery_buffers = [Some(SceneryVertex::LAYOUT)];
        let skinned_buffers = [Some(PosedVertex::LAYOUT)];
        let base = |label, module, vertex_entry, fragment_entry| PipelineSpec {
            label,
            module,
            vertex_entry,
            fragment_entry: Some(fragment_entry),
            buffers: &[],
            layouts: &frame,
            color: opaque.clone(),
            depth: Some(depth_state(pass.depth, true, wgpu::CompareFunction::Less)),
            cull: Some(wgpu::Face::Back),
            winding: Winding::Direct,
            samples: pass.samples,
            topology: wgpu::PrimitiveTopology::TriangleList,
        };
        // A main-pass pipeline's reflected twin: mirrored, into the reflection image, with
        // `fragment_entry`.
        let reflected_twin = |spec: PipelineSpec<'_>, fragment_entry| {
            pipeline(
                device,
                &PipelineSpec {
                    fragment_entry: Some(fragment_entry),
                    color: Some(wgpu::ColorTargetState {
                        format: REFLECTION_PASS.color,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    }),
                    depth: Some(depth_state(
                        REFLECTION_PASS.depth,
                        true,
                        wgpu::CompareFunction::Less,
                    )),
                    winding: Winding::Mirrored,
                    samples: REFLECTION_PASS.samples,
                    ..spec
                },
            )
        };

        // Drawn last at the far plane: only pixels nothing else covered run it.
        let sky = pipeline(
            device,
            &PipelineSpec {
                depth: Some(depth_state(
                    pass.depth,
                    false,
                    wgpu::CompareFunction::LessEqual,
                )),
                cull: None,
                ..base("stage sky", &sky_module, "vs_main", "fs_main")
            },
        );
        let depth_reset = pipeline(
            device,
            &PipelineSpec {
                color: target(None, wgpu::ColorWrites::empty()),
                depth: Some(depth_state(pass.depth, true, wgpu::CompareFunction::Always)),
                cull: None,
                ..base(
                    "stage depth reset",
                    &sky_module,
                    "vs_main",
                    "fs_depth_reset",
                )
            },
        );
        let floor = base("stage floor", &floor_module, "vs_main", "fs_main");
        let scenery = PipelineSpec {
            buffers: &scenery_buffers,
            ..base("stage scenery", &scenery_module, "vs_main", "fs_main")
        };
        let skinned = PipelineSpec {
            buffers: &skinned_buffers,
            ..base("stage dancers", &skinned_module, "vs_main", "fs_main")
        };
        let direct = ScenePipelines {
            skinned: pipeline(device, &skinned),
            floor: pipeline(device, &floor),
            scenery: pipeline(device, &scenery),
        };
        let reflected = ScenePipelines {
            skinned: reflected_twin(skinned, "fs_reflected"),
            floor: reflected_twin(floor, "fs_main"),
            scenery: reflected_twin(scenery, "fs_main"),
        };
        let glass = pipeline(
            device,
            &PipelineSpec {
                buffers: &scenery_buffers,
                layouts: &[&layouts.frame, &layouts.image],
                ..base(
                    "stage mirror glass",
                    &scenery_module,
                    "vs_glass",
                    "fs_glass",
                )
            },
        );
        let shadow = pipeline(
            device,
            &PipelineSpec {
                label: "stage dancer shadows",
                module: &skinned_module,
                vertex_entry: "vs_shadow",
                fragment_entry: None,
                buffers: &skinned_buffers,
                layouts: &[&layouts.frame_shadow],
                color: None,
                depth: Some(wgpu::DepthStencilState {
                    // Slope-scaled bias keeps lit surfaces from shadowing themselves.
                    bias: wgpu::DepthBiasState {
                        constant: 2,
                        slope_scale: 2.0,
                        clamp: 0.0,
                    },
                    ..depth_state(DEPTH_FORMAT, true, wgpu::CompareFunction::Less)
                }),
                // Back faces only: the lit side never tests against itself, and half the
                // triangles are dropped before rasterising.
                cull: Some(wgpu::Face::Front),
                winding: Winding::Direct,
                samples: 1,
                topology: wgpu::PrimitiveTopology::TriangleList,
            },
        );
        let markers_module = shaders::module(device, "markers.wgsl")?;
        let point_buffers = [Some(GpuMarker::POINT_LAYOUT)];
        let line_buffers = [Some(GpuMarker::LINE_LAYOUT)];
        let marker_points = pipeline(
            device,
            &PipelineSpec {
                buffers: &point_buffers,
                cull: None,
                ..base(
                    "stage marker points",
                    &markers_module,
                    "vs_point",
                    "fs_main",
                )
            },
        );
        let marker_lines = pipeline(
            device,
            &PipelineSpec {
                buffers: &line_buffers,
                cull: None,
                topology: wgpu::PrimitiveTopology::LineList,
                ..base("stage marker lines", &markers_module, "vs_line", "fs_main")
            },
        );
        Ok(Self {
            sky,
            depth_reset,
            direct,
            reflected,
            glass,
            shadow,
            marker_points,
            marker_lines,
        })
    }
}

/// The pipeline copying the offscreen stage image into egui's pass (which has no depth).
pub(super) fn composite_pipeline(
    device: &wgpu::Device,
    layouts: &Layouts,
    target_format: wgpu::TextureFormat,
    samples: u32,
) -> anyhow::Result<wgpu::RenderPipeline> {
    let module = shaders::module(device, "composite.wgsl")?;
    Ok(pipeline(
        device,
        &PipelineSpec {
            label: "stage composite",
            module: &module,
            vertex_entry: "vs_main",
            fragment_entry: Some("fs_main"),
            buffers: &[],
            layouts: &[&layouts.image],
            color: Some(wgpu::ColorTargetState {
                format: target_format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            }),
            depth: None,
            cull: None,
            winding: Winding::Direct,
            samples,
            topology: wgpu::PrimitiveTopology::TriangleList,
        },
    ))
}
