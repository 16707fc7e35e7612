//! The bridge's two clocks. **Lockstep**: publish tick k (every pose, then the intruder),
//! wait for every leased defender's command for tick k, integrate one step; deterministic.
//! **Real time**: every `period` of wall time, apply the latest command of each defender
//! (zero-order hold), integrate, publish; commands arrive with real network delay.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail};
use barrier::Polygon;
use coordinator::Plan;
use protocol::messages::{Command, IntruderSample, Pose, SimClock};
use protocol::{keys, DefenderId, Site};
use serde::Serialize;
use sim::motion::IntruderMotion;
use sim::report::Report;
use sim::trace::Trace;
use sim::world::Simulation;
use tokio::sync::mpsc;
use zenoh::pubsub::Subscriber;
use zenoh::Session;

use super::Timing;
use crate::net::inbox::on_own_key;
use crate::net::wire::{put, unix_now_ns};
use crate::net::Inbox;

/// How often (in simulated seconds) the run clock is published.
const CLOCK_EVERY: f64 = 0.01;

/// What the bridge adds to the simulation report about its own clock.
#[derive(Debug, Clone, Default, Serialize)]
pub struct BridgeStats {
    pub mode: &'static str,
    /// Lockstep ticks at which some command did not arrive within the tick timeout.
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
    ids: Vec<DefenderId>,
    index: HashMap<DefenderId, usize>,
    sim: Simulation,
    trace: Trace,
    steps: u64,
    duration: f64,
    timing: &'a Timing,
    inbox: Inbox<(Command, Instant)>,
    /// Each command with the instant it arrived (stamped in Zenoh's callback).
    commands: mpsc::Receiver<(Command, Instant)>,
    _subscriber: Subscriber<()>,
}

impl<'a> Bridge<'a> {
    pub async fn new(
        session: &'a Session,
        site: &'a Site,
        polygon: &Polygon,
        plan: &Plan,
        intruder: IntruderMotion,
        timing: &'a Timing,
    ) -> anyhow::Result<Bridge<'a>> {
        let sim =
            Simulation::new(polygon, plan, intruder, timing.settings.dt()).map_err(|err| anyhow!("{err}"))?;
        let ids = plan
            .assignments
            .iter()
            .map(|a| {
                DefenderId::new(a.defender.as_str()).map_err(|err| anyhow!("defender {}: {err}", a.defender))
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        let index = ids.iter().cloned().enumerate().map(|(i, id)| (id, i)).collect();
        let steps = timing.settings.steps();
        let trace = Trace::new(&sim, steps);
        let (inbox, commands) = Inbox::new(1 << 16);
        let subscriber = inbox
            .subscribe(session, keys::agent_commands(site), |c: Command, s| {
                // A command counts only on its own defender's key.
                on_own_key(s, &c.defender).then(|| (c, Instant::now()))
            })
            .await?;
        let duration = timing.settings.duration();
        Ok(Bridge {
            session,
            site,
            ids,
            index,
            sim,
            trace,
            steps,
            duration,
            timing,
            inbox,
            commands,
            _subscriber: subscriber,
        })
    }

    /// Tick by tick, waiting for every command of each tick.
    pub async fn lockstep(mut self) -> anyhow::Result<RunOutcome> {
        let started = Instant::now();
        let mut stats = BridgeStats { mode: "lockstep", ..BridgeStats::default() };
        let mut controls = vec![0.0; self.ids.len()];
        for tick in 0..self.steps {
            self.publish_state().await?;
            let missing = self.collect(tick, &mut controls).await?;
            if missing > 0 {
                stats.tick_timeouts += 1;
                stats.missing_commands += missing;
                tracing::warn!(tick, missing, "commands missing at the tick timeout; holding the last ones");
            }
            self.step(&controls).await?;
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
        let mut controls = vec![0.0; self.ids.len()];
        let mut answers = Answers::default();
        let mut clock = tokio::time::interval(period);
        clock.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Burst);
        while self.sim.tick() < self.steps {
            self.publish_state().await?;
            answers.published(self.sim.tick());
            clock.tick().await;
            while let Ok((command, arrived)) = self.commands.try_recv() {
                if let Some(&i) = self.index.get(&command.defender) {
                    controls[i] = command.u;
                    answers.answered(command.tick, arrived, self.ids.len());
                }
            }
            for _ in 0..substeps.min(self.steps - self.sim.tick()) {
                self.step(&controls).await?;
            }
        }
        stats.wall_time = started.elapsed().as_secs_f64();
        stats.lag = (stats.wall_time - self.duration).max(0.0);
        stats.unanswered_samples = answers.unanswered + answers.pending.len() as u64;
        stats.command_latency = Latency::of(answers.latencies);
        Ok(self.finish(stats))
    }

    /// Publishes every pose of the current tick, then the intruder sample (in this order, so
    /// an agent answering the sample has its pose of the same tick).
    async fn publish_state(&self) -> anyhow::Result<()> {
        let obs = self.sim.observe();
        for (id, d) in self.ids.iter().zip(&obs.defenders) {
            let pose =
                Pose { defender: id.clone(), tick: obs.tick, time: obs.time, position: d.position.into() };
            put(self.session, &keys::pose(self.site, id), &pose).await?;
        }
        let velocity = self.sim.intruder().velocity();
        let sample = IntruderSample {
            tick: obs.tick,
            time: obs.time,
            position: obs.intruder.into(),
            velocity: Some(velocity.into()),
            stamp_ns: unix_now_ns(),
        };
        put(self.session, &keys::intruder(self.site), &sample).await
    }

    /// Waits for the commands of `tick`; returns how many were missing at the timeout.
    async fn collect(&mut self, tick: u64, controls: &mut [f64]) -> anyhow::Result<u64> {
        let mut fresh = vec![false; self.ids.len()];
        let mut left = self.ids.len();
        let deadline = tokio::time::Instant::now() + self.timing.tick_timeout;
        while left > 0 {
            match tokio::time::timeout_at(deadline, self.commands.recv()).await {
                Ok(Some((command, _))) => {
                    let Some(&i) = self.index.get(&command.defender) else { continue };
                    if command.tick == tick && !fresh[i] {
                        fresh[i] = true;
                        controls[i] = command.u;
                        left -= 1;
                    }
                }
                Ok(None) => bail!("the command subscription closed"),
                Err(_) => break,
            }
        }
        Ok(left as u64)
    }

    async fn step(&mut self, controls: &[f64]) -> anyhow::Result<()> {
        let obs = self.sim.observe();
        self.trace.record(&obs, controls);
        self.sim.advance(controls).map_err(|err| anyhow!("{err}"))?;
        let every = (CLOCK_EVERY / self.sim.dt()).round().max(1.0) as u64;
        if self.sim.tick() % every == 0 {
            let clock = SimClock { tick: self.sim.tick(), time: self.sim.time(), done: false };
            put(self.session, &keys::sim_clock(self.site), &clock).await?;
        }
        Ok(())
    }

    fn finish(self, mut stats: BridgeStats) -> RunOutcome {
        stats.dropped = self.inbox.dropped();
        RunOutcome { report: Report::from_simulation(&self.sim, self.duration), trace: self.trace, stats }
    }
}
