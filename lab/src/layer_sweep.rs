//! `perimeter sweep --intruders`: how many intruders at once a fleet guarantees, over the
//! number of intruders `k` and the fleet's size (docs/multi-intruder.md).
//!
//! The fleet of a point is the scenario's defenders `copies` times over, every one placed by
//! the planner (ids `{id}-{c}`, `c = 0..copies`; explicit placements are dropped, since copies
//! of them would overlap). The intruders are the first `k` of the scenario's (`i1`, then
//! `[[intruder.extra]]` in file order), or adversaries from where they start. The planner asks
//! for `k` layers; when they cannot be made the run uses the most layers the fleet does make
//! (`guaranteed`, at least one), as a deployment would, and the intruders beyond them are
//! outnumbered. Each point is one offline run of every intruder; a miss is expected only by an
//! outnumbered intruder, so `missed_unexpected` must be 0 at every point.

use std::fmt;

use planner::plan::{plan_layers, PlanError, Request};
use planner::{DefenderSpec, Layering, MotionSpec, Scenario};
use serde::{Deserialize, Serialize};
use world::motion::{IntruderMotion, MotionError};
use world::run::{run_offline_against, RunSettings};
use world::simulation::SimError;

/// Why the sweep cannot be run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LayerSweepError {
    #[error("the sweep needs at least one fleet size (--copies) and one number of intruders (--intruders)")]
    Empty,
    #[error("--copies and --intruders count from 1, got 0")]
    Zero,
    #[error(
        "--intruders {asked}: the scenario has {has} intruder(s) (intruder.motion and [[intruder.extra]])"
    )]
    TooFew { asked: usize, has: usize },
    #[error("intruder {id}: {source}")]
    Motion { id: String, source: MotionError },
    #[error("{copies} copies, {k} intruders: {source}")]
    Plan { copies: usize, k: usize, source: PlanError },
    #[error("{copies} copies, {k} intruders: {source}")]
    Run { copies: usize, k: usize, source: SimError },
}

/// What to sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct LayerSweepSettings {
    /// Fleet sizes, as copies of the scenario's defenders.
    pub copies: Vec<usize>,
    /// Numbers of intruders at once.
    pub intruders: Vec<usize>,
    /// Replace each intruder by an adversary from its start (seeded `seed + j` for the `j`-th).
    pub adversarial: bool,
    pub seed: u64,
    pub run: RunSettings,
}

/// One point of the sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LayerRow {
    pub copies: usize,
    /// Intruders at once, `k`.
    pub intruders: usize,
    pub defenders: usize,
    /// Whether `k` layers exist for this fleet.
    pub feasible: bool,
    /// How many intruders at once the fleet guarantees (the layers the run used, when at least
    /// one exists).
    pub guaranteed: usize,
    pub crossings: usize,
    pub missed: usize,
    pub missed_expected: usize,
    pub missed_unexpected: usize,
}

/// Everything the sweep produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LayerSweepReport {
    pub scenario: Option<String>,
    /// `scenario` (each intruder's own motion) or `adversarial`.
    pub motion: String,
    pub duration: f64,
    pub dt: f64,
    pub rows: Vec<LayerRow>,
}

