//! The coordinator's state machine: roster, poses and acknowledgements in; leases, plans and
//! alarms out.
//!
//! - **Roster.** A defender is in the roster while its liveliness token is alive and once it
//!   has announced its speed and guard. Every change of the roster re-plans.
//! - **Re-planning** ([`replan`]): before the fleet is deployed (no poses yet) the planner
//!   places everyone, with the scenario's explicit placements for the ids it names. A deployed
//!   defender keeps its side and stretch; when one is lost, its neighbours stretch over the gap
//!   as far as their capacity allows; spares are placed on what is left.
//! - **Safe switching.** A new lease is issued only when switching is safe now: the
//!   defender's current position, with the current intruder position, is inside the new set
//!   `C_i` (both barriers non-negative). Until then it keeps the old lease and the switch is
//!   *pending*; pending switches are retried on every tick, pose and intruder update. An
//!   unchanged stretch keeps its lease and epoch.
//! - **Layers** ([`layers`]): a plan for `k` intruders has `k` layers, each a complete
//!   cover, and each layer follows one intruder, named in its leases. A new track takes a
//!   free layer only when every defender of the layer is inside its `C_i` for it; meanwhile
//!   it is alarmed as `switching`, and a track with no layer at all as `outnumbered`.
//! - **Alarms** ([`coverage`]): what no live defender holds an accepted lease for, with the
//!   run time it became so (in a plan of several layers, against each layer's intruder). A
//!   defender whose token has vanished counts as not holding its stretch at once
//!   ([`CoordinatorEvent::AgentVanished`]), before the Zenoh shell decides that it is gone
//!   and the machine re-plans: the alarm says at once what may be unguarded.
//! - **Charge.** The machine acts only once in charge ([`CoordinatorEvent::TakeCharge`]),
//!   after learning from the agents the leases in force; it then takes a term above every term
//!   it saw, so its leases supersede the old coordinator's and an unchanged plan issues none.
//!   A lease learnt later that it cannot have issued makes it take a higher term again.
//! - **Reports** (`report`): the status, the alarms in force, the plan as announced and the
//!   lease terms of an assignment, built from the state.
//! - **Departed** ([`departed`]): a defender lost or left stays listed in the status until it
//!   is back, an operator forgets it or [`DEPARTED_KEPT_FOR`] has passed.

mod alarming;
pub mod coverage;
pub mod departed;
mod fit;
pub mod layers;
mod member;
mod planning;
pub mod replan;
mod report;
mod switching;

use std::collections::BTreeMap;

use barrier::Vec2;
use protocol::messages::{
    AgentAlarms, AgentState, Alarm, Alarms, Announce, DepartureReason, Epoch, Forgotten, Grant, Lateness,
    Lease, LeaseAck, PlanAnnouncement, World,
};
use protocol::{DefenderId, IntruderId, Now};

use barrier::IntruderLimits;
pub use departed::DEPARTED_KEPT_FOR;
use departed::{Departure, Departures};
use layers::Layers;
pub use member::GONE_GRACE;
use member::{Deployment, Member, Params, Target, Token};
use planner::plan::Plan;
use planner::Scenario;
use replan::{Released, Replan};
pub use report::{announcement, grant_of};
use switching::same_terms;

/// Run seconds after which an unanswered lease is sent again.
pub const RESEND_AFTER: f64 = 0.5;

/// Seconds of the coordinator's clock after which the alarms in force are published again,
/// changed or not.
pub const ALARMS_AGAIN_AFTER: f64 = 1.0;

/// Seconds of the coordinator's clock after which an agent whose token is present but whose
/// parameters are still unknown is asked for its state again: one query can go unanswered (a
/// token is routed before the agent's queryable, right after a router restarts), and an agent
/// announces itself only when it starts.
pub const ASK_AGAIN_AFTER: f64 = 1.0;

