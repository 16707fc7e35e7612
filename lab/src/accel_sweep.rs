//! `perimeter sweep --accels`: what robots of limited acceleration do to a plan that does not
//! know the limit, and what a plan made for it holds (docs/robust-control.md sections 13-17).
//!
//! For each fleet size (`copies` of the scenario's defenders) and each acceleration limit `a`,
//! two offline runs, like the latency sweep's two laws:
//! - **undeclared**: the scenario's plan as it stands (one copy: the scenario's own placements
//!   and dynamics; more: the copies placed by the planner), every robot limited to `a`. The
//!   paper's law falls behind on its reversals; each miss must come under an alarm the
//!   defender's own monitors raised (`outside`, `not_following`), so `missed_unexpected` must
//!   be 0 at every point.
//! - **declared**: the same robots with `max_accel = a` declared on each, placed by the planner
//!   for the acceleration-limited law (D10)-(D11). Refused, not run, when no plan of this fleet
//!   holds: the row then says what the fleet's law could hold (`capacity`) and what no law
//!   beats (`any_law`, (D13)) against what the covers need.
//!
//! `a = None` is the paper's model (instant velocity), the baseline of the same run.

use std::fmt;

use judge::report::Report;
use planner::plan::json::{FleetReport, PlanReport};
use planner::plan::{plan, plan_layers, PlanError, Request};
use planner::{DefenderSpec, MotionSpec, Plan, Scenario};
use serde::{Deserialize, Serialize};
use world::motion::{IntruderMotion, MotionError};
use world::run::{run_offline_against, RunSettings};
use world::simulation::SimError;

use crate::layer_sweep::copied_fleet;

/// Why the sweep cannot be run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AccelSweepError {
    #[error("the sweep needs at least one acceleration limit (--accels) and one fleet size (--copies)")]
    Empty,
    #[error("--copies counts from 1, got 0")]
    Zero,
    #[error("--accels: {0} is not an acceleration limit: give positive numbers of m/s^2, or none")]
    BadAccel(f64),
    #[error("intruder {id}: {source}")]
    Motion { id: String, source: MotionError },
    #[error("{copies} copies, {accel}: {source}")]
    Plan { copies: usize, accel: String, source: PlanError },
    #[error("{copies} copies, {accel}: {source}")]
    Run { copies: usize, accel: String, source: SimError },
}

/// What to sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct AccelSweepSettings {
    /// The robots' acceleration limits, m/s²; `None`: the paper's instant velocity.
    pub accels: Vec<Option<f64>>,
    /// Fleet sizes, as copies of the scenario's defenders.
    pub copies: Vec<usize>,
    pub run: RunSettings,
}

/// Which plan a row ran.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Declared {
    /// The scenario's plan; the limit only on the robots.
    Undeclared,
    /// The limit declared on every defender and planned for.
    Declared,
}

/// One run of the sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AccelRow {
    pub copies: usize,
    pub defenders: usize,
    /// The robots' limit, m/s² (`null`: instant velocity).
    pub accel: Option<f64>,
    pub plan: Declared,
    /// Whether the plan run covers the perimeter.
    pub feasible: bool,
    /// The plan's smallest margin `1 - ℓ/ℓ*` (against `ℓ*_a` when declared).
    pub margin: Option<f64>,
    /// The largest intruder-sample latency every assignment of the plan tolerates, s.
    pub max_latency: Option<f64>,
    /// What the fleet could hold against what the covers need.
    pub fleet: Option<FleetReport>,
    /// Why the plan was not run (no plan of the fleet holds under the declared limit).
    pub refused: Option<String>,
    pub crossings: usize,
    pub missed: usize,
    /// Missed with no alarm in force: must be 0.
    pub missed_unexpected: usize,
    /// Episodes of the defenders' own alarms.
    pub alarms: usize,
    /// The least true barrier (59)/(60) of the fleet over the run (`null` when refused).
    pub min_h: Option<f64>,
}

