//! `perimeter coordinator`: the roster, the plan and the leases, as a service.
//!
//! Several coordinators may run; the oldest one alive is in charge ([`leadership`]), the
//! others wait. The one in charge learns the leases in force from the agents, takes a higher
//! term, and then feeds its state machine ([`coordinator::Coordinator`]) with everything it
//! hears (the agents' liveliness, announcements and acknowledgements, poses, intruder samples,
//! worlds and the run clock); it publishes the leases, plans and alarms the machine returns.
//! It serves the machine's plan, leases in force and status on queryables, so that a process
//! that starts later (the sim bridge, `perimeter status`) learns them without waiting, and
//! answers `perimeter forget` on the forget queryable with what the machine forgot. The
//! shell keeps no state of its own: what it serves it asks the machine.

mod leadership;

use std::time::{Duration, Instant};

use anyhow::{anyhow, Context};
use coordinator::{Coordinator, CoordinatorAction, CoordinatorEvent};
use planner::Scenario;
use protocol::messages::{
    AgentAlarms, AgentState, Announce, IntruderSample, Lateness, LeaseAck, Pose, SimClock, World,
};
use protocol::{encode, keys, CoordinatorName, DefenderId, Now, Site};
use zenoh::config::WhatAmI;
use zenoh::pubsub::Subscriber;
use zenoh::query::Query;
use zenoh::Session;

use crate::net::query::query_all;
use crate::net::wire::{put, unix_now_ns};
use crate::net::{shutdown, Inbox, NetArgs};
use crate::Exit;

/// How long a status query waits for the agents' own state.
const AGENT_QUERY_TIMEOUT: Duration = Duration::from_millis(300);
/// How long a coordinator that takes charge waits for the agents to say what they hold.
const LEARN_TIMEOUT: Duration = Duration::from_millis(500);
/// How often the machine is woken when nothing arrives: pending switches are retried, and
/// vanished tokens checked against their grace.
const REFRESH: Duration = Duration::from_millis(10);

#[derive(clap::Args)]
pub struct Args {
    /// The scenario file: polygon, intruder limits, explicit placements.
    pub scenario: std::path::PathBuf,
    #[command(flatten)]
    pub net: NetArgs,
}

pub async fn run(args: Args) -> anyhow::Result<Exit> {
    let scenario = Scenario::load(&args.scenario)?;
    let site = args.net.site()?;
    let session = args.net.open(WhatAmI::Peer).await?;
    let result = serve(&session, &site, scenario).await;
    session.close().await.map_err(|err| anyhow!("closing the session: {err}"))?;
    result.map(|_| Exit::Success)
}

