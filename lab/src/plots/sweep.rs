//! The sweep's figure: missed crossings (top) and the true `min h` (bottom) against the
//! intruder samples' latency, for the paper's law and the robust law at each control period,
//! with the fleet's largest tolerable latency `τ_max` (R15) of each period marked. Where the
//! robust law is refused (over budget) it has no point.

use std::path::Path;

use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::{padded, DrawResult};
use crate::sweep::{SweepReport, SweepRow};
use judge::report::control::LawName;

const TITLE_STYLE: (&str, u32) = ("sans-serif", 24);
const LABEL_STYLE: (&str, u32) = ("sans-serif", 16);
const AXIS_STYLE: (&str, u32) = ("sans-serif", 18);
/// Room on the right for the legend, px.
const LEGEND_WIDTH: u32 = 250;

/// Reds for the paper's law and blues for the robust one, darker for longer periods.
fn law_colour(law: LawName, period_index: usize) -> RGBColor {
    const NOMINAL: [RGBColor; 3] = [RGBColor(214, 39, 40), RGBColor(255, 127, 14), RGBColor(140, 86, 75)];
    const ROBUST: [RGBColor; 3] = [RGBColor(31, 119, 180), RGBColor(23, 190, 207), RGBColor(44, 160, 44)];
    match law {
        LawName::Nominal => NOMINAL[period_index % NOMINAL.len()],
        LawName::Robust => ROBUST[period_index % ROBUST.len()],
    }
}

fn ms(seconds: f64) -> f64 {
    seconds * 1e3
}

/// The rows of one law at one period that were run, in latency order.
fn series(report: &SweepReport, law: LawName, period: f64) -> Vec<&SweepRow> {
    let mut rows: Vec<&SweepRow> =
        report.rows.iter().filter(|r| r.law == law && r.period == period && r.refused.is_none()).collect();
    rows.sort_by(|a, b| a.latency.total_cmp(&b.latency));
    rows
}

type Panel<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;

pub(super) fn draw(path: &Path, report: &SweepReport) -> DrawResult {
    let root = SVGBackend::new(path, (1200, 900)).into_drawing_area();
    root.fill(&WHITE)?;
    let title = match &report.scenario {
        Some(name) => format!("{name}: {} intruder, the paper's law and the robust law", report.motion),
        None => format!("{} intruder: the paper's law and the robust law", report.motion),
    };
    let root = root.titled(&title, TITLE_STYLE)?;
    let (top, bottom) = root.split_vertically(430);
    let latency_max = report.rows.iter().map(|r| ms(r.latency)).fold(0.0f64, f64::max).max(1e-3);
    let missed = report.rows.iter().map(|r| r.missed as f64).fold(1.0f64, f64::max);
    draw_panel(&top, report, "missed crossings", 0.0..missed * 1.08, latency_max, |r| Some(r.missed as f64))?;
    let (lo, hi) = report
        .rows
        .iter()
        .filter_map(|r| r.min_h)
        .map(ms)
        .fold((0.0f64, 0.0f64), |(lo, hi), h| (lo.min(h), hi.max(h)));
    draw_panel(&bottom, report, "true min h (ms)", padded(lo, hi, 0.05), latency_max, |r| r.min_h.map(ms))?;
    draw_legend(&root, report)?;
    root.present()
}

fn draw_panel(
    panel: &Panel,
    report: &SweepReport,
    y_desc: &str,
    y_range: std::ops::Range<f64>,
    latency_max: f64,
    value: impl Fn(&SweepRow) -> Option<f64>,
) -> DrawResult {
    let mut chart = ChartBuilder::on(panel)
        .margin(15)
        .margin_right(LEGEND_WIDTH)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(padded(0.0, latency_max, 0.02), y_range.clone())?;
    chart
        .configure_mesh()
        .x_desc("intruder sample latency (ms)")
        .y_desc(y_desc)
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .label_style(LABEL_STYLE)
        .axis_desc_style(AXIS_STYLE)
        .max_light_lines(1)
        .light_line_style(RGBColor(240, 240, 240))
        .draw()?;
    let zero = [(0.0, 0.0), (latency_max, 0.0)];
    chart.draw_series(LineSeries::new(zero, BLACK.stroke_width(1)))?;
    for (j, t) in report.tolerances.iter().enumerate() {
        if let Some(tau) = t.max_latency.filter(|tau| *tau >= 0.0) {
            let x = ms(tau);
            let line = [(x, y_range.start), (x, y_range.end)];
            let style = law_colour(LawName::Robust, j).stroke_width(1);
            chart.draw_series(DashedLineSeries::new(line, 6, 4, style))?;
        }
    }
    for (j, t) in report.tolerances.iter().enumerate() {
        for law in [LawName::Nominal, LawName::Robust] {
            let colour = law_colour(law, j);
            let points: Vec<(f64, f64)> = series(report, law, t.period)
                .iter()
                .filter_map(|r| Some((ms(r.latency), value(r)?)))
                .collect();
            // Later periods dashed and with smaller marks, so that equal curves stay visible.
            if j == 0 {
                chart.draw_series(LineSeries::new(points.clone(), colour.stroke_width(2)))?;
            } else {
                chart.draw_series(DashedLineSeries::new(points.clone(), 8, 5, colour.stroke_width(2)))?;
            }
            let radius = 5u32.saturating_sub(u32::try_from(j).unwrap_or(u32::MAX)).max(2);
            chart.draw_series(points.iter().map(|&p| Circle::new(p, radius, colour.filled())))?;
        }
    }
    Ok(())
}

/// Beside the panels: one entry per law and period, and the `τ_max` markers.
fn draw_legend(root: &Panel, report: &SweepReport) -> DrawResult {
    let x = i32::try_from(root.dim_in_pixel().0 - LEGEND_WIDTH + 20).unwrap_or(0);
    let text = |label: String, y: i32| Text::new(label, (x + 32, y - 8), LABEL_STYLE);
    let mut y = 60;
    for (j, t) in report.tolerances.iter().enumerate() {
        let period = format!("{:.3} ms", ms(t.period));
        for (law, name) in [(LawName::Nominal, "paper's law"), (LawName::Robust, "robust law")] {
            let style = law_colour(law, j).stroke_width(3);
            if j == 0 {
                root.draw(&PathElement::new([(x, y), (x + 25, y)], style))?;
            } else {
                root.draw(&DashedPathElement::new([(x, y), (x + 25, y)], 8, 5, style))?;
            }
            root.draw(&Circle::new((x + 12, y), 4, law_colour(law, j).filled()))?;
            root.draw(&text(format!("{name}, Δt = {period}"), y))?;
            y += 26;
        }
        if let Some(tau) = t.max_latency {
            let style = law_colour(LawName::Robust, j).stroke_width(1);
            root.draw(&DashedPathElement::new([(x, y), (x + 25, y)], 6, 4, style))?;
            root.draw(&text(format!("τ_max = {:.3} ms", ms(tau)), y))?;
            y += 26;
        }
        y += 14;
    }
    root.draw(&text("beyond τ_max the robust".to_string(), y))?;
    root.draw(&text("law is refused: no point".to_string(), y + 20))?;
    Ok(())
}
