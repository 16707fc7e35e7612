//! `perimeter agent`: one defender, as its own process.
//!
//! It declares a liveliness token (its presence in the roster), announces its speed and guard,
//! and then feeds its state machine ([`agents::Agent`]) with the leases addressed to it, the
//! intruder samples and its own pose, publishing the commands, acknowledgements and state the
//! machine returns. On SIGINT/SIGTERM it announces that it is leaving, undeclares and exits.
//!
//! Its commands go out as frames, or with `--command-encoding json` in the protocol's JSON form
//! for robot drivers written outside the project: with `velocity`, the command in world
//! coordinates (`u` along the stretch of the lease it was computed under), what a robot base
//! executes without knowing the perimeter.
//!
//! Its own alarms (what its monitors find of its guarantee's premises) ride on every command
//! and go out on its `alarms` key; each change is logged once, at `warn` when one is raised and
//! at `info` when it clears.

use std::time::{Duration, Instant};

use agents::alarms::monitor_of;
use agents::{AgeClock, Agent, AgentAction, AgentConfig, AgentEvent};
use anyhow::{anyhow, bail};
use barrier::Raised;
use protocol::codec::json::command_json;
use protocol::messages::{AgentAlarms, Command, Grant, IntruderSample, Lease, Pose, World};
use protocol::{encode, keys, DefenderId, IntruderId, Now, Site};
use zenoh::config::WhatAmI;
use zenoh::Session;

use crate::net::wire::{age_of, publisher, put, unix_now_ns, Publisher};
use crate::net::{shutdown, Inbox, NetArgs};
use crate::Exit;

/// How often the agent checks the freshness of its intruder data.
const TICK: Duration = Duration::from_millis(20);

/// An event and the agent's clocks when it arrived (read in Zenoh's callback). The machine
/// handles it at that time, not when its turn in the inbox comes: a sample or a pose counts
/// from its arrival however long it waited behind others (its age, too, is measured on
/// arrival, from its stamp).
type Stamped = (AgentEvent, Now);

#[derive(clap::Args)]
pub struct Args {
    /// The defender's id (letters, digits, '_' and '-'). Default: `$HOSTNAME`, which a
    /// container or a pod sets to its own name (so `docker compose --scale` gives each agent
    /// its own id).
    #[arg(long, env = "PERIMETER_AGENT_ID")]
    pub id: Option<String>,
    /// Top speed `v_D`, m/s.
    #[arg(long, env = "PERIMETER_MAX_SPEED")]
    pub max_speed: f64,
    /// Guard half-length `s`, m.
    #[arg(long, env = "PERIMETER_GUARD")]
    pub guard: f64,
    /// Seconds without a fresh intruder sample after which the agent stops trusting its data
    /// and holds the midpoint of its stretch.
    #[arg(long, default_value_t = 1.0)]
    pub stale_after: f64,
    /// The clock a sample's age (and staleness) is measured on: `source` (each sample says:
    /// `run` for a lockstep sim bridge's, `wall` for a tracker's or a real-time bridge's),
    /// `wall` (from the sample's stamp; the hosts' clocks must be synchronised) or `run` (the
    /// newest pose's time minus the sample's time: for a lockstep simulation, whose world
    /// waits for the agents).
    #[arg(long, value_enum, default_value_t = AgeClockChoice::Source, env = "PERIMETER_AGE_CLOCK")]
    pub age_clock: AgeClockChoice,
    /// How the agent publishes its commands: `postcard` (frames, what the project's own
    /// processes read) or `json` (the JSON form with the world velocity, for drivers outside
    /// the project; every receiver of the project reads both).
    #[arg(long, value_enum, default_value_t = CommandEncoding::Postcard, env = "PERIMETER_COMMAND_ENCODING")]
    pub command_encoding: CommandEncoding,
    /// How fast the robot changes its speed along its side, m/s^2 (absent: at once, the
    /// paper's instant velocity). The agent runs the acceleration-limited law for it and checks
    /// that the robot follows; a lease planned for another acceleration is refused.
    #[arg(long, value_name = "M_PER_S2", env = "PERIMETER_MAX_ACCEL", allow_negative_numbers = true)]
    pub max_accel: Option<f64>,
    /// The accuracy of the intruder's tracker, m: a lease planned for a more accurate one is
    /// refused.
    #[arg(
        long,
        value_name = "M",
        default_value_t = 0.0,
        env = "PERIMETER_POSITION_ERROR",
        allow_negative_numbers = true
    )]
    pub position_error: f64,
    #[command(flatten)]
    pub net: NetArgs,
}

