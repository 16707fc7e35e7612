//! Before the run: wait until the coordinator's plan names every defender the scenario's own
//! plan uses, and every one of them holds (has accepted) the lease for its stretch. The
//! simulated assignment is then rebuilt from the leases the agents hold, so the bridge judges
//! exactly what the agents act under.

use std::time::{Duration, Instant};

use anyhow::{anyhow, bail};
use barrier::{Segment, Vec2};
use coordinator::{Assignment, Plan, Scenario, Stretch};
use protocol::messages::{AgentState, Lease, PlanAnnouncement, StatusReport, StretchMsg};
use protocol::{keys, Site};
use zenoh::Session;

use crate::net::query::{query_all, query_states};

/// How long one round of queries waits for replies.
const QUERY_TIMEOUT: Duration = Duration::from_millis(500);
/// Pause between rounds while the roster is still forming.
const RETRY: Duration = Duration::from_millis(100);

/// What the run starts from: the plan the held leases make, the leases, and the alarms in
/// force.
pub struct Start {
    pub plan: Plan,
    pub leases: Vec<Lease>,
    pub alarms: Vec<StretchMsg>,
}

/// Waits for the leases and returns the plan they make.
pub async fn wait_for_leases(
    session: &Session,
    site: &Site,
    scenario: &Scenario,
    expected: &[String],
    timeout: Duration,
) -> anyhow::Result<Start> {
    let expected = expected_defenders(scenario, expected);
    let deadline = Instant::now() + timeout;
    let mut waiting_for = String::from("no plan from a coordinator yet");
    loop {
        let plans = query_all::<PlanAnnouncement>(session, &keys::plan(site), QUERY_TIMEOUT).await?;
        if let Some(plan) = plans.into_iter().max_by_key(|p| p.epoch) {
            let states = query_states(session, &keys::agent_states(site), QUERY_TIMEOUT).await?;
            match held_leases(&plan, &states, &expected) {
                Ok(leases) => {
                    let status =
                        query_all::<StatusReport>(session, &keys::status(site), QUERY_TIMEOUT).await?;
                    let alarms = status
                        .into_iter()
                        .max_by_key(|s| (s.term, s.seq))
                        .map(|s| s.alarms)
                        .unwrap_or_default();
                    return Ok(Start { plan: plan_of(scenario, &plan, &leases)?, leases, alarms });
                }
                Err(reason) => waiting_for = reason,
            }
        }
        if Instant::now() >= deadline {
            bail!("the defenders were not ready after {timeout:?}: {waiting_for}");
        }
        tracing::debug!(waiting_for, "not ready yet");
        tokio::time::sleep(RETRY).await;
    }
}

/// The defenders that must take part: those the scenario's own plan assigns (all of the
/// scenario's defenders when it cannot be planned).
fn expected_defenders(scenario: &Scenario, all: &[String]) -> Vec<String> {
    match coordinator::plan::plan(scenario) {
        Ok(plan) => plan.assignments.iter().map(|a| a.defender.clone()).collect(),
        Err(_) => all.to_vec(),
    }
}

/// The lease each assigned defender holds, in the plan's order, or what is still missing.
fn held_leases(
    plan: &PlanAnnouncement,
    states: &[AgentState],
    expected: &[String],
) -> Result<Vec<Lease>, String> {
    if let Some(missing) =
        expected.iter().find(|id| !plan.assignments.iter().any(|a| a.defender.as_str() == id.as_str()))
    {
        return Err(format!("plan {} does not assign {missing} yet", plan.epoch));
    }
    plan.assignments
        .iter()
        .map(|a| {
            let state = states.iter().find(|s| s.defender == a.defender);
            let lease =
                state.and_then(|s| s.lease.clone()).ok_or(format!("{} holds no lease yet", a.defender))?;
            match &lease.grant {
                Some(g) if g.from == a.from && g.to == a.to => Ok(lease),
                _ => Err(format!("{} does not hold its lease of plan {} yet", a.defender, plan.epoch)),
            }
        })
        .collect()
}

/// The plan the held leases make.
fn plan_of(scenario: &Scenario, announced: &PlanAnnouncement, leases: &[Lease]) -> anyhow::Result<Plan> {
    let assignments = leases.iter().map(assignment_of).collect::<anyhow::Result<Vec<_>>>()?;
    let uncovered = announced
        .uncovered
        .iter()
        .map(|s| Stretch {
            side: s.side as usize,
            segment: Segment::new(Vec2::from(s.from), Vec2::from(s.to)),
            shortfall: 0.0,
        })
        .collect::<Vec<_>>();
    Ok(Plan {
        feasible: uncovered.is_empty(),
        limits: scenario.limits,
        assignments,
        uncovered,
        unused: Vec::new(),
        intruder_at: scenario.motion.as_ref().map(|m| m.initial_position()),
        search: None,
        control: scenario.control,
    })
}

/// The assignment a lease describes.
pub fn assignment_of(lease: &Lease) -> anyhow::Result<Assignment> {
    let grant = lease.grant.as_ref().ok_or_else(|| anyhow!("{} holds a revoked lease", lease.defender))?;
    let granted = agents::lease::law_of(grant, grant.max_speed, grant.guard)
        .map_err(|reason| anyhow!("the lease of {} is unusable: {reason}", lease.defender))?;
    let law = *granted.nominal();
    let position = grant.position.map(Vec2::from).unwrap_or_else(|| law.neutral_position());
    Ok(Assignment {
        defender: lease.defender.to_string(),
        side: grant.side as usize,
        capacity: law.defender().capacity(law.limits()),
        law,
        position,
        explicit: false,
        initially_safe: true,
        budget: granted.budget().copied(),
    })
}
