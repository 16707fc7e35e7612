//! Fig. 2: the perimeter, the assignment, the detection circles and the intruder's path,
//! drawn to scale (one metre is as long across as up).

use std::path::Path;

use barrier::{Polygon, Vec2};
use planner::{Assignment, Plan};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{colour, padded, DrawResult};
use world::trace::Trace;

/// The plotting area's width in pixels; its height follows from the data's aspect.
const PLOT_WIDTH: u32 = 900;
const MARGIN: u32 = 15;
const TITLE_HEIGHT: u32 = 35;
const X_LABELS: u32 = 45;
const Y_LABELS: u32 = 55;
/// The legend's column, right of the plotting area, so that it hides none of the perimeter.
const LEGEND_WIDTH: u32 = 270;
/// The height of one legend line, in pixels.
const LEGEND_LINE: u32 = 21;
/// Half the drawn thickness of a defender's bar, m.
const BAR_HALF_WIDTH: f64 = 0.09;
/// Points per detection circle.
const CIRCLE_POINTS: usize = 180;
/// How far inside the perimeter each further layer's stretches are drawn, m: every layer
/// tiles the whole perimeter, so drawn on the side itself they would hide each other.
const LAYER_GAP: f64 = 0.3;
/// How much further out each further layer's labels are, m.
const LABEL_GAP: f64 = 0.4;

/// A detection circle: centre (a stretch's endpoint) and radius (53)/(54).
struct DetectionCircle {
    centre: Vec2,
    radius: f64,
}

fn detection_circles(a: &Assignment) -> [DetectionCircle; 2] {
    let (from_left, from_right) = a.law.detection_distances_at(&a.position);
    let segment = a.law.segment();
    [
        DetectionCircle { centre: segment.left, radius: from_left },
        DetectionCircle { centre: segment.right, radius: from_right },
    ]
}

/// The data's bounding box, padded, as x and y ranges.
fn bounds(polygon: &Polygon, plan: &Plan, trace: &Trace) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let mut points: Vec<Vec2> = polygon.vertices().to_vec();
    points.extend(&trace.intruder);
    points.extend(trace.others.iter().flatten());
    for circle in plan.assignments.iter().flat_map(detection_circles) {
        points.push(circle.centre - Vec2::repeat(circle.radius));
        points.push(circle.centre + Vec2::repeat(circle.radius));
    }
    let fold =
        |f: fn(f64, f64) -> f64, init: f64, pick: fn(&Vec2) -> f64| points.iter().map(pick).fold(init, f);
    let (x0, x1) = (fold(f64::min, f64::INFINITY, |p| p.x), fold(f64::max, f64::NEG_INFINITY, |p| p.x));
    let (y0, y1) = (fold(f64::min, f64::INFINITY, |p| p.y), fold(f64::max, f64::NEG_INFINITY, |p| p.y));
    (padded(x0, x1, 0.03), padded(y0, y1, 0.03))
}

