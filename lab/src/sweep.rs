//! `perimeter sweep`: one scenario run over a range of latencies (and control periods) with
//! the paper's law and the robust law, side by side.
//!
//! For each period `Δt` the fleet tolerates intruder samples up to `τ_max = min δ_max(ℓ) - Δt`
//! old (R15); the sweep shows what that bound means in practice. Each point is two
//! [`links::control::run_controlled`] runs with the same links (the latency and jitter on the intruder
//! samples, perfect commands): the nominal law, and the robust law with the budget those
//! links need ([`default_budget`]). The robust law is refused, not run, where the budget
//! exceeds some stretch's tolerance: beyond `τ_max` it does not exist (the planner would
//! need more defenders). Each run reports the missed crossings and the true `min h` (the
//! barriers (59)/(60) of the true positions, as the oracle sees them, not the agent's).
//!
//! With several intruders ([`sweep_against`], docs/multi-intruder.md) every run has them all,
//! each layer's agents sensing their own intruder over the same links, and each row says how
//! each intruder fared.

use std::fmt;

use barrier::Polygon;
use planner::{MotionSpec, Plan};
use serde::{Deserialize, Serialize};

use judge::report::control::LawName;
use judge::report::{IntruderReport, Report};
use links::control::{
    default_budget, fleet_max_latency, run_controlled_against, ControlError, ControlSettings, LoopLaw,
};
use links::impair::{ImpairError, Impairment};
use links::Links;
use world::motion::{IntruderMotion, MotionError};
use world::run::RunSettings;

/// Why a sweep cannot be run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SweepError {
    #[error("the sweep needs at least one latency and one period")]
    Empty,
    #[error("latency {0}: {1}")]
    Impair(f64, ImpairError),
    #[error("intruder.motion: {0}")]
    Motion(#[from] MotionError),
    #[error("intruder {id}: {source}")]
    ExtraMotion { id: String, source: MotionError },
    #[error("period {period} s, latency {latency} s: {source}")]
    Run { period: f64, latency: f64, source: ControlError },
}

/// What to sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSettings {
    /// The intruder samples' fixed delays, s.
    pub latencies: Vec<f64>,
    /// The control periods, s (each a whole number of steps).
    pub periods: Vec<f64>,
    /// Extra random delay and loss on the samples, the same at every point.
    pub jitter: f64,
    pub loss: f64,
    pub seed: u64,
    pub run: RunSettings,
}

/// The fleet's tolerance at one period.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PeriodTolerance {
    pub period: f64,
    /// (R15), s; `null` without defenders.
    pub max_latency: Option<f64>,
    pub bottleneck: Option<String>,
}

/// One run of the sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepRow {
    pub period: f64,
    pub latency: f64,
    pub law: LawName,
    /// Why the law was not run (the robust law over its budget), `null` when it was.
    pub refused: Option<String>,
    pub crossings: usize,
    pub missed: usize,
    /// Missed on stretches a defender is assigned to.
    pub missed_unexpected: usize,
    /// The least true barrier of the fleet over the run, s (`null` when refused).
    pub min_h: Option<f64>,
    pub min_h_defender: Option<String>,
    /// The largest sample age behind a command when it took effect, s.
    pub max_sample_age: f64,
    /// For the robust law: whether the run kept to its budget (loss can break it).
    pub budget_held: Option<bool>,
    /// Each intruder's counts, the first first (empty when refused).
    #[serde(default)]
    pub intruders: Vec<IntruderReport>,
}

/// Everything a sweep produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepReport {
    pub scenario: Option<String>,
    /// `adversarial`, `lissajous`, ...: the first intruder's.
    pub motion: String,
    /// Every intruder's id, the first first.
    #[serde(default)]
    pub intruders: Vec<String>,
    pub duration: f64,
    pub dt: f64,
    pub jitter: f64,
    pub loss: f64,
    pub seed: u64,
    pub tolerances: Vec<PeriodTolerance>,
    /// Per period, per latency: the nominal run, then the robust one.
    pub rows: Vec<SweepRow>,
}

