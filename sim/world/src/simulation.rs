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
//! (`x_D += u dt l̂`, the kinematics `ẋ_D = u l̂` of (58); for a robot of limited acceleration
//! the actuator (D1) of docs/robust-control.md, its velocity moving towards `u`), move the
//! intruder (showing it where the defenders were at the start of the step: an adversarial
//! intruder reacts to them, as the defenders react to it), and let the oracle judge the step.
//!
//! A robot's acceleration is what its plan declares (`max_accel`), unless the run imposes
//! another on every robot ([`Simulation::with_robot_accel`]): a limit the plan does not know,
//! which the defenders' own monitors must then notice.

use barrier::dynamics::bounds::{accel_barriers, actuate};
use barrier::{Barriers, GuardLaw, Law, Polygon, Vec2, VelocityBounds};
use planner::scenario::FIRST_INTRUDER;
use planner::Plan;

use crate::adversary::{Field, FieldGuard, View};
use crate::motion::IntruderMotion;
use arrivals::Arrivals;
pub(crate) use arrivals::Ends;
use judge::alarms::{AlarmEpisode, AlarmLog};
use judge::oracle::{Crossing, Guard, Standing};
use judge::referee::{Referee, Step};
use judge::report::{CrossingRecord, Names, Report};
use judge::stats::Statistics;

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

/// One assigned defender: its identity, its law (stretch, parameters, gain: for an
/// acceleration-limited defender the paper's law at its cruise speed), the acceleration that
/// law was planned for, where it is and how fast it moves.
#[derive(Debug, Clone, PartialEq)]
pub struct Defender {
    pub id: String,
    pub law: GuardLaw,
    /// The acceleration its law's barriers (D3) carry; `None`: the paper's barriers.
    pub max_accel: Option<f64>,
    pub position: Vec2,
    /// Its velocity along its stretch's direction `l̂`, m/s.
    pub velocity: f64,
}

impl Defender {
    /// A defender at rest at `position` under `law`.
    pub fn at_rest(id: String, law: &Law, position: Vec2) -> Self {
        Self { id, law: *law.nominal(), max_accel: law.max_accel(), position, velocity: 0.0 }
    }

    /// The barriers its law keeps non-negative, from the paper's (59)/(60) of its law: those
    /// themselves, or (D3) with its lags at its true velocity.
    fn law_barriers(&self, paper: Barriers) -> Barriers {
        match self.max_accel {
            None => paper,
            Some(a) => {
                accel_barriers(paper, VelocityBounds::exact(self.velocity), self.law.defender().v_d(), a)
            }
        }
    }
}

/// What a defender's controller sees of itself.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DefenderObservation {
    pub position: Vec2,
    /// Its velocity along `l̂`, which a real driver does not report: for the simulators'
    /// own traces and tests.
    pub velocity: f64,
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

/// A defender's direction of travel `l̂` and speed `v_D` as its law has them, and its robot's
/// acceleration (`INFINITY`: it takes its setpoint at once): read every step, so kept at hand.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Drive {
    unit: Vec2,
    v_d: f64,
    accel: f64,
}

impl Drive {
    /// `defender`'s drive, on a robot of acceleration `robot_accel` when the run imposes one.
    fn of(defender: &Defender, robot_accel: Option<f64>) -> Self {
        let law = &defender.law;
        let accel = robot_accel.or(defender.max_accel).unwrap_or(f64::INFINITY);
        Self { unit: law.segment().unit(), v_d: law.defender().v_d(), accel }
    }
}

/// One intruder of a run: its id and its motion.
#[derive(Debug, Clone)]
struct Track {
    id: String,
    motion: IntruderMotion,
}

