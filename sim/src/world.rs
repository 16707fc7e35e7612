//! The simulated world: the intruder, the assigned defenders' kinematics, the oracle and the
//! statistics, stepped one control period at a time.
//!
//! The controls come from outside ([`Simulation::advance`] takes them as given), so the same
//! stepping serves the offline simulator, which computes them with the law in the same
//! process, and a networked bridge, whose controls come from agent processes. One step is:
//! record the statistics of the current state, hold each `u` over the step
//! (`x_D += u dt l̂`, the kinematics `ẋ_D = u l̂` of (58)), move the intruder (showing it
//! where the defenders were at the start of the step: an adversarial intruder reacts to
//! them, as the defenders react to it), and let the oracle judge the step.

use barrier::{Barriers, GuardLaw, Polygon, Vec2};
use coordinator::Plan;

use crate::adversary::{Field, FieldGuard, View};
use crate::motion::IntruderMotion;
use crate::oracle::{Crossing, Guard, Oracle};
use crate::stats::Statistics;

/// Why the simulation cannot be built or stepped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    #[error("dt must be a positive finite number of seconds, got {0}")]
    BadStep(f64),
    #[error("duration must be a positive finite number of seconds, got {0}")]
    BadDuration(f64),
    #[error("dt = {dt} s exceeds the duration {duration} s")]
    StepLongerThanRun { dt: f64, duration: f64 },
    #[error("expected one control per defender ({expected}), got {got}")]
    ControlCount { expected: usize, got: usize },
    #[error("the control of defender {defender} is not a finite number: {value}")]
    NonFiniteControl { defender: String, value: f64 },
}

/// One assigned defender: its identity, its law (subsegment, parameters, gain) and where it
/// is.
#[derive(Debug, Clone, PartialEq)]
pub struct Defender {
    pub id: String,
    pub law: GuardLaw,
    pub position: Vec2,
}

/// What a defender's controller sees of itself.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DefenderObservation {
    pub position: Vec2,
    pub barriers: Barriers,
}

/// The state at one tick, as published to the controllers.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    pub tick: u64,
    pub time: f64,
    pub intruder: Vec2,
    /// In the order of the plan's assignments.
    pub defenders: Vec<DefenderObservation>,
}

/// The world, one control period `dt` at a time.
#[derive(Debug, Clone)]
pub struct Simulation {
    defenders: Vec<Defender>,
    /// The barriers of the current state, kept in step with the positions.
    barriers: Vec<Barriers>,
    intruder: IntruderMotion,
    /// The perimeter and the subsegments, as an adversarial intruder sees them.
    field: Field,
    dt: f64,
    tick: u64,
    oracle: Oracle,
    stats: Statistics,
    crossings: Vec<Crossing>,
}