async fn serve(session: &Session, site: &Site, scenario: Scenario) -> anyhow::Result<()> {
    let name = coordinator_name()?;
    let _token = session
        .liveliness()
        .declare_token(keys::alive_coordinator(site, &name))
        .await
        .map_err(|err| anyhow!("cannot declare liveliness: {err}"))?;
    let stop = shutdown::install();
    tokio::pin!(stop);
    tracing::info!(%site, coordinator = %name, "coordinator up; waiting to be in charge");
    tokio::select! {
        leader = leadership::wait_until_leader(session, site, &name) => leader?,
        _ = &mut stop => return Ok(()),
    }
    tracing::info!(coordinator = %name, "leader: learning the leases in force");
    let (inbox, mut events) = Inbox::new(4096);
    let _subscriptions = subscribe(session, site, &inbox).await?;
    let plan_queries = queryable(session, keys::plan(site)).await?;
    let lease_queries = queryable(session, keys::leases(site)).await?;
    let status_queries = queryable(session, keys::status(site)).await?;
    let forget_queries = queryable(session, keys::forgets(site)).await?;
    // A status query is answered once the agents said what they know of themselves.
    let (states_heard, mut status_due) = tokio::sync::mpsc::channel::<(Query, Vec<AgentState>)>(64);
    let started = Instant::now();
    // The coordinator's clocks: seconds since it took the lead, and the wall clock.
    let now = || Now { mono: started.elapsed().as_secs_f64(), unix_ns: unix_now_ns() };
    let mut machine = Coordinator::new(scenario);
    for state in query_all::<AgentState>(session, &keys::agent_states(site), LEARN_TIMEOUT).await? {
        machine.handle(CoordinatorEvent::AgentState(Box::new(state)), now());
    }
    let actions = machine.handle(CoordinatorEvent::TakeCharge, now());
    execute(session, site, &inbox, actions).await;
    tracing::info!(epoch = %machine.epoch(), "in charge");
    let mut refresh = tokio::time::interval(REFRESH);
    loop {
        tokio::select! {
            Some(event) = events.recv() => {
                if let CoordinatorEvent::AgentVanished(id) = &event {
                    tracing::info!(defender = %id, "liveliness token vanished");
                }
                let actions = machine.handle(event, now());
                execute(session, site, &inbox, actions).await;
            }
            Ok(query) = plan_queries.recv_async() => {
                let plan = machine.announced().map(|plan| (keys::plan(site), encode(plan)));
                reply_all(query, plan.into_iter().collect());
            }
            Ok(query) = lease_queries.recv_async() => {
                let leases = machine.leases();
                reply_all(query, leases.iter().map(|l| (keys::lease(site, &l.defender), encode(l))).collect());
            }
            Ok(query) = status_queries.recv_async() => {
                let (session, key, heard) = (session.clone(), keys::agent_states(site), states_heard.clone());
                tokio::spawn(async move {
                    let states = query_all::<AgentState>(&session, &key, AGENT_QUERY_TIMEOUT).await.unwrap_or_default();
                    heard.send((query, states)).await.ok();
                });
            }
            Ok(query) = forget_queries.recv_async() => {
                // A key that names no one defender (a wildcard) gets no answer.
                let Some(id) = keys::defender_of(query.key_expr().as_str()) else { continue };
                let actions = machine.handle(CoordinatorEvent::Forget(id), now());
                let (answers, actions): (Vec<_>, Vec<_>) =
                    actions.into_iter().partition(|a| matches!(a, CoordinatorAction::Forgot(_)));
                reply_all(query, answers.iter().filter_map(|a| forgot_reply(site, a)).collect());
                execute(session, site, &inbox, actions).await;
            }
            Some((query, states)) = status_due.recv() => {
                let status = machine.status_with(&states, inbox.dropped());
                reply_all(query, vec![(keys::status(site), encode(&status))]);
            }
            _ = refresh.tick() => {
                let actions = machine.handle(CoordinatorEvent::Tick, now());
                execute(session, site, &inbox, actions).await;
            }
            _ = &mut stop => break,
        }
    }
    tracing::info!("coordinator stopping");
    Ok(())
}

