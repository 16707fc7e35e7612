//! The agent's state machine: events in, messages out.
//!
//! The agent acts on the newest intruder sample with its latest pose, under the lease it
//! holds. When its intruder data is older than `stale_after` (on its age clock) it stops
//! trusting it: it steers to the neutral point of its stretch (the midpoint, the best
//! place against an intruder of unknown position) and marks its commands degraded, until a
//! fresh sample arrives.
//!
//! Under a lease with a timing budget (the robust law of `docs/robust-control.md`) the
//! guarantee holds only for samples at most `τ` old. A sample that arrives older than that
//! raises the budget alarm ([`AgentState::budget_exceeded`], counted in
//! `over_budget_samples`) and is treated like stale data: the agent holds the neutral point,
//! degraded, until a sample within the budget arrives. The age is the one measured on
//! arrival, from the sample's timestamp; the time the agent itself takes to answer is not in
//! it, so the budget should leave room for it (robust-control.md (A3)).
//!
//! The agent computes its law on board ([`barrier::Onboard`]): on its own velocity, which it
//! predicts from its poses and its own commands (the acceleration-limited law needs it), and
//! it watches the premises of its guarantee with four monitors ([`barrier::monitors`]): its
//! state outside the safe set, a stale sample, a stale or missing pose, a robot that does not
//! follow its commands. Each raised is an alarm on its stretch: every command carries them,
//! and the agent publishes them (`AgentAlarms`) at each change and every
//! [`ALARMS_AGAIN_AFTER`] while it holds a lease; the coordinator holds them.

use barrier::monitors::Findings;
use barrier::{Barriers, Law, Monitors, Onboard, Raised, Vec2};
use protocol::messages::{
    AgentAlarms, AgentState, Announce, Command, IntruderSample, Lease, LeaseAck, Pose, RaisedAlarm,
};
use protocol::{DefenderId, IntruderId, Now};

use crate::ages::SampleAges;
use crate::alarms::reason_of;
use crate::lease::{decide, HeldLease, LeaseDecision, Robot};

/// How often (s, the agent's clock) the alarms in force are published again while it holds a
/// lease, changed or not.
pub const ALARMS_AGAIN_AFTER: f64 = 0.5;

/// Who the agent is and how long it trusts intruder data.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentConfig {
    pub id: DefenderId,
    /// `v_D`.
    pub max_speed: f64,
    /// `s`.
    pub guard: f64,
    /// Seconds without a fresh intruder sample after which the agent degrades.
    pub stale_after: f64,
    /// The clock a sample's age is measured on.
    pub age_clock: AgeClock,
    /// How fast the robot changes its speed, m/s^2; `None`: at once (the paper's (2)).
    pub max_accel: Option<f64>,
    /// The accuracy of the intruder's tracker, m (what a grant must have been planned for).
    pub position_error: f64,
}

impl AgentConfig {
    /// The robot a grant must have been planned for.
    pub fn robot(&self) -> Robot {
        Robot {
            max_speed: self.max_speed,
            guard: self.guard,
            max_accel: self.max_accel,
            position_error: self.position_error,
        }
    }
}

/// The clock on which the agent measures how old an intruder sample is.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum AgeClock {
    /// The sample's own: [`AgeClock::Run`] for a sample whose source waits for the answers
    /// (`IntruderSample::lockstep`, a lockstep sim bridge), [`AgeClock::Wall`] otherwise.
    #[default]
    Source,
    /// The wall clock: on arrival, from the sample's stamp (the publisher's wall clock; the
    /// hosts' clocks must be synchronised). For a deployment, where time runs on its own.
    Wall,
    /// The run's clock: the time of the agent's newest pose minus the sample's time. For a
    /// lockstep simulation, whose world waits for the agents between ticks, so that the
    /// wall-clock time a message spends in transit is no age at all (and would make the
    /// agents' answers depend on the machine's load).
    Run,
}

impl AgeClock {
    /// Whether ages of `sample` are on the run's clock.
    fn on_run_clock(self, sample: &IntruderSample) -> bool {
        match self {
            AgeClock::Source => sample.lockstep,
            AgeClock::Wall => false,
            AgeClock::Run => true,
        }
    }
}

