//! `perimeter coordinator`: the roster, the plan and the leases, as a service.
//!
//! Several coordinators may run; the oldest one alive is in charge ([`leadership`]), the
//! others wait. The one in charge learns the leases in force from the agents, takes a higher
//! term, and then feeds its state machine ([`coordinator::Coordinator`]) with the
//! agents' liveliness, announcements and acknowledgements, and the latest poses, intruder
//! position and run clock; it publishes the leases, plans and alarms the machine returns. It
//! serves the current plan, the leases in force and the status on queryables, so that a
//! process that starts later (the sim bridge, `perimeter status`) learns them without waiting.

mod leadership;

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{anyhow, Context};
use coordinator::{Coordinator, CoordinatorAction, CoordinatorEvent};
use planner::Scenario;
use protocol::messages::{
    AgentAlarms, AgentState, Announce, IntruderSample, Lateness, Lease, LeaseAck, PlanAnnouncement, Pose,
    SimClock, StatusReport, World,
};
use protocol::{encode, keys, CoordinatorName, DefenderId, IntruderId, Site};
use zenoh::config::WhatAmI;
use zenoh::pubsub::Subscriber;
use zenoh::query::Query;
use zenoh::Session;

use crate::net::query::query_all;
use crate::net::wire::put;
use crate::net::{shutdown, Inbox, NetArgs};
use crate::Exit;

/// How long a status query waits for the agents' own state.
const AGENT_QUERY_TIMEOUT: Duration = Duration::from_millis(300);
/// How long a coordinator that takes charge waits for the agents to say what they hold.
const LEARN_TIMEOUT: Duration = Duration::from_millis(500);
/// How often the latest poses, intruder position and run clock are handed to the machine
/// (and pending switches retried, and vanished tokens checked against their grace).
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

/// The coordinator's view, shared with the tasks that answer queries.
#[derive(Default)]
struct Published {
    plan: Option<PlanAnnouncement>,
    leases: Vec<Lease>,
    status: Option<StatusReport>,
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
    let latest = Arc::new(Mutex::new(Latest::default()));
    let _subscriptions = subscribe(session, site, &inbox, &latest).await?;
    let plan_queries = queryable(session, keys::plan(site)).await?;
    let lease_queries = queryable(session, keys::leases(site)).await?;
    let status_queries = queryable(session, keys::status(site)).await?;
    let started = Instant::now();
    let now = || started.elapsed().as_secs_f64();
    let mut machine = Coordinator::new(scenario);
    for state in query_all::<AgentState>(session, &keys::agent_states(site), LEARN_TIMEOUT).await? {
        machine.handle(CoordinatorEvent::AgentState(Box::new(state)), now());
    }
    let published = Arc::new(Mutex::new(Published::default()));
    let actions = machine.handle(CoordinatorEvent::TakeCharge, now());
    execute(session, site, &machine, &published, &inbox, actions).await?;
    tracing::info!(epoch = %machine.epoch(), "in charge");
    let mut refresh = tokio::time::interval(REFRESH);
    loop {
        tokio::select! {
            Some(event) = events.recv() => {
                if let CoordinatorEvent::AgentVanished(id) = &event {
                    tracing::info!(defender = %id, "liveliness token vanished");
                }
                let actions = machine.handle(event, now());
                execute(session, site, &machine, &published, &inbox, actions).await?;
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
                let updates = latest.lock().map(|mut l| l.take(started)).unwrap_or_default();
                let mut actions = Vec::new();
                for event in updates {
                    actions.extend(machine.handle(event, now()));
                }
                execute(session, site, &machine, &published, &inbox, actions).await?;
            }
            _ = &mut stop => break,
        }
    }
    tracing::info!("coordinator stopping");
    Ok(())
}

/// What arrives too often to handle one by one (the intruder, the poses, the run clock): the
/// latest of each, handed to the machine on every refresh.
#[derive(Default)]
struct Latest {
    /// The newest position of every track.
    intruders: BTreeMap<IntruderId, [f64; 2]>,
    poses: BTreeMap<DefenderId, [f64; 2]>,
    clock: Option<f64>,
}

impl Latest {
    /// The updates since the last call, and the run clock (the sim's, else the wall clock
    /// since `started`).
    fn take(&mut self, started: Instant) -> Vec<CoordinatorEvent> {
        let mut events: Vec<CoordinatorEvent> = std::mem::take(&mut self.poses)
            .into_iter()
            .map(|(defender, position)| CoordinatorEvent::Pose { defender, position })
            .collect();
        events.extend(
            std::mem::take(&mut self.intruders)
                .into_iter()
                .map(|(intruder, position)| CoordinatorEvent::Intruder { intruder, position }),
        );
        let run_time = self.clock.unwrap_or_else(|| started.elapsed().as_secs_f64());
        events.push(CoordinatorEvent::Tick { run_time });
        events
    }
}