/// The motion's kind, as the scenario file names it.
pub fn motion_kind(motion: &MotionSpec) -> &'static str {
    match motion {
        MotionSpec::Lissajous { .. } => "lissajous",
        MotionSpec::Waypoints { .. } => "waypoints",
        MotionSpec::Still { .. } => "still",
        MotionSpec::Adversarial { .. } => "adversarial",
        MotionSpec::Replay { .. } => "replay",
        MotionSpec::Pincer { .. } => "pincer",
    }
}

/// Runs the sweep against one intruder; `progress(done, total)` after each run.
pub fn sweep(
    polygon: &Polygon,
    plan: &Plan,
    motion: &MotionSpec,
    settings: &SweepSettings,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<SweepReport, SweepError> {
    let first = [(planner::scenario::FIRST_INTRUDER.to_string(), motion.clone())];
    sweep_against(polygon, plan, &first, settings, progress)
}

/// [`sweep`] against several intruders at once, each with its id, the first first (layer `j`
/// of the plan following intruder `j`, as in every simulator).
pub fn sweep_against(
    polygon: &Polygon,
    plan: &Plan,
    intruders: &[(String, MotionSpec)],
    settings: &SweepSettings,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<SweepReport, SweepError> {
    let Some((_, motion)) = intruders.first() else { return Err(SweepError::Empty) };
    if settings.latencies.is_empty() || settings.periods.is_empty() {
        return Err(SweepError::Empty);
    }
    motions(intruders)?;
    let total = 2 * settings.latencies.len() * settings.periods.len();
    let mut rows = Vec::with_capacity(total);
    for &period in &settings.periods {
        for &latency in &settings.latencies {
            let samples =
                Impairment::named(latency, settings.jitter, settings.loss, ["latency", "jitter", "loss"])
                    .map_err(|e| SweepError::Impair(latency, e))?;
            let links = Links { samples, commands: Impairment::NONE, seed: settings.seed };
            let point = Point { polygon, plan, intruders, settings, period, latency, links };
            rows.push(point.row(LawName::Nominal)?);
            progress(rows.len(), total);
            rows.push(point.row(LawName::Robust)?);
            progress(rows.len(), total);
        }
    }
    let tolerances = settings
        .periods
        .iter()
        .map(|&period| {
            let tolerance = fleet_max_latency(plan, period);
            PeriodTolerance {
                period,
                max_latency: tolerance.as_ref().map(|t| t.0),
                bottleneck: tolerance.map(|t| t.1),
            }
        })
        .collect();
    Ok(SweepReport {
        scenario: None,
        motion: motion_kind(motion).to_string(),
        intruders: intruders.iter().map(|(id, _)| id.clone()).collect(),
        duration: settings.run.duration(),
        dt: settings.run.dt(),
        jitter: settings.jitter,
        loss: settings.loss,
        seed: settings.seed,
        tolerances,
        rows,
    })
}

/// The intruders' motions, ready to run.
fn motions(intruders: &[(String, MotionSpec)]) -> Result<Vec<(String, IntruderMotion)>, SweepError> {
    let mut motions = Vec::with_capacity(intruders.len());
    for (k, (id, spec)) in intruders.iter().enumerate() {
        let motion = IntruderMotion::new(spec).map_err(|source| match k {
            0 => SweepError::Motion(source),
            _ => SweepError::ExtraMotion { id: id.clone(), source },
        })?;
        motions.push((id.clone(), motion));
    }
    Ok(motions)
}

/// One (period, latency) of the sweep.
struct Point<'a> {
    polygon: &'a Polygon,
    plan: &'a Plan,
    intruders: &'a [(String, MotionSpec)],
    settings: &'a SweepSettings,
    period: f64,
    latency: f64,
    links: Links,
}

impl Point<'_> {
    fn row(&self, law: LawName) -> Result<SweepRow, SweepError> {
        let (period, latency) = (self.period, self.latency);
        let in_point = |source| SweepError::Run { period, latency, source };
        let dt = self.settings.run.dt();
        let controller = match law {
            LawName::Nominal => LoopLaw::Nominal,
            LawName::Robust => LoopLaw::Robust(default_budget(dt, period, &self.links).map_err(in_point)?),
        };
        let control = ControlSettings::new(dt, period, controller, self.links).map_err(in_point)?;
        let intruders = motions(self.intruders)?;
        let run = self.settings.run;
        match run_controlled_against(self.polygon, self.plan, intruders, run, &control, &mut |_, _| {}) {
            Ok(outcome) => Ok(SweepRow::ran(period, latency, law, &outcome.report)),
            Err(refusal @ ControlError::Robust { .. }) => {
                Ok(SweepRow::refused(period, latency, law, &refusal))
            }
            Err(other) => Err(in_point(other)),
        }
    }
}