/// Seconds of the coordinator's clock after which a driver's lateness report, or an agent's
/// report of its own alarms, is forgotten if it was not repeated: the driver stopped (a run
/// ended), and says nothing any more. Drivers and agents repeat their reports every half
/// second.
pub const LATENESS_EXPIRES: f64 = 2.0;

/// What happens to the coordinator.
#[derive(Debug, Clone, PartialEq)]
pub enum CoordinatorEvent {
    /// A defender's liveliness token appeared.
    AgentAlive(DefenderId),
    /// A defender's liveliness token disappeared (a crash, a hang past its lease, an exit, or
    /// a link that flaps): its stretch is alarmed at once, but it keeps its place in the plan;
    /// it is lost, and re-planned, if the token stays away for [`GONE_GRACE`]. A later
    /// [`CoordinatorEvent::AgentAlive`] clears that.
    AgentVanished(DefenderId),
    /// A defender announced itself (or, with `leaving`, its departure).
    Announce(Announce),
    /// A defender acknowledged (or refused) a lease.
    Ack(LeaseAck),
    /// What an agent says of itself (its answer to a state query): its parameters and the
    /// lease it acts under.
    AgentState(Box<AgentState>),
    /// The latest position of one intruder's track.
    Intruder { intruder: IntruderId, position: [f64; 2] },
    /// A defender's latest position: it is deployed on its side.
    Pose { defender: DefenderId, position: [f64; 2] },
    /// A sim bridge's world: every track's sample and every defender's pose of one tick, each
    /// taken as its own [`CoordinatorEvent::Intruder`] or [`CoordinatorEvent::Pose`].
    World(World),
    /// A defender's driver (or the sim bridge) reports how old the information behind what
    /// it executes is: while `late`, its stretch is alarmed as `late`.
    Lateness(Lateness),
    /// A defender's agent reports its own alarms (its monitors): while it holds the lease they
    /// are about, its stretch is alarmed for each.
    AgentAlarms(AgentAlarms),
    /// This coordinator is now in charge, having learnt the agents' states.
    TakeCharge,
    /// The sim bridge's run clock, in seconds: from then on the coordinator's run time.
    Clock { run_time: f64 },
    /// Time passed: pending switches are retried and vanished tokens checked against their
    /// grace. Without a sim clock the run time is the coordinator's own clock.
    Tick,
    /// An operator forgets a departed defender; answered with [`CoordinatorAction::Forgot`].
    Forget(DefenderId),
}

/// What the coordinator asks the Zenoh shell to publish, or to ask.
#[derive(Debug, Clone, PartialEq)]
pub enum CoordinatorAction {
    Lease(Lease),
    Plan(PlanAnnouncement),
    Alarms(Alarms),
    /// Ask this agent for its state: its token is present but its speed and guard are unknown
    /// (its announcement came before this coordinator listened, or was lost with a router).
    /// The answer comes back as [`CoordinatorEvent::AgentState`].
    AskState(DefenderId),
    /// The answer to a [`CoordinatorEvent::Forget`].
    Forgot(Forgotten),
}

/// The coordinator's state.
#[derive(Debug, Clone)]
pub struct Coordinator {
    scenario: Scenario,
    term: u64,
    seq: u64,
    in_charge: bool,
    members: BTreeMap<DefenderId, Member>,
    plan: Option<Plan>,
    /// Which intruder each layer follows, and the live tracks.
    layers: Layers,
    alarms: coverage::AlarmSets,
    /// The alarms last published, and when (the coordinator's clock).
    published_alarms: Vec<Alarm>,
    alarms_sent_at: f64,
    /// The run time (the sim's clock when one was heard, else the coordinator's own).
    now: f64,
    /// The sim bridge's run clock, once heard.
    run_clock: Option<f64>,
    /// The plan as last announced, for the plan queryable.
    announced: Option<PlanAnnouncement>,
    /// Stretches of deployed defenders lost since the last plan: their neighbours may take
    /// them over.
    released: Vec<Released>,
    /// What the last re-plan left uncovered because no lease its neighbours' loops tolerate
    /// reaches it: alarmed `unfit` while unheld.
    unfit: Vec<Released>,
    /// When a re-plan was last tried for the unfit gaps (the coordinator's clock).
    unfit_checked_at: f64,
    /// The defenders lost or left, for the status.
    departed: Departures,
}

