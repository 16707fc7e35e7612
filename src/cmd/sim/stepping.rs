//! The bridge's two clocks. **Lockstep**: publish tick k (every pose, then the intruder),
//! wait for every leased defender's command for tick k, integrate one step; deterministic.
//! **Real time**: every `period` of wall time, apply the latest command of each defender
//! (zero-order hold), integrate, publish; commands arrive with real network delay, and a
//! defender whose commands stop for longer than the command timeout is stopped (u = 0), as a
//! robot's driver would.
//!
//! In both, the fleet may change during the run ([`super::roster`]): leases accepted,
//! agents lost and back, alarms raised and cleared.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail};
use barrier::Polygon;
use coordinator::Plan;
use protocol::messages::{Alarms, Announce, Command, IntruderSample, Lease, LeaseAck, Pose, SimClock};
use protocol::{keys, DefenderId, Site};
use serde::Serialize;
use sim::motion::IntruderMotion;
use sim::report::Report;
use sim::trace::Trace;
use sim::world::Simulation;
use tokio::sync::mpsc;
use zenoh::pubsub::Subscriber;
use zenoh::Session;

use super::roster::Roster;
use super::Timing;
use crate::net::inbox::on_own_key;
use crate::net::wire::{put, put_latest, unix_now_ns};
use crate::net::Inbox;

/// What reaches the bridge, in arrival order.
enum BridgeEvent {
    /// A command, with the instant it arrived (stamped in Zenoh's callback).
    Command(Command, Instant),
    Lease(Lease),
    Ack(LeaseAck),
    Liveliness(DefenderId, bool),
    /// The agent announced that it is leaving.
    Leaving(DefenderId),
    Alarms(Alarms),
}

/// How many times a lockstep tick is published again before the missing commands are held.
const LOCKSTEP_RETRIES: usize = 2;

/// How often (in simulated seconds) the run clock is published.
const CLOCK_EVERY: f64 = 0.01;

/// What the bridge adds to the simulation report about its own clock.
#[derive(Debug, Clone, Default, Serialize)]
pub struct BridgeStats {
    pub mode: &'static str,
    /// Lockstep ticks published again because some command did not arrive in time.
    pub tick_retries: u64,
    /// Lockstep ticks at which some command was still missing after every retry.
    pub tick_timeouts: u64,
    /// Commands that were missing at those ticks (the last command was held instead).
    pub missing_commands: u64,
    /// Real time: how far the simulation fell behind the wall clock at the end, s.
    pub lag: f64,
    /// Real time: from publishing an intruder sample to holding every defender's command for
    /// it, s (median, 99th percentile, maximum), over the samples every defender answered.
    pub command_latency: Option<Latency>,
    /// Real time: samples that some defender never answered (it answered a newer one).
    pub unanswered_samples: u64,
    /// Wall-clock seconds the run took.
    pub wall_time: f64,
    /// Undecodable messages received.
    pub dropped: u64,
    /// Joins, switches, departures and returns during the run.
    pub changes: Vec<super::roster::Change>,
}

/// Percentiles of a latency, s.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct Latency {
    pub p50: f64,
    pub p99: f64,
    pub max: f64,
    pub samples: usize,
}

impl Latency {
    pub fn of(mut values: Vec<f64>) -> Option<Latency> {
        if values.is_empty() {
            return None;
        }
        values.sort_by(f64::total_cmp);
        let at = |q: f64| values[((values.len() - 1) as f64 * q).round() as usize];
        Some(Latency { p50: at(0.5), p99: at(0.99), max: at(1.0), samples: values.len() })
    }
}

/// When each recent sample was published and how many defenders have answered it.
#[derive(Default)]
struct Answers {
    pending: std::collections::VecDeque<(u64, Instant, usize)>,
    latencies: Vec<f64>,
    unanswered: u64,
}

impl Answers {
    fn published(&mut self, tick: u64) {
        self.pending.push_back((tick, Instant::now(), 0));
    }

