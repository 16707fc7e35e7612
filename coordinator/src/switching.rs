//! Safe switching: a defender is given a new lease only when its state is inside the new
//! lease's safe set `C_i` for the intruder it will follow (until then the switch is pending),
//! and only when what it gives up of its stretch is held by others (so a fleet healing back to
//! its plan grows the neighbours' stretches before it shrinks the stretched ones, and no gap
//! opens on the way); a layer follows a new intruder only when every defender of the layer is
//! inside its set for it, and an offer that got no answer is sent again.

use barrier::{Polygon, Segment, Vec2, VelocityBounds};
use protocol::messages::{Grant, Lease};
use protocol::DefenderId;

use crate::coverage::{self, stretch_of, Interval};
use crate::member::{Member, Offer};
use crate::report::announcement;
use crate::{Coordinator, CoordinatorAction, RESEND_AFTER};

impl Coordinator {
    /// Completes every pending layer switch that is safe now: every defender the plan puts in
    /// the layer is inside its `C_i` for the new intruder. The layer's targets then name it, and
    /// the new leases go out under a new epoch, announced with the plan.
    pub(crate) fn switch_layers(&mut self) -> Vec<CoordinatorAction> {
        let mut switched = false;
        for (layer, to) in self.layers.pending_switches() {
            let at = self.layers.position(&to);
            let in_layer = |m: &Member| {
                m.plannable() && m.target.as_ref().is_some_and(|t| t.grant.layer as usize == layer)
            };
            if !self.members.values().filter(|m| in_layer(m)).all(|m| safe_against(m, at)) {
                continue;
            }
            let Some(to) = self.layers.complete_switch(layer) else { continue };
            for member in self.members.values_mut().filter(|m| in_layer(m)) {
                if let Some(target) = member.target.as_mut() {
                    target.grant.intruder = to.clone();
                    member.pending = true;
                }
            }
            switched = true;
        }
        let Some(plan) = self.plan.as_ref().filter(|_| switched) else { return Vec::new() };
        self.seq += 1;
        tracing::info!(epoch = %self.epoch(), "layers switched");
        let announcement = announcement(self.epoch(), plan, &self.layers);
        self.announced = Some(announcement.clone());
        vec![CoordinatorAction::Plan(announcement)]
    }

    /// Sends again a lease that got no answer within [`RESEND_AFTER`] (it may have been lost
    /// with the router); an agent that already holds it acknowledges it again.
    pub(crate) fn resend_unanswered(&mut self) -> Vec<CoordinatorAction> {
        let now = self.now;
        self.members
            .values_mut()
            .filter(|m| m.seen())
            .filter_map(|m| {
                let offer = m.offer.as_mut().filter(|o| now - o.sent_at > RESEND_AFTER)?;
                offer.sent_at = now;
                Some(CoordinatorAction::Lease(offer.lease.clone()))
            })
            .collect()
    }

    /// Issues every pending switch that is safe now.
    pub(crate) fn issue_safe_switches(&mut self) -> Vec<CoordinatorAction> {
        let epoch = self.epoch();
        let layers = &self.layers;
        let polygon = &self.scenario.polygon;
        let holdings: Vec<(DefenderId, Grant)> = self
            .members
            .iter()
            .filter(|(_, m)| m.token_present())
            .filter_map(|(id, m)| Some((id.clone(), m.held.as_ref()?.grant.clone()?)))
            .collect();
        let mut actions = Vec::new();
        for (id, member) in self.members.iter_mut().filter(|(_, m)| m.pending && m.plannable()) {
            if member.offer.is_some() {
                continue;
            }
            let grant = member.target.as_ref().map(|t| t.grant.clone());
            let held_same = match (member.held.as_ref().map(|l| &l.grant), &grant) {
                (Some(Some(a)), Some(b)) => same_terms(a, b),
                (Some(None), None) => true,
                _ => false,
            };
            if held_same {
                member.pending = false;
                continue;
            }
            let intruder = member.target.as_ref().and_then(|t| layers.position(&t.grant.intruder));
            if !switch_is_safe(member, intruder)
                || !gives_up_only_what_others_hold(polygon, id, member, &holdings)
            {
                continue;
            }
            let lease = Lease { defender: id.clone(), epoch, grant };
            member.offer = Some(Offer { lease: lease.clone(), sent_at: self.now });
            member.pending = false;
            actions.push(CoordinatorAction::Lease(lease));
        }
        actions
    }
}

/// Whether `member` can switch to its target now: a revocation always can; a stretch only
/// when [`safe_against`] the intruder the target names, at `intruder`.
fn switch_is_safe(member: &Member, intruder: Option<Vec2>) -> bool {
    member.target.is_none() || safe_against(member, intruder)
}

/// Whether every part of the stretch `member` (`id`) holds that its target does not cover is
/// held by another live defender of the same layer. (A layer that switches to a new intruder
/// keeps its stretches: following the new track, it gives up nothing of its cover.) A member
/// whose token is gone, or that is not deployed yet, guards nothing, and gives up nothing.
fn gives_up_only_what_others_hold(
    polygon: &Polygon,
    id: &DefenderId,
    member: &Member,
    holdings: &[(DefenderId, Grant)],
) -> bool {
    // Before deployment (no pose yet) nothing is defended, and a fleet still gathering
    // re-plans with every join: switches go out as they are safe.
    let live = member.token_present() && member.deployed();
    let Some(old) = member.held.as_ref().and_then(|l| l.grant.as_ref()).filter(|_| live) else {
        return true;
    };
    let same_cover = |g: &Grant| g.layer == old.layer;
    let kept: Vec<(usize, Segment)> = member
        .target
        .as_ref()
        .map(|t| &t.grant)
        .filter(|g| same_cover(g))
        .map(stretch_of)
        .into_iter()
        .collect();
    let (_, given_up) = coverage::split(polygon, vec![interval_of(polygon, old)], &kept);
    let others: Vec<(usize, Segment)> =
        holdings.iter().filter(|(who, g)| who != id && same_cover(g)).map(|(_, g)| stretch_of(g)).collect();
    coverage::split(polygon, given_up, &others).1.is_empty()
}

/// A grant's stretch as distances along its side.
fn interval_of(polygon: &Polygon, grant: &Grant) -> Interval {
    let side = grant.side as usize;
    let edge = polygon.side(side);
    let (a, b) = (edge.along(&Vec2::from(grant.from)), edge.along(&Vec2::from(grant.to)));
    Interval { side, from: a.min(b), to: a.max(b) }
}

/// Whether `member` is inside the safe set `C_i` of its target's law against an intruder at
/// `intruder` (unknown: yes): both barriers non-negative at the defender's position, its
/// planned one if it is not deployed yet. A member without a target is in no set. The
/// coordinator sees poses, not velocities: for an acceleration-limited law the barriers (D3)
/// are taken at the worst velocity the law allows.
pub(crate) fn safe_against(member: &Member, intruder: Option<Vec2>) -> bool {
    let Some(target) = &member.target else { return false };
    let Some(x_a) = intruder else { return true };
    let position = member.position().or(target.grant.position.map(Vec2::from));
    let unknown = VelocityBounds { low: f64::NEG_INFINITY, high: f64::INFINITY };
    position.is_some_and(|x_d| target.law.barriers(&x_d, unknown, &x_a).in_safe_set())
}

/// Whether two grants give the same stretch under the same law (the planned initial position
/// does not matter to a defender already deployed).
pub(crate) fn same_terms(a: &Grant, b: &Grant) -> bool {
    Grant { position: None, ..a.clone() } == Grant { position: None, ..b.clone() }
}