pub(super) fn draw(path: &Path, polygon: &Polygon, plan: &Plan, trace: &Trace) -> DrawResult {
    let (x_range, y_range) = bounds(polygon, plan, trace);
    let aspect = (y_range.end - y_range.start) / (x_range.end - x_range.start);
    let plot_height = (f64::from(PLOT_WIDTH) * aspect).round() as u32;
    let entries = legend(plan, trace);
    // Tall enough for the legend of a large fleet too.
    let lines = u32::try_from(entries.len() + 1).unwrap_or(u32::MAX / LEGEND_LINE / 2);
    let height = (plot_height + X_LABELS).max(LEGEND_LINE * lines) + TITLE_HEIGHT + 2 * MARGIN;
    let size = (PLOT_WIDTH + Y_LABELS + LEGEND_WIDTH + 2 * MARGIN, height);
    let root = SVGBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE)?;
    root.draw_text(
        "Perimeter, assignment and detection distances (Fig. 2)",
        &("sans-serif", 24).into_text_style(&root),
        (i32::try_from(MARGIN + Y_LABELS).unwrap_or(0), i32::try_from(MARGIN).unwrap_or(0)),
    )?;
    let mut chart = ChartBuilder::on(&root)
        .margin(MARGIN)
        .margin_top(MARGIN + TITLE_HEIGHT)
        .margin_right(MARGIN + LEGEND_WIDTH)
        .x_label_area_size(X_LABELS)
        .y_label_area_size(Y_LABELS)
        .build_cartesian_2d(x_range, y_range)?;
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .max_light_lines(1)
        .light_line_style(RGBColor(240, 240, 240))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()?;

    let ring: Vec<(f64, f64)> =
        polygon.vertices().iter().chain(polygon.vertices().first()).map(|p| (p.x, p.y)).collect();
    chart.draw_series(LineSeries::new(ring, BLACK.stroke_width(1)))?;
    draw_intruder(&mut chart, trace)?;
    for (i, a) in plan.assignments.iter().enumerate() {
        draw_assignment(&mut chart, polygon, a, colour(i))?;
    }
    let left = i32::try_from(MARGIN + Y_LABELS + PLOT_WIDTH + MARGIN).unwrap_or(0);
    let top = i32::try_from(MARGIN + TITLE_HEIGHT).unwrap_or(0);
    draw_legend(&root, &entries, (left, top))?;
    root.present()
}

/// One line of the legend: a marker in the series' colour (a dot for an intruder, a bar for a
/// defender) and its text.
struct LegendEntry {
    label: String,
    colour: RGBColor,
    dot: bool,
}

/// The intruders, then the defenders in the plan's order (with their layer when there are
/// several).
fn legend(plan: &Plan, trace: &Trace) -> Vec<LegendEntry> {
    let intruders = 1 + trace.others.len();
    let mut entries: Vec<LegendEntry> = (0..intruders)
        .map(|k| LegendEntry {
            label: match intruders {
                1 => "intruder (start and path)".to_string(),
                _ => format!("intruder {} (start and path)", k + 1),
            },
            colour: INTRUDER_COLOURS[k % INTRUDER_COLOURS.len()],
            dot: true,
        })
        .collect();
    let layered = plan.layers > 1 || plan.partial;
    entries.extend(plan.assignments.iter().enumerate().map(|(i, a)| {
        let layer = if layered { format!(", layer {}", a.layer) } else { String::new() };
        let label =
            format!("{} (v_D {}, s {}{layer})", a.defender, a.law.defender().v_d(), a.law.defender().s());
        LegendEntry { label, colour: colour(i), dot: false }
    }));
    entries
}

/// The legend in the column right of the plot, from `(left, top)` in pixels, so that it hides
/// nothing of the perimeter.
fn draw_legend(
    root: &DrawingArea<SVGBackend, Shift>,
    entries: &[LegendEntry],
    (left, top): (i32, i32),
) -> DrawResult {
    let font = ("sans-serif", 17).into_font().color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center));
    for (k, entry) in entries.iter().enumerate() {
        let line = i32::try_from(LEGEND_LINE).unwrap_or(21);
        let y = top + line / 2 + line * i32::try_from(k).unwrap_or(i32::MAX / 64 / line);
        let fill = entry.colour.filled();
        if entry.dot {
            root.draw(&Circle::new((left + 10, y), 5, fill))?;
        } else {
            root.draw(&Rectangle::new([(left, y - 4), (left + 20, y + 4)], fill))?;
        }
        root.draw(&Text::new(entry.label.clone(), (left + 30, y), font.clone()))?;
    }
    Ok(())
}

type Chart<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

fn xy(p: &Vec2) -> (f64, f64) {
    (p.x, p.y)
}

