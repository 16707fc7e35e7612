//! The simulated world: the intruder, the assigned defenders' kinematics, the oracle and the
//! statistics, stepped one control period at a time.
//!
//! With several intruders (docs/multi-intruder.md) each defender's law reacts to the intruder
//! of its layer (layer `j` to intruder `j`), every intruder moves and is judged by an oracle of
//! its own, and the crossings of an intruder beyond the plan's layers are *outnumbered*: a
//! miss of theirs is expected.
//!
//! The controls come from outside ([`Simulation::advance`] takes them as given), so the same
//! stepping serves the offline simulator, which computes them with the law in the same
//! process, and a networked bridge, whose controls come from agent processes. One step is:
//! record the statistics of the current state, hold each `u` over the step
//! (`x_D += u dt l̂`, the kinematics `ẋ_D = u l̂` of (58)), move the intruder (showing it
//! where the defenders were at the start of the step: an adversarial intruder reacts to
//! them, as the defenders react to it), and let the oracle judge the step.

use barrier::{Barriers, GuardLaw, Polygon, Segment, Vec2};
use planner::scenario::FIRST_INTRUDER;
use planner::Plan;

use crate::adversary::{Field, FieldGuard, View};
use crate::motion::IntruderMotion;
use crate::oracle::{Crossing, Guard, Oracle, ON_STRETCH};
use crate::stats::Statistics;
use arrivals::Arrivals;
pub(crate) use arrivals::Ends;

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
    #[error("a simulation needs at least one intruder")]
    NoIntruder,
    #[error("the thread stepping the intruders stopped before the end of the run")]
    IntruderThreadStopped,
}

/// The end of a step as a thread stepping the intruders ahead computed it
/// ([`Simulation::advance_to`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct IntrudersAhead<'a> {
    /// Where each intruder is, in the run's order.
    pub(crate) intruders_at: &'a [Vec2],
    /// The arrival time at each of the [`Simulation::arrival_ends`] from there.
    pub(crate) arrival_times: &'a [f64],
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
    /// The first intruder's position.
    pub intruder: Vec2,
    /// The further intruders' positions, in the run's order (empty with one intruder).
    pub others: Vec<Vec2>,
    /// In the order of the plan's assignments.
    pub defenders: Vec<DefenderObservation>,
}

/// A defender's direction of travel `l̂` and top speed `v_D`, as its law has them: read every
/// step, so kept at hand.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Drive {
    unit: Vec2,
    v_d: f64,
}

impl Drive {
    fn of(law: &GuardLaw) -> Self {
        Self { unit: law.segment().unit(), v_d: law.defender().v_d() }
    }
}

/// One intruder of a run: its id, its motion, and the oracle that judges its crossings (an
/// oracle remembers which side of each line its intruder was last on).
#[derive(Debug, Clone)]
struct Track {
    id: String,
    motion: IntruderMotion,
    oracle: Oracle,
}

/// The world, one control period `dt` at a time.
#[derive(Debug, Clone)]
pub struct Simulation {
    defenders: Vec<Defender>,
    /// The barriers of the current state, kept in step with the positions: each against the
    /// intruder its defender follows.
    barriers: Vec<Barriers>,
    /// Never empty; the first is the run's first intruder.
    intruders: Vec<Track>,
    /// Per defender, the index of the intruder its law reacts to: its layer's.
    follows: Vec<usize>,
    /// Where each intruder is now, in the order of `intruders` (read once per defender and step,
    /// so kept at hand).
    intruders_at: Vec<Vec2>,
    /// How many intruders have a layer of their own (the first ones); the others are
    /// outnumbered, but for the next one on the stretches of a partial layer.
    guarded: usize,
    /// The stretches of the plan's partial layer ([`Plan::beyond`]), which intruder `guarded`
    /// follows: its crossings there are guaranteed.
    partial: Vec<Segment>,
    /// The perimeter and the subsegments, as an adversarial intruder sees them.
    field: Field,
    dt: f64,
    tick: u64,
    stats: Statistics,
    crossings: Vec<Crossing>,
    /// What moving each defender takes, kept in step with its law.
    drives: Vec<Drive>,
    /// The defenders' positions at the start and at the end of the step being taken (reused
    /// from step to step).
    before: Vec<Vec2>,
    after: Vec<Vec2>,
    /// The ends of the subsegments, for the barriers of each step; kept in step with the laws.
    arrivals: Arrivals,
}

impl Simulation {
    /// The world at tick 0: each assigned defender at its planned position, the intruder at
    /// its initial state.
    pub fn new(polygon: &Polygon, plan: &Plan, intruder: IntruderMotion, dt: f64) -> Result<Self, SimError> {
        Self::with_intruders(polygon, plan, vec![(FIRST_INTRUDER.to_string(), intruder)], dt)
    }