    /// Counts an answer to `tick`; when all `n` defenders have answered, its latency is kept
    /// and older samples still pending are counted as unanswered.
    fn answered(&mut self, tick: u64, arrived: Instant, n: usize) {
        let Some(pos) = self.pending.iter().position(|(t, _, _)| *t == tick) else { return };
        self.pending[pos].2 += 1;
        if self.pending[pos].2 == n {
            let (_, at, _) = self.pending[pos];
            self.latencies.push(arrived.saturating_duration_since(at).as_secs_f64());
            self.unanswered += pos as u64;
            self.pending.drain(..=pos);
        }
    }
}

/// What a run produces.
pub struct RunOutcome {
    pub report: Report,
    pub trace: Trace,
    pub stats: BridgeStats,
}

/// The bridge's state for one run.
pub struct Bridge<'a> {
    session: &'a Session,
    site: &'a Site,
    sim: Simulation,
    roster: Roster,
    trace: Trace,
    steps: u64,
    duration: f64,
    timing: &'a Timing,
    inbox: Inbox<BridgeEvent>,
    events: mpsc::Receiver<BridgeEvent>,
    _subscribers: Vec<Subscriber<()>>,
    lockstep: bool,
}

impl<'a> Bridge<'a> {
    pub async fn new(
        session: &'a Session,
        site: &'a Site,
        polygon: &Polygon,
        start: super::ready::Start,
        intruder: IntruderMotion,
        timing: &'a Timing,
    ) -> anyhow::Result<Bridge<'a>> {
        let plan: &Plan = &start.plan;
        let sim =
            Simulation::new(polygon, plan, intruder, timing.settings.dt()).map_err(|err| anyhow!("{err}"))?;
        let ids = plan
            .assignments
            .iter()
            .map(|a| {
                DefenderId::new(a.defender.as_str()).map_err(|err| anyhow!("defender {}: {err}", a.defender))
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        let roster = Roster::new(&ids, start.leases, start.alarms);
        let steps = timing.settings.steps();
        let trace = Trace::new(&sim, steps);
        let (inbox, events) = Inbox::new(1 << 16);
        let subscribers = subscribe(session, site, &inbox).await?;
        let duration = timing.settings.duration();
        Ok(Bridge {
            session,
            site,
            sim,
            roster,
            trace,
            steps,
            duration,
            timing,
            inbox,
            events,
            _subscribers: subscribers,
            lockstep: false,
        })
    }

    /// Tick by tick, waiting for the command of every guarding defender for each tick.
    pub async fn lockstep(mut self) -> anyhow::Result<RunOutcome> {
        self.lockstep = true;
        let started = Instant::now();
        let mut stats = BridgeStats { mode: "lockstep", ..BridgeStats::default() };
        let mut controls = Vec::new();
        let mut pace = self.timing.pace.map(tokio::time::interval);
        for tick in 0..self.steps {
            if let Some(pace) = pace.as_mut() {
                pace.tick().await;
            }
            let mut missing = 0;
            for attempt in 0..=LOCKSTEP_RETRIES {
                if attempt > 0 {
                    // A sample or its answers were lost (a link flapped): ask again; an agent
                    // answers the same tick with the same command.
                    stats.tick_retries += 1;
                    tracing::warn!(
                        tick,
                        missing,
                        attempt,
                        "commands missing at the tick timeout; publishing the tick again"
                    );
                }
                self.publish_state().await?;
                missing = self.collect(tick, &mut controls).await?;
                if missing == 0 {
                    break;
                }
            }
            if missing > 0 {
                stats.tick_timeouts += 1;
                stats.missing_commands += missing;
                tracing::warn!(tick, missing, "commands still missing; holding the last ones");
            }
            self.step(&mut controls).await?;
        }
        stats.wall_time = started.elapsed().as_secs_f64();
        Ok(self.finish(stats))
    }

    /// In real time: every `period`, the latest commands are held over the period's steps.
    pub async fn realtime(mut self) -> anyhow::Result<RunOutcome> {
        let started = Instant::now();
        let mut stats = BridgeStats { mode: "realtime", ..BridgeStats::default() };
        let period = Duration::from_secs_f64(self.timing.period);
        let substeps = ((self.timing.period / self.sim.dt()).round() as u64).max(1);
        let mut controls = Vec::new();
        let mut last_command: HashMap<usize, Instant> = HashMap::new();
        let mut answers = Answers::default();
        let mut clock = tokio::time::interval(period);
        clock.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Burst);
        while self.sim.tick() < self.steps {
            self.publish_state().await?;
            answers.published(self.sim.tick());
            clock.tick().await;
            while let Ok(event) = self.events.try_recv() {
                if let Some((command, arrived)) = self.apply(event) {
                    if let Some(i) = self.roster.guarding(&command.defender) {
                        self.roster.heard_from(i);
                        set(&mut controls, i, command.u);
                        last_command.insert(i, arrived);
                        answers.answered(command.tick, arrived, self.roster.guarding_count());
                    }
                }
            }
            self.roster.settle(&mut self.sim);
            // The driver's watchdog: no fresh command, no motion.
            for (&i, at) in &last_command {
                if at.elapsed() > self.timing.command_timeout {
                    set(&mut controls, i, 0.0);
                }
            }
            for _ in 0..substeps.min(self.steps - self.sim.tick()) {
                self.step(&mut controls).await?;
            }
        }
        stats.wall_time = started.elapsed().as_secs_f64();
        stats.lag = (stats.wall_time - self.duration).max(0.0);
        stats.unanswered_samples = answers.unanswered + answers.pending.len() as u64;
        stats.command_latency = Latency::of(answers.latencies);
        Ok(self.finish(stats))
    }

