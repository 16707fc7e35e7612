//! Before the run: the bridge waits until the coordinator's plan names every defender the
//! scenario's own plan uses, and every one of them holds (has accepted) the lease for its
//! stretch. The simulated assignment is then rebuilt from the leases the agents hold, so the
//! bridge judges exactly what the agents act under. (The shell asks the queryables; this
//! module decides from the answers.)

use barrier::{Segment, Vec2};
use planner::{Assignment, Plan, Scenario, Uncovered};
use protocol::messages::{AgentState, Alarm, Lease, PlanAnnouncement};

/// What the run starts from: the plan the held leases make, the leases, and the alarms in
/// force.
#[derive(Debug, Clone)]
pub struct Start {
    pub plan: Plan,
    pub leases: Vec<Lease>,
    pub alarms: Vec<Alarm>,
}

/// Why the run cannot start yet, or at all.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StartError {
    /// Not yet: what is still missing (the shell asks again).
    #[error("{0}")]
    NotReady(String),
    /// Never: a held lease the bridge cannot simulate.
    #[error("{0}")]
    Unusable(String),
}

/// The defenders that must take part: those the scenario's own plan assigns (all of the
/// scenario's defenders when it cannot be planned).
pub fn expected_defenders(scenario: &Scenario) -> Vec<String> {
    match planner::plan::plan(scenario) {
        Ok(plan) => plan.assignments.iter().map(|a| a.defender.clone()).collect(),
        Err(_) => scenario.defenders.iter().map(|d| d.id.clone()).collect(),
    }
}

/// The start, if the newest `plan` names every `expected` defender and each holds its lease
/// of that plan in its `states`.
pub fn start_from(
    scenario: &Scenario,
    plan: &PlanAnnouncement,
    states: &[AgentState],
    expected: &[String],
    alarms: Vec<Alarm>,
) -> Result<Start, StartError> {
    let leases = held_leases(plan, states, expected).map_err(StartError::NotReady)?;
    let plan = plan_of(scenario, plan, &leases).map_err(StartError::Unusable)?;
    Ok(Start { plan, leases, alarms })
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
fn plan_of(scenario: &Scenario, announced: &PlanAnnouncement, leases: &[Lease]) -> Result<Plan, String> {
    let assignments = leases.iter().map(assignment_of).collect::<Result<Vec<_>, _>>()?;
    let uncovered = announced
        .uncovered
        .iter()
        .map(|s| Uncovered {
            layer: 0,
            side: s.side as usize,
            segment: Segment::new(Vec2::from(s.from), Vec2::from(s.to)),
            shortfall: 0.0,
        })
        .collect::<Vec<_>>();
    let feasible = uncovered.is_empty();
    // The covers: a partial layer (the last, `simultaneous`) is not one of them.
    let layers = match scenario.partial_layer {
        true => scenario.simultaneous,
        false => assignments.iter().map(|a| a.layer + 1).max().unwrap_or(1).max(scenario.simultaneous),
    };
    Ok(Plan {
        feasible,
        limits: scenario.limits,
        assignments,
        uncovered,
        unused: Vec::new(),
        intruders: scenario.intruder_starts(),
        layers,
        guaranteed: if feasible { layers } else { 0 },
        partial: scenario.partial_layer,
        search: None,
        control: scenario.control,
        fleet: Vec::new(),
    })
}

/// The assignment a lease describes.
pub fn assignment_of(lease: &Lease) -> Result<Assignment, String> {
    let grant = lease.grant.as_ref().ok_or_else(|| format!("{} holds a revoked lease", lease.defender))?;
    let granted = agents::lease::law_of(grant, &agents::Robot::granted(grant))
        .map_err(|reason| format!("the lease of {} is unusable: {reason}", lease.defender))?;
    let law = *granted.nominal();
    let position = grant.position.map(Vec2::from).unwrap_or_else(|| law.neutral_position());
    Ok(Assignment {
        defender: lease.defender.to_string(),
        layer: grant.layer as usize,
        side: grant.side as usize,
        capacity: law.defender().capacity(law.limits()),
        law,
        position,
        explicit: false,
        initially_safe: true,
        budget: granted.budget().copied(),
        accel: match granted {
            barrier::Law::Accel(law) => Some(law),
            barrier::Law::Nominal(_) | barrier::Law::Robust(_) => None,
        },
        accel_capacity: None,
        any_law_limit: None,
    })
}
