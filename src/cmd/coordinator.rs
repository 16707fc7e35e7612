//! `perimeter coordinator`: the roster, the plan and the leases, as a service.
//!
//! It watches the agents' liveliness tokens and announcements, feeds its state machine
//! ([`coordinator::service::Coordinator`]) and publishes the leases and plans it returns. It
//! serves the current plan, the leases in force and the status on queryables, so that a
//! process that starts later (the sim bridge, `perimeter status`) learns them without waiting.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use anyhow::{anyhow, Context};
use coordinator::service::{Coordinator, CoordinatorAction, CoordinatorEvent};
use coordinator::Scenario;
use protocol::messages::{Announce, IntruderSample, Lease, LeaseAck, PlanAnnouncement, StatusReport};
use protocol::{encode, keys, DefenderId, Site};
use zenoh::config::WhatAmI;
use zenoh::query::Query;
use zenoh::Session;

use crate::net::inbox::on_own_key;
use crate::net::query::query_states;
use crate::net::wire::put;
use crate::net::{shutdown, Inbox, NetArgs};
use crate::Outcome;

/// How long a status query waits for the agents' own state.
const AGENT_QUERY_TIMEOUT: Duration = Duration::from_millis(300);
/// How often the latest intruder position is handed to the planner.
const INTRUDER_REFRESH: Duration = Duration::from_millis(100);

#[derive(clap::Args)]
pub struct Args {
    /// The scenario file: polygon, intruder limits, explicit placements.
    pub scenario: std::path::PathBuf,
    #[command(flatten)]
    pub net: NetArgs,
}

pub async fn run(args: Args) -> anyhow::Result<Outcome> {
    let scenario = Scenario::load(&args.scenario)?;
    let site = args.net.site()?;
    let session = args.net.open(WhatAmI::Peer).await?;
    let result = serve(&session, &site, scenario).await;
    session.close().await.map_err(|err| anyhow!("closing the session: {err}"))?;
    result.map(|_| Outcome::Success)
}

/// The coordinator's view, shared with the tasks that answer queries.
#[derive(Default)]
struct Published {
    plan: Option<PlanAnnouncement>,
    leases: Vec<Lease>,
    status: Option<StatusReport>,
}

async fn serve(session: &Session, site: &Site, scenario: Scenario) -> anyhow::Result<()> {
    let (inbox, mut events) = Inbox::new(4096);
    let latest_intruder: Arc<Mutex<Option<[f64; 2]>>> = Arc::default();
    // An agent speaks only for itself: a message naming another defender than its key does
    // is dropped.
    let _announces = inbox
        .subscribe(session, keys::agent_announces(site), |a: Announce, s| {
            on_own_key(s, &a.defender).then_some(CoordinatorEvent::Announce(a))
        })
        .await?;
    let _acks = inbox
        .subscribe(session, keys::agent_acks(site), |a: LeaseAck, s| {
            on_own_key(s, &a.defender).then_some(CoordinatorEvent::Ack(a))
        })
        .await?;
    let store = latest_intruder.clone();
    let _intruder = inbox
        .subscribe(session, keys::intruder(site), move |s: IntruderSample, _| {
            if let Ok(mut latest) = store.lock() {
                *latest = Some(s.position);
            }
            None
        })
        .await?;
    let _roster = inbox
        .liveliness(session, keys::alive_agents(site), |alive, key| {
            let id = keys::defender_of(key)?;
            Some(if alive { CoordinatorEvent::AgentAlive(id) } else { CoordinatorEvent::AgentGone(id) })
        })
        .await?;
    let plan_queries = queryable(session, keys::plan(site)).await?;
    let lease_queries = queryable(session, keys::leases(site)).await?;
    let status_queries = queryable(session, keys::status(site)).await?;
    let _token = session
        .liveliness()
        .declare_token(keys::alive_coordinator(site, &coordinator_name()?))
        .await
        .map_err(|err| anyhow!("cannot declare liveliness: {err}"))?;
    let mut machine = Coordinator::new(scenario, 1);
    let published = Arc::new(Mutex::new(Published::default()));
    tracing::info!(%site, epoch = %machine.epoch(), "coordinator up");
    let mut refresh = tokio::time::interval(INTRUDER_REFRESH);
    let mut last_intruder = None;
    let stop = shutdown::signal();
    tokio::pin!(stop);
    loop {
        tokio::select! {
            Some(event) = events.recv() => {
                if let CoordinatorEvent::AgentAlive(id) = &event {
                    learn_parameters(session, site, id, &inbox);
                }
                let actions = machine.handle(event);
                execute(session, site, &machine, &published, actions).await?;
            }
            Ok(query) = plan_queries.recv_async() => {
                let plan = published.lock().ok().and_then(|p| p.plan.clone());
                reply_all(query, plan.into_iter().map(|plan| (keys::plan(site), encode(&plan))).collect());
            }
            Ok(query) = lease_queries.recv_async() => {
                let leases = published.lock().map(|p| p.leases.clone()).unwrap_or_default();
                reply_all(query, leases.iter().map(|l| (keys::lease(site, &l.defender), encode(l))).collect());
            }
            Ok(query) = status_queries.recv_async() => {
                if let Some(status) = published.lock().ok().and_then(|p| p.status.clone()) {
                    let (session, site, dropped) = (session.clone(), site.clone(), inbox.dropped());
                    tokio::spawn(async move { answer_status(&session, &site, query, status, dropped).await });
                }
            }
            _ = refresh.tick() => {
                let now = latest_intruder.lock().ok().and_then(|l| *l);
                if now.is_some() && now != last_intruder {
                    last_intruder = now;
                    machine.handle(CoordinatorEvent::Intruder(now.unwrap_or_default()));
                }
            }
            _ = &mut stop => break,
        }
    }
    tracing::info!("coordinator stopping");
    Ok(())
}

