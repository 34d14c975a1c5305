//! egui rendered offscreen through `egui_wgpu` into a texture that is read back every frame, the
//! way a window's frame costs on a software rasteriser (fill plus read-back), without a display.
//! `choreo bench stage` times frames with it; the app's stage tests read its pixels.
//!
//! A crate of its own because it needs `egui_wgpu`, which `choreo_stage` must not depend on (the
//! stage knows nothing of egui), while the bench and the tests share it, so it belongs to neither
//! the app's command line nor one test file. It is not split into a pure-wgpu target in the stage
//! plus an egui part in the app: the target, its depth buffer and the read-back exist only to host
//! egui's pass, so the halves would not be used apart.

use std::time::Instant;

use anyhow::Context as _;
use egui_wgpu::{RenderState, ScreenDescriptor};

/// Timing of one offscreen frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameTiming {
    /// CPU time of the app's side: egui's frame, tessellation, paint-callback preparation,
    /// command recording and submission (s).
    pub cpu_s: f64,
    /// Until the frame's pixels are back in CPU memory (s).
    pub total_s: f64,
    /// How soon the UI asked to be drawn again (s); +∞ when it did not ask.
    pub repaint_after_s: f64,
}

/// An egui context with a wgpu device, a target texture and a read-back buffer.
pub struct OffscreenEgui {
    render_state: RenderState,
    ctx: egui::Context,
    size_px: [u32; 2],
    target: wgpu::Texture,
    target_view: wgpu::TextureView,
    /// egui's depth buffer, if it has one.
    depth_view: Option<wgpu::TextureView>,
    depth_format: Option<wgpu::TextureFormat>,
    readback: wgpu::Buffer,
    padded_bytes_per_row: u32,
    clear_color: wgpu::Color,
    time_s: f64,
}