/// The encoding of the agent's commands on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum CommandEncoding {
    Postcard,
    Json,
}

/// [`AgeClock`] on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum AgeClockChoice {
    Source,
    Wall,
    Run,
}

impl Args {
    fn config(&self) -> anyhow::Result<AgentConfig> {
        let id = match &self.id {
            Some(id) => id.clone(),
            None => std::env::var("HOSTNAME").map_err(|_| {
                anyhow!("--id is required (or PERIMETER_AGENT_ID, or HOSTNAME as in a container)")
            })?,
        };
        let id = DefenderId::new(id.as_str()).map_err(|err| anyhow!("--id {id:?}: {err}"))?;
        for (flag, value) in
            [("--max-speed", self.max_speed), ("--guard", self.guard), ("--stale-after", self.stale_after)]
        {
            if !(value.is_finite() && value > 0.0) {
                bail!("{flag} must be a positive number, got {value}");
            }
        }
        if let Some(a) = self.max_accel.filter(|a| !(a.is_finite() && *a > 0.0)) {
            bail!("--max-accel must be a positive number of m/s^2, got {a}");
        }
        if !(self.position_error.is_finite() && self.position_error >= 0.0) {
            bail!("--position-error must be a distance of at least 0 m, got {}", self.position_error);
        }
        let age_clock = match self.age_clock {
            AgeClockChoice::Source => AgeClock::Source,
            AgeClockChoice::Wall => AgeClock::Wall,
            AgeClockChoice::Run => AgeClock::Run,
        };
        Ok(AgentConfig {
            id,
            max_speed: self.max_speed,
            guard: self.guard,
            stale_after: self.stale_after,
            age_clock,
            max_accel: self.max_accel,
            position_error: self.position_error,
        })
    }
}

pub async fn run(args: Args) -> anyhow::Result<Exit> {
    let config = args.config()?;
    let site = args.net.site()?;
    let session = args.net.open(WhatAmI::Peer).await?;
    let result = serve(&session, &site, config, args.command_encoding).await;
    session.close().await.map_err(|err| anyhow!("closing the session: {err}"))?;
    result.map(|_| Exit::Success)
}

async fn serve(
    session: &Session,
    site: &Site,
    config: AgentConfig,
    encoding: CommandEncoding,
) -> anyhow::Result<()> {
    let id = config.id.clone();
    let started = Instant::now();
    // The agent's clocks: seconds since it started, and the wall clock.
    let now = move || Now { mono: started.elapsed().as_secs_f64(), unix_ns: unix_now_ns() };
    let stamp = move |event: AgentEvent| Some((event, now()));
    let (inbox, mut events) = Inbox::<Stamped>::new(4096);
    // Subscriptions first, then the token: whoever sees the token can already reach us.
    let _leases = inbox
        .subscribe(session, keys::lease(site, &id), move |lease: Lease| stamp(AgentEvent::Lease(lease)))
        .await?;
    let _poses = inbox
        .subscribe(session, keys::pose(site, &id), move |pose: Pose| stamp(AgentEvent::Pose(pose)))
        .await?;
    let _intruder = inbox
        .subscribe(session, keys::intruder(site), move |sample: IntruderSample| {
            let age = age_of(sample.stamp_ns);
            stamp(AgentEvent::Intruder { sample, age })
        })
        .await?;
    // A sim bridge publishes the samples and the poses together.
    let me = id.clone();
    let _world = inbox
        .subscribe(session, keys::sim_world(site), move |world: World| {
            let World { sample, poses, others } = world;
            let pose = poses.into_iter().find(|p| p.defender == me);
            let age = age_of(sample.stamp_ns);
            let samples = std::iter::once(sample).chain(others).collect();
            stamp(AgentEvent::World { pose, samples, age })
        })
        .await?;
    let state_key = keys::agent_state(site, &id);
    let queries = session
        .declare_queryable(state_key.clone())
        .await
        .map_err(|err| anyhow!("cannot serve {state_key}: {err}"))?;
    let token = session
        .liveliness()
        .declare_token(keys::alive_agent(site, &id))
        .await
        .map_err(|err| anyhow!("cannot declare liveliness: {err}"))?;
    let commands = publisher(session, keys::agent_command(site, &id)).await?;
    let out = Outbox { session, site, commands, encoding };
    let mut agent = Agent::new(config);
    let stop = shutdown::install();
    tracing::info!(defender = %id, command_encoding = ?encoding, "agent up");
    let actions = agent.handle(AgentEvent::Started, now());
    out.execute(actions, &agent).await;
    let mut tick = tokio::time::interval(TICK);
    tokio::pin!(stop);
    loop {
        tokio::select! {
            Some(event) = events.recv() => {
                for (event, arrived) in newest_samples_only(event, &mut events) {
                    let (was, others) = (agent.degraded(), agent.counters().samples_of_other_intruders);
                    let actions = agent.handle(event, arrived);
                    out.execute(actions, &agent).await;
                    log_degradation(was, &agent);
                    log_first_other_intruder(others, &agent);
                }
            }
            Ok(query) = queries.recv_async() => {
                let state = agent.state(inbox.dropped());
                if let Err(err) = query.reply(state_key.as_str(), encode(&state)).await {
                    tracing::warn!(error = %err, "cannot answer a state query");
                }
            }
            _ = tick.tick() => {
                let was = agent.degraded();
                let actions = agent.handle(AgentEvent::Tick, now());
                out.execute(actions, &agent).await;
                log_degradation(was, &agent);
            }
            _ = &mut stop => break,
        }
    }
    let actions = agent.handle(AgentEvent::Shutdown, now());
    out.execute(actions, &agent).await;
    token.undeclare().await.map_err(|err| anyhow!("cannot undeclare liveliness: {err}"))?;
    tracing::info!(defender = %id, "agent left");
    Ok(())
}