impl Coordinator {
    /// A coordinator for `scenario`, not yet in charge.
    pub fn new(scenario: Scenario) -> Self {
        let intruders = scenario
            .intruders()
            .into_iter()
            .filter_map(|(id, motion)| Some((IntruderId::new(id).ok()?, motion.initial_position())))
            .collect();
        let layers = match scenario.partial_layer {
            true => Layers::with_partial_layer(scenario.simultaneous, intruders),
            false => Layers::new(scenario.simultaneous, intruders),
        };
        Self {
            scenario,
            term: 0,
            seq: 0,
            in_charge: false,
            members: BTreeMap::new(),
            plan: None,
            layers,
            alarms: coverage::AlarmSets::default(),
            published_alarms: Vec::new(),
            alarms_sent_at: f64::NEG_INFINITY,
            now: 0.0,
            run_clock: None,
            announced: None,
            released: Vec::new(),
            unfit: Vec::new(),
            unfit_checked_at: f64::NEG_INFINITY,
            departed: Departures::default(),
        }
    }

    /// The epoch of the latest plan.
    pub fn epoch(&self) -> Epoch {
        Epoch { term: self.term, seq: self.seq }
    }

    pub fn in_charge(&self) -> bool {
        self.in_charge
    }

    /// The current plan, if any.
    pub fn plan(&self) -> Option<&Plan> {
        self.plan.as_ref()
    }

    /// The plan as last announced (what the plan queryable serves).
    pub fn announced(&self) -> Option<&PlanAnnouncement> {
        self.announced.as_ref()
    }

    /// The leases in force, one per member: the one offered and not yet answered, else the
    /// one it holds (what the leases queryable serves).
    pub fn leases(&self) -> Vec<Lease> {
        let in_force = |m: &Member| m.offer.as_ref().map(|o| &o.lease).or(m.held.as_ref()).cloned();
        self.members.values().filter_map(in_force).collect()
    }

