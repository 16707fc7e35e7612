//! The coordinator's state machine: roster events in, leases and plan announcements out.
//!
//! The roster is what liveliness and announcements say: a defender is plannable once its
//! liveliness token is alive and it has announced its speed and guard. Every change of the
//! plannable set re-plans with the planner ([`crate::plan::plan_fleet`]): the scenario's
//! explicit placements for the ids it names, automatic placement for the others. A lease is
//! (re-)issued only to a defender whose grant changed; an unchanged grant keeps its epoch, so
//! agents see no lease change when nothing changed.

use std::collections::BTreeMap;

use barrier::{DefenderParams, Vec2};
use protocol::messages::{
    Announce, DefenderStatus, Epoch, Grant, Lease, LeaseAck, LeaseSummary, PlanAnnouncement, PlannedStretch,
    StatusReport, StretchMsg,
};
use protocol::DefenderId;

use crate::plan::{plan_fleet, Assignment, Plan};
use crate::{DefenderSpec, Scenario};

/// What happens to the coordinator.
#[derive(Debug, Clone, PartialEq)]
pub enum CoordinatorEvent {
    /// A defender's liveliness token appeared.
    AgentAlive(DefenderId),
    /// A defender's liveliness token disappeared (crash, hang past its lease, or exit).
    AgentGone(DefenderId),
    /// A defender announced itself (or, with `leaving`, its departure).
    Announce(Announce),
    /// A defender acknowledged (or refused) a lease.
    Ack(LeaseAck),
    /// The latest intruder position, for initial positions of new plans.
    Intruder([f64; 2]),
}

/// What the coordinator asks the network layer to publish.
#[derive(Debug, Clone, PartialEq)]
pub enum CoordinatorAction {
    Lease(Lease),
    Plan(PlanAnnouncement),
}

/// One defender as the coordinator knows it.
#[derive(Debug, Clone, Default, PartialEq)]
struct Member {
    alive: bool,
    /// `(v_D, s)` from its announcement.
    params: Option<(f64, f64)>,
    /// The lease in force: the last one issued to it.
    lease: Option<Lease>,
    /// Whether the defender acknowledged (accepted) that lease.
    acknowledged: bool,
    /// The reason of its last refusal, if it refused.
    refusal: Option<String>,
}

impl Member {
    fn plannable(&self) -> bool {
        self.alive && self.params.is_some()
    }
}

/// The coordinator's state.
#[derive(Debug, Clone)]
pub struct Coordinator {
    scenario: Scenario,
    term: u64,
    seq: u64,
    members: BTreeMap<DefenderId, Member>,
    plan: Option<Plan>,
    intruder_at: Option<Vec2>,
}

impl Coordinator {
    /// A coordinator for `scenario`, in charge under `term`.
    pub fn new(scenario: Scenario, term: u64) -> Self {
        let intruder_at = scenario.motion.as_ref().map(|m| m.initial_position());
        Self { scenario, term, seq: 0, members: BTreeMap::new(), plan: None, intruder_at }
    }

    /// The epoch of the latest plan.
    pub fn epoch(&self) -> Epoch {
        Epoch { term: self.term, seq: self.seq }
    }

    /// The current plan, if any.
    pub fn plan(&self) -> Option<&Plan> {
        self.plan.as_ref()
    }

    /// Handles one event and returns what to publish.
    pub fn handle(&mut self, event: CoordinatorEvent) -> Vec<CoordinatorAction> {
        match event {
            CoordinatorEvent::AgentAlive(id) => {
                let member = self.members.entry(id).or_default();
                let was = member.plannable();
                member.alive = true;
                let now = member.plannable();
                self.replan_if(was != now)
            }
            CoordinatorEvent::AgentGone(id) => {
                let was = self.members.remove(&id).is_some_and(|m| m.plannable());
                self.replan_if(was)
            }
            CoordinatorEvent::Announce(announce) => self.on_announce(announce),
            CoordinatorEvent::Ack(ack) => {
                self.on_ack(ack);
                Vec::new()
            }
            CoordinatorEvent::Intruder(position) => {
                self.intruder_at = Some(Vec2::from(position));
                Vec::new()
            }
        }
    }

    fn on_announce(&mut self, announce: Announce) -> Vec<CoordinatorAction> {
        if announce.leaving {
            let was = self.members.remove(&announce.defender).is_some_and(|m| m.plannable());
            return self.replan_if(was);
        }
        let member = self.members.entry(announce.defender).or_default();
        let params = Some((announce.max_speed, announce.guard));
        if member.params == params {
            return Vec::new();
        }
        let was = member.plannable();
        member.params = params;
        let now = member.plannable();
        self.replan_if(was || now)
    }

    fn on_ack(&mut self, ack: LeaseAck) {
        let Some(member) = self.members.get_mut(&ack.defender) else { return };
        if member.lease.as_ref().is_some_and(|l| l.epoch == ack.epoch) {
            member.acknowledged = ack.accepted;
            member.refusal = ack.reason;
        }
    }

    fn replan_if(&mut self, changed: bool) -> Vec<CoordinatorAction> {
        if changed {
            self.replan()
        } else {
            Vec::new()
        }
    }