impl OffscreenEgui {
    /// Creates the device (the best adapter wgpu finds: a GPU where there is one, else lavapipe)
    /// and a `size_px` target; `depth_format` gives egui's pass a depth buffer (as eframe's
    /// `NativeOptions::depth_buffer` does).
    pub fn new(
        size_px: [u32; 2],
        depth_format: Option<wgpu::TextureFormat>,
    ) -> anyhow::Result<Self> {
        let mut setup = egui_wgpu::WgpuSetupCreateNew::without_display_handle();
        setup.power_preference = wgpu::PowerPreference::HighPerformance;
        let setup = egui_wgpu::WgpuSetup::CreateNew(setup);
        let instance = pollster::block_on(setup.new_instance());
        let render_state = pollster::block_on(RenderState::create(
            &egui_wgpu::WgpuConfiguration {
                wgpu_setup: setup,
                ..Default::default()
            },
            &instance,
            None,
            egui_wgpu::RendererOptions {
                depth_stencil_format: depth_format,
                ..egui_wgpu::RendererOptions::default()
            },
        ))
        .context("creating a wgpu device for offscreen rendering")?;
        let [width, height] = size_px;
        let target = render_state
            .device
            .create_texture(&wgpu::TextureDescriptor {
                label: Some("offscreen egui"),
                size: wgpu::Extent3d {
                    width,
                    height,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: render_state.target_format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
                view_formats: &[],
            });
        let target_view = target.create_view(&wgpu::TextureViewDescriptor::default());
        let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let padded_bytes_per_row = (width * 4).div_ceil(align) * align;
        let depth_view = depth_format.map(|format| {
            render_state
                .device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some("offscreen egui depth"),
                    size: target.size(),
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                    view_formats: &[],
                })
                .create_view(&wgpu::TextureViewDescriptor::default())
        });
        let readback = render_state.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("offscreen egui read-back"),
            size: u64::from(padded_bytes_per_row) * u64::from(height),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Ok(Self {
            render_state,
            ctx: egui::Context::default(),
            size_px,
            target,
            target_view,
            depth_view,
            depth_format,
            readback,
            padded_bytes_per_row,
            clear_color: wgpu::Color::BLACK,
            time_s: 0.0,
        })
    }

    /// The egui context the frames run in.
    pub fn ctx(&self) -> &egui::Context {
        &self.ctx
    }

    /// The wgpu device, queue and egui renderer (register paint-callback resources here).
    pub fn render_state(&self) -> &RenderState {
        &self.render_state
    }

    /// Clears each frame to `rgba` (gamma-encoded, in [0, 1]) instead of black, as eframe clears
    /// its window to `eframe::App::clear_color`.
    pub fn set_clear_color(&mut self, rgba: [f32; 4]) {
        let [r, g, b, a] = rgba.map(f64::from);
        self.clear_color = wgpu::Color { r, g, b, a };
    }

    /// egui's pass as configured here, for the stage.
    pub fn egui_pass(&self) -> choreo_stage::EguiPass {
        choreo_stage::EguiPass {
            color_format: self.render_state.target_format,
            depth_format: self.depth_format,
            msaa_samples: 1,
        }
    }

    /// A human-readable adapter description.
    pub fn adapter_description(&self) -> String {
        let info = self.render_state.adapter.get_info();
        format!("{} ({:?}, {:?})", info.name, info.backend, info.device_type)
    }

    /// Runs, renders and reads back one frame of `ui`, advancing egui's clock by 1/60 s.
    pub fn frame(&mut self, ui: &mut dyn FnMut(&mut egui::Ui)) -> anyhow::Result<FrameTiming> {
        self.frame_with_pixels(ui, None)
    }

    /// [`Self::frame`], also copying the frame's pixels (RGBA rows, top first) into `pixels`.
    pub fn frame_with_pixels(
        &mut self,
        ui: &mut dyn FnMut(&mut egui::Ui),
        pixels: Option<&mut Vec<u8>>,
    ) -> anyhow::Result<FrameTiming> {
        let started = Instant::now();
        let [width, height] = self.size_px;
        let raw_input = egui::RawInput {
            screen_rect: Some(egui::Rect::from_min_size(
                egui::Pos2::ZERO,
                egui::vec2(width as f32, height as f32),
            )),
            time: Some(self.time_s),
            ..egui::RawInput::default()
        };
        self.time_s += 1.0 / 60.0;
        let mut output = self.ctx.run_ui(raw_input, |ui_root| ui(ui_root));
        let repaint_after_s = output
            .viewport_output
            .get(&egui::ViewportId::ROOT)
            .map_or(f64::INFINITY, |v| v.repaint_delay.as_secs_f64());
        let jobs = self
            .ctx
            .tessellate(std::mem::take(&mut output.shapes), output.pixels_per_point);
        let screen = ScreenDescriptor {
            size_in_pixels: self.size_px,
            pixels_per_point: output.pixels_per_point,
        };
        let RenderState {
            device,
            queue,
            renderer,
            ..
        } = &self.render_state;
        let mut renderer = renderer.write();
        #[expect(
            clippy::iter_over_hash_type,
            reason = "texture uploads are independent"
        )]
        for (id, deltas) in output.textures_delta.set.drain() {
            for delta in deltas {
                renderer.update_texture(device, queue, id, &delta);
            }
        }
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("offscreen egui"),
        });
        let callback_buffers = renderer.update_buffers(device, queue, &mut encoder, &jobs, &screen);
        {
            let mut pass = encoder
                .begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("offscreen egui"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &self.target_view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(self.clear_color),
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    // As eframe does: cleared each frame, not kept.
                    depth_stencil_attachment: self.depth_view.as_ref().map(|view| {
                        wgpu::RenderPassDepthStencilAttachment {
                            view,
                            depth_ops: Some(wgpu::Operations {
                                load: wgpu::LoadOp::Clear(1.0),
                                store: wgpu::StoreOp::Discard,
                            }),
                            stencil_ops: None,
                        }
                    }),
                    ..wgpu::RenderPassDescriptor::default()
                })
                .forget_lifetime();
            renderer.render(&mut pass, &jobs, &screen);
        }
        encoder.copy_texture_to_buffer(
            self.target.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &self.readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.padded_bytes_per_row),
                    rows_per_image: None,
                },
            },
            self.target.size(),
        );
        let submission = queue.submit(callback_buffers.into_iter().chain([encoder.finish()]));
        #[expect(
            clippy::iter_over_hash_type,
            reason = "textures are freed independently"
        )]
        for id in output.textures_delta.free.drain() {
            renderer.free_texture(&id);
        }
        drop(renderer);
        let cpu_s = started.elapsed().as_secs_f64();

        let slice = self.readback.slice(..);
        slice.map_async(wgpu::MapMode::Read, |_| ());
        device
            .poll(wgpu::PollType::Wait {
                submission_index: Some(submission),
                timeout: Some(std::time::Duration::from_secs(30)),
            })
            .context("waiting for the offscreen frame")?;
        {
            let mapped = slice
                .get_mapped_range()
                .context("mapping the offscreen frame")?;
            match pixels {
                Some(out) => {
                    out.clear();
                    for row in mapped.chunks_exact(self.padded_bytes_per_row as usize) {
                        out.extend_from_slice(&row[..width as usize * 4]);
                    }
                }
                // Touch the pixels so the read-back is not optimised away.
                None => {
                    std::hint::black_box(
                        mapped
                            .iter()
                            .step_by(4096)
                            .map(|&b| u32::from(b))
                            .sum::<u32>(),
                    );
                }
            }
        }
        self.readback.unmap();
        Ok(FrameTiming {
            cpu_s,
            total_s: started.elapsed().as_secs_f64(),
            repaint_after_s,
        })
    }
}