/// Everything the sweep produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AccelSweepReport {
    pub scenario: Option<String>,
    /// The first intruder's motion.
    pub motion: String,
    pub duration: f64,
    pub dt: f64,
    /// Per fleet size, per limit: the undeclared run, then the declared one.
    pub rows: Vec<AccelRow>,
}

/// Runs the sweep of `scenario` against `intruders` (each with its id, the first first);
/// `progress(done, total)` after each run.
pub fn sweep_accels(
    scenario: &Scenario,
    intruders: &[(String, MotionSpec)],
    settings: &AccelSweepSettings,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<AccelSweepReport, AccelSweepError> {
    let Some((_, first)) = intruders.first() else { return Err(AccelSweepError::Empty) };
    if settings.accels.is_empty() || settings.copies.is_empty() {
        return Err(AccelSweepError::Empty);
    }
    if settings.copies.contains(&0) {
        return Err(AccelSweepError::Zero);
    }
    if let Some(&Some(bad)) = settings.accels.iter().find(|a| a.is_some_and(|a| !(a.is_finite() && a > 0.0)))
    {
        return Err(AccelSweepError::BadAccel(bad));
    }
    let total = 2 * settings.accels.len() * settings.copies.len();
    let mut rows = Vec::with_capacity(total);
    for &copies in &settings.copies {
        for &accel in &settings.accels {
            let point = Point { scenario, intruders, run: settings.run, copies, accel };
            for declared in [Declared::Undeclared, Declared::Declared] {
                rows.push(point.row(declared)?);
                progress(rows.len(), total);
            }
        }
    }
    Ok(AccelSweepReport {
        scenario: scenario.name.clone(),
        motion: crate::sweep::motion_kind(first).to_string(),
        duration: settings.run.duration(),
        dt: settings.run.dt(),
        rows,
    })
}

/// `40 m/s^2`, or `instant`.
fn accel_name(accel: Option<f64>) -> String {
    accel.map_or_else(|| "instant".to_string(), |a| format!("{a} m/s^2"))
}

/// One (fleet size, limit) of the sweep.
struct Point<'a> {
    scenario: &'a Scenario,
    intruders: &'a [(String, MotionSpec)],
    run: RunSettings,
    copies: usize,
    accel: Option<f64>,
}

impl Point<'_> {
    /// The fleet `declared` asks for: the scenario's own with one copy and the limit
    /// undeclared; else copies placed by the planner, with the limit declared or not.
    fn fleet(&self, declared: Declared) -> Option<Vec<DefenderSpec>> {
        match declared {
            Declared::Undeclared if self.copies == 1 => None,
            Declared::Undeclared => Some(copied_fleet(self.scenario, self.copies)),
            Declared::Declared => Some(
                copied_fleet(self.scenario, self.copies)
                    .into_iter()
                    .map(|d| DefenderSpec { max_accel: self.accel, ..d })
                    .collect(),
            ),
        }
    }

    fn plan(&self, declared: Declared) -> Result<Plan, PlanError> {
        let Some(fleet) = self.fleet(declared) else { return plan(self.scenario) };
        let scenario = self.scenario;
        plan_layers(&Request {
            polygon: &scenario.polygon,
            limits: &scenario.limits,
            fleet: &fleet,
            intruders: &scenario.intruder_starts(),
            control: scenario.control,
            layering: scenario.layering(),
        })
    }

    fn row(&self, declared: Declared) -> Result<AccelRow, AccelSweepError> {
        let (copies, accel) = (self.copies, accel_name(self.accel));
        let plan = self.plan(declared).map_err(|source| AccelSweepError::Plan {
            copies,
            accel: accel.clone(),
            source,
        })?;
        let planned = PlanReport::from(&plan);
        let mut row = AccelRow {
            copies,
            defenders: plan.assignments.len() + plan.unused.len(),
            accel: self.accel,
            plan: declared,
            feasible: plan.feasible,
            margin: planned.margin,
            max_latency: planned.max_latency,
            fleet: planned.fleet,
            refused: None,
            crossings: 0,
            missed: 0,
            missed_unexpected: 0,
            alarms: 0,
            min_h: None,
        };
        if declared == Declared::Declared && !plan.feasible {
            row.refused = Some(refusal(row.fleet.as_ref()));
            return Ok(row);
        }
        let intruders = self.motions()?;
        let settings = self.run.with_robot_accel(self.accel);
        let outcome = run_offline_against(&self.scenario.polygon, &plan, intruders, settings, &mut |_, _| {})
            .map_err(|source| AccelSweepError::Run { copies, accel, source })?;
        row.ran(&outcome.report);
        Ok(row)
    }

    fn motions(&self) -> Result<Vec<(String, IntruderMotion)>, AccelSweepError> {
        self.intruders
            .iter()
            .map(|(id, spec)| {
                let motion = IntruderMotion::new(spec)
                    .map_err(|source| AccelSweepError::Motion { id: id.clone(), source })?;
                Ok((id.clone(), motion))
            })
            .collect()
    }
}