    /// [`Simulation::new`] with several intruders, each with its id, the first first: the
    /// defenders of layer `j` follow intruder `j` (those of a layer beyond the intruders
    /// follow intruder `j mod m`), and intruders beyond the plan's layers are outnumbered.
    pub fn with_intruders(
        polygon: &Polygon,
        plan: &Plan,
        intruders: Vec<(String, IntruderMotion)>,
        dt: f64,
    ) -> Result<Self, SimError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SimError::BadStep(dt));
        }
        if intruders.is_empty() {
            return Err(SimError::NoIntruder);
        }
        let count = intruders.len();
        let follows: Vec<usize> = plan.assignments.iter().map(|a| a.layer % count).collect();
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
        let oracle = Oracle::new(polygon, guards);
        let intruders: Vec<Track> =
            intruders.into_iter().map(|(id, motion)| Track { id, motion, oracle: oracle.clone() }).collect();
        let intruders_at: Vec<Vec2> = intruders.iter().map(|t| t.motion.position()).collect();
        let barriers: Vec<Barriers> = defenders
            .iter()
            .zip(&follows)
            .map(|(d, &j)| d.law.barriers(&d.position, &intruders_at[j]))
            .collect();
        let stats = Statistics::with_intruders(&barriers, count);
        let drives = defenders.iter().map(|d| Drive::of(&d.law)).collect();
        let positions: Vec<Vec2> = defenders.iter().map(|d| d.position).collect();
        let arrivals = Arrivals::new(&defenders, &follows);
        Ok(Self {
            defenders,
            barriers,
            intruders,
            follows,
            intruders_at,
            guarded: plan.layers.min(count),
            partial: plan.beyond().into_iter().map(|(_, segment)| segment).collect(),
            field,
            dt,
            tick: 0,
            stats,
            crossings: Vec::new(),
            drives,
            before: positions.clone(),
            after: positions,
            arrivals,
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

    /// The first intruder.
    pub fn intruder(&self) -> &IntruderMotion {
        &self.intruders[0].motion
    }

    /// Every intruder with its id, the first first.
    pub fn intruders(&self) -> impl Iterator<Item = (&str, &IntruderMotion)> {
        self.intruders.iter().map(|t| (t.id.as_str(), &t.motion))
    }

    /// The intruders' ids, the first first.
    pub fn intruder_ids(&self) -> Vec<&str> {
        self.intruders.iter().map(|t| t.id.as_str()).collect()
    }

    /// Where the intruder that defender `index`'s law reacts to (its layer's) is now.
    pub fn followed_position(&self, index: usize) -> Vec2 {
        let followed = self.follows.get(index).copied().unwrap_or(0);
        self.intruders_at[followed]
    }

    /// The perimeter and the subsegments, as the adversary sees them.
    pub fn field(&self) -> &Field {
        &self.field
    }

    /// Every crossing so far, in time order.
    pub fn crossings(&self) -> &[Crossing] {
        &self.crossings
    }

    /// Each defender's barriers `h_L` (59), `h_R` (60) now, in index order.
    pub fn barriers(&self) -> &[Barriers] {
        &self.barriers
    }

    pub fn statistics(&self) -> &Statistics {
        &self.stats
    }

    /// The current state: positions and each defender's barriers `h_L` (59), `h_R` (60).
    pub fn observe(&self) -> Observation {
        Observation {
            tick: self.tick,
            time: self.time(),
            intruder: self.intruders_at[0],
            others: self.intruders_at[1..].to_vec(),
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
        let mut controls = Vec::with_capacity(self.defenders.len());
        self.law_controls_into(&mut controls);
        controls
    }

    /// [`Simulation::law_controls`] into `controls` (replacing what it held), so that a loop
    /// can reuse one buffer.
    pub fn law_controls_into(&self, controls: &mut Vec<f64>) {
        controls.clear();
        controls.extend(self.defenders.iter().zip(&self.barriers).map(|(d, b)| d.law.control(b)));
    }

    /// One step of `dt` under the given controls (one per defender, in the plan's order,
    /// held constant over the step). Returns the crossings of this step.
    pub fn advance(&mut self, controls: &[f64]) -> Result<Vec<Crossing>, SimError> {
        self.advance_with_late(controls, &[])
    }

    /// [`Simulation::advance`], where `late[i]` says defender `i` is late over the step
    /// ([`crate::lateness`]): a miss on its stretch is then expected.
    pub fn advance_with_late(&mut self, controls: &[f64], late: &[bool]) -> Result<Vec<Crossing>, SimError> {
        self.step(controls, late, None)
    }

    /// [`Simulation::advance`] to the intruders' positions at the end of the step, given in the
    /// run's order, with their arrival times at the [`Simulation::arrival_ends`] from there, for
    /// a run that steps their motions ahead on a thread of their own ([`crate::ahead`]). The
    /// motions held here stay where they were until [`Simulation::set_motions`] puts the stepped
    /// ones back.
    pub(crate) fn advance_to(
        &mut self,
        controls: &[f64],
        ahead: IntrudersAhead<'_>,
    ) -> Result<Vec<Crossing>, SimError> {
        debug_assert_eq!(ahead.intruders_at.len(), self.intruders.len(), "one position per intruder");
        debug_assert_eq!(ahead.arrival_times.len(), self.arrivals.ends().len(), "one time per end");
        self.step(controls, &[], Some(ahead))
    }

    /// The ends of the subsegments, where the barriers need the intruders' arrival times: what a
    /// thread stepping the intruders ahead times them at (unchanged in a run without changes of
    /// assignment).
    pub(crate) fn arrival_ends(&self) -> &Ends {
        self.arrivals.ends()
    }

    /// Whether some intruder's motion reacts to the defenders, so that it must be stepped with
    /// them.
    pub fn intruders_watch_defenders(&self) -> bool {
        self.intruders.iter().any(|t| t.motion.watches_defenders())
    }

    /// The intruders' motions as they are now, the first first.
    pub(crate) fn motions(&self) -> Vec<IntruderMotion> {
        self.intruders.iter().map(|t| t.motion.clone()).collect()
    }

    /// Puts back the intruders' motions, stepped elsewhere to the current tick.
    pub(crate) fn set_motions(&mut self, motions: Vec<IntruderMotion>) {
        for (track, motion) in self.intruders.iter_mut().zip(motions) {
            track.motion = motion;
        }
    }

    /// One step; the intruders move to `given` when it is there, else by their motions.
    fn step(
        &mut self,
        controls: &[f64],
        late: &[bool],
        given: Option<IntrudersAhead<'_>>,
    ) -> Result<Vec<Crossing>, SimError> {
        self.check_controls(controls)?;
        let speeds = self.drives.iter().map(|drive| drive.v_d);
        self.stats.record_tick(&self.barriers, controls.iter().copied().zip(speeds));
        let moves = self.defenders.iter_mut().zip(&self.drives).zip(controls);
        for (((d, drive), u), (before, after)) in moves.zip(self.before.iter_mut().zip(&mut self.after)) {
            *before = d.position;
            d.position += drive.unit * (u * self.dt);
            *after = d.position;
        }
        let t0 = self.time();
        let view = View { field: &self.field, defenders: &self.before };
        let mut step = Vec::new();
        for (j, track) in self.intruders.iter_mut().enumerate() {
            let x_a0 = self.intruders_at[j];
            let x_a1 = match &given {
                Some(ahead) => ahead.intruders_at[j],
                None => {
                    track.motion.advance_watching(self.dt, &view);
                    track.motion.position()
                }
            };
            self.intruders_at[j] = x_a1;
            self.stats.record_intruder_step(&(x_a1 - x_a0), self.dt);
            let crossings = track.oracle.observe_with_late(
                t0,
                self.dt,
                (&x_a0, &x_a1),
                (&self.before, &self.after),
                late,
            );
            let guarded = |c: &Crossing| {
                j < self.guarded
                    || j == self.guarded && self.partial.iter().any(|s| s.distance_to(&c.point) <= ON_STRETCH)
            };
            step.extend(crossings.into_iter().map(|c| Crossing {
                intruder: j,
                outnumbered: !guarded(&c),
                ..c
            }));
        }
        if self.intruders.len() > 1 {
            step.sort_by(|a, b| a.time.total_cmp(&b.time));
        }
        self.stats.record_crossings(&step);
        self.crossings.extend_from_slice(&step);
        self.tick += 1;
        match given {
            Some(ahead) => {
                self.arrivals.barriers_from_times(&self.defenders, ahead.arrival_times, &mut self.barriers)
            }
            None => self.arrivals.barriers_into(&self.defenders, &self.intruders_at, &mut self.barriers),
        }
        Ok(step)
    }

    /// The statistics including the current (last) state, for the final report.
    pub fn final_statistics(&self) -> Statistics {
        let mut stats = self.stats.clone();
        stats.record_state(&self.barriers);
        stats
    }

    /// Replaces the oracle's guards when the assignments change during a run (`membership`),
    /// and keeps the adversary's field, each defender's direction and the step's buffers in step
    /// with them.
    fn set_guards(&mut self, guards: Vec<Guard>) {
        self.field.set_guards(field_guards(&guards, &self.defenders));
        for track in &mut self.intruders {
            track.oracle.set_guards(guards.clone());
        }
        self.drives = self.defenders.iter().map(|d| Drive::of(&d.law)).collect();
        self.arrivals = Arrivals::new(&self.defenders, &self.follows);
        self.before = self.defenders.iter().map(|d| d.position).collect();
        self.after.clone_from(&self.before);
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

mod arrivals;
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
