//! The view's Zenoh side: it only listens. It subscribes to what the site publishes and asks
//! the coordinator's queryables (plan, leases, status) at the start and now and then, so that a
//! view started mid-run knows the plan, the leases and the roster at once. It never publishes:
//! the site's publishers send with `CongestionControl::Drop`, so a view that falls behind loses
//! its own copies and holds no one else.
//!
//! Everything decoded goes through the [`Inbox`], in arrival order, as [`ViewEvent`]s.

use std::time::Duration;

use protocol::keys;
use protocol::messages::{
    Alarms, Command, IntruderSample, Lateness, Lease, LeaseAck, PlanAnnouncement, Pose, SimClock,
    StatusReport, World,
};
use protocol::{Msg, Site};
use zenoh::pubsub::Subscriber;
use zenoh::Session;

use super::state::ViewEvent;
use crate::net::query::query_all;
use crate::net::Inbox;

/// How long one round of queries waits for the coordinator's replies.
const QUERY_TIMEOUT: Duration = Duration::from_millis(1000);
/// How often the coordinator's status is asked again: the budget alarm is only in the status.
const ASK_EVERY: Duration = Duration::from_secs(5);

/// Subscribes to every key the view shows; keep the subscribers alive while it runs.
pub async fn listen(
    session: &Session,
    site: &Site,
    inbox: &Inbox<ViewEvent>,
) -> anyhow::Result<Vec<Subscriber<()>>> {
    Ok(vec![
        inbox.subscribe(session, keys::sim_world(site), |w: World| heard(Msg::World(w))).await?,
        inbox
            .subscribe(session, keys::intruder(site), |s: IntruderSample| heard(Msg::IntruderSample(s)))
            .await?,
        inbox.subscribe(session, keys::poses(site), |p: Pose| heard(Msg::Pose(p))).await?,
        inbox.subscribe(session, keys::leases(site), |l: Lease| heard(Msg::Lease(l))).await?,
        inbox.subscribe(session, keys::agent_acks(site), |a: LeaseAck| heard(Msg::LeaseAck(a))).await?,
        inbox.subscribe(session, keys::agent_commands(site), |c: Command| heard(Msg::Command(c))).await?,
        inbox.subscribe(session, keys::lateness_all(site), |l: Lateness| heard(Msg::Lateness(l))).await?,
        inbox.subscribe(session, keys::alarms(site), |a: Alarms| heard(Msg::Alarms(a))).await?,
        inbox.subscribe(session, keys::plan(site), |p: PlanAnnouncement| heard(Msg::Plan(p))).await?,
        inbox.subscribe(session, keys::sim_clock(site), |c: SimClock| heard(Msg::Clock(c))).await?,
        inbox
            .liveliness(session, keys::alive_agents(site), |alive, key| {
                keys::defender_of(key).map(|id| ViewEvent::Alive(id, alive))
            })
            .await?,
    ])
}

fn heard(msg: Msg) -> Option<ViewEvent> {
    Some(ViewEvent::Heard(Box::new(msg)))
}

/// Asks the coordinator for its plan, its leases and its status, and again every [`ASK_EVERY`],
/// until the task is dropped. A failed round is logged and tried again.
pub async fn keep_asking(session: Session, site: Site, inbox: Inbox<ViewEvent>) {
    loop {
        if let Err(err) = ask(&session, &site, &inbox).await {
            tracing::warn!(error = %err, "asking the coordinator");
        }
        tokio::time::sleep(ASK_EVERY).await;
    }
}

async fn ask(session: &Session, site: &Site, inbox: &Inbox<ViewEvent>) -> anyhow::Result<()> {
    let plans = query_all::<PlanAnnouncement>(session, &keys::plan(site), QUERY_TIMEOUT).await?;
    plans.into_iter().for_each(|plan| inbox.push(ViewEvent::Heard(Box::new(Msg::Plan(plan)))));
    let leases = query_all::<Lease>(session, &keys::leases(site), QUERY_TIMEOUT).await?;
    leases.into_iter().for_each(|lease| inbox.push(ViewEvent::Heard(Box::new(Msg::Lease(lease)))));
    let statuses = query_all::<StatusReport>(session, &keys::status(site), QUERY_TIMEOUT).await?;
    if let Some(status) = statuses.into_iter().max_by_key(|s| (s.term, s.seq)) {
        inbox.push(ViewEvent::Heard(Box::new(Msg::Status(status))));
    }
    Ok(())
}