/// Why a declared plan is not run: what its fleet could hold against what is needed.
fn refusal(fleet: Option<&FleetReport>) -> String {
    let metres = |m: Option<f64>| m.map_or_else(|| "unbounded".to_string(), |m| format!("{m:.2} m"));
    match fleet {
        Some(f) if f.any_law.is_some_and(|any| any < f.needed) => format!(
            "no law holds: the fleet holds {} under its law and {} under any, of {:.2} m",
            metres(f.capacity),
            metres(f.any_law),
            f.needed
        ),
        Some(f) => format!(
            "infeasible: the fleet holds {} under its law (any law: {}), of {:.2} m",
            metres(f.capacity),
            metres(f.any_law),
            f.needed
        ),
        None => "infeasible".to_string(),
    }
}

impl AccelRow {
    fn ran(&mut self, report: &Report) {
        self.crossings = report.crossings;
        self.missed = report.missed;
        self.missed_unexpected = report.missed_unexpected;
        self.alarms = report.alarms.len();
        self.min_h = report.defenders.iter().map(|d| d.min_h).reduce(f64::min);
    }
}

/// `crossings missed unannounced alarms min_h` of one run, or why it was not run.
fn cells(row: &AccelRow) -> String {
    if row.refused.is_some() {
        let short = row.fleet.as_ref().map_or(String::new(), |f| match f.capacity {
            Some(c) => format!("holds {c:.2} of {:.2} m", f.needed),
            None => String::new(),
        });
        return format!("{:>44}", format!("refused: {short}"));
    }
    let min_h = row.min_h.map_or_else(|| "-".to_string(), |h| format!("{h:.3}"));
    format!(
        "{:>9} {:>6} {:>11} {:>6} {:>8}",
        row.crossings, row.missed, row.missed_unexpected, row.alarms, min_h
    )
}

fn percent(margin: Option<f64>) -> String {
    margin.map_or_else(|| "-".to_string(), |m| format!("{:.1}%", m * 100.0))
}