    /// Plans for the plannable members and issues the leases that changed.
    fn replan(&mut self) -> Vec<CoordinatorAction> {
        let fleet = self.fleet();
        let polygon = &self.scenario.polygon;
        let limits = &self.scenario.limits;
        let plan = match plan_fleet(polygon, limits, &fleet, self.intruder_at) {
            Ok(plan) => plan,
            Err(err) => {
                // The scenario's placements do not fit the fleet that announced itself (for
                // instance a robot with another speed): plan everything automatically.
                tracing::warn!(error = %err, "explicit placements refused; planning automatically");
                let auto: Vec<DefenderSpec> =
                    fleet.into_iter().map(|d| DefenderSpec { placement: None, ..d }).collect();
                match plan_fleet(polygon, limits, &auto, self.intruder_at) {
                    Ok(plan) => plan,
                    Err(err) => {
                        tracing::error!(error = %err, "no plan can be made; keeping the leases in force");
                        return Vec::new();
                    }
                }
            }
        };
        self.seq += 1;
        let epoch = self.epoch();
        let mut actions = Vec::new();
        for (id, member) in self.members.iter_mut().filter(|(_, m)| m.plannable()) {
            let grant = plan.assignments.iter().find(|a| a.defender == id.as_str()).map(grant_of);
            if member.lease.as_ref().map(|l| &l.grant) == Some(&grant) {
                continue;
            }
            let lease = Lease { defender: id.clone(), epoch, grant };
            member.lease = Some(lease.clone());
            member.acknowledged = false;
            member.refusal = None;
            actions.push(CoordinatorAction::Lease(lease));
        }
        tracing::info!(%epoch, feasible = plan.feasible, leases = actions.len(), "re-planned");
        actions.push(CoordinatorAction::Plan(announcement(epoch, &plan)));
        self.plan = Some(plan);
        actions
    }

    /// The plannable members as the planner's fleet: the scenario's defenders in file order
    /// (with their placements), then the others by id.
    fn fleet(&self) -> Vec<DefenderSpec> {
        let limits = &self.scenario.limits;
        let spec = |id: &DefenderId, m: &Member| {
            let (v_d, s) = m.params?;
            match DefenderParams::new(v_d, s, limits) {
                Ok(params) => Some(DefenderSpec { id: id.to_string(), params, placement: None }),
                Err(err) => {
                    tracing::warn!(defender = %id, error = %err, "announced parameters unusable; not planned");
                    None
                }
            }
        };
        let mut fleet = Vec::new();
        for named in &self.scenario.defenders {
            let Some((id, member)) = self.members.iter().find(|(id, _)| id.as_str() == named.id) else {
                continue;
            };
            if member.plannable() {
                if let Some(d) = spec(id, member) {
                    fleet.push(DefenderSpec { placement: named.placement, ..d });
                }
            }
        }
        for (id, member) in &self.members {
            let named = self.scenario.defenders.iter().any(|d| d.id == id.as_str());
            if !named && member.plannable() {
                fleet.extend(spec(id, member));
            }
        }
        fleet
    }

    /// The roster, leases and coverage as `perimeter status` shows them.
    pub fn status(&self) -> StatusReport {
        let defenders = self
            .members
            .iter()
            .map(|(id, m)| DefenderStatus {
                defender: id.clone(),
                alive: m.alive,
                degraded: false,
                lease: m.lease.as_ref().and_then(summary),
                acknowledged: m.acknowledged,
                h: None,
                sample_age: None,
                sample_age_max: None,
            })
            .collect();
        let uncovered = self.plan.as_ref().map(uncovered_of).unwrap_or_default();
        StatusReport {
            term: self.term,
            seq: self.seq,
            defenders,
            alarms: uncovered.clone(),
            pending: Vec::new(),
            uncovered,
            dropped: 0,
        }
    }
}

/// The lease terms of one assignment.
pub fn grant_of(a: &Assignment) -> Grant {
    let seg = a.law.segment();
    let limits = a.law.limits();
    let defender = a.law.defender();
    Grant {
        side: a.side as u32,
        from: seg.left.into(),
        to: seg.right.into(),
        intruder_speed: limits.v_a(),
        epsilon: limits.epsilon(),
        gamma: a.law.gamma(),
        guard: defender.s(),
        max_speed: defender.v_d(),
        position: Some(a.position.into()),
        period: a.budget.map(|b| b.period()),
        latency_budget: a.budget.map(|b| b.latency()),
    }
}

fn summary(lease: &Lease) -> Option<LeaseSummary> {
    let g = lease.grant.as_ref()?;
    Some(LeaseSummary { epoch: lease.epoch, side: g.side, from: g.from, to: g.to })
}

fn uncovered_of(plan: &Plan) -> Vec<StretchMsg> {
    plan.uncovered
        .iter()
        .map(|s| StretchMsg {
            side: s.side as u32,
            from: s.segment.left.into(),
            to: s.segment.right.into(),
            since: None,
        })
        .collect()
}

/// The plan as announced to everyone.
pub fn announcement(epoch: Epoch, plan: &Plan) -> PlanAnnouncement {
    let assignments = plan
        .assignments
        .iter()
        .filter_map(|a| {
            let defender = DefenderId::new(a.defender.as_str()).ok()?;
            let seg = a.law.segment();
            Some(PlannedStretch {
                defender,
                side: a.side as u32,
                from: seg.left.into(),
                to: seg.right.into(),
            })
        })
        .collect();
    PlanAnnouncement { epoch, assignments, uncovered: uncovered_of(plan) }
}

#[cfg(test)]
mod tests;