impl SweepRow {
    fn ran(period: f64, latency: f64, law: LawName, report: &Report) -> Self {
        let least = report.defenders.iter().min_by(|a, b| a.min_h.total_cmp(&b.min_h));
        Self {
            period,
            latency,
            law,
            refused: None,
            crossings: report.crossings,
            missed: report.missed,
            missed_unexpected: report.missed_unexpected,
            min_h: least.map(|d| d.min_h),
            min_h_defender: least.map(|d| d.defender.clone()),
            max_sample_age: report.control.as_ref().map_or(0.0, |c| c.observed.max_sample_age),
            budget_held: report.control.as_ref().and_then(|c| c.budget.as_ref()).map(|b| b.held),
            intruders: report.intruders.clone(),
        }
    }

    fn refused(period: f64, latency: f64, law: LawName, why: &ControlError) -> Self {
        Self {
            period,
            latency,
            law,
            refused: Some(why.to_string()),
            crossings: 0,
            missed: 0,
            missed_unexpected: 0,
            min_h: None,
            min_h_defender: None,
            max_sample_age: 0.0,
            budget_held: None,
            intruders: Vec::new(),
        }
    }
}

fn ms(seconds: f64) -> String {
    format!("{:.3}", seconds * 1e3)
}

/// `crossings missed min_h(ms)` of one run, or why it was not run.
fn cells(row: Option<&SweepRow>) -> String {
    match row {
        None => format!("{:>28} ", "-"),
        Some(r) if r.refused.is_some() => format!("{:>28} ", "over budget"),
        Some(r) => {
            let min_h = r.min_h.map_or_else(|| "-".to_string(), ms);
            let broken = if r.budget_held == Some(false) { "!" } else { " " };
            format!("{:>9} {:>7} {:>10}{broken}", r.crossings, r.missed, min_h)
        }
    }
}

