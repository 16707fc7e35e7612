//! The agent's state machine: events in, messages out.
//!
//! The agent acts on the newest intruder sample with its latest pose, under the lease it
//! holds. When its intruder data is older than `stale_after` (on its age clock) it stops
//! trusting it: it steers to the neutral point of its subsegment (the midpoint, the best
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

use barrier::{Barriers, Vec2, VelocityBounds};
use protocol::messages::{AgentState, Announce, Command, IntruderSample, Lease, LeaseAck, Pose};
use protocol::{DefenderId, IntruderId};

use crate::ages::SampleAges;
use barrier::Law;

use crate::lease::{decide, HeldLease, LeaseDecision};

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
    /// An intruder sample arrived at local time `now` (seconds, monotonic); `age` is how old
    /// it was on arrival, from its timestamp.
    Intruder { sample: IntruderSample, age: f64, now: f64 },
    /// This defender's own pose.
    Pose(Pose),
    /// A sim bridge's world: the samples of every intruder it simulates, with this defender's
    /// pose of the same tick when the world has one (it is handled as that pose, then the
    /// sample of the intruder the agent follows; `age` is that of the samples, which share
    /// their stamp).
    World { pose: Option<Pose>, samples: Vec<IntruderSample>, age: f64, now: f64 },
    /// A periodic clock tick at local time `now`: staleness is checked here.
    Tick { now: f64 },
    /// The process is stopping.
    Shutdown,
}

/// What the agent asks the network layer to send.
#[derive(Debug, Clone, PartialEq)]
pub enum AgentAction {
    Announce(Announce),
    Ack(LeaseAck),
    Command(Command),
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
    /// The tick and run time of that pose.
    pose_tick: Option<u64>,
    pose_time: Option<f64>,
    intruder: Option<IntruderSample>,
    last_sample_at: Option<f64>,
    degraded: bool,
    last_barriers: Option<Barriers>,
    ages: SampleAges,
    counters: AgentCounters,
    /// The newest sample was older on arrival than the lease's latency budget.
    budget_exceeded: bool,
    over_budget_samples: u64,
    /// The first intruder's id, followed without a lease.
    first: IntruderId,
}

impl Agent {
    pub fn new(config: AgentConfig) -> Self {
        Self {
            config,
            held: None,
            pose: None,
            pose_tick: None,
            pose_time: None,
            intruder: None,
            last_sample_at: None,
            degraded: false,
            last_barriers: None,
            ages: SampleAges::default(),
            counters: AgentCounters::default(),
            budget_exceeded: false,
            over_budget_samples: 0,
            first: IntruderId::first(),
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

    /// The intruder whose samples the agent answers: the one its lease names (its layer's,
    /// docs/multi-intruder.md), the first (`i1`) without a lease.
    pub fn follows(&self) -> &IntruderId {
        match self.held.as_ref().and_then(|h| h.lease.grant.as_ref()) {
            Some(grant) => &grant.intruder,
            None => &self.first,
        }
    }

    /// Handles one event and returns what to send.
    pub fn handle(&mut self, event: AgentEvent) -> Vec<AgentAction> {
        match event {
            AgentEvent::Started => vec![AgentAction::Announce(self.announce(false))],
            AgentEvent::Shutdown => vec![AgentAction::Announce(self.announce(true))],
            AgentEvent::Lease(lease) => self.on_lease(lease),
            AgentEvent::Pose(pose) => self.on_pose(pose),
            AgentEvent::Intruder { sample, age, now } => self.on_intruder(sample, age, now),
            AgentEvent::World { pose, samples, age, now } => {
                let mut actions = pose.map(|p| self.on_pose(p)).unwrap_or_default();
                if let Some(sample) = samples.into_iter().find(|s| s.intruder == *self.follows()) {
                    actions.extend(self.on_intruder(sample, age, now));
                }
                actions
            }
            AgentEvent::Tick { now } => self.on_tick(now),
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
        }
    }

    fn announce(&self, leaving: bool) -> Announce {
        Announce {
            defender: self.config.id.clone(),
            max_speed: self.config.max_speed,
            guard: self.config.guard,
            leaving,
        }
    }

    fn on_lease(&mut self, lease: Lease) -> Vec<AgentAction> {
        let c = &self.config;
        let decision = decide(&c.id, c.max_speed, c.guard, self.held.as_ref(), &lease);
        let (accepted, reason) = match decision {
            LeaseDecision::NotAddressed => {
                self.counters.leases_not_addressed += 1;
                return Vec::new();
            }
            LeaseDecision::Accept(held) => {
                let before = self.follows().clone();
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

    fn on_pose(&mut self, pose: Pose) -> Vec<AgentAction> {
        if pose.defender != self.config.id {
            self.counters.poses_not_addressed += 1;
            return Vec::new();
        }
        self.pose = Some(Vec2::from(pose.position));
        self.pose_tick = Some(pose.tick);
        self.pose_time = Some(pose.time);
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
        self.command(tick, age).into_iter().map(AgentAction::Command).collect()
    }

    /// Whether a sample of `age` is older than the held lease's latency budget (never for a
    /// lease without one).
    fn over_budget(&self, age: f64) -> bool {
        let budget = self.held.as_ref().and_then(|h| h.law.as_ref()).and_then(Law::latency_budget);
        budget.is_some_and(|tau| age > tau)
    }

    fn on_tick(&mut self, now: f64) -> Vec<AgentAction> {
        let since_sample = self.since_last_sample(now);
        let stale = match since_sample {
            Some(elapsed) => elapsed > self.config.stale_after,
            None => self.intruder.is_none() && self.held.as_ref().is_some_and(|h| h.law.is_some()),
        };
        if !stale {
            return Vec::new();
        }
        self.degraded = true;
        // A stale-data command is tagged with the tick of the last sample, which nobody waits
        // for any more (a lockstep bridge waits for the next one). Before the first sample there
        // is no tick to tag it with, and nothing to answer: the agent is degraded but silent,
        // and a driver holds the robot still.
        let (Some(sample), Some(elapsed)) = (&self.intruder, since_sample) else { return Vec::new() };
        let tick = sample.tick;
        self.command(tick, elapsed.max(0.0)).into_iter().map(AgentAction::Command).collect()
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

    /// The command for the current state, if the agent holds a lease and knows its pose.
    fn command(&mut self, tick: u64, sample_age: f64) -> Option<Command> {
        let held = self.held.as_ref()?;
        let x_d = self.pose?;
        let epoch = Some(held.epoch());
        let (u, barriers) = match (&held.law, &self.intruder, self.degraded) {
            (None, _, _) => (0.0, None),
            (Some(law), Some(sample), false) => {
                let (u, b) = law.command(&x_d, VelocityBounds::AT_REST, &Vec2::from(sample.position));
                (u, Some(b))
            }
            (Some(law), _, _) => (hold_neutral(law.nominal(), &x_d), None),
        };
        if barriers.is_some() {
            self.last_barriers = barriers;
        }
        let b = barriers.or(self.last_barriers).unwrap_or(Barriers { h_l: 0.0, h_r: 0.0 });
        let answered = self.intruder.as_ref();
        Some(Command {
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
        })
    }
}

/// Steers towards the neutral point of the subsegment at up to `v_D`, with the law's own gain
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
