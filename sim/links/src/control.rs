//! The offline simulator with the control loop of a deployed agent: commands at a period
//! longer than the integration step, held in between (zero-order hold), computed from
//! intruder samples that cross an impaired link, and sent to the actuator over another.
//!
//! paper-notes 7 measured what this costs the paper's law; robust-control.md derives the law that
//! pays for it. This module runs either, on the same world, so that the two can be compared
//! (and `lab::sweep` does so over a range of latencies).
//!
//! One tick of the integration step `dt` is, for each defender:
//! 1. the tracker's sample of the intruder (its position at this tick, stamped with the
//!    tick's time) goes into the defender's **sample link**;
//! 2. at a control tick (every `period / dt` ticks, from tick 0) the agent takes every sample
//!    due on its link, keeps the newest by timestamp (samples may arrive out of order), and
//!    sends the command computed from it and from its exact own position into its
//!    **command link**;
//! 3. the actuator takes every command due on its link and applies the newest by computation
//!    time, holding it until a newer one arrives.
//!
//! Before its first sample arrives an agent knows where the intruder was at `t = 0` (the run
//! starts with the intruder in view: that sample's age never exceeds the link's delay);
//! before the first command arrives the defender stands still. With perfect links and
//! `period = dt` the run is exactly [`world::run::run_offline`].
//!
//! **The robust law's budget.** The theorem of robust-control.md (A2)-(A4) needs the age of
//! the sample behind each command at the instant the command takes effect, plus the error of
//! the own position it used over `v_D`, to be at most `τ`, and the time between commands taking
//! effect to be at most `Δt`. The agent's position is exact when it computes, and the defender
//! moves at up to `v_D` while the command crosses its link, so on the tick grid, without loss,
//! these are ([`default_budget`]), with `c = ⌈(command latency + command jitter) / dt⌉ dt`:
//!
//! ```text
//! τ  = ⌈(sample latency + sample jitter) / dt⌉ dt + 2 c
//! Δt = period + ⌈command jitter / dt⌉ dt
//! ```
//!
//! Loss has no bound (a lost sample makes the next command use an older one, a lost command
//! holds the previous one longer), and command jitter above the period reorders commands
//! (the older one is then never applied and a hold can last longer than `Δt`); neither is in
//! the default budget. The report gives the largest age and hold the run actually saw
//! ([`judge::report::control::WorstTiming`]), so a run outside its budget shows it.

use barrier::robust::{bounds, Budget, RobustError};
use barrier::Polygon;
use planner::Plan;

use judge::report::control::LawName;
use world::motion::IntruderMotion;
use world::run::{Outcome, RunSettings};
use world::simulation::{SimError, Simulation};
use world::trace::Trace;

use crate::agent::Agents;
use crate::ends::Links;

/// Relative slack when checking that the period is a whole number of steps.
const WHOLE_STEPS: f64 = 1e-6;
/// Slack (in steps) when rounding a delay up to the tick grid.
const GRID_SLACK: f64 = 1e-9;

/// The law every agent of a controlled loop builds on its stretch: the paper's, or the robust
/// law for a timing budget. (Each defender's built law, on its stretch, is a `barrier::Law`;
/// the report names this one by its [`LawName`].)
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LoopLaw {
    /// The paper's law (48)/(67), saturated, with the gain (63).
    Nominal,
    /// The robust law of robust-control.md, built for this budget.
    Robust(Budget),
}

impl LoopLaw {
    pub fn name(&self) -> LawName {
        match self {
            LoopLaw::Nominal => LawName::Nominal,
            LoopLaw::Robust(_) => LawName::Robust,
        }
    }
}

/// Why a controlled run cannot be set up or run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error("the control period must be a positive finite number of seconds, got {0}")]
    BadPeriod(f64),
    #[error("the control period {period} s is not a whole number of integration steps of {dt} s")]
    PeriodNotWholeSteps { period: f64, dt: f64 },
    #[error("defender {defender}: the robust law cannot be used: {reason}")]
    Robust { defender: String, reason: String },
    #[error("the robust budget: {0}")]
    Budget(RobustError),
}

/// The control period and law, and the links.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlSettings {
    period: f64,
    steps_per_command: u64,
    law: LoopLaw,
    links: Links,
}

impl ControlSettings {
    /// `period` must be a whole number (at least 1) of integration steps `dt`.
    pub fn new(dt: f64, period: f64, law: LoopLaw, links: Links) -> Result<Self, ControlError> {
        Ok(Self { period, steps_per_command: whole_steps(period, dt)?, law, links })
    }