/// The world, one control period `dt` at a time.
#[derive(Debug, Clone)]
pub struct Simulation {
    defenders: Vec<Defender>,
    /// The paper's barriers (59)/(60) of each defender's law (at its law's speed) in the current
    /// state, kept in step with the positions: each against the intruder its defender follows.
    paper: Vec<Barriers>,
    /// The barriers each law keeps non-negative: `paper`, or (D3) at the defenders' velocities.
    barriers: Vec<Barriers>,
    /// Never empty; the first is the run's first intruder.
    intruders: Vec<Track>,
    /// Per defender, the index of the intruder its law reacts to: its layer's.
    follows: Vec<usize>,
    /// Where each intruder is now, in the order of `intruders` (read once per defender and step,
    /// so kept at hand).
    intruders_at: Vec<Vec2>,
    /// Where each intruder was at the start of the step being taken (reused from step to step).
    intruders_from: Vec<Vec2>,
    /// The perimeter and the stretches, as an adversarial intruder sees them.
    field: Field,
    dt: f64,
    tick: u64,
    /// The judge of every step: the oracles, the statistics, the crossings.
    referee: Referee,
    /// What moving each defender takes, kept in step with its law.
    drives: Vec<Drive>,
    /// The defenders' positions at the start and at the end of the step being taken (reused
    /// from step to step).
    before: Vec<Vec2>,
    after: Vec<Vec2>,
    /// The ends of the stretches, for the barriers of each step; kept in step with the laws.
    arrivals: Arrivals,
    /// The acceleration every robot has, whatever its plan declares (`None`: as declared).
    robot_accel: Option<f64>,
    /// Each defender's own alarms over the run, from the standing of every step.
    alarm_logs: Vec<AlarmLog>,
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
            .map(|a| Defender::at_rest(a.defender.clone(), &a.agent_law(), a.position))
            .collect();
        let guards: Vec<Guard> = plan
            .assignments
            .iter()
            .map(|a| Guard { side: a.side, stretch: *a.law.segment(), s: a.law.defender().s() })
            .collect();
        let field = Field::new(polygon, field_guards(&guards, &defenders));
        let intruders: Vec<Track> = intruders.into_iter().map(|(id, motion)| Track { id, motion }).collect();
        let intruders_at: Vec<Vec2> = intruders.iter().map(|t| t.motion.position()).collect();
        let paper: Vec<Barriers> = defenders
            .iter()
            .zip(&follows)
            .map(|(d, &j)| d.law.barriers(&d.position, &intruders_at[j]))
            .collect();
        let barriers: Vec<Barriers> = defenders.iter().zip(&paper).map(|(d, b)| d.law_barriers(*b)).collect();
        let partial = plan.beyond().into_iter().map(|(_, segment)| segment).collect();
        let referee =
            Referee::new(polygon, guards, count, &barriers).with_layers(plan.layers.min(count), partial);
        let drives = defenders.iter().map(|d| Drive::of(d, None)).collect();
        let positions: Vec<Vec2> = defenders.iter().map(|d| d.position).collect();
        let arrivals = Arrivals::new(&defenders, &follows);
        Ok(Self {
            defenders,
            paper,
            barriers,
            intruders,
            follows,
            intruders_from: intruders_at.clone(),
            intruders_at,
            field,
            dt,
            tick: 0,
            referee,
            drives,
            before: positions.clone(),
            after: positions,
            arrivals,
            robot_accel: None,
            alarm_logs: Vec::new(),
        })
    }

    /// The same world with every robot changing its speed at most at `accel` m/s^2 (D1),
    /// whatever its plan declares (`None`: as declared).
    pub fn with_robot_accel(mut self, accel: Option<f64>) -> Self {
        self.robot_accel = accel;
        self.drives = self.defenders.iter().map(|d| Drive::of(d, accel)).collect();
        self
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

    /// The perimeter and the stretches, as the adversary sees them.
    pub fn field(&self) -> &Field {
        &self.field
    }

    /// Every crossing so far, in time order.
    pub fn crossings(&self) -> &[Crossing] {
        self.referee.crossings()
    }

    /// Each defender's paper barriers `h_L` (59), `h_R` (60) now, of its law at its law's
    /// speed (without the lags of (D3)), in index order: what its agent computes from its pose
    /// and sample.
    pub fn paper_barriers(&self) -> &[Barriers] {
        &self.paper
    }

    /// Each defender's barriers now, in index order: `h_L` (59), `h_R` (60), or for an
    /// acceleration-limited law (D3) at the defender's true velocity.
    pub fn barriers(&self) -> &[Barriers] {
        &self.barriers
    }

    pub fn statistics(&self) -> &Statistics {
        self.referee.statistics()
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
                .map(|(d, b)| DefenderObservation {
                    position: d.position,
                    velocity: d.velocity,
                    barriers: *b,
                })
                .collect(),
        }
    }

    /// The saturated law (67) on the current barriers, defender by defender: the paper's law,
    /// as tests and tools that step a world without agents use it (an offline run computes
    /// each defender's command on board, `barrier::Onboard`).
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
        self.advance_with(controls, &[])
    }

    /// [`Simulation::advance`], where `standing[i]` says whether defender `i` is late over the
    /// step ([`crate::lateness`]) and which of its monitors are raised: a miss on its stretch
    /// is then expected.
    pub fn advance_with(
        &mut self,
        controls: &[f64],
        standing: &[Standing],
    ) -> Result<Vec<Crossing>, SimError> {
        self.step(controls, standing, None)
    }

    /// [`Simulation::advance`] to the intruders' positions at the end of the step, given in the
    /// run's order, with their arrival times at the [`Simulation::arrival_ends`] from there, for
    /// a run that steps their motions ahead on a thread of their own ([`crate::ahead`]). The
    /// motions held here stay where they were until [`Simulation::set_motions`] puts the stepped
    /// ones back.
    pub(crate) fn advance_to(
        &mut self,
        controls: &[f64],
        standing: &[Standing],
        ahead: IntrudersAhead<'_>,
    ) -> Result<Vec<Crossing>, SimError> {
        debug_assert_eq!(ahead.intruders_at.len(), self.intruders.len(), "one position per intruder");
        debug_assert_eq!(ahead.arrival_times.len(), self.arrivals.ends().len(), "one time per end");
        self.step(controls, standing, Some(ahead))
    }

    /// The ends of the stretches, where the barriers need the intruders' arrival times: what a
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
        standing: &[Standing],
        given: Option<IntrudersAhead<'_>>,
    ) -> Result<Vec<Crossing>, SimError> {
        self.check_controls(controls)?;
        self.log_alarms(standing);
        let moves = self.defenders.iter_mut().zip(&self.drives).zip(controls);
        for (((d, drive), &u), (before, after)) in moves.zip(self.before.iter_mut().zip(&mut self.after)) {
            *before = d.position;
            if drive.accel.is_infinite() {
                d.position += drive.unit * (u * self.dt);
                d.velocity = u;
            } else {
                let (moved, velocity) = actuate(d.velocity, u, drive.accel, self.dt);
                d.position += drive.unit * moved;
                d.velocity = velocity;
            }
            *after = d.position;
        }
        let view = View { field: &self.field, defenders: &self.before };
        self.intruders_from.clone_from(&self.intruders_at);
        for (j, track) in self.intruders.iter_mut().enumerate() {
            self.intruders_at[j] = match &given {
                Some(ahead) => ahead.intruders_at[j],
                None => {
                    track.motion.advance_watching(self.dt, &view);
                    track.motion.position()
                }
            };
        }
        let step = Step {
            time: self.time(),
            dt: self.dt,
            barriers: &self.barriers,
            intruders: Some((&self.intruders_from, &self.intruders_at)),
            defenders: (&self.before, &self.after),
            standing,
        };
        let speeds = self.drives.iter().map(|drive| drive.v_d);
        let step = self.referee.judge(step, controls.iter().copied().zip(speeds));
        self.tick += 1;
        match given {
            Some(ahead) => {
                self.arrivals.barriers_from_times(&self.defenders, ahead.arrival_times, &mut self.paper)
            }
            None => self.arrivals.barriers_into(&self.defenders, &self.intruders_at, &mut self.paper),
        }
        for ((b, paper), d) in self.barriers.iter_mut().zip(&self.paper).zip(&self.defenders) {
            *b = d.law_barriers(*paper);
        }
        Ok(step)
    }

    /// Each defender's alarms of the step about to be taken, as `standing` gives them (a
    /// defender without an entry has none).
    fn log_alarms(&mut self, standing: &[Standing]) {
        let time = self.time();
        for (i, d) in self.defenders.iter().enumerate() {
            if self.alarm_logs.len() <= i {
                self.alarm_logs.push(AlarmLog::new(d.id.clone()));
            }
            let raised = standing.get(i).map_or_else(Default::default, |s| s.raised);
            self.alarm_logs[i].observe(time, raised);
        }
    }

    /// Every episode a defender's own alarm was raised, defender by defender in index order.
    pub fn alarm_episodes(&self) -> Vec<AlarmEpisode> {
        self.alarm_logs.iter().flat_map(|log| log.episodes().iter().cloned()).collect()
    }

    /// The report of this run, asked to last `duration` seconds, including its current (final)
    /// state.
    pub fn report(&self, duration: f64) -> Report {
        let ids: Vec<&str> = self.defenders.iter().map(|d| d.id.as_str()).collect();
        let intruders = self.intruder_ids();
        let named = Names { defenders: &ids, intruders: &intruders };
        let crossings = self.crossings().iter().map(|c| CrossingRecord::new(c, &named)).collect();
        let report = Report::from_statistics(&self.final_statistics(), &named, crossings, self.dt, duration);
        Report { alarms: self.alarm_episodes(), ..report }
    }

    /// The statistics including the current (last) state, for the final report.
    pub fn final_statistics(&self) -> Statistics {
        self.referee.final_statistics(&self.barriers)
    }

    /// Replaces the oracle's guards when the assignments change during a run (`membership`),
    /// and keeps the adversary's field, each defender's direction and the step's buffers in step
    /// with them.
    fn set_guards(&mut self, guards: Vec<Guard>) {
        self.field.set_guards(field_guards(&guards, &self.defenders));
        self.referee.set_guards(guards);
        self.drives = self.defenders.iter().map(|d| Drive::of(d, self.robot_accel)).collect();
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
#[path = "simulation_tests.rs"]
mod tests;