    /// Handles one event at `now` (its monotonic reading, s, is the coordinator's clock: the
    /// grace of a vanished token runs on it) and returns what to publish (nothing until in
    /// charge).
    pub fn handle(&mut self, event: CoordinatorEvent, now: Now) -> Vec<CoordinatorAction> {
        let clocks = now;
        let now = now.mono;
        // Positions move pending switches but never what is held: coverage stays as it was.
        let mut coverage_may_change = !matches!(
            event,
            CoordinatorEvent::Pose { .. } | CoordinatorEvent::Intruder { .. } | CoordinatorEvent::World(_)
        );
        let lost = self.lose_the_overdue(clocks);
        coverage_may_change |= lost | self.forget_old_lateness(now);
        let forgot = self.departed.heard(&event, now);
        let replan = lost
            | match event {
                CoordinatorEvent::AgentAlive(id) => self.update_member(id, |m| m.token = Token::Present),
                CoordinatorEvent::AgentVanished(id) => self.vanish(&id, now),
                CoordinatorEvent::Announce(a) if a.leaving => {
                    self.remove(&a.defender, Some(self.departure(DepartureReason::Left, clocks)))
                }
                CoordinatorEvent::Announce(a) => {
                    let params =
                        Some(Params { max_speed: a.max_speed, guard: a.guard, max_accel: a.max_accel });
                    self.update_member(a.defender, |m| m.params = params)
                }
                CoordinatorEvent::AgentState(state) => self.learn(*state),
                CoordinatorEvent::Ack(ack) => {
                    self.on_ack(ack);
                    false
                }
                CoordinatorEvent::Intruder { intruder, position } => {
                    self.layers.observe(intruder, Vec2::from(position), now);
                    false
                }
                CoordinatorEvent::Pose { defender, position } => {
                    self.deployed_at(&defender, position);
                    false
                }
                CoordinatorEvent::World(world) => {
                    for sample in world.samples() {
                        self.layers.observe(sample.intruder.clone(), Vec2::from(sample.position), now);
                    }
                    world.poses.iter().for_each(|p| self.deployed_at(&p.defender, p.position));
                    false
                }
                CoordinatorEvent::Lateness(report) => {
                    if let Some(m) = self.members.get_mut(&report.defender) {
                        m.measured.observe(&report, now);
                        m.lateness = Some((report, now));
                    }
                    self.unfit_changed(now)
                }
                CoordinatorEvent::AgentAlarms(report) => {
                    if let Some(m) = self.members.get_mut(&report.defender) {
                        m.alarms = Some((report, now));
                    }
                    false
                }
                CoordinatorEvent::TakeCharge => self.take_charge(),
                CoordinatorEvent::Clock { run_time } => {
                    self.run_clock = Some(run_time);
                    self.now = run_time;
                    false
                }
                CoordinatorEvent::Tick => {
                    self.now = self.run_clock.unwrap_or(now);
                    false
                }
                CoordinatorEvent::Forget(_) => false,
            };
        coverage_may_change |= self.layers.update(now);
        if !self.in_charge {
            return Vec::new();
        }
        let mut actions = if replan { self.replan(now) } else { Vec::new() };
        actions.extend(forgot.map(CoordinatorAction::Forgot));
        let switches = self.switch_layers();
        coverage_may_change |= !switches.is_empty();
        actions.extend(switches);
        actions.extend(self.ask_the_unannounced(now));
        actions.extend(self.resend_unanswered());
        actions.extend(self.issue_safe_switches());
        if coverage_may_change || now - self.alarms_sent_at >= ALARMS_AGAIN_AFTER {
            actions.extend(self.update_alarms(now));
        }
        actions
    }

    /// Whether a re-plan at `now` would leave other gaps unfit than the last one did: a
    /// neighbour's loop, measured again, now tolerates a longer stretch. The `unfit` alarm
    /// must not outlive its cause.
    ///
    /// Checked at most once a [`fit::NEED_WINDOW`] (a real-time loop's measures move with
    /// every report), and only a gain of more than a millimetre re-plans.
    fn unfit_changed(&mut self, now: f64) -> bool {
        if self.unfit.is_empty() || !self.in_charge || now - self.unfit_checked_at < fit::NEED_WINDOW {
            return false;
        }
        self.unfit_checked_at = now;
        let length = |gaps: &[Released]| gaps.iter().map(|g| g.segment.length()).sum::<f64>();
        self.make_plan(now).is_ok_and(|r| length(&r.unfit) < length(&self.unfit) - 1e-3)
    }

    /// A pose of `defender` at `position`: it is deployed there.
    fn deployed_at(&mut self, defender: &DefenderId, position: [f64; 2]) {
        if let Some(m) = self.members.get_mut(defender) {
            m.deployment = Deployment::Deployed { at: Some(Vec2::from(position)) };
        }
    }

    /// An [`CoordinatorAction::AskState`] for every member whose token is present and whose
    /// parameters are unknown, at once and then every [`ASK_AGAIN_AFTER`] until they are known.
    fn ask_the_unannounced(&mut self, now: f64) -> Vec<CoordinatorAction> {
        let mut asks = Vec::new();
        for (id, m) in self.members.iter_mut().filter(|(_, m)| m.token_present() && m.params.is_none()) {
            if m.asked_at.is_none_or(|at| now - at >= ASK_AGAIN_AFTER) {
                m.asked_at = Some(now);
                asks.push(CoordinatorAction::AskState(id.clone()));
            }
        }
        asks
    }

    /// Applies `change` to the member `id` (creating it); whether its plannability changed.
    fn update_member(&mut self, id: DefenderId, change: impl FnOnce(&mut Member)) -> bool {
        let member = self.members.entry(id).or_default();
        let before = (member.plannable(), member.params);
        change(member);
        before != (member.plannable(), member.params) && (before.0 || member.plannable())
    }