/// What happens to an agent.
#[derive(Debug, Clone, PartialEq)]
pub enum AgentEvent {
    /// The agent has started: it announces itself.
    Started,
    /// A lease arrived (possibly not addressed to this agent).
    Lease(Lease),
    /// An intruder sample arrived; `age` is how old it was on arrival, from its timestamp.
    Intruder { sample: IntruderSample, age: f64 },
    /// This defender's own pose arrived.
    Pose(Pose),
    /// A sim bridge's world: the samples of every intruder it simulates, with this defender's
    /// pose of the same tick when the world has one (it is handled as that pose, then the
    /// sample of the intruder the agent follows; `age` is that of the samples, which share
    /// their stamp).
    World { pose: Option<Pose>, samples: Vec<IntruderSample>, age: f64 },
    /// Time passed: staleness is checked here.
    Tick,
    /// The process is stopping.
    Shutdown,
}

/// What the agent asks the Zenoh shell to send.
#[derive(Debug, Clone, PartialEq)]
pub enum AgentAction {
    Announce(Announce),
    Ack(LeaseAck),
    Command(Command),
    /// Its own alarms, published on its `alarms` key, with the monitors `raised` and `cleared`
    /// since its last publication (each change, to be logged once).
    Alarms {
        alarms: AgentAlarms,
        raised: Raised,
        cleared: Raised,
    },
}

/// Counters of things the agent refused or ignored, for its status.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct AgentCounters {
    pub leases_refused: u64,
    pub leases_not_addressed: u64,
    pub poses_not_addressed: u64,
    /// Samples on the intruder key of an intruder other than the one the agent follows.
    pub samples_of_other_intruders: u64,
}

/// One defender agent.
#[derive(Debug, Clone)]
pub struct Agent {
    config: AgentConfig,
    held: Option<HeldLease>,
    pose: Option<Vec2>,
    /// The tick and run time of that pose, and the local time it arrived.
    pose_tick: Option<u64>,
    pose_time: Option<f64>,
    pose_at: Option<f64>,
    intruder: Option<IntruderSample>,
    last_sample_at: Option<f64>,
    degraded: bool,
    last_barriers: Option<Barriers>,
    ages: SampleAges,
    counters: AgentCounters,
    /// The local time of the first look at the clock under the lease held: silence counts
    /// from there until a first sample or pose arrives.
    watched_since: Option<f64>,
    /// The newest sample was older on arrival than the lease's latency budget.
    budget_exceeded: bool,
    over_budget_samples: u64,
    /// The first intruder's id, followed without a lease.
    first: IntruderId,
    /// The law on board, with what the agent knows of its velocity (with a lease that has one).
    onboard: Option<Onboard>,
    monitors: Monitors,
    /// The alarms last published, and when (local time).
    alarms_sent: Option<(Raised, f64)>,
}

impl Agent {
    pub fn new(config: AgentConfig) -> Self {
        Self {
            config,
            held: None,
            pose: None,
            pose_tick: None,
            pose_time: None,
            pose_at: None,
            intruder: None,
            last_sample_at: None,
            degraded: false,
            last_barriers: None,
            ages: SampleAges::default(),
            counters: AgentCounters::default(),
            watched_since: None,
            budget_exceeded: false,
            over_budget_samples: 0,
            first: IntruderId::first(),
            onboard: None,
            monitors: Monitors::default(),
            alarms_sent: None,
        }
    }

    pub fn id(&self) -> &DefenderId {
        &self.config.id
    }

    /// The lease the agent acts under.
    pub fn held(&self) -> Option<&HeldLease> {
        self.held.as_ref()
    }

    pub fn degraded(&self) -> bool {
        self.degraded
    }

    /// Whether the newest intruder sample arrived older than the lease's latency budget.
    pub fn budget_exceeded(&self) -> bool {
        self.budget_exceeded
    }

    pub fn counters(&self) -> AgentCounters {
        self.counters
    }

    /// The agent's own alarms in force.
    pub fn raised(&self) -> Raised {
        self.monitors.raised()
    }

    /// The intruder whose samples the agent answers: the one its lease names (its layer's,
    /// docs/multi-intruder.md), the first (`i1`) without a lease.
    pub fn follows(&self) -> &IntruderId {
        match self.held.as_ref().and_then(|h| h.lease.grant.as_ref()) {
            Some(grant) => &grant.intruder,
            None => &self.first,
        }
    }

