//! The sim bridge as a state machine: it stands in for the world between the agent processes.
//! It integrates the intruder's motion and each defender's kinematics from the commands the
//! agents send, says what to publish (the intruder sample, each defender's pose, the run
//! clock), follows the fleet's leases and liveliness, and judges every crossing with the same
//! interception oracle as the offline simulator.
//!
//! Like the agent and the coordinator it is plain Rust: [`Bridge::handle`] takes one
//! [`Event`] and the time ([`Now`]) and returns the [`Action`]s to carry out, in order. It
//! has no clock and does no I/O; the `perimeter sim` shell decodes what arrives, feeds it,
//! publishes what comes back, and wakes it when it asks ([`Action::WakeAt`]).
//!
//! # Two clocks
//! - **Lockstep** ([`lockstep`]): publish tick k (the intruder sample with every pose), wait
//!   for every guarding defender's command for tick k, integrate; a tick whose commands are
//!   missing at its deadline is published again, twice, before the missing ones are held.
//!   Deterministic: the same report as `perimeter simulate` with the same flags.
//! - **Real time** ([`realtime`]): every period of the bridge's clock, apply the latest
//!   command of each defender (zero-order hold), integrate, publish; a defender whose commands
//!   stop for longer than the command timeout is stopped, as a robot's driver would.
//!
//! # Layout
//! - [`start`]: what a run starts from (the plan the held leases make).
//! - [`roster`]: the fleet during the run: leases, liveliness, departures, alarms, and the
//!   classification of misses as expected (alarmed) or not.
//! - [`network`]: the emulated links between the world and the agents.
//! - [`stats`]: what the bridge adds to the report about its clock and network.
//! - `late`: the bridge as a driver that measures the age of what it executes, and raises
//!   `late` for a defender outside its lease's tolerance.

mod late;
pub mod lockstep;
pub mod network;
pub mod realtime;
pub mod roster;
pub mod start;
pub mod stats;

use barrier::Polygon;
use judge::oracle::Standing;
use links::Links;
use protocol::messages::{Alarms, Command, IntruderSample, Lateness, Lease, LeaseAck, Pose, SimClock, World};
use protocol::{DefenderId, IntruderId, Now};
use world::motion::IntruderMotion;
use world::simulation::{SimError, Simulation};
use world::trace::Trace;

use network::EmulatedNetwork;
use roster::Roster;
use start::Start;
use stats::{BridgeStats, Mode};

/// How often (in simulated seconds) the run clock is published.
const CLOCK_EVERY: f64 = 0.01;

/// The timing of a run, validated by the shell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    pub mode: Mode,
    /// Simulated seconds asked for.
    pub duration: f64,
    /// Integration steps of the run.
    pub steps: u64,
    /// The integration step, s.
    pub dt: f64,
    /// Real time: the period of the loop, s.
    pub period: f64,
    /// Time between the samples the agents answer, s, and in lockstep in steps.
    pub control_period: f64,
    pub steps_per_command: u64,
    /// The emulated links between the world and the agents.
    pub links: Links,
    /// Lockstep: how long to wait for one attempt at a tick's commands, s.
    pub tick_timeout: f64,
    /// Real time: a defender whose last command is older than this is stopped, s.
    pub command_timeout: f64,
    /// Lockstep: the least time per tick on the bridge's clock, s.
    pub pace: Option<f64>,
    /// The acceleration every simulated robot has, whatever its lease declares (`None`: as
    /// declared).
    pub robot_accel: Option<f64>,
}

/// What happens to the bridge.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// The run begins.
    Start,
    /// A defender's command, on its own key.
    Command(Command),
    /// A lease the coordinator granted (or revoked).
    Lease(Lease),
    /// A defender accepted (or refused) a lease.
    Ack(LeaseAck),
    /// A defender's liveliness token appeared or vanished.
    Liveliness { defender: DefenderId, alive: bool },
    /// A defender announced that it is leaving.
    Leaving(DefenderId),
    /// The coordinator's alarms.
    Alarms(Alarms),
    /// The time asked for by [`Action::WakeAt`] has come.
    Timer,
}