impl Simulation {
    /// The world at tick 0: each assigned defender at its planned position, the intruder at
    /// its initial state.
    pub fn new(polygon: &Polygon, plan: &Plan, intruder: IntruderMotion, dt: f64) -> Result<Self, SimError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SimError::BadStep(dt));
        }
        let defenders: Vec<Defender> = plan
            .assignments
            .iter()
            .map(|a| Defender { id: a.defender.clone(), law: a.law, position: a.position })
            .collect();
        let guards: Vec<Guard> = plan
            .assignments
            .iter()
            .map(|a| Guard { side: a.side, stretch: *a.law.segment(), s: a.law.defender().s() })
            .collect();
        let field = Field::new(polygon, field_guards(&guards, &defenders));
        let x_a = intruder.position();
        let barriers: Vec<Barriers> = defenders.iter().map(|d| d.law.barriers(&d.position, &x_a)).collect();
        let stats = Statistics::new(&barriers);
        Ok(Self {
            defenders,
            barriers,
            intruder,
            field,
            dt,
            tick: 0,
            oracle: Oracle::new(polygon, guards),
            stats,
            crossings: Vec::new(),
        })
    }

    pub fn dt(&self) -> f64 {
        self.dt
    }

    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// The time of the current tick, `tick · dt` (not accumulated, so it does not drift).
    pub fn time(&self) -> f64 {
        self.tick as f64 * self.dt
    }

    pub fn defenders(&self) -> &[Defender] {
        &self.defenders
    }

    pub fn intruder(&self) -> &IntruderMotion {
        &self.intruder
    }

    /// The perimeter and the subsegments, as the adversary sees them.
    pub fn field(&self) -> &Field {
        &self.field
    }

    /// Every crossing so far, in time order.
    pub fn crossings(&self) -> &[Crossing] {
        &self.crossings
    }

    pub fn statistics(&self) -> &Statistics {
        &self.stats
    }

    /// The current state: positions and each defender's barriers `h_L` (59), `h_R` (60).
    pub fn observe(&self) -> Observation {
        Observation {
            tick: self.tick,
            time: self.time(),
            intruder: self.intruder.position(),
            defenders: self
                .defenders
                .iter()
                .zip(&self.barriers)
                .map(|(d, b)| DefenderObservation { position: d.position, barriers: *b })
                .collect(),
        }
    }

    /// The controls of the offline simulator: the saturated law (67) on the current barriers.
    pub fn law_controls(&self) -> Vec<f64> {
        self.defenders.iter().zip(&self.barriers).map(|(d, b)| d.law.control(b)).collect()
    }

    /// One step of `dt` under the given controls (one per defender, in the plan's order,
    /// held constant over the step). Returns the crossings of this step.
    pub fn advance(&mut self, controls: &[f64]) -> Result<Vec<Crossing>, SimError> {
        self.check_controls(controls)?;
        self.stats.record_tick(&self.barriers, &self.ratios(controls));
        let before: Vec<Vec2> = self.defenders.iter().map(|d| d.position).collect();
        for (d, u) in self.defenders.iter_mut().zip(controls) {
            d.position += d.law.segment().unit() * (u * self.dt);
        }
        let after: Vec<Vec2> = self.defenders.iter().map(|d| d.position).collect();
        let (t0, x_a0) = (self.time(), self.intruder.position());
        self.sync_field();
        self.intruder.advance_watching(self.dt, &View { field: &self.field, defenders: &before });
        let x_a1 = self.intruder.position();
        self.stats.record_intruder_speed((x_a1 - x_a0).norm() / self.dt);
        let step = self.oracle.observe(t0, self.dt, &x_a0, &x_a1, &before, &after);
        self.stats.record_crossings(&step);
        self.crossings.extend_from_slice(&step);
        self.tick += 1;
        self.barriers = self.defenders.iter().map(|d| d.law.barriers(&d.position, &x_a1)).collect();
        Ok(step)
    }

    /// The statistics including the current (last) state, for the final report.
    pub fn final_statistics(&self) -> Statistics {
        let mut stats = self.stats.clone();
        stats.record_state(&self.barriers);
        stats
    }

    /// Keeps the adversary's field in step with the oracle's guards, which change when the
    /// assignments do during a run (`membership`).
    fn sync_field(&mut self) {
        let (ours, theirs) = (self.field.guards(), self.oracle.guards());
        let same = ours.len() == theirs.len()
            && ours.iter().zip(theirs).all(|(f, g)| (f.side, f.stretch, f.s) == (g.side, g.stretch, g.s));
        if !same {
            self.field.set_guards(field_guards(theirs, &self.defenders));
        }
    }

    fn ratios(&self, controls: &[f64]) -> Vec<f64> {
        self.defenders.iter().zip(controls).map(|(d, u)| u.abs() / d.law.defender().v_d()).collect()
    }

    fn check_controls(&self, controls: &[f64]) -> Result<(), SimError> {
        if controls.len() != self.defenders.len() {
            return Err(SimError::ControlCount { expected: self.defenders.len(), got: controls.len() });
        }
        match self.defenders.iter().zip(controls).find(|(_, u)| !u.is_finite()) {
            Some((d, u)) => Err(SimError::NonFiniteControl { defender: d.id.clone(), value: *u }),
            None => Ok(()),
        }
    }
}

mod membership;

/// The adversary's view of the oracle's guards, with each defender's top speed.
fn field_guards(guards: &[Guard], defenders: &[Defender]) -> Vec<FieldGuard> {
    guards
        .iter()
        .zip(defenders)
        .map(|(g, d)| FieldGuard { side: g.side, stretch: g.stretch, s: g.s, v_d: d.law.defender().v_d() })
        .collect()
}

#[cfg(test)]
#[path = "world_tests.rs"]
mod tests;
