//! `perimeter agent`: one defender, as its own process.
//!
//! It declares a liveliness token (its presence in the roster), announces its speed and guard,
//! and then feeds its state machine ([`agents::Agent`]) with the leases addressed to it, the
//! intruder samples and its own pose, publishing the commands, acknowledgements and state the
//! machine returns. On SIGINT/SIGTERM it announces that it is leaving, undeclares and exits.

use std::time::{Duration, Instant};

use agents::{AgeClock, Agent, AgentAction, AgentConfig, AgentEvent};
use anyhow::{anyhow, bail};
use protocol::messages::{IntruderSample, Lease, Pose};
use protocol::{encode, keys, DefenderId, Site};
use zenoh::config::WhatAmI;
use zenoh::Session;

use crate::net::wire::{age_of, put};
use crate::net::{shutdown, Inbox, NetArgs};
use crate::Outcome;

/// How often the agent checks the freshness of its intruder data.
const TICK: Duration = Duration::from_millis(20);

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
    /// and holds the midpoint of its subsegment.
    #[arg(long, default_value_t = 1.0)]
    pub stale_after: f64,
    /// The clock a sample's age (and staleness) is measured on: `source` (each sample says:
    /// `run` for a lockstep sim bridge's, `wall` for a tracker's or a real-time bridge's),
    /// `wall` (from the sample's stamp; the hosts' clocks must be synchronised) or `run` (the
    /// newest pose's time minus the sample's time: for a lockstep simulation, whose world
    /// waits for the agents).
    #[arg(long, value_enum, default_value_t = AgeClockChoice::Source, env = "PERIMETER_AGE_CLOCK")]
    pub age_clock: AgeClockChoice,
    #[command(flatten)]
    pub net: NetArgs,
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
        })
    }
}

pub async fn run(args: Args) -> anyhow::Result<Outcome> {
    let config = args.config()?;
    let site = args.net.site()?;
    let session = args.net.open(WhatAmI::Peer).await?;
    let result = serve(&session, &site, config).await;
    session.close().await.map_err(|err| anyhow!("closing the session: {err}"))?;
    result.map(|_| Outcome::Success)
}

async fn serve(session: &Session, site: &Site, config: AgentConfig) -> anyhow::Result<()> {
    let id = config.id.clone();
    let started = Instant::now();
    let (inbox, mut events) = Inbox::new(4096);
    // Subscriptions first, then the token: whoever sees the token can already reach us.
    let _leases = inbox
        .subscribe(session, keys::lease(site, &id), |lease: Lease, _| Some(AgentEvent::Lease(lease)))
        .await?;
    let _poses =
        inbox.subscribe(session, keys::pose(site, &id), |pose: Pose, _| Some(AgentEvent::Pose(pose))).await?;
    let _intruder = inbox
        .subscribe(session, keys::intruder(site), move |sample: IntruderSample, _| {
            let age = age_of(sample.stamp_ns);
            Some(AgentEvent::Intruder { sample, age, now: started.elapsed().as_secs_f64() })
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
    let mut agent = Agent::new(config);
    tracing::info!(defender = %id, "agent up");
    execute(session, site, agent.handle(AgentEvent::Started)).await?;
    let mut tick = tokio::time::interval(TICK);
    let stop = shutdown::signal();
    tokio::pin!(stop);
    loop {
        tokio::select! {
            Some(event) = events.recv() => {
                for event in newest_samples_only(event, &mut events) {
                    let was = agent.degraded();
                    execute(session, site, agent.handle(event)).await?;
                    log_degradation(was, &agent);
                }
            }
            Ok(query) = queries.recv_async() => {
                let state = agent.state(inbox.dropped());
                if let Err(err) = query.reply(state_key.as_str(), encode(&state)).await {
                    tracing::warn!(error = %err, "cannot answer a state query");
                }
            }
            _ = tick.tick() => {
                let now = started.elapsed().as_secs_f64();
                let was = agent.degraded();
                execute(session, site, agent.handle(AgentEvent::Tick { now })).await?;
                log_degradation(was, &agent);
            }
            _ = &mut stop => break,
        }
    }
    execute(session, site, agent.handle(AgentEvent::Shutdown)).await?;
    token.undeclare().await.map_err(|err| anyhow!("cannot undeclare liveliness: {err}"))?;
    tracing::info!(defender = %id, "agent left");
    Ok(())
}

/// `first` and every event already queued behind it, in order, except intruder samples that a
/// newer queued sample supersedes: an agent that fell behind acts on the newest sample rather
/// than working through stale ones (in lockstep there is never more than one to answer).
fn newest_samples_only(
    first: AgentEvent,
    events: &mut tokio::sync::mpsc::Receiver<AgentEvent>,
) -> Vec<AgentEvent> {
    let mut batch = vec![first];
    while let Ok(event) = events.try_recv() {
        batch.push(event);
    }
    let last_sample = batch.iter().rposition(|e| matches!(e, AgentEvent::Intruder { .. }));
    let mut skipped = 0usize;
    let kept: Vec<AgentEvent> = batch
        .into_iter()
        .enumerate()
        .filter(|(i, e)| {
            let superseded = matches!(e, AgentEvent::Intruder { .. }) && Some(*i) != last_sample;
            skipped += usize::from(superseded);
            !superseded
        })
        .map(|(_, e)| e)
        .collect();
    if skipped > 0 {
        tracing::debug!(skipped, "skipped superseded intruder samples");
    }
    kept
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

/// Publishes what the machine returned. A failed put (the router is gone, say) is logged and
/// the agent carries on under the lease it holds: its state is its own.
async fn execute(session: &Session, site: &Site, actions: Vec<AgentAction>) -> anyhow::Result<()> {
    if let Err(err) = publish(session, site, actions).await {
        tracing::warn!(error = %err, "cannot publish; carrying on");
    }
    Ok(())
}

async fn publish(session: &Session, site: &Site, actions: Vec<AgentAction>) -> anyhow::Result<()> {
    for action in actions {
        match action {
            AgentAction::Announce(a) => put(session, &keys::agent_announce(site, &a.defender), &a).await?,
            AgentAction::Ack(ack) => {
                if ack.accepted {
                    tracing::info!(epoch = %ack.epoch, "lease accepted");
                } else {
                    tracing::warn!(epoch = %ack.epoch, reason = ack.reason.as_deref().unwrap_or(""), "lease refused");
                }
                put(session, &keys::agent_ack(site, &ack.defender), &ack).await?
            }
            AgentAction::Command(c) => put(session, &keys::agent_command(site, &c.defender), &c).await?,
        }
    }
    Ok(())
}
