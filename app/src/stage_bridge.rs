//! The one place where egui meets the stage: an `egui_wgpu` paint callback around
//! [`StageRenderer`], the view state a panel keeps, and `stage_ui`, which lays the stage out,
//! turns drags, wheel and pinch into camera moves and adds the callback.

use egui_wgpu::{CallbackResources, CallbackTrait, ScreenDescriptor};

use choreo_stage::{
    CharacterId, DancerPose, EguiPass, FloorGrid, Markers, OrbitCamera, StageOptions, StagePreset,
    StageRenderer, StageScene, ViewId,
};

/// Radians of orbit per point of drag.
const ORBIT_RAD_PER_POINT: f32 = 0.008;
/// Zoom factor per point of scroll.
const ZOOM_PER_SCROLL_POINT: f32 = 0.0025;

/// What one stage panel remembers between frames (persistable).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StageView {
    pub camera: OrbitCamera,
    pub preset: StagePreset,
    pub grid: FloorGrid,
}

/// Depth-buffer bits that let the stage draw straight into egui's pass.
pub const STAGE_DEPTH_BUFFER_BITS: u8 = 32;

/// Gives eframe's window the depth buffer the stage draws into directly: the fast path (no
/// offscreen image, no copy). Without it the stage still works, rendered offscreen.
pub fn configure_native_options(options: &mut eframe::NativeOptions) {
    options.depth_buffer = STAGE_DEPTH_BUFFER_BITS;
}

/// The egui pass eframe renders with `options` (pass the same options the window was opened
/// with).
pub fn egui_pass(
    render_state: &egui_wgpu::RenderState,
    options: &eframe::NativeOptions,
) -> EguiPass {
    EguiPass {
        color_format: render_state.target_format,
        depth_format: egui_wgpu::depth_format_from_bits(
            options.depth_buffer,
            options.stencil_buffer,
        ),
        msaa_samples: u32::from(options.multisampling.max(1)),
    }
}

/// Creates the stage renderer for `pass` and stores it in egui's callback resources; call once
/// from the app's constructor with `eframe::CreationContext::wgpu_render_state`.
pub fn register_stage(render_state: &egui_wgpu::RenderState, pass: EguiPass) -> anyhow::Result<()> {
    let renderer =
        StageRenderer::for_egui_pass(&render_state.device, pass, StageOptions::default())?;
    render_state
        .renderer
        .write()
        .callback_resources
        .insert(renderer);
    Ok(())
}

/// Uploads a character to the registered stage; `None` if [`register_stage`] wasn't called.
pub fn add_character(
    render_state: &egui_wgpu::RenderState,
    character: choreo_core::character::SkinnedCharacter,
) -> Option<CharacterId> {
    let mut renderer = render_state.renderer.write();
    let stage = renderer.callback_resources.get_mut::<StageRenderer>()?;
    Some(stage.add_character(&render_state.device, character))
}

/// The stage filling the available space; see [`stage_sized_ui`].
pub fn stage_ui(
    ui: &mut egui::Ui,
    view: &mut StageView,
    dancers: Vec<DancerPose>,
) -> egui::Response {
    let size = ui.available_size();
    stage_sized_ui(ui, view, dancers, Markers::default(), size)
}

/// The stage in a `size` (points) rectangle showing `dancers`. Drag to orbit; right- or
/// middle-drag, or Shift+drag, to pan; scroll or pinch to zoom; double-click to reset the camera.
pub fn stage_sized_ui(
    ui: &mut egui::Ui,
    view: &mut StageView,
    dancers: Vec<DancerPose>,
    markers: Markers,
    size: egui::Vec2,
) -> egui::Response {
    let (rect, response) = ui.allocate_exact_size(size, egui::Sense::click_and_drag());
    let shift = ui.input(|i| i.modifiers.shift);
    let delta = response.drag_delta();
    if response.dragged_by(egui::PointerButton::Primary) && !shift {
        view.camera.orbit(
            -delta.x * ORBIT_RAD_PER_POINT,
            delta.y * ORBIT_RAD_PER_POINT,
        );
    } else if response.dragged_by(egui::PointerButton::Secondary)
        || response.dragged_by(egui::PointerButton::Middle)
        || response.dragged_by(egui::PointerButton::Primary)
    {
        view.camera.pan(
            glam::Vec2::new(delta.x, delta.y),
            glam::Vec2::new(rect.width(), rect.height()),
        );
    }
    if response.hovered() {
        let (scroll, pinch) = ui.input(|i| (i.smooth_scroll_delta.y, i.zoom_delta()));
        view.camera
            .zoom((-scroll * ZOOM_PER_SCROLL_POINT).exp() / pinch);
    }
    if response.double_clicked() {
        view.camera = OrbitCamera::default();
    }

    let pixels_per_point = ui.ctx().pixels_per_point();
    let scene = StageScene {
        camera: view.camera,
        preset: view.preset,
        grid: view.grid,
        dancers,
        markers,
        viewport_px: [
            (rect.width() * pixels_per_point).round() as u32,
            (rect.height() * pixels_per_point).round() as u32,
        ],
    };
    ui.painter().add(egui_wgpu::Callback::new_paint_callback(
        rect,
        StageCallback {
            view: response.id.value(),
            frame_number: ui.ctx().cumulative_frame_nr(),
            scene,
        },
    ));
    response
}

/// One frame of one stage view, handed to egui's renderer.
struct StageCallback {
    view: ViewId,
    frame_number: u64,
    scene: StageScene,
}

impl CallbackTrait for StageCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen_descriptor: &ScreenDescriptor,
        egui_encoder: &mut wgpu::CommandEncoder,
        callback_resources: &mut CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        if let Some(stage) = callback_resources.get_mut::<StageRenderer>() {
            stage.prepare(
                device,
                queue,
                egui_encoder,
                self.view,
                self.frame_number,
                &self.scene,
            );
        }
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        render_pass: &mut wgpu::RenderPass<'static>,
        callback_resources: &CallbackResources,
    ) {
        if let Some(stage) = callback_resources.get::<StageRenderer>() {
            stage.paint(self.view, render_pass);
        }
    }
}
