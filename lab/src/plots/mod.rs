//! The paper's figures, from a run's plan and trace, as SVG files (no fonts needed: the SVG
//! backend writes text as `<text>` elements for the viewer to render).
//!
//! - `perimeter.svg` (Fig. 2): the polygon, each defender's stretch in its colour, each
//!   defender as a bar of its guard length `2s` at its initial position, the detection
//!   circles (53)/(54) dashed around each stretch's endpoints, the intruder's path dotted
//!   red with its start as a red circle.
//! - `barriers.svg` (Fig. 3): `h_L` (solid) and `h_R` (dashed) of every defender over time.
//! - `controls.svg` (Fig. 4): one panel per defender, `u_i(t)` with its bounds `±v_D` dashed.
//!
//! And the sweep's figure ([`write_sweep`]): missed crossings and true `min h` against latency.

mod perimeter;
mod series;
mod sweep;

use std::path::{Path, PathBuf};

use barrier::Polygon;
use planner::Plan;
use plotters::prelude::*;

use crate::sweep::SweepReport;
use world::trace::Trace;

/// The file names written into the plot directory.
pub const FILES: [&str; 3] = ["perimeter.svg", "barriers.svg", "controls.svg"];

/// Why the plots could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("cannot create the plot directory {}: {source}", path.display())]
    Directory { path: PathBuf, source: std::io::Error },
    #[error("cannot draw {}: {message}", path.display())]
    Draw { path: PathBuf, message: String },
    #[error("there is nothing to plot: the trace is empty")]
    EmptyTrace,
    #[error("there is nothing to plot: the sweep has no runs")]
    EmptySweep,
}

/// What a drawing function returns: the SVG backend's errors are I/O errors.
type DrawResult = Result<(), DrawingAreaErrorKind<std::io::Error>>;

/// Writes the three figures into `dir`, creating it if needed.
pub fn write_all(dir: &Path, polygon: &Polygon, plan: &Plan, trace: &Trace) -> Result<(), PlotError> {
    if trace.is_empty() {
        return Err(PlotError::EmptyTrace);
    }
    std::fs::create_dir_all(dir)
        .map_err(|source| PlotError::Directory { path: dir.to_path_buf(), source })?;
    let [fig2, fig3, fig4] = FILES.map(|name| dir.join(name));
    draw(&fig2, |path| perimeter::draw(path, polygon, plan, trace))?;
    draw(&fig3, |path| series::draw_barriers(path, trace))?;
    draw(&fig4, |path| series::draw_controls(path, trace))
}

/// Writes the sweep's figure to `path` (its directory is created if needed).
pub fn write_sweep(path: &Path, report: &SweepReport) -> Result<(), PlotError> {
    if report.rows.is_empty() {
        return Err(PlotError::EmptySweep);
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|source| PlotError::Directory { path: dir.to_path_buf(), source })?;
    }
    draw(path, |path| sweep::draw(path, report))
}

fn draw(path: &Path, figure: impl FnOnce(&Path) -> DrawResult) -> Result<(), PlotError> {
    figure(path).map_err(|e| PlotError::Draw { path: path.to_path_buf(), message: e.to_string() })
}

/// One colour per defender: the "tab10" palette, then hues a golden angle apart (so that no
/// two defenders of a large fleet share one).
fn colour(index: usize) -> RGBColor {
    const TAB10: [RGBColor; 10] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
    ];
    if let Some(&c) = TAB10.get(index) {
        return c;
    }
    let turn = ((index - TAB10.len()) as f64 * 0.381_966_011_250_105).fract();
    let (r, g, b) = HSLColor(turn, 0.65, 0.42).rgb();
    RGBColor(r, g, b)
}

/// `lo..hi` widened by `fraction` of its span on each side (and made non-empty).
fn padded(lo: f64, hi: f64, fraction: f64) -> std::ops::Range<f64> {
    let span = (hi - lo).max(1e-9);
    (lo - fraction * span)..(hi + fraction * span)
}

#[cfg(test)]
mod tests {
    use super::*;
    use planner::MotionSpec;
    use world::motion::IntruderMotion;
    use world::run::{run_offline, RunSettings};
    use world::testing::{assignment, plan, square, v};

    #[test]
    fn writes_three_svg_files() {
        let plan = plan(vec![
            assignment("a", 0, v(0.0, 0.0), v(2.0, 0.0), (8.5, 0.5), v(1.0, 0.0)),
            assignment("b", 0, v(2.0, 0.0), v(4.0, 0.0), (8.5, 0.5), v(3.0, 0.0)),
        ]);
        let points = vec![v(1.0, -3.0), v(3.0, 3.0)];
        let intruder =
            IntruderMotion::new(&MotionSpec::Waypoints { points, speed: 10.0, repeat: false }).unwrap();
        let outcome =
            run_offline(&square(), &plan, intruder, RunSettings::new(0.5, 1e-3).unwrap(), &mut |_, _| {})
                .unwrap();
        let dir = std::env::temp_dir().join(format!("sim-plots-{}", std::process::id()));
        write_all(&dir.join("nested"), &square(), &plan, &outcome.trace).unwrap();
        for name in FILES {
            let text = std::fs::read_to_string(dir.join("nested").join(name)).unwrap();
            assert!(text.starts_with("<svg"), "{name}: {}", &text[..text.len().min(80)]);
            for id in ["a", "b"] {
                let labelled = text.lines().any(|l| l == id || l.starts_with(&format!("{id} (")));
                assert!(labelled, "{name} labels defender {id}");
            }
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn writes_the_sweep_figure_and_refuses_an_empty_sweep() {
        use crate::sweep::{sweep, SweepSettings};
        let settings = SweepSettings {
            latencies: vec![0.0, 0.03],
            periods: vec![1e-3],
            jitter: 0.0,
            loss: 0.0,
            seed: 0,
            run: RunSettings::new(0.5, 1e-3).unwrap(),
        };
        let motion =
            MotionSpec::Waypoints { points: vec![v(3.9, -3.0), v(3.9, 2.0)], speed: 10.0, repeat: false };
        let plan = plan(vec![assignment("a", 0, v(0.0, 0.0), v(4.0, 0.0), (8.5, 0.5), v(2.0, 0.0))]);
        let mut report = sweep(&square(), &plan, &motion, &settings, &mut |_, _| {}).unwrap();
        let path = std::env::temp_dir().join(format!("sim-sweep-{}", std::process::id())).join("sweep.svg");
        write_sweep(&path, &report).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("<svg") && text.contains("missed crossings"), "{}", &text[..80]);
        assert!(
            text.contains("τ_max = 22.429 ms") && text.contains("robust law, Δt = 1.000 ms"),
            "the legend"
        );
        std::fs::remove_dir_all(path.parent().unwrap()).unwrap();
        report.rows.clear();
        assert!(matches!(write_sweep(&path, &report), Err(PlotError::EmptySweep)));
    }
}
