//! PNG plots of a tracker's error over time, written next to the harness's report.

use std::path::Path;

use choreo_core::capture::eval::{REPORTED, VariantRun};
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};

/// The font plots are labelled in: egui's own, so nothing is needed from the system.
const FONT: &str = "sans-serif";

/// Error over time of the reported joints (each side of wrists and ankles its own line), with
/// the 10 cm line the paper's table counts within.
pub fn error_plot(path: &Path, clip: &str, run: &VariantRun) -> anyhow::Result<()> {
    // Registering again is harmless; the font is needed once per process.
    register_font(FONT, FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT)
        .map_err(|_invalid| anyhow::anyhow!("egui's bundled font is not a font ab_glyph reads"))?;
    let root = BitMapBackend::new(path, (1000, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let (start_s, end_s) = match (run.errors.first(), run.errors.last()) {
        (Some(first), Some(last)) if last.0 > first.0 => (first.0, last.0),
        _ => (0.0, 1.0),
    };
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("{clip}: {} — joint error over time", run.variant.label()),
            (FONT, 20),
        )
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(52)
        .build_cartesian_2d(start_s..end_s, 0.0..40.0)?;
    chart
        .configure_mesh()
        .x_desc("take time (s)")
        .y_desc("error (cm)")
        .label_style((FONT, 14))
        .draw()?;
    let palette = [
        RGBColor(31, 119, 180),
        RGBColor(174, 199, 232),
        RGBColor(214, 39, 40),
        RGBColor(255, 152, 150),
        RGBColor(44, 160, 44),
    ];
    let mut colour = palette.iter().cycle();
    for (label, joints) in REPORTED {
        for joint in joints {
            let c = *colour.next().unwrap_or(&BLACK);
            let points = run
                .errors
                .iter()
                .filter(|(_, e)| e[joint.index()].is_finite())
                .map(|(t, e)| (*t, f64::from(e[joint.index()]).min(0.4) * 100.0));
            chart
                .draw_series(LineSeries::new(points, c.stroke_width(2)))?
                .label(format!("{label}: {}", joint.name()))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                });
        }
    }
    chart.draw_series(LineSeries::new(
        [(start_s, 10.0), (end_s, 10.0)],
        BLACK.mix(0.5).stroke_width(1),
    ))?;
    chart
        .configure_series_labels()
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK.mix(0.3))
        .draw()?;
    root.present()?;
    Ok(())
}