    pub fn period(&self) -> f64 {
        self.period
    }

    /// How many integration steps each command is held for.
    pub fn steps_per_command(&self) -> u64 {
        self.steps_per_command
    }

    pub fn law(&self) -> &LoopLaw {
        &self.law
    }

    pub fn links(&self) -> &Links {
        &self.links
    }
}

fn whole_steps(period: f64, dt: f64) -> Result<u64, ControlError> {
    if !(period.is_finite() && period > 0.0) {
        return Err(ControlError::BadPeriod(period));
    }
    let ratio = period / dt;
    let steps = ratio.round();
    if steps < 1.0 || (ratio - steps).abs() > WHOLE_STEPS * steps {
        return Err(ControlError::PeriodNotWholeSteps { period, dt });
    }
    Ok(steps as u64)
}

/// `delay` rounded up to the tick grid of `dt`.
fn on_grid(delay: f64, dt: f64) -> f64 {
    (delay / dt - GRID_SLACK).ceil().max(0.0) * dt
}

/// The budget the robust law needs for these links at this period, without loss (see the
/// module documentation): the largest age of a command at its effect and the largest time
/// between commands taking effect, on the tick grid. A command's age counts its own-position
/// error over `v_D` (A4, `crate::lateness`): the agent's exact position when it computed the
/// command is as old as the command's delay when it takes effect, and at up to `v_D` that is
/// the same delay again.
pub fn default_budget(dt: f64, period: f64, links: &Links) -> Result<Budget, ControlError> {
    whole_steps(period, dt)?;
    let latency = on_grid(links.samples.max_delay(), dt) + 2.0 * on_grid(links.commands.max_delay(), dt);
    let hold = period + on_grid(links.commands.jitter, dt);
    Budget::new(latency, hold).map_err(ControlError::Budget)
}

/// The fleet's largest tolerable latency at a control period `Δt` with exact own positions:
/// the least (R15) `τ_max = δ_max(ℓ) - Δt` over the plan's assignments, with the defender
/// that sets it. `None` for a plan without assignments.
pub fn fleet_max_latency(plan: &Plan, period: f64) -> Option<(f64, String)> {
    plan.assignments
        .iter()
        .map(|a| {
            let (d, lim) = (a.law.defender(), a.law.limits());
            let tau =
                bounds::max_latency(a.law.length(), d.s(), d.v_d(), lim.v_a(), lim.epsilon(), period, 0.0);
            (tau, a.defender.clone())
        })
        .min_by(|x, y| x.0.total_cmp(&y.0))
}

/// Simulates `plan` against `intruder` with the control loop of `control`. `progress(done,
/// total)` is called about a hundred times along the way.
pub fn run_controlled(
    polygon: &Polygon,
    plan: &Plan,
    intruder: IntruderMotion,
    settings: RunSettings,
    control: &ControlSettings,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Outcome, ControlError> {
    let first = vec![(planner::scenario::FIRST_INTRUDER.to_string(), intruder)];
    run_controlled_against(polygon, plan, first, settings, control, progress)
}

/// [`run_controlled`] against several intruders, each with its id, the first first: each agent
/// senses the intruder its layer follows (layer `j`, intruder `j`), through its own links.
pub fn run_controlled_against(
    polygon: &Polygon,
    plan: &Plan,
    intruders: Vec<(String, IntruderMotion)>,
    settings: RunSettings,
    control: &ControlSettings,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Outcome, ControlError> {
    let mut sim = Simulation::with_intruders(polygon, plan, intruders, settings.dt())?
        .with_robot_accel(settings.robot_accel());
    let mut agents = Agents::new(&sim, plan, control)?;
    let steps = settings.steps();
    let mut trace = Trace::new(&sim, steps);
    let every = (steps / 100).max(1);
    for tick in 0..steps {
        let now = sim.time();
        agents.sense(now, |i| sim.followed_position(i));
        if tick % control.steps_per_command() == 0 {
            agents.command(now, sim.defenders());
        }
        let controls = agents.actuate(now, sim.defenders());
        let standing = agents.standing_over_step(now, sim.dt(), sim.barriers());
        if trace.samples(tick) {
            trace.record(&sim.observe(), &controls);
        }
        sim.advance_with(&controls, &standing)?;
        if (tick + 1) % every == 0 {
            progress(tick + 1, steps);
        }
    }
    let mut report = sim.report(settings.duration());
    report.control = Some(agents.report(plan, control, sim.time()));
    report.late = agents.late_episodes();
    Ok(Outcome { report, trace })
}

#[cfg(test)]
#[path = "control_tests.rs"]
mod tests;
