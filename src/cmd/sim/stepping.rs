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
use sim::control::ends::Setpoint;
use sim::motion::IntruderMotion;
use sim::report::Report;
use sim::trace::Trace;
use sim::world::Simulation;
use tokio::sync::mpsc;
use zenoh::pubsub::Subscriber;
use zenoh::Session;

use super::network::EmulatedNetwork;
use super::roster::Roster;
use super::stats::{Answers, BridgeStats, Latency};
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
    network: EmulatedNetwork,
    trace: Trace,
    steps: u64,
    duration: f64,
    timing: &'a Timing,
    stats: BridgeStats,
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
        let network = EmulatedNetwork::new(timing.links, intruder_sample(&sim));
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
            network,
            trace,
            steps,
            duration,
            timing,
            stats: BridgeStats::default(),
            inbox,
            events,
            _subscribers: subscribers,
            lockstep: false,
        })
    }

    /// Tick by tick, on simulated time: every tick's sample enters the emulated sample link;
    /// at every control tick the newest sample the agents have is published with the poses,
    /// and the bridge waits for every guarding defender's command for it, which then crosses
    /// that defender's command link. Each step applies what each actuator holds.
    pub async fn lockstep(mut self) -> anyhow::Result<RunOutcome> {
        self.lockstep = true;
        self.stats.mode = "lockstep";
        let started = Instant::now();
        let mut pace = self.timing.pace.map(tokio::time::interval);
        for tick in 0..self.steps {
            if let Some(pace) = pace.as_mut() {
                pace.tick().await;
            }
            let now = self.sim.time();
            self.network.sense(now, intruder_sample(&self.sim));
            if tick % self.timing.steps_per_command == 0 {
                let sample = self.network.newest_sample(now).clone();
                self.control_tick(tick, now, sample).await?;
            }
            let mut controls = self.actuate(now);
            self.step(&mut controls).await?;
        }
        self.stats.wall_time = started.elapsed().as_secs_f64();
        Ok(self.finish())
    }

    /// One lockstep control tick: asks every guarding defender to answer `sample` (taken
    /// earlier when the sample link delays it) as tick `tick`, again if answers are missing;
    /// a defender that never answers keeps its last command.
    async fn control_tick(&mut self, tick: u64, now: f64, sample: IntruderSample) -> anyhow::Result<()> {
        let sample_time = sample.time;
        let asked =
            IntruderSample { tick, stamp_ns: stamp_aged(now - sample_time), lockstep: true, ..sample };
        let mut answers = Vec::new();
        for attempt in 0..=LOCKSTEP_RETRIES {
            if attempt > 0 {
                // A sample or its answers were lost (a link flapped): ask again; an agent
                // answers the same tick with the same command.
                self.stats.tick_retries += 1;
                let missing = self.roster.guarding_count().saturating_sub(answers.len());
                tracing::warn!(
                    tick,
                    missing,
                    attempt,
                    "commands missing at the tick timeout; publishing the tick again"
                );
            }
            self.publish_poses().await;
            self.publish_sample(&asked).await;
            if self.collect(tick, &mut answers).await? == 0 {
                break;
            }
        }
        let missing = self.roster.guarding_count().saturating_sub(answers.len()) as u64;
        if missing > 0 {
            self.stats.tick_timeouts += 1;
            self.stats.missing_commands += missing;
            tracing::warn!(tick, missing, "commands still missing; holding the last ones");
        }
        for (i, u) in answers {
            self.network.command(i, now, Setpoint { computed_at: now, sample_time, u });
        }
        Ok(())
    }

    /// In real time: every `period` of wall time, the commands that arrived cross their
    /// emulated links and the world advances under what each actuator holds; the samples
    /// cross theirs and are published the moment they arrive, in arrival order (a late one
    /// after a newer one, as a network reorders them).
    pub async fn realtime(mut self) -> anyhow::Result<RunOutcome> {
        self.stats.mode = "realtime";
        let started = Instant::now();
        let run_time = || started.elapsed().as_secs_f64();
        let period = Duration::from_secs_f64(self.timing.period);
        let substeps = ((self.timing.period / self.sim.dt()).round() as u64).max(1);
        let mut last_command: HashMap<usize, Instant> = HashMap::new();
        let mut answers = Answers::default();
        let mut clock = tokio::time::interval(period);
        clock.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Burst);
        self.sense_and_publish(run_time(), &mut answers).await;
        while self.sim.tick() < self.steps {
            let due = self
                .network
                .next_sample_due()
                .map(|t| tokio::time::Instant::from_std(started) + Duration::from_secs_f64(t));
            tokio::select! {
                _ = clock.tick() => {}
                _ = tokio::time::sleep_until(due.unwrap_or_else(tokio::time::Instant::now)), if due.is_some() => {
                    self.publish_arrivals(run_time(), &mut answers).await;
                    continue;
                }
            }
            while let Ok(event) = self.events.try_recv() {
                let Some((command, arrived)) = self.apply(event) else { continue };
                let Some(i) = self.roster.guarding(&command.defender) else { continue };
                self.roster.heard_from(i);
                let at = arrived.saturating_duration_since(started).as_secs_f64();
                self.network.command(i, at, Setpoint { computed_at: at, sample_time: at, u: command.u });
                last_command.insert(i, arrived);
                answers.answered(command.tick, arrived, self.roster.guarding_count());
            }
            self.roster.settle(&mut self.sim);
            // After the drain: every command that arrived has been sent into its link by now.
            let mut controls = self.actuate(run_time());
            // The driver's watchdog: no fresh command, no motion.
            for (&i, at) in &last_command {
                if at.elapsed() > self.timing.command_timeout {
                    set(&mut controls, i, 0.0);
                }
            }
            for _ in 0..substeps.min(self.steps - self.sim.tick()) {
                self.step(&mut controls).await?;
            }
            self.sense_and_publish(run_time(), &mut answers).await;
        }
        self.stats.wall_time = started.elapsed().as_secs_f64();
        self.stats.lag = (self.stats.wall_time - self.duration).max(0.0);
        self.stats.unanswered_samples = answers.unanswered + answers.pending.len() as u64;
        self.stats.command_latency = Latency::of(answers.latencies);
        Ok(self.finish())
    }

    /// Real time: the poses now, the intruder sample into its link, and what has arrived.
    async fn sense_and_publish(&mut self, now: f64, answers: &mut Answers) {
        self.publish_poses().await;
        self.network.sense(now, intruder_sample(&self.sim));
        self.publish_arrivals(now, answers).await;
    }

    async fn publish_arrivals(&mut self, now: f64, answers: &mut Answers) {
        for sample in self.network.arriving_samples(now) {
            self.publish_sample(&sample).await;
            answers.published(sample.tick);
        }
    }

    /// The control of every simulated defender over the step from `now`: what its actuator
    /// holds if it guards, 0 otherwise (and a defender that stopped forgets its command).
    fn actuate(&mut self, now: f64) -> Vec<f64> {
        (0..self.sim.defenders().len())
            .map(|i| {
                if self.roster.is_guarding(i) {
                    self.network.actuate(i, now)
                } else {
                    self.network.release(i);
                    0.0
                }
            })
            .collect()
    }

    /// Applies a fleet event to the world; hands back a command for the caller to use.
    fn apply(&mut self, event: BridgeEvent) -> Option<(Command, Instant)> {
        match event {
            BridgeEvent::Command(c, at) => {
                self.stats.degraded_commands += u64::from(c.degraded);
                return Some((c, at));
            }
            BridgeEvent::Lease(lease) => self.roster.on_lease(lease),
            BridgeEvent::Ack(ack) => self.roster.on_ack(&ack, &mut self.sim),
            BridgeEvent::Liveliness(id, alive) => self.roster.on_liveliness(&id, alive, &mut self.sim),
            BridgeEvent::Leaving(id) => self.roster.on_leaving(&id, &mut self.sim),
            BridgeEvent::Alarms(alarms) => self.roster.on_alarms(alarms, self.sim.time()),
        }
        None
    }

    /// Publishes the pose of every guarding defender for the current tick (before the
    /// intruder sample, so an agent answering the sample has its pose of the same tick). The
    /// world goes on when the network does not: a failed put is logged.
    async fn publish_poses(&self) {
        let obs = self.sim.observe();
        for (i, id) in self.roster.guarding_ids() {
            let position = obs.defenders[i].position.into();
            let pose = Pose { defender: id.clone(), tick: obs.tick, time: obs.time, position };
            if let Err(err) = self.publish(&keys::pose(self.site, &id), &pose).await {
                tracing::warn!(error = %err, defender = %id, "cannot publish a pose");
            }
        }
    }

    async fn publish_sample(&self, sample: &IntruderSample) {
        if let Err(err) = self.publish(&keys::intruder(self.site), sample).await {
            tracing::warn!(error = %err, "cannot publish the intruder sample");
        }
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
    /// waiting), adding them to `answers` as (simulation index, u); returns how many were
    /// missing at the timeout.
    async fn collect(&mut self, tick: u64, answers: &mut Vec<(usize, f64)>) -> anyhow::Result<u64> {
        let deadline = tokio::time::Instant::now() + self.timing.tick_timeout;
        loop {
            let suspect_due = self.roster.settle(&mut self.sim).map(tokio::time::Instant::from_std);
            answers.retain(|(i, _)| self.roster.is_guarding(*i));
            let waiting = self.roster.guarding_count().saturating_sub(answers.len());
            if waiting == 0 {
                return Ok(0);
            }
            let wake = suspect_due.map_or(deadline, |due| due.min(deadline));
            match tokio::time::timeout_at(wake, self.events.recv()).await {
                Ok(Some(event)) => {
                    let Some((command, _)) = self.apply(event) else { continue };
                    let Some(i) = self.roster.guarding(&command.defender) else { continue };
                    self.roster.heard_from(i);
                    if answers.iter().any(|(j, _)| *j == i) {
                        continue;
                    }
                    match judge_answer(&command, tick) {
                        Answer::Counts => answers.push((i, command.u)),
                        Answer::StalePose => self.stats.stale_pose_answers += 1,
                        Answer::OtherTick => {}
                    }
                }
                Ok(None) => bail!("the bridge's subscriptions closed"),
                Err(_) if tokio::time::Instant::now() < deadline => continue,
                Err(_) => return Ok(waiting as u64),
            }
        }
    }

    /// One step under `controls`.
    async fn step(&mut self, controls: &mut Vec<f64>) -> anyhow::Result<()> {
        controls.resize(self.sim.defenders().len(), 0.0);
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

    fn finish(self) -> RunOutcome {
        let mut stats = self.stats;
        stats.dropped = self.inbox.dropped();
        stats.changes = self.roster.changes.clone();
        let end = if self.lockstep { self.sim.time() } else { stats.wall_time };
        stats.network = Some(self.network.report(self.timing.control_period, end, self.lockstep));
        let report = self.roster.finish(Report::from_simulation(&self.sim, self.duration));
        RunOutcome { report, trace: self.trace, stats }
    }
}

/// What a command is worth to a lockstep tick.
#[derive(Debug, PartialEq, Eq)]
enum Answer {
    /// It answers this tick's sample from this tick's pose.
    Counts,
    /// It answers this tick's sample, but from an older pose (this tick's was lost on the
    /// way): it is for another state; the tick waits, and a retry publishes the pose again.
    StalePose,
    /// A late answer to an earlier tick (or a retry's duplicate).
    OtherTick,
}

fn judge_answer(command: &Command, tick: u64) -> Answer {
    match (command.tick == tick, command.pose_tick == tick) {
        (true, true) => Answer::Counts,
        (true, false) => Answer::StalePose,
        (false, _) => Answer::OtherTick,
    }
}

/// The tracker's sample of the intruder now, stamped with the wall clock (a lockstep control
/// tick marks what it asks as `lockstep`).
fn intruder_sample(sim: &Simulation) -> IntruderSample {
    let intruder = sim.intruder();
    IntruderSample {
        tick: sim.tick(),
        time: sim.time(),
        position: intruder.position().into(),
        velocity: Some(intruder.velocity().into()),
        stamp_ns: unix_now_ns(),
        lockstep: false,
    }
}

/// A wall-clock stamp `age` seconds ago: in lockstep a sample the emulated link delayed is
/// stamped as old as it is on the run's clock, so that the agents measure that age.
fn stamp_aged(age: f64) -> u64 {
    unix_now_ns().saturating_sub((age.max(0.0) * 1e9).round() as u64)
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

#[cfg(test)]
mod tests {
    use super::*;

    fn command(tick: u64, pose_tick: u64) -> Command {
        Command {
            defender: DefenderId::new("d1").expect("a valid id"),
            tick,
            pose_tick,
            u: 1.0,
            h_l: 0.1,
            h_r: 0.2,
            epoch: None,
            degraded: false,
            sample_age: 0.0,
        }
    }

    #[test]
    fn a_lockstep_tick_takes_only_answers_from_its_own_pose() {
        assert_eq!(judge_answer(&command(5, 5), 5), Answer::Counts);
        assert_eq!(judge_answer(&command(5, 4), 5), Answer::StalePose, "the pose of tick 5 was lost");
        assert_eq!(judge_answer(&command(4, 4), 5), Answer::OtherTick);
    }
}