fn coordinator_name() -> anyhow::Result<protocol::CoordinatorName> {
    let name = format!("c{}", std::process::id());
    protocol::CoordinatorName::new(name).context("coordinator name")
}

/// An agent's announcement may have been published before this coordinator subscribed; its
/// state queryable says the same, so ask it once when its token appears.
fn learn_parameters(session: &Session, site: &Site, id: &DefenderId, inbox: &Inbox<CoordinatorEvent>) {
    let (session, key, inbox, id) = (session.clone(), keys::agent_state(site, id), inbox.clone(), id.clone());
    tokio::spawn(async move {
        match query_states(&session, &key, AGENT_QUERY_TIMEOUT).await {
            Ok(states) => {
                for s in states.into_iter().filter(|s| s.defender == id) {
                    let (max_speed, guard) = (s.max_speed, s.guard);
                    inbox.push(CoordinatorEvent::Announce(Announce {
                        defender: id.clone(),
                        max_speed,
                        guard,
                        leaving: false,
                    }));
                }
            }
            Err(err) => {
                tracing::warn!(defender = %id, error = %err, "cannot ask an agent for its parameters")
            }
        }
    });
}

async fn execute(
    session: &Session,
    site: &Site,
    machine: &Coordinator,
    published: &Arc<Mutex<Published>>,
    actions: Vec<CoordinatorAction>,
) -> anyhow::Result<()> {
    for action in actions {
        match action {
            CoordinatorAction::Lease(lease) => {
                put(session, &keys::lease(site, &lease.defender), &lease).await?;
                if let Ok(mut p) = published.lock() {
                    p.leases.retain(|l| l.defender != lease.defender);
                    p.leases.push(lease);
                }
            }
            CoordinatorAction::Plan(plan) => {
                put(session, &keys::plan(site), &plan).await?;
                if let Ok(mut p) = published.lock() {
                    p.plan = Some(plan);
                }
            }
        }
    }
    if let Ok(mut p) = published.lock() {
        p.status = Some(machine.status());
    }
    Ok(())
}

async fn queryable(
    session: &Session,
    key: String,
) -> anyhow::Result<zenoh::query::Queryable<zenoh::handlers::FifoChannelHandler<Query>>> {
    session.declare_queryable(key.clone()).await.map_err(|err| anyhow!("cannot serve {key}: {err}"))
}

/// Sends the replies from a task of their own, so the service loop never waits on the network.
fn reply_all(query: Query, replies: Vec<(String, Vec<u8>)>) {
    tokio::spawn(async move {
        for (key, bytes) in replies {
            if let Err(err) = query.reply(key, bytes).await {
                tracing::warn!(error = %err, "cannot answer a query");
            }
        }
    });
}

/// The status, completed with what the agents themselves report (barriers, degraded, ages).
async fn answer_status(session: &Session, site: &Site, query: Query, mut status: StatusReport, dropped: u64) {
    let states =
        query_states(session, &keys::agent_states(site), AGENT_QUERY_TIMEOUT).await.unwrap_or_default();
    for d in &mut status.defenders {
        if let Some(s) = states.iter().find(|s| s.defender == d.defender) {
            d.degraded = s.degraded;
            d.h = s.h;
            d.sample_age = Some(s.sample_age_p50);
        }
    }
    status.dropped = dropped;
    if let Err(err) = query.reply(keys::status(site), encode(&status)).await {
        tracing::warn!(error = %err, "cannot answer a status query");
    }
}
