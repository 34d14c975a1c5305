//! Per-view GPU resources: each on-screen stage view (a [`ViewId`](crate::ViewId)) has its own
//! frame uniforms, shadow map, dancer and marker vertices and, for an egui pass without depth, offscreen
//! target, and mirror reflection image, all sized to the view, so several stages can be drawn in
//! one frame.

use super::posing::DancerDraw;
use super::{Output, StageRenderer};
use crate::gpu_types::{FrameUniform, GpuMarker};
use crate::pipelines::{DEPTH_FORMAT, REFLECTION_PASS};
use crate::{Markers, StagePreset};

/// Largest shadow map edge, in texels (fitted around the dancers, so 512 gives about 1 cm; the
/// floor samples it per pixel, and on software rasterisers 1024 cost a tenth of the empty window).
const MAX_SHADOW_MAP_PX: u32 = 512;

/// The reflection image has a quarter of the view's pixels (half each way): seen through tinted
/// glass it needs no more, and software rasterisers pay for the mirror's set and dancers per pixel.
const REFLECTION_SCALE: u32 = 2;

/// Views not prepared for this many frames are dropped with their textures.
pub(super) const VIEW_MAX_IDLE_FRAMES: u64 = 3;

/// An offscreen colour + depth target, for an egui pass without depth.
pub(super) struct OffscreenTarget {
    /// Multisampled colour, when MSAA is on.
    pub msaa_color: Option<wgpu::TextureView>,
    pub depth: wgpu::TextureView,
    /// The (resolved) image the composite samples.
    pub color: wgpu::TextureView,
    pub composite_group: wgpu::BindGroup,
}

/// The mirror's reflection, drawn in `prepare` and sampled by the glass.
pub(super) struct ReflectionTarget {
    pub size_px: [u32; 2],
    pub color: wgpu::TextureView,
    pub depth: wgpu::TextureView,
    pub glass_group: wgpu::BindGroup,
}

impl ReflectionTarget {
    /// The reflection pass's scissor for the mirror's box in view pixels (x, y, width, height):
    /// the box scaled down, grown by a texel so the glass never filters in what lies outside.
    pub fn scissor_px(&self, mirror_box_px: [u32; 4]) -> [u32; 4] {
        let [x, y, width, height] = mirror_box_px;
        let [x0, y0] = [x, y].map(|v| (v / REFLECTION_SCALE).saturating_sub(1));
        let x1 = ((x + width).div_ceil(REFLECTION_SCALE) + 1).min(self.size_px[0]);
        let y1 = ((y + height).div_ceil(REFLECTION_SCALE) + 1).min(self.size_px[1]);
        [x0, y0, x1.saturating_sub(x0), y1.saturating_sub(y0)]
    }
}

/// One on-screen view's buffers, shadow map, optional offscreen target, and what to draw.
pub(super) struct ViewResources {
    pub size_px: [u32; 2],
    pub frame: wgpu::Buffer,
    pub mirror_frame: wgpu::Buffer,
    pub frame_group: wgpu::BindGroup,
    pub mirror_frame_group: wgpu::BindGroup,
    pub shadow_frame_group: wgpu::BindGroup,
    pub shadow_map: wgpu::TextureView,
    /// This frame's posed dancers' vertices, drawn by `dancer_draws`.
    pub dancer_vertices: VertexStream,
    pub dancer_draws: Vec<DancerDraw>,
    pub offscreen: Option<OffscreenTarget>,
    pub reflection: ReflectionTarget,
    pub preset: StagePreset,
    /// The mirror glass's box in view pixels (x, y, width, height), when the reflection is drawn
    /// (a mirror exists, the eye is in front of it and the glass is on screen).
    pub mirror_box_px: Option<[u32; 4]>,
    pub markers: MarkerBuffers,
    pub last_frame: u64,
}

/// A vertex buffer rewritten every frame, grown to the next power of two when a frame's vertices
/// outgrow it.
pub(super) struct VertexStream {
    label: &'static str,
    buffer: Option<wgpu::Buffer>,
}

impl VertexStream {
    pub fn new(label: &'static str) -> Self {
        Self {
            label,
            buffer: None,
        }
    }

