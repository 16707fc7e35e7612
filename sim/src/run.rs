//! The offline simulator: the world stepped under the law computed in the same process,
//! `loop { observe; u = law(observation); advance(u) }`, deterministic and as fast as the
//! machine allows.

use barrier::Polygon;
use coordinator::Plan;

use crate::motion::IntruderMotion;
use crate::report::Report;
use crate::trace::Trace;
use crate::world::{SimError, Simulation};

/// How long to simulate and with which step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSettings {
    duration: f64,
    dt: f64,
}

impl RunSettings {
    /// Both positive and finite, and `dt <= duration`.
    pub fn new(duration: f64, dt: f64) -> Result<Self, SimError> {
        if !(duration.is_finite() && duration > 0.0) {
            return Err(SimError::BadDuration(duration));
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SimError::BadStep(dt));
        }
        if dt > duration {
            return Err(SimError::StepLongerThanRun { dt, duration });
        }
        Ok(Self { duration, dt })
    }

    pub fn duration(&self) -> f64 {
        self.duration
    }

    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The number of steps that covers the duration: `duration / dt`, rounded when it is
    /// an integer up to rounding error, else rounded up.
    pub fn steps(&self) -> u64 {
        let ratio = self.duration / self.dt;
        let nearest = ratio.round();
        if (ratio - nearest).abs() <= 1e-9 * nearest {
            nearest as u64
        } else {
            ratio.ceil() as u64
        }
    }
}

/// What an offline run produces.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub report: Report,
    pub trace: Trace,
}

/// Simulates `plan` against `intruder` on `polygon` with the saturated law (67).
/// `progress(done, total)` is called about a hundred times along the way.
pub fn run_offline(
    polygon: &Polygon,
    plan: &Plan,
    intruder: IntruderMotion,
    settings: RunSettings,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Outcome, SimError> {
    let mut sim = Simulation::new(polygon, plan, intruder, settings.dt)?;
    let steps = settings.steps();
    let mut trace = Trace::new(&sim, steps);
    let every = (steps / 100).max(1);
    for tick in 0..steps {
        let controls = sim.law_controls();
        if trace.samples(tick) {
            trace.record(&sim.observe(), &controls);
        }
        for crossing in sim.advance(&controls)? {
            tracing::debug!(
                time = crossing.time,
                side = crossing.side,
                intercepted = crossing.defender.is_some(),
                "crossing"
            );
        }
        if (tick + 1) % every == 0 {
            progress(tick + 1, steps);
        }
    }
    Ok(Outcome { report: Report::from_simulation(&sim, settings.duration), trace })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{bottom_plan, square, v};
    use coordinator::MotionSpec;

    #[test]
    fn validates_duration_and_step() {
        assert_eq!(RunSettings::new(0.0, 0.1), Err(SimError::BadDuration(0.0)));
        assert!(matches!(RunSettings::new(f64::NAN, 0.1), Err(SimError::BadDuration(_))));
        assert_eq!(RunSettings::new(1.0, -0.1), Err(SimError::BadStep(-0.1)));
        assert!(matches!(RunSettings::new(1.0, 2.0), Err(SimError::StepLongerThanRun { .. })));
        assert!(RunSettings::new(1.0, 1.0).is_ok());
    }

    #[test]
    fn step_counts_cover_the_duration() {
        assert_eq!(RunSettings::new(10.0, 1e-4).unwrap().steps(), 100_000);
        assert_eq!(RunSettings::new(0.3, 0.1).unwrap().steps(), 3);
        assert_eq!(RunSettings::new(1.0, 0.3).unwrap().steps(), 4);
    }

    #[test]
    fn an_offline_run_reports_and_traces() {
        let points = vec![v(3.5, -3.0), v(3.5, 2.0)];
        let intruder =
            IntruderMotion::new(&MotionSpec::Waypoints { points, speed: 10.0, repeat: false }).unwrap();
        let settings = RunSettings::new(0.5, 1e-4).unwrap();
        let mut calls = Vec::new();
        let outcome = run_offline(&square(), &bottom_plan(2.0), intruder, settings, &mut |done, total| {
            calls.push((done, total))
        })
        .unwrap();
        assert_eq!(outcome.report.steps, 5_000);
        assert_eq!((outcome.report.crossings, outcome.report.intercepted), (1, 1));
        assert_eq!(calls.len(), 100);
        assert_eq!(calls.last(), Some(&(5_000, 5_000)));
        assert_eq!(outcome.trace.len(), 5_000 / outcome.trace.stride() as usize);
    }

    /// Fig. 2 for 10 s at the contract's default step: the paper's claims, checked by the
    /// oracle. Set `SIM_PLOTS=DIR` to write its figures.
    #[test]
    fn the_papers_scenario_is_defended() {
        use crate::testing::{paper_intruder, paper_plan, paper_polygon};
        let (polygon, plan) = (paper_polygon(), paper_plan());
        let intruder = IntruderMotion::new(&paper_intruder()).unwrap();
        let outcome =
            run_offline(&polygon, &plan, intruder, RunSettings::new(10.0, 1e-4).unwrap(), &mut |_, _| {})
                .unwrap();
        let report = &outcome.report;
        if let Some(dir) = std::env::var_os("SIM_PLOTS") {
            crate::plots::write_all(std::path::Path::new(&dir), &polygon, &plan, &outcome.trace).unwrap();
            eprintln!("{report}");
        }
        assert!(report.initially_safe);
        assert!(report.crossings > 0);
        assert_eq!(report.missed, 0, "{report}");
        for d in &report.defenders {
            assert!(d.min_h >= 0.0 && d.max_u_ratio <= 1.0, "{d:?}");
        }
        assert!((report.max_intruder_speed - 10.0).abs() < 1e-6, "{}", report.max_intruder_speed);
    }
}