/// What the bridge asks the shell to do, in order.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// Publish the world: the intruder samples the agents are to answer, with every guarding
    /// defender's pose of the same tick.
    World(World),
    /// Publish the run clock.
    Clock(SimClock),
    /// Publish how old what a defender executes is (on its `lateness` key).
    Lateness(Lateness),
    /// Feed [`Event::Timer`] at this time of the bridge's clock (replaces any earlier ask).
    WakeAt(f64),
    /// The run is over: take [`Bridge::finish`].
    Finished,
}

/// What a bridge run produces: the run's report and trace, as the offline simulator's, and
/// what the bridge adds about its clock and network.
pub struct Outcome {
    pub run: world::run::Outcome,
    pub stats: BridgeStats,
}

/// Why a run cannot go on.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BridgeError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error("defender {defender}: {reason}")]
    Defender { defender: String, reason: String },
    #[error("intruder: {0}")]
    Intruder(String),
}

/// The bridge's state for one run.
pub struct Bridge {
    sim: Simulation,
    /// The simulation's intruders' ids, as the samples carry them.
    intruder_ids: Vec<IntruderId>,
    roster: Roster,
    network: EmulatedNetwork,
    trace: Trace,
    settings: Settings,
    stats: BridgeStats,
    /// The bridge's clock when the run started.
    started: Option<f64>,
    clock_every: u64,
    lockstep: lockstep::State,
    realtime: realtime::State,
    late: late::Late,
    finished: bool,
}