    /// A member's token vanished at `now`: its stretch is unguarded from now on (it is lost
    /// after the grace). A member whose token was never seen here is removed at once.
    fn vanish(&mut self, id: &DefenderId, now: f64) -> bool {
        match self.members.get(id).map(|m| m.token) {
            Some(Token::Present) => {
                if let Some(m) = self.members.get_mut(id) {
                    m.token = Token::Vanished { since: now };
                }
                false
            }
            Some(Token::Unseen) => self.remove(id, None),
            Some(Token::Vanished { .. }) | None => false,
        }
    }

    /// Removes the members whose token has stayed away for the grace at `now`, listing them
    /// as departed; whether any counted in the plan.
    fn lose_the_overdue(&mut self, now: Now) -> bool {
        let lost: Vec<DefenderId> =
            self.members.iter().filter(|(_, m)| m.lost_at(now.mono)).map(|(id, _)| id.clone()).collect();
        let mut replan = false;
        for id in lost {
            tracing::info!(defender = %id, "liveliness token stayed away: lost");
            replan |= self.remove(&id, Some(self.departure(DepartureReason::Lost, now)));
        }
        replan
    }

    /// Forgets the lateness and alarm reports no driver or agent repeated for
    /// [`LATENESS_EXPIRES`]; whether any.
    fn forget_old_lateness(&mut self, now: f64) -> bool {
        let mut forgot = false;
        for m in self.members.values_mut() {
            if m.lateness.as_ref().is_some_and(|(_, at)| now - at >= LATENESS_EXPIRES) {
                m.lateness = None;
                forgot = true;
            }
            if m.alarms.as_ref().is_some_and(|(_, at)| now - at >= LATENESS_EXPIRES) {
                m.alarms = None;
                forgot = true;
            }
        }
        forgot
    }

    /// Removes a lost or departed member, releasing its stretch and listing it as departed
    /// with `departure` (none for a member never seen); whether it counted in the plan.
    fn remove(&mut self, id: &DefenderId, departure: Option<Departure>) -> bool {
        let Some(member) = self.members.remove(id) else { return false };
        self.departed.record(id, departure, member.held.as_ref());
        if let Some(t) = member.target.as_ref().filter(|_| member.deployed()) {
            let (layer, side) = (t.grant.layer as usize, t.grant.side as usize);
            self.released.push(Released { layer, side, segment: *t.law.nominal().segment() });
        }
        tracing::info!(defender = %id, "left the roster");
        member.plannable()
    }

    /// An agent's own account: parameters, and the lease it holds when newer than ours.
    ///
    /// A lease learnt once in charge that we cannot have issued (a term above ours, or our term
    /// with a seq above ours) comes from another coordinator of that term: one in charge
    /// before us, whose leases we did not learn in our learning window. Our leases would look
    /// no newer to their holders, which would refuse them for ever; so we take a term above
    /// it, and the next plan's leases are newer. (A foreign lease of our term with a seq we
    /// also issued is not told apart here: its holder refuses our offers until the next term.)
    fn learn(&mut self, state: AgentState) -> bool {
        let member = self.members.entry(state.defender).or_default();
        let before = (member.plannable(), member.params);
        member.params =
            Some(Params { max_speed: state.max_speed, guard: state.guard, max_accel: state.max_accel });
        let mut newer_term = false;
        if let Some(lease) = state.lease {
            if member.held.as_ref().is_none_or(|h| lease.epoch > h.epoch) {
                if lease.grant.is_some() && !self.in_charge && !member.deployed() {
                    member.deployment = Deployment::Deployed { at: None };
                }
                let foreign = lease.epoch > Epoch { term: self.term, seq: self.seq };
                if self.in_charge && foreign {
                    tracing::warn!(
                        defender = %lease.defender,
                        their = lease.epoch.term,
                        ours = self.term,
                        "a lease from another coordinator of our term or later: taking a higher term"
                    );
                    self.term = lease.epoch.term + 1;
                    self.seq = 0;
                    newer_term = true;
                }
                member.held = Some(lease);
            }
        }
        newer_term || before != (member.plannable(), member.params) && (before.0 || member.plannable())
    }