/// The coordinator's subscriptions; dropping them undeclares them.
async fn subscribe(
    session: &Session,
    site: &Site,
    inbox: &Inbox<CoordinatorEvent>,
) -> anyhow::Result<Vec<Subscriber<()>>> {
    // An agent speaks only for itself: a message naming another defender than its key does
    // is dropped.
    Ok(vec![
        inbox
            .subscribe(session, keys::agent_announces(site), |a: Announce| {
                Some(CoordinatorEvent::Announce(a))
            })
            .await?,
        inbox
            .subscribe(session, keys::agent_acks(site), |a: LeaseAck| Some(CoordinatorEvent::Ack(a)))
            .await?,
        inbox
            .subscribe(session, keys::lateness_all(site), |l: Lateness| Some(CoordinatorEvent::Lateness(l)))
            .await?,
        inbox
            .subscribe(session, keys::agent_alarms_all(site), |a: AgentAlarms| {
                Some(CoordinatorEvent::AgentAlarms(a))
            })
            .await?,
        inbox
            .subscribe(session, keys::intruder(site), |s: IntruderSample| {
                Some(CoordinatorEvent::Intruder { intruder: s.intruder, position: s.position })
            })
            .await?,
        inbox
            .subscribe(session, keys::poses(site), |p: Pose| {
                Some(CoordinatorEvent::Pose { defender: p.defender, position: p.position })
            })
            .await?,
        inbox.subscribe(session, keys::sim_world(site), |w: World| Some(CoordinatorEvent::World(w))).await?,
        inbox
            .subscribe(session, keys::sim_clock(site), |c: SimClock| {
                Some(CoordinatorEvent::Clock { run_time: c.time })
            })
            .await?,
        inbox
            .liveliness(session, keys::alive_agents(site), |alive, key| {
                let id = keys::defender_of(key)?;
                Some(if alive {
                    CoordinatorEvent::AgentAlive(id)
                } else {
                    CoordinatorEvent::AgentVanished(id)
                })
            })
            .await?,
    ])
}

/// `c{start time in ms}-{pid}`: names order coordinators by age, so the oldest one alive
/// leads and a newcomer never takes charge from it (on hosts with synchronised clocks).
fn coordinator_name() -> anyhow::Result<CoordinatorName> {
    let ms = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_millis())
        .unwrap_or(0);
    CoordinatorName::new(format!("c{ms:014}-{}", std::process::id())).context("coordinator name")
}

/// An agent's announcement may have been published before this coordinator subscribed (or
/// lost while the router restarted); its state queryable says the same and more (the lease it
/// holds), so the machine asks it ([`CoordinatorAction::AskState`]) when its token appears,
/// and again while no answer came.
fn learn_parameters(session: &Session, site: &Site, id: &DefenderId, inbox: &Inbox<CoordinatorEvent>) {
    let (session, key, inbox, id) = (session.clone(), keys::agent_state(site, id), inbox.clone(), id.clone());
    tokio::spawn(async move {
        match query_all::<AgentState>(&session, &key, AGENT_QUERY_TIMEOUT).await {
            Ok(states) => {
                for state in states.into_iter().filter(|s| s.defender == id) {
                    inbox.push(CoordinatorEvent::AgentState(Box::new(state)));
                }
            }
            Err(err) => {
                tracing::warn!(defender = %id, error = %err, "cannot ask an agent for its state")
            }
        }
    });
}

/// Publishes what the machine returned. A failed put (the router is gone, say) is logged; the
/// machine's state stands, and an unacknowledged lease is offered again when its defender
/// comes back.
async fn execute(
    session: &Session,
    site: &Site,
    inbox: &Inbox<CoordinatorEvent>,
    actions: Vec<CoordinatorAction>,
) {
    for action in actions {
        let sent = match &action {
            CoordinatorAction::Lease(lease) => put(session, &keys::lease(site, &lease.defender), lease).await,
            CoordinatorAction::Plan(plan) => put(session, &keys::plan(site), plan).await,
            CoordinatorAction::Alarms(alarms) => put(session, &keys::alarms(site), alarms).await,
            CoordinatorAction::AskState(id) => {
                learn_parameters(session, site, id, inbox);
                Ok(())
            }
            // An answer goes to its query, which only the service loop holds.
            CoordinatorAction::Forgot(forgotten) => {
                tracing::warn!(defender = %forgotten.defender, "a forget answer without its query");
                Ok(())
            }
        };
        if let Err(err) = sent {
            tracing::warn!(error = %err, "cannot publish");
        }
    }
}

/// The reply to a forget query that `action` gives, if it is an answer.
fn forgot_reply(site: &Site, action: &CoordinatorAction) -> Option<(String, Vec<u8>)> {
    match action {
        CoordinatorAction::Forgot(f) => Some((keys::forget(site, &f.defender), encode(f))),
        _ => None,
    }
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