impl Bridge {
    /// A run of `start` on `polygon` against `intruders`, each with its id, the first (`i1`)
    /// first: layer `j` of the start's plan is simulated against intruder `j`, as offline.
    pub fn new(
        polygon: &Polygon,
        start: Start,
        intruders: Vec<(String, IntruderMotion)>,
        settings: Settings,
    ) -> Result<Bridge, BridgeError> {
        let sim = Simulation::with_intruders(polygon, &start.plan, intruders, settings.dt)?
            .with_robot_accel(settings.robot_accel);
        let ids = start
            .plan
            .assignments
            .iter()
            .map(|a| {
                DefenderId::new(a.defender.as_str()).map_err(|err| BridgeError::Defender {
                    defender: a.defender.clone(),
                    reason: err.to_string(),
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let roster = Roster::new(&ids, start.leases, start.alarms);
        let intruder_ids = sim
            .intruder_ids()
            .into_iter()
            .map(|id| IntruderId::new(id).map_err(|err| BridgeError::Intruder(err.to_string())))
            .collect::<Result<Vec<_>, _>>()?;
        let network = EmulatedNetwork::new(settings.links, Sighting::of(&sim, &intruder_ids, 0));
        let trace = Trace::new(&sim, settings.steps);
        let clock_every = (CLOCK_EVERY / sim.dt()).round().max(1.0) as u64;
        let stats = BridgeStats { mode: settings.mode, ..BridgeStats::default() };
        Ok(Bridge {
            sim,
            intruder_ids,
            roster,
            network,
            trace,
            settings,
            stats,
            started: None,
            clock_every,
            lockstep: lockstep::State::default(),
            realtime: realtime::State::default(),
            late: late::Late::default(),
            finished: false,
        })
    }

    /// Handles one event at `now`; returns what to do, in order.
    pub fn handle(&mut self, event: Event, now: Now) -> Result<Vec<Action>, BridgeError> {
        let mut out = Vec::new();
        if self.finished {
            return Ok(out);
        }
        match event {
            Event::Start => self.start(now, &mut out)?,
            Event::Timer => self.timer(now, &mut out)?,
            Event::Command(command) => self.command(command, now, &mut out)?,
            other => {
                self.fleet_event(other, now);
                self.after_fleet_event(now, &mut out)?;
            }
        }
        Ok(out)
    }

    /// The run's report, trace and bridge statistics; `now` is when it ended.
    pub fn finish(self, now: Now) -> Outcome {
        let mut stats = self.stats;
        stats.wall_time = now.mono - self.started.unwrap_or(now.mono);
        if self.settings.mode == Mode::Realtime {
            stats.lag = (stats.wall_time - self.settings.duration).max(0.0);
            (stats.command_latency, stats.unanswered_samples) = self.realtime.answers.finish();
        }
        stats.changes = self.roster.changes.clone();
        let lockstep = self.settings.mode == Mode::Lockstep;
        let end = if lockstep { self.sim.time() } else { stats.wall_time };
        stats.network = Some(self.network.report(self.settings.control_period, end, lockstep));
        let mut report = self.sim.report(self.settings.duration);
        report.late = self.late.episodes();
        let report = self.roster.finish(report);
        Outcome { run: world::run::Outcome { report, trace: self.trace }, stats }
    }

    fn start(&mut self, now: Now, out: &mut Vec<Action>) -> Result<(), BridgeError> {
        if self.started.is_some() {
            return Ok(());
        }
        self.started = Some(now.mono);
        match self.settings.mode {
            Mode::Lockstep => self.lockstep_start(now, out),
            Mode::Realtime => self.realtime_start(now, out),
        }
    }

    fn timer(&mut self, now: Now, out: &mut Vec<Action>) -> Result<(), BridgeError> {
        if self.started.is_none() {
            return Ok(());
        }
        match self.settings.mode {
            Mode::Lockstep => self.lockstep_timer(now, out),
            Mode::Realtime => self.realtime_timer(now, out),
        }
    }

    fn command(&mut self, command: Command, now: Now, out: &mut Vec<Action>) -> Result<(), BridgeError> {
        self.stats.degraded_commands += u64::from(command.degraded);
        let Some(i) = self.roster.guarding(&command.defender) else { return Ok(()) };
        self.roster.heard_from(i, now.mono);
        if self.started.is_none() {
            return Ok(());
        }
        match self.settings.mode {
            Mode::Lockstep => self.lockstep_answer(i, &command, now, out),
            Mode::Realtime => {
                self.realtime_command(i, &command, now);
                Ok(())
            }
        }
    }

    /// Applies a change of the fleet (a lease, an acknowledgement, liveliness, a departure,
    /// alarms) to the world.
    fn fleet_event(&mut self, event: Event, now: Now) {
        match event {
            Event::Lease(lease) => self.roster.on_lease(lease, now.mono),
            Event::Ack(ack) => self.roster.on_ack(ack, now.mono, &mut self.sim),
            Event::Liveliness { defender, alive } => {
                self.roster.on_liveliness(&defender, alive, now.mono, &mut self.sim)
            }
            Event::Leaving(defender) => self.roster.on_leaving(&defender, &mut self.sim),
            Event::Alarms(alarms) => self.roster.on_alarms(alarms, self.sim.time()),
            Event::Start | Event::Timer | Event::Command(_) => {}
        }
    }

    /// A fleet event may complete a lockstep tick (a defender it waited for stopped) or bring
    /// a suspect's deadline forward.
    fn after_fleet_event(&mut self, now: Now, out: &mut Vec<Action>) -> Result<(), BridgeError> {
        if self.started.is_none() {
            return Ok(());
        }
        match self.settings.mode {
            Mode::Lockstep => self.lockstep_recheck(now, out),
            Mode::Realtime => {
                self.realtime_wake(out);
                Ok(())
            }
        }
    }

    /// The control of every simulated defender over the step from `now`: what its actuator
    /// holds if it guards, 0 otherwise (and a defender that stopped forgets its command).
    fn actuate(&mut self, now: f64) -> Vec<f64> {
        (0..self.sim.defenders().len())
            .map(|i| {
                if self.roster.is_guarding(i) {
                    let position = self.sim.defenders()[i].position;
                    self.network.actuate(i, now, position)
                } else {
                    self.network.release(i);
                    0.0
                }
            })
            .collect()
    }

    /// The tracker's samples of every intruder now, stamped `unix_ns`.
    fn sighting(&self, unix_ns: u64) -> Sighting {
        Sighting::of(&self.sim, &self.intruder_ids, unix_ns)
    }

    /// The pose of every guarding defender for the current tick, in index order.
    fn poses(&self) -> Vec<Pose> {
        let (tick, time, defenders) = (self.sim.tick(), self.sim.time(), self.sim.defenders());
        self.roster
            .guarding_ids()
            .into_iter()
            .map(|(i, id)| Pose { defender: id, tick, time, position: defenders[i].position.into() })
            .collect()
    }

    /// One integration step under `controls` at `mono` on the bridge's clock: who is late
    /// over it, the step, and the run clock every [`CLOCK_EVERY`].
    fn step(&mut self, controls: &mut Vec<f64>, mono: f64, out: &mut Vec<Action>) -> Result<(), BridgeError> {
        controls.resize(self.sim.defenders().len(), 0.0);
        let late = self.late_over_step(mono, out);
        let standing: Vec<Standing> = late
            .into_iter()
            .enumerate()
            .map(|(i, late)| Standing { late, raised: self.network.raised(i) })
            .collect();
        if self.trace.samples(self.sim.tick()) {
            self.trace.record(&self.sim.observe(), controls);
        }
        self.sim.advance_with(controls, &standing)?;
        if self.sim.tick() % self.clock_every == 0 {
            out.push(Action::Clock(SimClock { tick: self.sim.tick(), time: self.sim.time(), done: false }));
        }
        Ok(())
    }

    /// Ends the run. (The shell publishes the report, then the clock that says `done`.)
    fn done(&mut self, out: &mut Vec<Action>) {
        self.finished = true;
        out.push(Action::Finished);
    }

    /// The simulation, for inspection.
    pub fn simulation(&self) -> &Simulation {
        &self.sim
    }

    /// The statistics so far.
    pub fn stats(&self) -> &BridgeStats {
        &self.stats
    }
}

/// The tracker's samples of every intruder at one instant: the first intruder's (`i1`), then
/// the others' in the scenario's order. They travel together, as one tracker's output, and
/// cross the emulated sample link together.
#[derive(Debug, Clone, PartialEq)]
pub struct Sighting {
    pub first: IntruderSample,
    pub others: Vec<IntruderSample>,
}

impl Sighting {
    /// Every intruder of `sim` now, named by `ids` (the simulation's, validated), stamped
    /// `unix_ns` on the wall clock.
    fn of(sim: &Simulation, ids: &[IntruderId], unix_ns: u64) -> Sighting {
        let mut samples = sim.intruders().zip(ids).map(|((_, motion), intruder)| IntruderSample {
            tick: sim.tick(),
            time: sim.time(),
            position: motion.position().into(),
            velocity: Some(motion.velocity().into()),
            stamp_ns: unix_ns,
            lockstep: false,
            intruder: intruder.clone(),
        });
        // A simulation has at least one intruder, and the ids are its own.
        let first = samples.next().unwrap_or_else(|| unreachable!("a simulation without an intruder"));
        Sighting { first, others: samples.collect() }
    }

    /// The sighting with `change` applied to every sample (a tick, a stamp, the lockstep flag).
    fn map(self, change: impl Fn(IntruderSample) -> IntruderSample) -> Sighting {
        Sighting { first: change(self.first), others: self.others.into_iter().map(change).collect() }
    }

    /// When the samples were taken, on the run's clock.
    fn time(&self) -> f64 {
        self.first.time
    }

    /// The world of these samples with `poses`.
    fn world(self, poses: Vec<Pose>) -> World {
        World { sample: self.first, poses, others: self.others }
    }
}

/// `controls[i] = u`, growing the vector for defenders that joined.
fn set(controls: &mut Vec<f64>, i: usize, u: f64) {
    if controls.len() <= i {
        controls.resize(i + 1, 0.0);
    }
    controls[i] = u;
}

#[cfg(test)]
mod tests;