impl fmt::Display for AccelSweepReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = self.scenario.as_deref().map_or(String::new(), |n| format!(" of {n}"));
        writeln!(
            f,
            "sweep{name} over the robots' acceleration limit: {} intruder, {} s at dt = {} ms",
            self.motion,
            self.duration,
            self.dt * 1e3
        )?;
        writeln!(f, "undeclared: the scenario's plan on limited robots; declared: planned for the limit")?;
        writeln!(f)?;
        writeln!(
            f,
            "{:>6} {:>9} {:>12} {:>10} | {:>9} {:>6} {:>11} {:>6} {:>8} | {:>7} {:>10}",
            "copies",
            "defenders",
            "accel m/s^2",
            "plan",
            "crossings",
            "missed",
            "unannounced",
            "alarms",
            "min h",
            "margin",
            "tau_max ms"
        )?;
        for r in &self.rows {
            let accel = r.accel.map_or_else(|| "instant".to_string(), |a| a.to_string());
            let plan = match r.plan {
                Declared::Undeclared => "undeclared",
                Declared::Declared => "declared",
            };
            let (margin, tau) = match r.max_latency {
                Some(tau) if r.feasible => (percent(r.margin), format!("{:.1}", tau * 1e3)),
                _ => ("-".to_string(), "-".to_string()),
            };
            writeln!(
                f,
                "{:>6} {:>9} {:>12} {:>10} | {} | {:>7} {:>10}",
                r.copies,
                r.defenders,
                accel,
                plan,
                cells(r),
                margin,
                tau
            )?;
        }
        for r in self.rows.iter().filter(|r| r.refused.is_some()) {
            let why = r.refused.as_deref().unwrap_or_default();
            writeln!(f, "{} copies at {}: {why}", r.copies, accel_name(r.accel))?;
        }
        if self.rows.iter().any(|r| r.missed_unexpected > 0) {
            writeln!(f, "unannounced misses: a crossing no alarm announced (a bug)")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PAPER: &str = include_str!("../../scenarios/paper.toml");

    fn settings(accels: Vec<Option<f64>>, copies: Vec<usize>) -> AccelSweepSettings {
        AccelSweepSettings { accels, copies, run: RunSettings::new(2.0, 1e-3).expect("valid settings") }
    }

    fn paper() -> (Scenario, Vec<(String, MotionSpec)>) {
        let scenario = Scenario::parse(PAPER, "paper.toml").expect("the scenario parses");
        let motion = scenario.motion.clone().expect("a motion");
        (scenario, vec![("i1".to_string(), motion)])
    }

    #[test]
    fn bad_settings_are_refused_naming_the_flag() {
        let (scenario, intruders) = paper();
        let refuse = |s: AccelSweepSettings| {
            sweep_accels(&scenario, &intruders, &s, &mut |_, _| {}).expect_err("refused")
        };
        assert_eq!(refuse(settings(vec![], vec![1])), AccelSweepError::Empty);
        assert_eq!(refuse(settings(vec![Some(40.0)], vec![0])), AccelSweepError::Zero);
        assert_eq!(refuse(settings(vec![Some(-1.0)], vec![1])), AccelSweepError::BadAccel(-1.0));
        assert!(refuse(settings(vec![Some(0.0)], vec![1])).to_string().starts_with("--accels: 0 is not"));
    }

    /// The paper's nine on robots of 40 m/s²: the undeclared plan misses, every miss under an
    /// alarm; the instant baseline misses nothing; declared, no plan of the nine holds, and the
    /// row says by how much.
    #[test]
    fn the_papers_nine_miss_under_alarms_and_cannot_be_planned_for_40() {
        let (scenario, intruders) = paper();
        let report =
            sweep_accels(&scenario, &intruders, &settings(vec![None, Some(40.0)], vec![1]), &mut |_, _| {})
                .expect("the sweep");
        let seen: Vec<(Option<f64>, Declared)> = report.rows.iter().map(|r| (r.accel, r.plan)).collect();
        assert_eq!(
            seen,
            [
                (None, Declared::Undeclared),
                (None, Declared::Declared),
                (Some(40.0), Declared::Undeclared),
                (Some(40.0), Declared::Declared)
            ]
        );
        let (instant, limited, declared) = (&report.rows[0], &report.rows[2], &report.rows[3]);
        assert!(instant.crossings > 0 && instant.missed == 0 && instant.alarms == 0, "{instant:?}");
        assert!(limited.missed > 0 && limited.alarms > 0, "{limited:?}");
        assert!(report.rows.iter().all(|r| r.missed_unexpected == 0), "{report}");
        let refused = declared.refused.as_deref().expect("refused");
        assert!(refused.starts_with("no law holds") || refused.starts_with("infeasible"), "{refused}");
        let fleet = declared.fleet.as_ref().expect("capacities");
        assert!(fleet.capacity.expect("bounded") < fleet.needed, "{fleet:?}");
        let text = report.to_string();
        assert!(text.contains("refused: holds") && text.contains("undeclared"), "{text}");
    }
}