/// `first` and every event already queued behind it, in order, except intruder samples that a
/// newer queued sample of the same intruder supersedes: an agent that fell behind acts on the
/// newest sample rather than working through stale ones (in lockstep there is never more than
/// one to answer).
fn newest_samples_only(first: Stamped, events: &mut tokio::sync::mpsc::Receiver<Stamped>) -> Vec<Stamped> {
    let mut batch = vec![first];
    while let Ok(event) = events.try_recv() {
        batch.push(event);
    }
    let (kept, skipped) = drop_superseded_samples(batch);
    if skipped > 0 {
        tracing::debug!(skipped, "skipped superseded intruder samples");
    }
    kept
}

/// The events of `batch` in order without the samples that a later sample of the same
/// intruder supersedes, and how many were dropped. Per intruder: with several tracks on the
/// intruder key, the newest sample of another track must not hide the one the agent follows.
/// A world holds every intruder's sample, so a later world supersedes it.
fn drop_superseded_samples(batch: Vec<Stamped>) -> (Vec<Stamped>, usize) {
    #[derive(PartialEq)]
    enum Track<'a> {
        Of(&'a IntruderId),
        World,
    }
    fn track((e, _): &Stamped) -> Option<Track<'_>> {
        match e {
            AgentEvent::Intruder { sample, .. } => Some(Track::Of(&sample.intruder)),
            AgentEvent::World { .. } => Some(Track::World),
            _ => None,
        }
    }
    let superseded: Vec<bool> = (0..batch.len())
        .map(|i| {
            track(&batch[i])
                .is_some_and(|t| batch[i + 1..].iter().any(|later| track(later).as_ref() == Some(&t)))
        })
        .collect();
    let skipped = superseded.iter().filter(|&&s| s).count();
    let kept = batch.into_iter().zip(superseded).filter(|(_, s)| !s).map(|(e, _)| e).collect();
    (kept, skipped)
}

/// Logs the agent's passage into and out of degraded mode.
fn log_degradation(was: bool, agent: &Agent) {
    match (was, agent.degraded()) {
        (false, true) => {
            tracing::warn!(defender = %agent.id(), "degraded: intruder data is stale; holding the midpoint")
        }
        (true, false) => tracing::info!(defender = %agent.id(), "recovered: fresh intruder data"),
        _ => {}
    }
}

/// Logs the first sample of an intruder the agent does not follow (it drops them all and
/// counts them).
fn log_first_other_intruder(before: u64, agent: &Agent) {
    if before == 0 && agent.counters().samples_of_other_intruders > 0 {
        tracing::info!(
            defender = %agent.id(),
            follows = %agent.follows(),
            "samples of other intruders arrive on the intruder key; this agent answers the one its lease names and drops the others"
        );
    }
}

/// Where the agent's messages go: its commands through a declared publisher (one every
/// sample) in their encoding, the rest as plain puts.
struct Outbox<'a> {
    session: &'a Session,
    site: &'a Site,
    commands: Publisher<Command>,
    encoding: CommandEncoding,
}

