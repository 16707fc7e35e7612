//! Figs. 3 and 4: the barriers and the controls of every defender over time.

use std::path::Path;

use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::{colour, padded, DrawResult};
use world::trace::{DefenderTrace, Trace};

const TITLE_STYLE: (&str, u32) = ("sans-serif", 24);
const LABEL_STYLE: (&str, u32) = ("sans-serif", 16);
const AXIS_STYLE: (&str, u32) = ("sans-serif", 18);

/// The time axis of the trace.
fn time_range(trace: &Trace) -> std::ops::Range<f64> {
    let last = trace.time.last().copied().unwrap_or(0.0);
    0.0..last.max(1e-9)
}

fn points<'a>(time: &'a [f64], values: &'a [f64]) -> impl Iterator<Item = (f64, f64)> + Clone + 'a {
    time.iter().copied().zip(values.iter().copied())
}

/// Fig. 3: `h_L` solid and `h_R` dashed, one colour per defender, over a zero line.
pub(super) fn draw_barriers(path: &Path, trace: &Trace) -> DrawResult {
    let root = SVGBackend::new(path, (1200, 650)).into_drawing_area();
    root.fill(&WHITE)?;
    let all = trace.defenders.iter().flat_map(|d| d.h_l.iter().chain(&d.h_r)).copied();
    let (lo, hi) = all.fold((0.0f64, 0.0f64), |(lo, hi), h| (lo.min(h), hi.max(h)));
    let mut chart = ChartBuilder::on(&root)
        .caption("Barriers h_L and h_R of each defender (Fig. 3)", TITLE_STYLE)
        .margin(15)
        .margin_right(LEGEND_WIDTH)
        .x_label_area_size(50)
        .y_label_area_size(65)
        .build_cartesian_2d(time_range(trace), padded(lo, hi, 0.03))?;
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc("h (s)")
        .label_style(LABEL_STYLE)
        .axis_desc_style(AXIS_STYLE)
        .max_light_lines(1)
        .light_line_style(RGBColor(240, 240, 240))
        .draw()?;
    chart
        .draw_series(LineSeries::new(points(&trace.time, &vec![0.0; trace.len()]), BLACK.stroke_width(1)))?;
    for (i, d) in trace.defenders.iter().enumerate() {
        let c = colour(i);
        chart.draw_series(LineSeries::new(points(&trace.time, &d.h_l), c.stroke_width(2)))?;
        chart.draw_series(DashedLineSeries::new(points(&trace.time, &d.h_r), 5, 4, c.stroke_width(2)))?;
    }
    draw_barrier_legend(&root, trace)?;
    root.present()
}

/// Room on the right of Fig. 3 for its legend, px.
const LEGEND_WIDTH: u32 = 130;

/// The legend of Fig. 3, beside the plot so that it hides no curve: the line styles, then
/// one colour per defender.
fn draw_barrier_legend(root: &DrawingArea<SVGBackend, plotters::coord::Shift>, trace: &Trace) -> DrawResult {
    let x = i32::try_from(root.dim_in_pixel().0 - LEGEND_WIDTH + 10).unwrap_or(0);
    let text = |label: &str, y: i32| Text::new(label.to_string(), (x + 32, y - 7), LABEL_STYLE);
    root.draw(&PathElement::new([(x, 60), (x + 25, 60)], BLACK.stroke_width(2)))?;
    root.draw(&text("h_L", 60))?;
    root.draw(&DashedPathElement::new([(x, 85), (x + 25, 85)], 5, 4, BLACK.stroke_width(2)))?;
    root.draw(&text("h_R", 85))?;
    for (i, d) in trace.defenders.iter().enumerate() {
        let y = 125 + 25 * i32::try_from(i).unwrap_or(0);
        root.draw(&PathElement::new([(x, y), (x + 25, y)], colour(i).stroke_width(4)))?;
        root.draw(&text(&d.id, y))?;
    }
    Ok(())
}

/// Fig. 4: one panel per defender, `u_i(t)` with `±v_D` dashed.
pub(super) fn draw_controls(path: &Path, trace: &Trace) -> DrawResult {
    let n = trace.defenders.len().max(1);
    let cols = (n as f64).sqrt().ceil() as usize;
    let rows = n.div_ceil(cols);
    let size = (380 * cols as u32, 40 + 260 * rows as u32);
    let root = SVGBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled("Controls u_i(t) within their bounds ±v_D (Fig. 4)", TITLE_STYLE)?;
    for (i, (panel, d)) in root.split_evenly((rows, cols)).iter().zip(&trace.defenders).enumerate() {
        draw_control_panel(panel, trace, d, colour(i))?;
    }
    root.present()
}

fn draw_control_panel(
    panel: &DrawingArea<SVGBackend, plotters::coord::Shift>,
    trace: &Trace,
    d: &DefenderTrace,
    colour: RGBColor,
) -> DrawResult {
    let bound = d.max_speed;
    let mut chart = ChartBuilder::on(panel)
        .caption(format!("{} (v_D = {bound})", d.id), ("sans-serif", 20))
        .margin(8)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(time_range(trace), -1.2 * bound..1.2 * bound)?;
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc("u (m/s)")
        .x_labels(6)
        .y_labels(5)
        .label_style(("sans-serif", 14))
        .axis_desc_style(LABEL_STYLE)
        .max_light_lines(1)
        .light_line_style(RGBColor(240, 240, 240))
        .draw()?;
    for limit in [bound, -bound] {
        let line = points(&trace.time, &vec![limit; trace.len()]).collect::<Vec<_>>();
        chart.draw_series(DashedLineSeries::new(line, 6, 4, BLACK.stroke_width(1)))?;
    }
    chart.draw_series(LineSeries::new(points(&trace.time, &d.u), colour.stroke_width(2)))?;
    Ok(())
}
