//! The plot under the timing editor: the composed dance's root speed and the blend weight over
//! timeline time, with the playhead.

use egui_plot::{Corner, Legend, Line, Plot, PlotPoints, VLine};

use crate::gui::workers::bake::Baked;

/// Draws the plot of `baked`, `height` points tall, with the playhead at `playhead_s`.
pub fn dance_plot_ui(ui: &mut egui::Ui, baked: &Baked, playhead_s: f32, height: f32) {
    Plot::new("blend weights")
        .height(height)
        .allow_scroll(false)
        .allow_zoom(false)
        .allow_drag(false)
        .include_y(0.0)
        .include_y(1.0)
        .y_axis_label("m/s · weight")
        .legend(Legend::default().position(Corner::RightTop))
        .show(ui, |plot_ui| {
            plot_ui.line(Line::new(
                "root speed m/s",
                PlotPoints::Borrowed(&baked.root_speed_points),
            ));
            plot_ui.line(Line::new(
                "blend weight",
                PlotPoints::Borrowed(&baked.blend_weight_points),
            ));
            plot_ui.vline(VLine::new("playhead", f64::from(playhead_s)));
        });
}