/// Runs the sweep over `scenario`; `progress(done, total)` after each point.
pub fn sweep_layers(
    scenario: &Scenario,
    settings: &LayerSweepSettings,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<LayerSweepReport, LayerSweepError> {
    if settings.copies.is_empty() || settings.intruders.is_empty() {
        return Err(LayerSweepError::Empty);
    }
    if settings.copies.contains(&0) || settings.intruders.contains(&0) {
        return Err(LayerSweepError::Zero);
    }
    let has = scenario.intruders().len();
    if let Some(&asked) = settings.intruders.iter().find(|&&k| k > has) {
        return Err(LayerSweepError::TooFew { asked, has });
    }
    let total = settings.copies.len() * settings.intruders.len();
    let mut rows = Vec::with_capacity(total);
    for &copies in &settings.copies {
        for &k in &settings.intruders {
            rows.push(point(scenario, settings, copies, k)?);
            progress(rows.len(), total);
        }
    }
    Ok(LayerSweepReport {
        scenario: scenario.name.clone(),
        motion: if settings.adversarial { "adversarial" } else { "scenario" }.to_string(),
        duration: settings.run.duration(),
        dt: settings.run.dt(),
        rows,
    })
}

/// The scenario's defenders `copies` times over, unplaced.
pub fn copied_fleet(scenario: &Scenario, copies: usize) -> Vec<DefenderSpec> {
    (0..copies)
        .flat_map(|c| {
            scenario.defenders.iter().map(move |d| DefenderSpec {
                id: format!("{}-{c}", d.id),
                params: d.params,
                placement: None,
                max_accel: d.max_accel,
            })
        })
        .collect()
}

/// The first `k` intruders of the scenario as the sweep runs them.
fn intruders_of(
    scenario: &Scenario,
    settings: &LayerSweepSettings,
    k: usize,
) -> Result<Vec<(String, IntruderMotion)>, LayerSweepError> {
    scenario
        .intruders()
        .into_iter()
        .take(k)
        .enumerate()
        .map(|(j, (id, motion))| {
            let spec = if settings.adversarial {
                let seed = settings.seed.wrapping_add(j as u64);
                MotionSpec::adversary_from(motion.initial_position(), scenario.limits.v_a(), seed)
            } else {
                motion.clone()
            };
            let motion = IntruderMotion::new(&spec)
                .map_err(|source| LayerSweepError::Motion { id: id.to_string(), source })?;
            Ok((id.to_string(), motion))
        })
        .collect()
}

/// One point: `k` intruders against `copies` of the fleet.
fn point(
    scenario: &Scenario,
    settings: &LayerSweepSettings,
    copies: usize,
    k: usize,
) -> Result<LayerRow, LayerSweepError> {
    let fleet = copied_fleet(scenario, copies);
    let intruders = intruders_of(scenario, settings, k)?;
    let starts: Vec<_> = intruders.iter().map(|(_, m)| m.position()).collect();
    let request = |covers| Request {
        polygon: &scenario.polygon,
        limits: &scenario.limits,
        fleet: &fleet,
        intruders: &starts,
        control: scenario.control,
        layering: Layering::covers(covers),
    };
    let plan_error = |source| LayerSweepError::Plan { copies, k, source };
    let asked = plan_layers(&request(k)).map_err(plan_error)?;
    let (feasible, guaranteed) = (asked.feasible, asked.guaranteed);
    let plan = if feasible { asked } else { plan_layers(&request(guaranteed.max(1))).map_err(plan_error)? };
    let outcome = run_offline_against(&scenario.polygon, &plan, intruders, settings.run, &mut |_, _| {})
        .map_err(|source| LayerSweepError::Run { copies, k, source })?;
    let report = outcome.report;
    Ok(LayerRow {
        copies,
        intruders: k,
        defenders: fleet.len(),
        feasible,
        guaranteed,
        crossings: report.crossings,
        missed: report.missed,
        missed_expected: report.missed_expected,
        missed_unexpected: report.missed_unexpected,
    })
}

impl fmt::Display for LayerSweepReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = self.scenario.as_deref().map_or(String::new(), |n| format!(" of {n}"));
        writeln!(
            f,
            "sweep{name} over intruders at once and fleet size: {} intruders, {} s at dt = {} ms",
            self.motion,
            self.duration,
            self.dt * 1e3
        )?;
        writeln!(f)?;
        writeln!(
            f,
            "{:>6} {:>9} {:>9} {:>9} {:>10} {:>9} {:>6} {:>8} {:>10}",
            "copies",
            "defenders",
            "intruders",
            "k layers",
            "guaranteed",
            "crossings",
            "missed",
            "expected",
            "unexpected"
        )?;
        for r in &self.rows {
            writeln!(
                f,
                "{:>6} {:>9} {:>9} {:>9} {:>10} {:>9} {:>6} {:>8} {:>10}",
                r.copies,
                r.defenders,
                r.intruders,
                if r.feasible { "yes" } else { "no" },
                r.guaranteed,
                r.crossings,
                r.missed,
                r.missed_expected,
                r.missed_unexpected
            )?;
        }
        if self.rows.iter().any(|r| r.missed_unexpected > 0) {
            writeln!(f, "unexpected misses: a crossing no alarm announced (a bug)")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const THREE: &str = include_str!("../../scenarios/sweep-intruders.toml");

    fn settings(copies: Vec<usize>, intruders: Vec<usize>) -> LayerSweepSettings {
        let run = RunSettings::new(0.5, 1e-3).expect("valid settings");
        LayerSweepSettings { copies, intruders, adversarial: true, seed: 0, run }
    }

    #[test]
    fn copies_are_renamed_and_unplaced() {
        let scenario = Scenario::parse(THREE, "sweep-intruders.toml").expect("the scenario parses");
        let fleet = copied_fleet(&scenario, 2);
        assert_eq!(fleet.len(), 2 * scenario.defenders.len());
        assert_eq!((fleet[0].id.as_str(), fleet[scenario.defenders.len()].id.as_str()), ("d1-0", "d1-1"));
        assert!(fleet.iter().all(|d| d.placement.is_none()));
    }

    #[test]
    fn bad_settings_are_refused_naming_the_flag() {
        let scenario = Scenario::parse(THREE, "sweep-intruders.toml").expect("the scenario parses");
        let refuse =
            |s: LayerSweepSettings| sweep_layers(&scenario, &s, &mut |_, _| {}).expect_err("refused");
        assert_eq!(refuse(settings(vec![], vec![1])), LayerSweepError::Empty);
        assert_eq!(refuse(settings(vec![1], vec![0])), LayerSweepError::Zero);
        assert_eq!(refuse(settings(vec![1], vec![4])), LayerSweepError::TooFew { asked: 4, has: 3 });
        assert!(refuse(settings(vec![1], vec![4]))
            .to_string()
            .starts_with("--intruders 4: the scenario has 3"));
    }

    #[test]
    fn one_copy_guarantees_one_intruder_and_two_copies_two() {
        let scenario = Scenario::parse(THREE, "sweep-intruders.toml").expect("the scenario parses");
        let report =
            sweep_layers(&scenario, &settings(vec![1, 2], vec![2]), &mut |_, _| {}).expect("the sweep");
        let seen: Vec<(usize, bool, usize)> =
            report.rows.iter().map(|r| (r.copies, r.feasible, r.guaranteed)).collect();
        assert_eq!(seen, [(1, false, 1), (2, true, 2)]);
        assert!(report.rows.iter().all(|r| r.missed_unexpected == 0), "{report}");
        assert_eq!(report.rows[1].missed, 0, "two layers, two intruders: {report}");
        assert!(report.to_string().contains("guaranteed"));
    }
}