    /// Applies a fleet event to the world; hands back a command for the caller to use.
    fn apply(&mut self, event: BridgeEvent) -> Option<(Command, Instant)> {
        match event {
            BridgeEvent::Command(c, at) => return Some((c, at)),
            BridgeEvent::Lease(lease) => self.roster.on_lease(lease),
            BridgeEvent::Ack(ack) => self.roster.on_ack(&ack, &mut self.sim),
            BridgeEvent::Liveliness(id, alive) => self.roster.on_liveliness(&id, alive, &mut self.sim),
            BridgeEvent::Leaving(id) => self.roster.on_leaving(&id, &mut self.sim),
            BridgeEvent::Alarms(alarms) => self.roster.on_alarms(alarms, self.sim.time()),
        }
        None
    }

    /// Publishes the pose of every guarding defender for the current tick, then the intruder
    /// sample (in this order, so an agent answering the sample has its pose of the same tick).
    /// The world goes on when the network does not: a failed put is logged.
    async fn publish_state(&self) -> anyhow::Result<()> {
        if let Err(err) = self.try_publish_state().await {
            tracing::warn!(error = %err, "cannot publish the state");
        }
        Ok(())
    }

    async fn try_publish_state(&self) -> anyhow::Result<()> {
        let obs = self.sim.observe();
        for (i, id) in self.roster.guarding_ids() {
            let position = obs.defenders[i].position.into();
            let pose = Pose { defender: id.clone(), tick: obs.tick, time: obs.time, position };
            self.publish(&keys::pose(self.site, &id), &pose).await?;
        }
        let velocity = self.sim.intruder().velocity();
        let sample = IntruderSample {
            tick: obs.tick,
            time: obs.time,
            position: obs.intruder.into(),
            velocity: Some(velocity.into()),
            stamp_ns: unix_now_ns(),
        };
        self.publish(&keys::intruder(self.site), &sample).await
    }

    /// In lockstep every sample and pose must arrive (a lost one stalls the tick or changes its
    /// answer): they block under congestion. In real time only the newest matters: they drop.
    async fn publish<M: protocol::Message>(&self, key: &str, msg: &M) -> anyhow::Result<()> {
        if self.lockstep {
            put(self.session, key, msg).await
        } else {
            put_latest(self.session, key, msg).await
        }
    }