    /// Writes this frame's vertices (none leaves the buffer as it was: nothing draws from it).
    pub fn write(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, bytes: &[u8]) {
        if bytes.is_empty() {
            return;
        }
        let fits = self
            .buffer
            .as_ref()
            .is_some_and(|b| b.size() >= bytes.len() as u64);
        if !fits {
            self.buffer = Some(device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(self.label),
                size: (bytes.len() as u64).next_power_of_two(),
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }));
        }
        if let Some(buffer) = &self.buffer {
            queue.write_buffer(buffer, 0, bytes);
        }
    }

    pub fn buffer(&self) -> Option<&wgpu::Buffer> {
        self.buffer.as_ref()
    }
}

/// A view's marker points and lines, in one vertex stream (points first).
pub(super) struct MarkerBuffers {
    pub vertices: VertexStream,
    pub points: u32,
    pub line_vertices: u32,
}

impl MarkerBuffers {
    pub fn empty() -> Self {
        Self {
            vertices: VertexStream::new("stage markers"),
            points: 0,
            line_vertices: 0,
        }
    }

    /// Writes this frame's markers.
    pub fn upload(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, markers: &Markers) {
        let line_vertices = markers.lines.len() & !1;
        let vertices: Vec<GpuMarker> = markers
            .points
            .iter()
            .chain(&markers.lines[..line_vertices])
            .map(GpuMarker::new)
            .collect();
        self.points = markers.points.len() as u32;
        self.line_vertices = line_vertices as u32;
        self.vertices
            .write(device, queue, bytemuck::cast_slice(&vertices));
    }
}

impl StageRenderer {
    /// A view's resources for `size_px` (physical pixels, both at least 1).
    pub(super) fn create_view(&self, device: &wgpu::Device, size_px: [u32; 2]) -> ViewResources {
        let image_group = |image: &wgpu::TextureView, sampler: &wgpu::Sampler| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("stage image"),
                layout: &self.layouts.image,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: wgpu::BindingResource::TextureView(image),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::Sampler(sampler),
                    },
                ],
            })
        };
        let texture = |label: &str, [width, height]: [u32; 2], format, samples, usage| {
            device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size: wgpu::Extent3d {
                        width,
                        height,
                        depth_or_array_layers: 1,
                    },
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
        let offscreen = match self.output {
            Output::Offscreen { color_format, .. } => Some(color_format),
            Output::Direct => None,
        }
        .map(|color_format| {
            let color = texture("stage image", size_px, color_format, 1, sampled);
            let composite_group = image_group(&color, &self.image_sampler);
            OffscreenTarget {
                msaa_color: (samples > 1)
                    .then(|| texture("stage msaa", size_px, color_format, samples, attachment)),
                depth: texture("stage depth", size_px, DEPTH_FORMAT, samples, attachment),
                color,
                composite_group,
            }
        });
        // Every view gets one (a few MB), so switching to the studio needs no new view.
        let reflection_size_px = size_px.map(|v| v.div_ceil(REFLECTION_SCALE));
        let reflection_color = texture(
            "stage reflection",
            reflection_size_px,
            REFLECTION_PASS.color,
            1,
            sampled,
        );
        let reflection = ReflectionTarget {
            size_px: reflection_size_px,
            depth: texture(
                "stage reflection depth",
                reflection_size_px,
                REFLECTION_PASS.depth,
                1,
                attachment,
            ),
            glass_group: image_group(&reflection_color, &self.reflection_sampler),
            color: reflection_color,
        };
        // Shadow texels follow the view size: small previews get small maps.
        let shadow_size = size_px[0]
            .max(size_px[1])
            .next_power_of_two()
            .clamp(256, MAX_SHADOW_MAP_PX);
        let shadow_map = texture(
            "stage shadow map",
            [shadow_size; 2],
            DEPTH_FORMAT,
            1,
            sampled,
        );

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
            dancer_vertices: VertexStream::new("stage dancers"),
            dancer_draws: Vec::new(),
            offscreen,
            reflection,
            preset: StagePreset::default(),
            mirror_box_px: None,
            markers: MarkerBuffers::empty(),
            last_frame: 0,
        }
    }
}