impl fmt::Display for SweepReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = self.scenario.as_deref().map_or(String::new(), |n| format!(" of {n}"));
        writeln!(
            f,
            "sweep{name}: {} intruder{}, {} s at dt = {} ms, sample jitter {} ms, loss {}, seed {}",
            self.motion,
            match self.intruders.len() {
                0 | 1 => String::new(),
                n => format!(" with {} ({n} intruders at once)", self.intruders[1..].join(", ")),
            },
            self.duration,
            ms(self.dt),
            ms(self.jitter),
            self.loss,
            self.seed
        )?;
        for t in &self.tolerances {
            match (t.max_latency, &t.bottleneck) {
                (Some(tau), Some(who)) => writeln!(
                    f,
                    "period {} ms: the fleet tolerates a sample latency up to {} ms (bottleneck {who})",
                    ms(t.period),
                    ms(tau)
                )?,
                _ => writeln!(f, "period {} ms: no defenders", ms(t.period))?,
            }
        }
        writeln!(f)?;
        let laws = format!("{:>10} {:>12} | {:^28}  | {:^28}", "", "", "nominal law", "robust law");
        writeln!(f, "{}", laws.trim_end())?;
        writeln!(
            f,
            "{:>10} {:>12} | {:>9} {:>7} {:>10}  | {:>9} {:>7} {:>10}",
            "period ms", "latency ms", "crossings", "missed", "min h ms", "crossings", "missed", "min h ms"
        )?;
        for pair in self.rows.chunks(2) {
            let find = |law| pair.iter().find(|r| r.law == law);
            let line = format!(
                "{:>10} {:>12} | {} | {}",
                ms(pair[0].period),
                ms(pair[0].latency),
                cells(find(LawName::Nominal)),
                cells(find(LawName::Robust))
            );
            writeln!(f, "{}", line.trim_end())?;
        }
        if self.rows.iter().any(|r| r.budget_held == Some(false)) {
            writeln!(f, "! the run broke the robust law's budget (loss): no guarantee there")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use world::testing::{bottom_plan, square, v};

    fn settings(latencies: Vec<f64>) -> SweepSettings {
        SweepSettings {
            latencies,
            periods: vec![1e-3],
            jitter: 0.0,
            loss: 0.0,
            seed: 0,
            run: RunSettings::new(0.5, 1e-3).unwrap(),
        }
    }

    fn crossing() -> MotionSpec {
        MotionSpec::Waypoints { points: vec![v(3.9, -3.0), v(3.9, 2.0)], speed: 10.0, repeat: false }
    }

    #[test]
    fn runs_both_laws_at_each_point_and_refuses_the_robust_one_over_budget() {
        // δ_max of the 4-long side is 23.4 ms: with a 1 ms period, 30 ms is over budget.
        let report =
            sweep(&square(), &bottom_plan(2.0), &crossing(), &settings(vec![0.0, 0.03]), &mut |_, _| {})
                .unwrap();
        let laws: Vec<(f64, LawName, bool)> =
            report.rows.iter().map(|r| (r.latency, r.law, r.refused.is_some())).collect();
        assert_eq!(
            laws,
            vec![
                (0.0, LawName::Nominal, false),
                (0.0, LawName::Robust, false),
                (0.03, LawName::Nominal, false),
                (0.03, LawName::Robust, true)
            ]
        );
        let tolerance = report.tolerances[0].max_latency.unwrap();
        assert!((0.02..0.025).contains(&tolerance), "{tolerance}");
        assert_eq!(report.rows[0].crossings, 1);
        assert!(report.rows[3].refused.as_ref().unwrap().contains("defender d1"), "{:?}", report.rows[3]);
        let text = report.to_string();
        assert!(text.contains("over budget") && text.contains("(bottleneck d1)"), "{text}");
    }

    #[test]
    fn a_late_nominal_law_misses_what_the_robust_one_intercepts() {
        // Straight at a point 0.1 from the right end of the 4-long side: with 20 ms of latency
        // the nominal defender lags v_D τ = 0.17 and misses; the robust one is within budget.
        let report =
            sweep(&square(), &bottom_plan(2.0), &crossing(), &settings(vec![0.02]), &mut |_, _| {}).unwrap();
        let (nominal, robust) = (&report.rows[0], &report.rows[1]);
        assert_eq!((nominal.crossings, nominal.missed), (1, 1), "{nominal:?}");
        assert!(nominal.min_h.unwrap() < 0.0);
        assert_eq!((robust.crossings, robust.missed, robust.refused.as_deref()), (1, 0, None), "{robust:?}");
        assert!(robust.min_h.unwrap() >= 0.0, "{robust:?}");
    }

    #[test]
    fn needs_something_to_sweep() {
        let err =
            sweep(&square(), &bottom_plan(2.0), &crossing(), &settings(vec![]), &mut |_, _| {}).unwrap_err();
        assert_eq!(err, SweepError::Empty);
    }
}