    /// Handles one event at `now` (its monotonic reading, s, is the agent's local clock:
    /// staleness and silence are measured on it) and returns what to send.
    pub fn handle(&mut self, event: AgentEvent, now: Now) -> Vec<AgentAction> {
        let now = now.mono;
        match event {
            AgentEvent::Started => vec![AgentAction::Announce(self.announce(false))],
            AgentEvent::Shutdown => vec![AgentAction::Announce(self.announce(true))],
            AgentEvent::Lease(lease) => self.on_lease(lease),
            AgentEvent::Pose(pose) => self.on_pose(pose, now),
            AgentEvent::Intruder { sample, age } => self.on_intruder(sample, age, now),
            AgentEvent::World { pose, samples, age } => {
                let mut actions = pose.map(|p| self.on_pose(p, now)).unwrap_or_default();
                if let Some(sample) = samples.into_iter().find(|s| s.intruder == *self.follows()) {
                    actions.extend(self.on_intruder(sample, age, now));
                }
                actions
            }
            AgentEvent::Tick => self.on_tick(now),
        }
    }

    /// The agent's state, as it answers a state query.
    pub fn state(&self, dropped: u64) -> AgentState {
        AgentState {
            defender: self.config.id.clone(),
            max_speed: self.config.max_speed,
            guard: self.config.guard,
            lease: self.held.as_ref().map(|h| h.lease.clone()),
            degraded: self.degraded,
            h: self.last_barriers.map(|b| [b.h_l, b.h_r]),
            sample_age_p50: self.ages.median(),
            sample_age_max: self.ages.max(),
            dropped,
            budget_exceeded: self.budget_exceeded,
            over_budget_samples: self.over_budget_samples,
            max_accel: self.config.max_accel,
            position_error: self.config.position_error,
            raised: self.raised_alarms(),
        }
    }

    fn announce(&self, leaving: bool) -> Announce {
        Announce {
            defender: self.config.id.clone(),
            max_speed: self.config.max_speed,
            guard: self.config.guard,
            leaving,
            max_accel: self.config.max_accel,
            position_error: self.config.position_error,
        }
    }

    /// The alarms in force, with since when.
    fn raised_alarms(&self) -> Vec<RaisedAlarm> {
        self.monitors
            .raised()
            .iter()
            .filter_map(|m| Some(RaisedAlarm { reason: reason_of(m), since: self.monitors.since(m)? }))
            .collect()
    }

    fn on_lease(&mut self, lease: Lease) -> Vec<AgentAction> {
        let c = &self.config;
        let decision = decide(&c.id, &c.robot(), self.held.as_ref(), &lease);
        let (accepted, reason) = match decision {
            LeaseDecision::NotAddressed => {
                self.counters.leases_not_addressed += 1;
                return Vec::new();
            }
            LeaseDecision::Accept(held) => {
                let before = self.follows().clone();
                self.onboard = match (self.onboard.take(), held.law) {
                    (_, None) => None,
                    (Some(mut onboard), Some(law)) => {
                        onboard.rebind(law);
                        Some(onboard)
                    }
                    (None, Some(law)) => Some(Onboard::new(law)),
                };
                // What was watched was the old stretch's guarantee.
                self.monitors.reset(0.0);
                self.watched_since = None;
                self.held = Some(*held);
                if *self.follows() != before {
                    // The last sample is of the intruder it no longer follows: it is not
                    // answered again, and the agent holds its neutral point until the new
                    // intruder's first sample.
                    self.intruder = None;
                    self.last_sample_at = None;
                }
                (true, None)
            }
            LeaseDecision::Repeat => (true, None),
            LeaseDecision::Refuse(reason) => {
                self.counters.leases_refused += 1;
                (false, Some(reason))
            }
        };
        vec![AgentAction::Ack(LeaseAck { defender: lease.defender, epoch: lease.epoch, accepted, reason })]
    }

    fn on_pose(&mut self, pose: Pose, now: f64) -> Vec<AgentAction> {
        if pose.defender != self.config.id {
            self.counters.poses_not_addressed += 1;
            return Vec::new();
        }
        let position = Vec2::from(pose.position);
        if let Some(onboard) = self.onboard.as_mut() {
            onboard.pose(pose.time, &position, 0.0);
        }
        self.pose = Some(position);
        self.pose_tick = Some(pose.tick);
        self.pose_time = Some(pose.time);
        self.pose_at = Some(now);
        Vec::new()
    }

    fn on_intruder(&mut self, sample: IntruderSample, age: f64, now: f64) -> Vec<AgentAction> {
        // Several tracks can share the intruder key (docs/multi-intruder.md); the law reacts
        // to one intruder, and mixing tracks would make it jump between them.
        if sample.intruder != *self.follows() {
            self.counters.samples_of_other_intruders += 1;
            return Vec::new();
        }
        if self
            .intruder
            .as_ref()
            .is_some_and(|last| sample.tick < last.tick && sample.stamp_ns <= last.stamp_ns)
        {
            // Out of order: a newer sample is already in hand. (A lower tick stamped later is a
            // new run of the source, whose ticks start again: it is followed.)
            return Vec::new();
        }
        let age = match self.pose_time {
            Some(pose_time) if self.config.age_clock.on_run_clock(&sample) => pose_time - sample.time,
            _ => age,
        }
        .max(0.0);
        self.ages.record(age);
        self.last_sample_at = Some(now);
        self.budget_exceeded = self.over_budget(age);
        self.over_budget_samples += u64::from(self.budget_exceeded);
        self.degraded = self.budget_exceeded;
        let tick = sample.tick;
        self.intruder = Some(sample);
        self.command(tick, age, now)
    }