/// The intruder's path dotted red, its start a red circle; further intruders likewise, in
/// their own colours.
fn draw_intruder(chart: &mut Chart, trace: &Trace) -> DrawResult {
    let paths = std::iter::once(&trace.intruder).chain(&trace.others);
    for (k, path) in paths.enumerate() {
        let colour = INTRUDER_COLOURS[k % INTRUDER_COLOURS.len()];
        let points: Vec<(f64, f64)> = path.iter().map(xy).collect();
        chart
            .draw_series(DottedLineSeries::new(points, 0, 5, move |c| Circle::new(c, 1, colour.filled())))?;
        if let Some(start) = path.first() {
            chart.draw_series(std::iter::once(Circle::new(xy(start), 7, colour.filled())))?;
        }
    }
    Ok(())
}

/// The intruders' colours: red for the first, as in the paper's Fig. 2.
const INTRUDER_COLOURS: [RGBColor; 4] =
    [RED, RGBColor(230, 120, 0), RGBColor(150, 0, 150), RGBColor(120, 60, 0)];

/// A defender's stretch, its guard bar at the initial position, its detection circles and
/// its label. Layer `j`'s stretch and bar are drawn `j` [`LAYER_GAP`]s inside the side,
/// and its label `j` [`LABEL_GAP`]s further out; the detection circles stay where they are.
fn draw_assignment(chart: &mut Chart, polygon: &Polygon, a: &Assignment, colour: RGBColor) -> DrawResult {
    let segment = a.law.segment();
    let l_hat = segment.unit();
    let outward = outward_normal(polygon, &a.position, &l_hat);
    let layer = a.layer as f64;
    let inside = -outward * (LAYER_GAP * layer);
    for circle in detection_circles(a) {
        let ring = (0..=CIRCLE_POINTS).map(|k| {
            let angle = std::f64::consts::TAU * k as f64 / CIRCLE_POINTS as f64;
            xy(&(circle.centre + Vec2::new(angle.cos(), angle.sin()) * circle.radius))
        });
        chart.draw_series(std::iter::once(DashedPathElement::new(
            ring,
            6,
            4,
            colour.mix(0.6).stroke_width(1),
        )))?;
    }
    let (left, right) = (segment.left + inside, segment.right + inside);
    chart.draw_series(LineSeries::new([xy(&left), xy(&right)], colour.stroke_width(3)))?;
    // Ticks across the side at the stretch's ends show where the side is split.
    let normal = Vec2::new(-l_hat.y, l_hat.x) * 0.15;
    for end in [left, right] {
        chart.draw_series(LineSeries::new(
            [xy(&(end - normal)), xy(&(end + normal))],
            BLACK.stroke_width(2),
        ))?;
    }
    // The guard, 2s long, as a filled bar across the side at the initial position.
    let s = a.law.defender().s();
    let across = Vec2::new(-l_hat.y, l_hat.x) * BAR_HALF_WIDTH;
    let bar = a.position + inside;
    let (lo, hi) = (bar - l_hat * s, bar + l_hat * s);
    let corners = [lo - across, hi - across, hi + across, lo + across];
    chart.draw_series(std::iter::once(plotters::element::Polygon::new(
        corners.map(|p| xy(&p)),
        colour.filled(),
    )))?;
    let outline: Vec<(f64, f64)> = corners.iter().chain(&corners[..1]).map(xy).collect();
    chart.draw_series(LineSeries::new(outline, BLACK.stroke_width(1)))?;
    let at = a.position + outward * (0.55 + LABEL_GAP * layer);
    let style = ("sans-serif", 20).into_font().color(&colour).pos(Pos::new(HPos::Center, VPos::Center));
    chart.draw_series(std::iter::once(Text::new(a.defender.clone(), xy(&at), style)))?;
    Ok(())
}

