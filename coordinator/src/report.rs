//! What the coordinator tells the others, built from its state: the status `perimeter status`
//! shows, the plan as announced, and the lease terms of an assignment.

use protocol::messages::{
    AgentState, DefenderStatus, Epoch, Grant, LayerFollowing, Lease, LeaseSummary, PlanAnnouncement,
    PlannedStretch, StatusReport, StretchMsg, Tolerance,
};
use protocol::{DefenderId, IntruderId};

use crate::layers::Layers;

use planner::plan::{Assignment, Plan};

use crate::Coordinator;

impl Coordinator {
    /// The status completed with what the agents say of themselves (`states`, the answers to
    /// a state query: barrier values, degraded, sample ages, the budget alarm), and the count of
    /// undecodable messages the coordinator dropped.
    pub fn status_with(&self, states: &[AgentState], dropped: u64) -> StatusReport {
        let mut status = self.status();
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
        status
    }

    /// The roster, leases, pending switches, alarms and coverage as `perimeter status` shows
    /// them.
    pub fn status(&self) -> StatusReport {
        let defenders = self
            .members
            .iter()
            .map(|(id, m)| DefenderStatus {
                defender: id.clone(),
                alive: m.token_present(),
                degraded: false,
                lease: m.held.as_ref().and_then(summary),
                acknowledged: m.held.is_some() && m.offer.is_none() && !m.pending,
                h: None,
                sample_age: None,
                sample_age_max: None,
                budget_exceeded: None,
                over_budget_samples: None,
                late: m.lateness.as_ref().map(|(l, _)| l.late),
                raised: m.alarms_in_force().map(|a| a.raised.clone()).unwrap_or_default(),
            })
            .collect();
        let pending = self
            .members
            .iter()
            .filter(|(_, m)| m.pending || m.offer.is_some())
            .filter_map(|(id, m)| {
                let g = &m.target.as_ref()?.grant;
                Some(PlannedStretch {
                    defender: id.clone(),
                    side: g.side,
                    from: g.from,
                    to: g.to,
                    layer: g.layer,
                })
            })
            .collect();
        StatusReport {
            term: self.term,
            seq: self.seq,
            defenders,
            alarms: self.alarm_messages(),
            pending,
            uncovered: self.plan.as_ref().map(uncovered_of).unwrap_or_default(),
            dropped: 0,
            departed: self.departed.list(),
        }
    }
}

/// The lease terms of one assignment, whose layer follows `intruder`.
pub fn grant_of(a: &Assignment, intruder: IntruderId) -> Grant {
    let seg = a.law.segment();
    let limits = a.law.limits();
    let defender = a.law.defender();
    let position_error = a.budget.map_or(0.0, |b| b.intruder_error());
    Grant {
        side: a.side as u32,
        from: seg.left.into(),
        to: seg.right.into(),
        intruder_speed: limits.v_a(),
        epsilon: limits.epsilon(),
        gamma: a.law.gamma(),
        guard: defender.s(),
        max_speed: a.top_speed(),
        position: Some(a.position.into()),
        period: a.budget.map(|b| b.period()),
        latency_budget: a.budget.map(|b| b.latency()),
        tolerance: {
            let barrier::Tolerance { age, hold } = a.tolerance();
            Tolerance { age, hold }
        },
        layer: a.layer as u32,
        intruder,
        max_accel: a.max_accel(),
        cruise_speed: a.accel.map(|l| l.cruise_speed()),
        position_error,
    }
}

/// The epoch and stretch of `lease`, if it grants one.
pub(crate) fn summary(lease: &Lease) -> Option<LeaseSummary> {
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

/// The plan as announced to everyone, with the intruder each of its layers follows.
pub fn announcement(epoch: Epoch, plan: &Plan, layers: &Layers) -> PlanAnnouncement {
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
                layer: a.layer as u32,
            })
        })
        .collect();
    let layers = (0..layers.count())
        .map(|j| LayerFollowing { layer: j as u32, intruder: layers.following(j) })
        .collect();
    PlanAnnouncement { epoch, assignments, uncovered: uncovered_of(plan), layers }
}