    fn on_ack(&mut self, ack: LeaseAck) {
        let Some(member) = self.members.get_mut(&ack.defender) else { return };
        if member.offer.as_ref().is_none_or(|o| o.lease.epoch != ack.epoch) {
            return;
        }
        let offered = member.offer.take().map(|o| o.lease);
        if ack.accepted {
            tracing::info!(defender = %ack.defender, epoch = %ack.epoch, "lease acknowledged");
            member.held = offered;
            member.refusal = None;
        } else {
            tracing::warn!(defender = %ack.defender, epoch = %ack.epoch, reason = ?ack.reason, "lease refused");
            member.refusal = ack.reason;
        }
    }

    /// Takes charge with a term above every term seen in the leases in force.
    fn take_charge(&mut self) -> bool {
        let seen =
            self.members.values().filter_map(|m| m.held.as_ref()).map(|l| l.epoch.term).max().unwrap_or(0);
        self.term = self.term.max(seen) + 1;
        self.seq = 0;
        self.in_charge = true;
        for m in self.members.values_mut() {
            m.target =
                m.held.as_ref().and_then(|l| l.grant.clone()).and_then(|g| target_of(g, &self.scenario));
            if let Some(grant) = m.target.as_ref().map(|t| &t.grant) {
                // The layers follow what the leases in force say, not the scenario's pairing.
                self.layers.adopt(grant.layer as usize, grant.intruder.clone());
            }
        }
        tracing::info!(term = self.term, members = self.members.len(), "in charge");
        self.members.values().any(Member::plannable)
    }

    /// Plans for the plannable members at `now` (the coordinator's clock) and records each
    /// one's target.
    fn replan(&mut self, now: f64) -> Vec<CoordinatorAction> {
        let Replan { plan, unfit } = match self.make_plan(now) {
            Ok(replanned) => replanned,
            Err(err) => {
                tracing::error!(error = %err, "no plan can be made; keeping the leases in force");
                return Vec::new();
            }
        };
        self.seq += 1;
        // What no lease fits stays free for the neighbours to take over once their loops allow.
        self.released = unfit.clone();
        self.unfit = unfit;
        for (id, member) in self.members.iter_mut().filter(|(_, m)| m.plannable()) {
            let target = plan
                .assignments
                .iter()
                .find(|a| a.defender == id.as_str())
                .map(|a| Target { grant: grant_of(a, self.layers.following(a.layer)), law: a.agent_law() });
            let unchanged = match (&member.target, &target) {
                (Some(a), Some(b)) => same_terms(&a.grant, &b.grant),
                (None, None) => true,
                _ => false,
            };
            if !unchanged || member.held.is_none() && member.offer.is_none() {
                member.target = target;
                member.pending = true;
            }
        }
        tracing::info!(epoch = %self.epoch(), feasible = plan.feasible, uncovered = plan.uncovered.len(), "re-planned");
        let announcement = announcement(self.epoch(), &plan, &self.layers);
        self.plan = Some(plan);
        self.announced = Some(announcement.clone());
        vec![CoordinatorAction::Plan(announcement)]
    }
}

/// The target a held grant describes, if it is valid for the scenario's intruder.
fn target_of(grant: Grant, scenario: &Scenario) -> Option<Target> {
    IntruderLimits::new(grant.intruder_speed, grant.epsilon).ok().filter(|l| *l == scenario.limits)?;
    let law = agents::lease::law_of(&grant, &agents::Robot::granted(&grant)).ok()?;
    Some(Target { grant, law })
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod layer_tests;

#[cfg(test)]
mod healing_tests;