/// The coordinator's subscriptions; dropping them undeclares them.
async fn subscribe(
    session: &Session,
    site: &Site,
    inbox: &Inbox<CoordinatorEvent>,
    latest: &Arc<Mutex<Latest>>,
) -> anyhow::Result<Vec<Subscriber<()>>> {
    // An agent speaks only for itself: a message naming another defender than its key does
    // is dropped.
    let announces = inbox
        .subscribe(session, keys::agent_announces(site), |a: Announce| Some(CoordinatorEvent::Announce(a)))
        .await?;
    let acks = inbox
        .subscribe(session, keys::agent_acks(site), |a: LeaseAck| Some(CoordinatorEvent::Ack(a)))
        .await?;
    let lateness = inbox
        .subscribe(session, keys::lateness_all(site), |l: Lateness| Some(CoordinatorEvent::Lateness(l)))
        .await?;
    let agent_alarms = inbox
        .subscribe(session, keys::agent_alarms_all(site), |a: AgentAlarms| {
            Some(CoordinatorEvent::AgentAlarms(a))
        })
        .await?;
    let store = latest.clone();
    let intruder = inbox
        .subscribe(session, keys::intruder(site), move |s: IntruderSample| {
            store.lock().map(|mut l| l.intruders.insert(s.intruder, s.position)).ok();
            None
        })
        .await?;
    let store = latest.clone();
    let poses = inbox
        .subscribe(session, keys::poses(site), move |p: Pose| {
            store.lock().map(|mut l| l.poses.insert(p.defender, p.position)).ok();
            None
        })
        .await?;
    let store = latest.clone();
    let world = inbox
        .subscribe(session, keys::sim_world(site), move |w: World| {
            if let Ok(mut l) = store.lock() {
                l.intruders.extend(w.samples().map(|s| (s.intruder.clone(), s.position)));
                l.poses.extend(w.poses.into_iter().map(|p| (p.defender, p.position)));
            }
            None
        })
        .await?;
    let store = latest.clone();
    let clock = inbox
        .subscribe(session, keys::sim_clock(site), move |c: SimClock| {
            store.lock().map(|mut l| l.clock = Some(c.time)).ok();
            None
        })
        .await?;
    let roster = inbox
        .liveliness(session, keys::alive_agents(site), |alive, key| {
            let id = keys::defender_of(key)?;
            Some(if alive { CoordinatorEvent::AgentAlive(id) } else { CoordinatorEvent::AgentVanished(id) })
        })
        .await?;
    Ok(vec![announces, acks, lateness, agent_alarms, intruder, poses, world, clock, roster])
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

/// Publishes what the machine returned and refreshes what the queryables serve. A failed put
/// (the router is gone, say) is logged; the machine's state stands, and an unacknowledged
/// lease is offered again when its defender comes back.
async fn execute(
    session: &Session,
    site: &Site,
    machine: &Coordinator,
    published: &Arc<Mutex<Published>>,
    inbox: &Inbox<CoordinatorEvent>,
    actions: Vec<CoordinatorAction>,
) -> anyhow::Result<()> {
    for action in actions {
        let sent = match &action {
            CoordinatorAction::Lease(lease) => put(session, &keys::lease(site, &lease.defender), lease).await,
            CoordinatorAction::Plan(plan) => put(session, &keys::plan(site), plan).await,
            CoordinatorAction::Alarms(alarms) => put(session, &keys::alarms(site), alarms).await,
            CoordinatorAction::AskState(id) => {
                learn_parameters(session, site, id, inbox);
                Ok(())
            }
        };
        if let Err(err) = sent {
            tracing::warn!(error = %err, "cannot publish");
        }
        if let Ok(mut p) = published.lock() {
            match action {
                CoordinatorAction::Lease(lease) => {
                    p.leases.retain(|l| l.defender != lease.defender);
                    p.leases.push(lease);
                }
                CoordinatorAction::Plan(plan) => p.plan = Some(plan),
                CoordinatorAction::Alarms(_) | CoordinatorAction::AskState(_) => {}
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
    let states = query_all::<AgentState>(session, &keys::agent_states(site), AGENT_QUERY_TIMEOUT)
        .await
        .unwrap_or_default();
    for d in &mut status.defenders {
        if let Some(s) = states.iter().find(|s| s.defender == d.defender) {
            d.degraded = s.degraded;
            d.h = s.h;
            d.sample_age = Some(s.sample_age_p50);
            d.sample_age_max = Some(s.sample_age_max);
            d.budget_exceeded = Some(s.budget_exceeded);
            d.over_budget_samples = Some(s.over_budget_samples);
        }
    }
    status.dropped = dropped;
    if let Err(err) = query.reply(keys::status(site), encode(&status)).await {
        tracing::warn!(error = %err, "cannot answer a status query");
    }
}
