//! The frames of the window's panels, and the colour the window is cleared to: the panel colour
//! itself, so the panels paint only their margins and contents over it. A panel's fill is a
//! blended full-area quad; on a software rasteriser (llvmpipe under Xvfb or a VM) one covering
//! the 1280×800 window costs about 28 ms, and the app's central panel with a tab's side and
//! central panels inside it had painted the window twice over in one colour.

/// The window's clear colour (`eframe::App::clear_color`): the panels' fill.
pub fn clear_color(visuals: &egui::Visuals) -> [f32; 4] {
    visuals.panel_fill.to_normalized_gamma_f32()
}

/// A top, bottom or side panel's frame: egui's, without the fill the clear colour already is.
pub fn side_panel_frame(style: &egui::Style) -> egui::Frame {
    egui::Frame::side_top_panel(style).fill(egui::Color32::TRANSPARENT)
}

/// A central panel's frame: egui's, without the fill the clear colour already is.
pub fn central_panel_frame(style: &egui::Style) -> egui::Frame {
    egui::Frame::central_panel(style).fill(egui::Color32::TRANSPARENT)
}

/// Runs `add_contents` in a `Ui` that knows its background is the panel colour though no frame
/// paints it: egui's scroll areas fade their edges to the blend of the fills of the frames
/// around them (`UiStack::bg_color`), which would otherwise be transparent.
pub fn over_clear_color_ui<R>(
    ui: &mut egui::Ui,
    add_contents: impl FnOnce(&mut egui::Ui) -> R,
) -> R {
    let backdrop = egui::Frame::NONE.fill(ui.visuals().panel_fill);
    let builder =
        egui::UiBuilder::new().ui_stack_info(egui::UiStackInfo::default().with_frame(backdrop));
    ui.scope_builder(builder, add_contents).inner
}