/// The unit normal to `l̂` at `p` that points out of the polygon.
fn outward_normal(polygon: &Polygon, p: &Vec2, l_hat: &Vec2) -> Vec2 {
    let normal = Vec2::new(-l_hat.y, l_hat.x);
    if polygon.contains(&(p + normal * 1e-3)) {
        -normal
    } else {
        normal
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use planner::MotionSpec;
    use world::motion::IntruderMotion;
    use world::run::{run_offline, RunSettings};
    use world::testing::{assignment, plan, square, v};

    /// The `x` of the `<text>` element whose content is the line starting with `label`.
    fn text_x(svg: &str, label: &str) -> Option<i64> {
        let lines: Vec<&str> = svg.lines().collect();
        let at = lines.iter().position(|l| l.starts_with(label))?;
        let tag = lines[..at].iter().rev().find(|l| l.starts_with("<text"))?;
        tag.split("x=\"").nth(1)?.split('"').next()?.parse().ok()
    }

    /// The doubled paper fleet: two layers, each tiling the whole perimeter with the same
    /// stretches. Each of the eighteen stretches is drawn where no other is.
    #[test]
    fn the_layers_of_a_layered_plan_are_drawn_apart() {
        let text = include_str!("../../../scenarios/paper-two-intruders.toml");
        let scenario = planner::Scenario::parse(text, "paper-two-intruders.toml").unwrap();
        let plan = planner::plan::plan(&scenario).unwrap();
        assert_eq!((plan.layers, plan.assignments.len()), (2, 18));
        let intruder = IntruderMotion::new(scenario.motion.as_ref().unwrap()).unwrap();
        let settings = RunSettings::new(0.1, 1e-3).unwrap();
        let outcome = run_offline(&scenario.polygon, &plan, intruder, settings, &mut |_, _| {}).unwrap();
        let path = std::env::temp_dir().join(format!("perimeter-layers-{}.svg", std::process::id()));
        draw(&path, &scenario.polygon, &plan, &outcome.trace).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        let stretches: Vec<&str> = svg
            .lines()
            .filter(|l| l.starts_with("<polyline") && l.contains("stroke-width=\"3\""))
            .filter_map(|l| l.split("points=\"").nth(1))
            .collect();
        let apart: std::collections::HashSet<&str> = stretches.iter().copied().collect();
        assert_eq!((stretches.len(), apart.len()), (18, 18), "{stretches:?}");
    }

    /// Forty defenders on the bottom side: the legend names each, right of the plotting area,
    /// the figure grows to hold it, and no two share a colour.
    #[test]
    fn the_legend_is_beside_the_plot_and_holds_a_large_fleet() {
        let fleet: Vec<Assignment> = (0..40)
            .map(|k| {
                let (from, to) = (0.1 * k as f64, 0.1 * (k + 1) as f64);
                assignment(&format!("d{k}"), 0, v(from, 0.0), v(to, 0.0), (8.5, 0.02), v(from + 0.05, 0.0))
            })
            .collect();
        let plan = plan(fleet);
        let motion =
            MotionSpec::Waypoints { points: vec![v(1.0, -3.0), v(3.0, 3.0)], speed: 10.0, repeat: false };
        let intruder = IntruderMotion::new(&motion).unwrap();
        let settings = RunSettings::new(0.1, 1e-3).unwrap();
        let outcome = run_offline(&square(), &plan, intruder, settings, &mut |_, _| {}).unwrap();
        let path = std::env::temp_dir().join(format!("perimeter-legend-{}.svg", std::process::id()));
        draw(&path, &square(), &plan, &outcome.trace).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        let beside = i64::from(MARGIN + Y_LABELS + PLOT_WIDTH);
        for k in 0..40 {
            let x = text_x(&svg, &format!("d{k} (v_D 8.5, s 0.02)"))
                .unwrap_or_else(|| panic!("d{k} in the legend"));
            assert!(x > beside, "d{k}'s legend line at x = {x}, inside the plot (< {beside})");
        }
        let height: u32 =
            svg.split("height=\"").nth(1).and_then(|h| h.split('"').next()).unwrap().parse().unwrap();
        assert!(height >= LEGEND_LINE * 41, "{height} px hold 41 legend lines");
        let colours: std::collections::HashSet<(u8, u8, u8)> =
            (0..81).map(super::colour).map(|c| (c.0, c.1, c.2)).collect();
        assert_eq!(colours.len(), 81, "81 defenders, 81 colours");
    }
}