    /// Waits for the commands of `tick` from every guarding defender (the set may change while
    /// waiting); returns how many were missing at the timeout.
    async fn collect(&mut self, tick: u64, controls: &mut Vec<f64>) -> anyhow::Result<u64> {
        let mut answered: Vec<usize> = Vec::new();
        let deadline = tokio::time::Instant::now() + self.timing.tick_timeout;
        loop {
            let suspect_due = self.roster.settle(&mut self.sim).map(tokio::time::Instant::from_std);
            let waiting = self.roster.guarding_ids().iter().filter(|(i, _)| !answered.contains(i)).count();
            if waiting == 0 {
                return Ok(0);
            }
            let wake = suspect_due.map_or(deadline, |due| due.min(deadline));
            match tokio::time::timeout_at(wake, self.events.recv()).await {
                Ok(Some(event)) => {
                    let Some((command, _)) = self.apply(event) else { continue };
                    let Some(i) = self.roster.guarding(&command.defender) else { continue };
                    self.roster.heard_from(i);
                    if command.tick == tick && !answered.contains(&i) {
                        answered.push(i);
                        set(controls, i, command.u);
                    }
                }
                Ok(None) => bail!("the bridge's subscriptions closed"),
                Err(_) if tokio::time::Instant::now() < deadline => continue,
                Err(_) => return Ok(waiting as u64),
            }
        }
    }

    /// One step under `controls` (a defender that does not guard does not move).
    async fn step(&mut self, controls: &mut Vec<f64>) -> anyhow::Result<()> {
        controls.resize(self.sim.defenders().len(), 0.0);
        let guarding = self.roster.guarding_ids();
        for (i, u) in controls.iter_mut().enumerate() {
            if !guarding.iter().any(|(j, _)| *j == i) {
                *u = 0.0;
            }
        }
        let obs = self.sim.observe();
        self.trace.record(&obs, controls);
        self.sim.advance(controls).map_err(|err| anyhow!("{err}"))?;
        let every = (CLOCK_EVERY / self.sim.dt()).round().max(1.0) as u64;
        if self.sim.tick() % every == 0 {
            let clock = SimClock { tick: self.sim.tick(), time: self.sim.time(), done: false };
            if let Err(err) = put_latest(self.session, &keys::sim_clock(self.site), &clock).await {
                tracing::warn!(error = %err, "cannot publish the run clock");
            }
        }
        Ok(())
    }

    fn finish(self, mut stats: BridgeStats) -> RunOutcome {
        stats.dropped = self.inbox.dropped();
        stats.changes = self.roster.changes.clone();
        let report = self.roster.finish(Report::from_simulation(&self.sim, self.duration));
        RunOutcome { report, trace: self.trace, stats }
    }
}

/// `controls[i] = u`, growing the vector for defenders that joined.
fn set(controls: &mut Vec<f64>, i: usize, u: f64) {
    if controls.len() <= i {
        controls.resize(i + 1, 0.0);
    }
    controls[i] = u;
}

/// The bridge's subscriptions, all into one inbox so that their order is kept.
async fn subscribe(
    session: &Session,
    site: &Site,
    inbox: &Inbox<BridgeEvent>,
) -> anyhow::Result<Vec<Subscriber<()>>> {
    Ok(vec![
        // A command counts only on its own defender's key.
        inbox
            .subscribe(session, keys::agent_commands(site), |c: Command, s| {
                on_own_key(s, &c.defender).then(|| BridgeEvent::Command(c, Instant::now()))
            })
            .await?,
        inbox
            .subscribe(session, keys::leases(site), |l: Lease, s| {
                on_own_key(s, &l.defender).then_some(BridgeEvent::Lease(l))
            })
            .await?,
        inbox
            .subscribe(session, keys::agent_acks(site), |a: LeaseAck, s| {
                on_own_key(s, &a.defender).then_some(BridgeEvent::Ack(a))
            })
            .await?,
        inbox
            .subscribe(session, keys::agent_announces(site), |a: Announce, s| {
                (a.leaving && on_own_key(s, &a.defender)).then_some(BridgeEvent::Leaving(a.defender))
            })
            .await?,
        inbox.subscribe(session, keys::alarms(site), |a: Alarms, _| Some(BridgeEvent::Alarms(a))).await?,
        inbox
            .liveliness(session, keys::alive_agents(site), |alive, key| {
                keys::defender_of(key).map(|id| BridgeEvent::Liveliness(id, alive))
            })
            .await?,
    ])
}