    /// Whether a sample of `age` is older than the held lease's latency budget (never for a
    /// lease without one).
    fn over_budget(&self, age: f64) -> bool {
        let budget = self.held.as_ref().and_then(|h| h.law.as_ref()).and_then(Law::latency_budget);
        budget.is_some_and(|tau| age > tau)
    }

    fn on_tick(&mut self, now: f64) -> Vec<AgentAction> {
        if self.held.is_some() {
            self.watched_since.get_or_insert(now);
        }
        let since_sample = self.since_last_sample(now);
        let stale = match since_sample {
            Some(elapsed) => elapsed > self.config.stale_after,
            None => self.intruder.is_none() && self.held.as_ref().is_some_and(|h| h.law.is_some()),
        };
        if !stale {
            // No command: what a tick can tell is that samples or poses stopped.
            let findings = self.silence(since_sample, now);
            return self.watch(findings, now);
        }
        self.degraded = true;
        // A stale-data command is tagged with the tick of the last sample, which nobody waits
        // for any more (a lockstep bridge waits for the next one). Before the first sample there
        // is no tick to tag it with, and nothing to answer: the agent is degraded but silent,
        // and a driver holds the robot still.
        let (Some(sample), Some(elapsed)) = (&self.intruder, since_sample) else {
            let findings = self.silence(since_sample, now);
            return self.watch(findings, now);
        };
        let tick = sample.tick;
        self.command(tick, elapsed.max(0.0), now)
    }

    /// What a look at the clock finds: samples or poses that stopped, or never came since the
    /// lease was first watched, for longer than a command may act (the lease's tolerated age
    /// plus its hold). A defender that never heard its tracker guarantees nothing either.
    fn silence(&self, since_sample: Option<f64>, now: f64) -> Findings {
        let Some(limit) = self.tolerated_silence() else { return Findings::default() };
        let watched = self.watched_since.map(|at| now - at);
        let stopped = |elapsed: Option<f64>| elapsed.or(watched).is_some_and(|e| e > limit).then_some(true);
        Findings {
            stale_sample: stopped(since_sample),
            stale_pose: stopped(self.pose_age(now)),
            ..Findings::default()
        }
    }

    /// The lease's tolerance, as the longest a sample or a pose may be missing: the age it
    /// tolerates plus the longest a command may act. `None` without a law.
    fn tolerated_silence(&self) -> Option<f64> {
        Some(self.law()?.tolerance().silence())
    }

    fn law(&self) -> Option<&Law> {
        self.held.as_ref()?.law.as_ref()
    }

    /// How old the newest pose is: on the run clock, the newest sample's time past the pose's
    /// (in lockstep, 0); on the wall clock, the local time since it arrived.
    fn pose_age(&self, now: f64) -> Option<f64> {
        let (pose_time, pose_at) = (self.pose_time?, self.pose_at?);
        match self.intruder.as_ref() {
            Some(sample) if self.config.age_clock.on_run_clock(sample) => {
                Some((sample.time - pose_time).max(0.0))
            }
            _ => Some(now - pose_at),
        }
    }

    /// The run clock's time now: the newest pose's, advanced by the local time since it
    /// arrived off a run clock (on one, no run time passes between poses).
    fn run_time(&self, now: f64) -> f64 {
        let (Some(pose_time), Some(pose_at)) = (self.pose_time, self.pose_at) else { return 0.0 };
        match self.intruder.as_ref() {
            Some(sample) if self.config.age_clock.on_run_clock(sample) => pose_time,
            _ => pose_time + (now - pose_at).max(0.0),
        }
    }