impl Outbox<'_> {
    /// Publishes what the machine returned (`agent`: the machine after it, for the lease its
    /// commands were computed under). A failed put (the router is gone, say) is logged and the
    /// agent carries on under the lease it holds: its state is its own.
    async fn execute(&self, actions: Vec<AgentAction>, agent: &Agent) {
        if let Err(err) = self.publish(actions, agent).await {
            tracing::warn!(error = %err, "cannot publish; carrying on");
        }
    }

    async fn publish(&self, actions: Vec<AgentAction>, agent: &Agent) -> anyhow::Result<()> {
        let (session, site) = (self.session, self.site);
        for action in actions {
            match action {
                AgentAction::Announce(a) => {
                    put(session, &keys::agent_announce(site, &a.defender), &a).await?
                }
                AgentAction::Ack(ack) => {
                    if ack.accepted {
                        tracing::info!(epoch = %ack.epoch, "lease accepted");
                    } else {
                        tracing::warn!(epoch = %ack.epoch, reason = ack.reason.as_deref().unwrap_or(""), "lease refused");
                    }
                    put(session, &keys::agent_ack(site, &ack.defender), &ack).await?
                }
                AgentAction::Command(c) => self.command(&c, agent).await?,
                AgentAction::Alarms { alarms, raised, cleared } => {
                    log_changes(&alarms, raised, cleared);
                    put(session, &keys::agent_alarms(site, &alarms.defender), &alarms).await?
                }
            }
        }
        Ok(())
    }

    async fn command(&self, command: &Command, agent: &Agent) -> anyhow::Result<()> {
        match self.encoding {
            CommandEncoding::Postcard => self.commands.put(command).await,
            CommandEncoding::Json => {
                self.commands.put_json(command_json(command, grant_of(command, agent))).await
            }
        }
    }
}

/// Logs each of the agent's alarms raised and each one cleared since its last publication,
/// once: at `warn` when raised, at `info` when cleared.
fn log_changes(alarms: &AgentAlarms, raised: Raised, cleared: Raised) {
    for alarm in alarms.raised.iter().filter(|r| monitor_of(r.reason).is_some_and(|m| raised.contains(m))) {
        tracing::warn!(defender = %alarms.defender, reason = %alarm.reason, since = alarm.since, "alarm raised");
    }
    for monitor in cleared.iter() {
        tracing::info!(defender = %alarms.defender, reason = %monitor, time = alarms.time, "alarm cleared");
    }
}

/// The grant `command` was computed under: the lease the agent holds, when the command names
/// its epoch (the machine computes every command from the lease it holds at the time, and a
/// batch of actions never spans a change of lease). `None` without a grant: then `u` is 0.
fn grant_of<'a>(command: &Command, agent: &'a Agent) -> Option<&'a Grant> {
    let held = agent.held()?;
    (command.epoch == Some(held.epoch())).then_some(held.lease.grant.as_ref()).flatten()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(tick: u64, intruder: &str) -> Stamped {
        let intruder = IntruderId::new(intruder).unwrap();
        let sample = IntruderSample {
            tick,
            time: 0.0,
            position: [0.0, 0.0],
            velocity: None,
            stamp_ns: 0,
            lockstep: false,
            intruder,
        };
        (AgentEvent::Intruder { sample, age: 0.0 }, Now::at(0.0))
    }

    fn ticks(events: &[Stamped]) -> Vec<(u64, String)> {
        events
            .iter()
            .filter_map(|(e, _)| match e {
                AgentEvent::Intruder { sample, .. } => Some((sample.tick, sample.intruder.to_string())),
                _ => None,
            })
            .collect()
    }

    /// Only a newer sample of the same intruder supersedes one: the newest of another track
    /// does not hide the newest of the followed one.
    #[test]
    fn the_newest_sample_of_each_intruder_is_kept() {
        let batch = vec![
            sample(1, "i1"),
            sample(1, "i2"),
            sample(2, "i1"),
            (AgentEvent::Tick, Now::at(1.0)),
            sample(2, "i2"),
        ];
        let (kept, skipped) = drop_superseded_samples(batch);
        assert_eq!(ticks(&kept), [(2, "i1".to_string()), (2, "i2".to_string())]);
        assert_eq!(skipped, 2);
        assert!(kept.iter().any(|(e, _)| matches!(e, AgentEvent::Tick)), "other events are kept");
    }
}
