//! Before the run: ask the coordinator's plan and status and the agents' states until the
//! plan names every defender the scenario's own plan uses and each holds its lease
//! ([`bridge::start`] decides from the answers).

use std::time::{Duration, Instant};

use anyhow::bail;
use bridge::start::{expected_defenders, start_from, Start, StartError};
use planner::Scenario;
use protocol::messages::{AgentState, PlanAnnouncement, StatusReport};
use protocol::{keys, Site};
use zenoh::Session;

use crate::net::query::query_all;

/// How long one round of queries waits for replies.
const QUERY_TIMEOUT: Duration = Duration::from_millis(500);
/// Pause between rounds while the roster is still forming.
const RETRY: Duration = Duration::from_millis(100);

/// Waits for the leases and returns what the run starts from.
pub async fn wait_for_start(
    session: &Session,
    site: &Site,
    scenario: &Scenario,
    timeout: Duration,
) -> anyhow::Result<Start> {
    let expected = expected_defenders(scenario);
    let deadline = Instant::now() + timeout;
    let mut waiting_for = String::from("no plan from a coordinator yet");
    loop {
        let plans = query_all::<PlanAnnouncement>(session, &keys::plan(site), QUERY_TIMEOUT).await?;
        if let Some(plan) = plans.into_iter().max_by_key(|p| p.epoch) {
            let states = query_all::<AgentState>(session, &keys::agent_states(site), QUERY_TIMEOUT).await?;
            let status = query_all::<StatusReport>(session, &keys::status(site), QUERY_TIMEOUT).await?;
            let alarms =
                status.into_iter().max_by_key(|s| (s.term, s.seq)).map(|s| s.alarms).unwrap_or_default();
            match start_from(scenario, &plan, &states, &expected, alarms) {
                Ok(start) => return Ok(start),
                Err(StartError::NotReady(reason)) => waiting_for = reason,
                Err(err @ StartError::Unusable(_)) => bail!("{err}"),
            }
        }
        if Instant::now() >= deadline {
            bail!("the defenders were not ready after {timeout:?}: {waiting_for}");
        }
        tracing::debug!(waiting_for, "not ready yet");
        tokio::time::sleep(RETRY).await;
    }
}