    /// Takes what the monitors found; returns the alarms to publish, when they changed or
    /// are due again.
    fn watch(&mut self, findings: Findings, now: f64) -> Vec<AgentAction> {
        if self.law().is_none() {
            self.monitors.reset(0.0);
            return Vec::new();
        }
        let time = self.run_time(now);
        let changed = !self.monitors.observe(time, &findings).is_empty();
        let due = self
            .alarms_sent
            .is_none_or(|(sent, at)| sent != self.monitors.raised() || now - at >= ALARMS_AGAIN_AFTER);
        if !(changed || due) {
            return Vec::new();
        }
        let (before, in_force) =
            (self.alarms_sent.map_or(Raised::default(), |(sent, _)| sent), self.raised());
        self.alarms_sent = Some((in_force, now));
        let epoch = self.held.as_ref().map(HeldLease::epoch);
        let alarms =
            AgentAlarms { defender: self.config.id.clone(), time, epoch, raised: self.raised_alarms() };
        vec![AgentAction::Alarms {
            alarms,
            raised: in_force.without(before),
            cleared: before.without(in_force),
        }]
    }

    /// How long ago the newest sample arrived, on the age clock: on the wall clock, local time
    /// since its arrival; on the run's clock, the newest pose's time minus the sample's time.
    /// A lockstep world that waits (for a slow agent, a lost message, a reconnecting link)
    /// does not make its intruder data stale: no run time passes.
    fn since_last_sample(&self, now: f64) -> Option<f64> {
        let sample = self.intruder.as_ref()?;
        if self.config.age_clock.on_run_clock(sample) {
            Some(self.pose_time? - sample.time)
        } else {
            self.last_sample_at.map(|at| now - at)
        }
    }

    /// The command for the current state, if the agent holds a lease and knows its pose, and
    /// the alarms its monitors then raise.
    fn command(&mut self, tick: u64, sample_age: f64, now: f64) -> Vec<AgentAction> {
        let Some(mut command) = self.compute(tick, sample_age, now) else {
            let findings = self.silence(self.since_last_sample(now), now);
            return self.watch(findings, now);
        };
        let mut actions = self.watch(command.1, now);
        command.0.alarms = self.monitors.raised().iter().map(reason_of).collect();
        actions.insert(0, AgentAction::Command(command.0));
        actions
    }

    /// The command, with what the monitors find in computing it.
    fn compute(&mut self, tick: u64, sample_age: f64, now: f64) -> Option<(Command, Findings)> {
        let held = self.held.as_ref()?;
        let x_d = self.pose?;
        let pose_time = self.pose_time.unwrap_or(0.0);
        let epoch = Some(held.epoch());
        let mut findings = Findings::default();
        let (u, barriers) = match (&held.law, &self.intruder, self.degraded, self.onboard.as_mut()) {
            (Some(_), Some(sample), false, Some(onboard)) => {
                let decision = onboard.command(pose_time, &x_d, &Vec2::from(sample.position));
                findings = decision.findings;
                (decision.u, Some(decision.barriers))
            }
            (Some(law), _, _, onboard) => {
                let u = hold_neutral(law.nominal(), &x_d);
                if let Some(onboard) = onboard {
                    onboard.sent(pose_time, u);
                }
                (u, None)
            }
            (None, ..) => (0.0, None),
        };
        if let Some(tolerance) = held.law.as_ref().map(Law::tolerance) {
            findings.stale_sample = Some(self.degraded || tolerance.sample_is_stale(sample_age));
            findings.stale_pose = self.pose_age(now).map(|age| age > tolerance.silence());
        }
        if barriers.is_some() {
            self.last_barriers = barriers;
        }
        let b = barriers.or(self.last_barriers).unwrap_or(Barriers { h_l: 0.0, h_r: 0.0 });
        let answered = self.intruder.as_ref();
        let command = Command {
            defender: self.config.id.clone(),
            tick,
            pose_tick: self.pose_tick?,
            u,
            h_l: b.h_l,
            h_r: b.h_r,
            epoch,
            degraded: self.degraded,
            sample_age,
            sample_time: answered.map_or(0.0, |s| s.time),
            sample_stamp_ns: answered.map_or(0, |s| s.stamp_ns),
            tolerance: held.lease.grant.as_ref().map(|g| g.tolerance),
            alarms: Vec::new(),
        };
        Some((command, findings))
    }
}

/// Steers towards the neutral point of the stretch at up to `v_D`, with the law's own gain
/// `γ` as the proportional gain (so the approach is as fast as the law's reactions; with a
/// budget `γ Δt <= 1`, so one held command does not overshoot).
fn hold_neutral(law: &barrier::GuardLaw, x_d: &Vec2) -> f64 {
    let seg = law.segment();
    let error = seg.along(&law.neutral_position()) - seg.along(x_d);
    barrier::equations::clamp_control(law.gamma() * error, law.defender().v_d())
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod budget_tests;

#[cfg(test)]
mod monitor_tests;
