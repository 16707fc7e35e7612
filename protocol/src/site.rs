//! The site as its messages tell it: one fold of the stream that every listener hears, so that
//! the view, the recorder's scene, `report` and the sim bridge's roster see the same plan, the
//! same leases and the same alarms from the same messages.
//!
//! Pure: no clock, no network. The caller hands it each decoded [`Msg`] with the time it
//! arrived on its own clock (`at`, seconds, any origin), and the liveliness of each defender's
//! token; [`SiteState::apply`] says what changed, so a projection can act on it (re-judge a
//! defender whose lease changed, log alarms that changed).
//!
//! # One epoch rule
//! Every lease, plan and alarm set carries an [`Epoch`]; [`newer`] decides whether what arrives
//! replaces what is known, for all of them:
//! - a lease **offered** (on `lease/{id}`) replaces the one offered before only if its epoch
//!   is higher;
//! - a lease is **held** once its defender accepts it (a [`LeaseAck`] of the offered lease's
//!   epoch), or once the defender's own state says it holds it ([`AgentState`]), or once the
//!   coordinator's status says it was acknowledged (which names only its stretch, a
//!   [`Holding::Reported`]); it replaces the held one only if its epoch is higher, or equal and it
//!   completes a reported stretch with the whole lease;
//! - a plan or an alarm set replaces the known one unless that one's epoch is higher (alarms
//!   are republished at the same epoch as they change).

use std::collections::BTreeMap;

use crate::codec::Msg;
use crate::messages::{
    AgentAlarms, AgentState, Alarm, Command, DefenderStatus, Epoch, Grant, IntruderSample, Lateness, Lease,
    LeaseAck, LeaseSummary, PlanAnnouncement, Pose, StatusReport,
};
use crate::names::{DefenderId, IntruderId};

/// A lease a defender holds, as far as the site knows it.
#[derive(Debug, Clone, PartialEq)]
pub enum Holding {
    /// The whole lease (its acknowledgement or its agent's state was heard).
    Lease(Lease),
    /// Only its stretch and epoch, from the coordinator's status.
    Reported(LeaseSummary),
}

impl Holding {
    pub fn epoch(&self) -> Epoch {
        match self {
            Holding::Lease(lease) => lease.epoch,
            Holding::Reported(summary) => summary.epoch,
        }
    }

    /// The whole lease, when known.
    pub fn lease(&self) -> Option<&Lease> {
        match self {
            Holding::Lease(lease) => Some(lease),
            Holding::Reported(_) => None,
        }
    }

    /// The stretch held, `None` for a lease that takes the stretch away: side, ends, and the
    /// guard when the whole lease is known.
    pub fn stretch(&self) -> Option<HeldStretch> {
        match self {
            Holding::Lease(lease) => lease.grant.as_ref().map(|g| HeldStretch::of(lease.epoch, g)),
            Holding::Reported(s) => {
                Some(HeldStretch { epoch: s.epoch, side: s.side, from: s.from, to: s.to, guard: None })
            }
        }
    }

    fn is_whole(&self) -> bool {
        matches!(self, Holding::Lease(_))
    }
}

/// The stretch of a held lease.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeldStretch {
    pub epoch: Epoch,
    pub side: u32,
    pub from: [f64; 2],
    pub to: [f64; 2],
    /// The guard's half-length, when the whole lease is known.
    pub guard: Option<f64>,
}

impl HeldStretch {
    fn of(epoch: Epoch, grant: &Grant) -> Self {
        Self { epoch, side: grant.side, from: grant.from, to: grant.to, guard: Some(grant.guard) }
    }
}

/// Whether something at `epoch` (a whole lease when `whole`) replaces what is known at
/// `known`: the one epoch rule of the module documentation.
pub fn newer(known: Option<(Epoch, bool)>, epoch: Epoch, whole: bool) -> bool {
    match known {
        None => true,
        Some((held, held_whole)) => epoch > held || (epoch == held && whole && !held_whole),
    }
}

/// One defender, as the site's messages tell it. The newest of each message is kept.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DefenderSite {
    /// The newest lease offered to it.
    pub offered: Option<Lease>,
    /// The lease it holds.
    pub held: Option<Holding>,
    /// Its guard's half-length (from its announcement, its state or its lease).
    pub guard: Option<f64>,
    pub pose: Option<Pose>,
    pub command: Option<Command>,
    /// Its driver's (or the sim bridge's) latest word on whether its loop runs late.
    pub lateness: Option<Lateness>,
    /// Its agent's own alarms, as last published on its alarms key.
    pub alarms: Option<AgentAlarms>,
    /// Its liveliness token: present (`true`) or gone, once heard.
    pub token: Option<bool>,
    /// What the coordinator's status said of it.
    pub reported: Option<DefenderStatus>,
    /// What its agent said of itself.
    pub state: Option<AgentState>,
    /// When anything naming it last arrived, on the caller's clock.
    pub heard_at: Option<f64>,
}

impl DefenderSite {
    /// Whether it is alive: its token when heard, else the coordinator's word.
    pub fn alive(&self) -> bool {
        self.token.unwrap_or_else(|| self.reported.as_ref().is_some_and(|r| r.alive))
    }

    /// Its latest barrier values `[h_L, h_R]`: from its command, else its state, else the
    /// coordinator's status.
    pub fn h(&self) -> Option<[f64; 2]> {
        let command = self.command.as_ref().map(|c| [c.h_l, c.h_r]);
        command
            .or_else(|| self.state.as_ref().and_then(|s| s.h))
            .or_else(|| self.reported.as_ref().and_then(|r| r.h))
    }

    /// Whether it runs without the guarantee: its command's word, else its state's, else the
    /// coordinator's.
    pub fn degraded(&self) -> bool {
        let command = self.command.as_ref().map(|c| c.degraded);
        command
            .or_else(|| self.state.as_ref().map(|s| s.degraded))
            .or_else(|| self.reported.as_ref().map(|r| r.degraded))
            .unwrap_or(false)
    }

    /// Whether its loop runs late: its driver's word, else the coordinator's.
    pub fn late(&self) -> Option<bool> {
        self.lateness.as_ref().map(|l| l.late).or_else(|| self.reported.as_ref().and_then(|r| r.late))
    }

    /// Whether its samples arrive older than its budget: its state's word, else the
    /// coordinator's.
    pub fn budget_exceeded(&self) -> Option<bool> {
        let own = self.state.as_ref().map(|s| s.budget_exceeded);
        own.or_else(|| self.reported.as_ref().and_then(|r| r.budget_exceeded))
    }

    fn held_epoch(&self) -> Option<(Epoch, bool)> {
        self.held.as_ref().map(|h| (h.epoch(), h.is_whole()))
    }

    /// Takes `held` under the epoch rule; whether it did.
    fn hold(&mut self, held: Holding) -> bool {
        if !newer(self.held_epoch(), held.epoch(), held.is_whole()) {
            return false;
        }
        if let Some(stretch) = held.stretch().filter(|s| s.guard.is_some()) {
            self.guard = stretch.guard;
        }
        self.held = Some(held);
        true
    }
}

/// What one message changed, for the projections that act on changes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Applied {
    /// The defenders whose held lease changed.
    pub held: Vec<DefenderId>,
    /// Whether the alarms in force changed.
    pub alarms: bool,
    /// Whether the plan changed.
    pub plan: bool,
}

/// The whole site.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SiteState {
    plan: Option<PlanAnnouncement>,
    defenders: BTreeMap<DefenderId, DefenderSite>,
    tracks: BTreeMap<IntruderId, IntruderSample>,
    alarms: Option<(Epoch, Vec<Alarm>)>,
    /// The newest run time any message carried (a world, a sample, the sim clock).
    run_time: Option<f64>,
}

impl SiteState {
    /// A site whose defenders are known to hold `leases` (a run that starts from them).
    pub fn holding(leases: impl IntoIterator<Item = Lease>) -> Self {
        let mut site = Self::default();
        for lease in leases {
            site.entry(&lease.defender).hold(Holding::Lease(lease));
        }
        site
    }

    /// Folds in one message that arrived at `at` (the caller's clock, s).
    pub fn apply(&mut self, msg: &Msg, at: f64) -> Applied {
        let mut applied = Applied::default();
        match msg {
            Msg::World(world) => {
                world.samples().for_each(|s| self.track(s));
                world.poses.iter().for_each(|p| self.heard(&p.defender, at).pose = Some(p.clone()));
            }
            Msg::IntruderSample(sample) => self.track(sample),
            Msg::Pose(pose) => self.heard(&pose.defender, at).pose = Some(pose.clone()),
            Msg::Announce(a) => self.heard(&a.defender, at).guard = Some(a.guard),
            Msg::Lease(lease) => {
                let d = self.entry(&lease.defender);
                let known = d.offered.as_ref().map(|l| (l.epoch, true));
                if newer(known, lease.epoch, true) {
                    d.offered = Some(lease.clone());
                }
            }
            Msg::LeaseAck(ack) => self.ack(ack, at, &mut applied),
            Msg::AgentState(state) => {
                let d = self.heard(&state.defender, at);
                d.guard = Some(state.guard);
                d.state = Some(state.clone());
                if state.lease.clone().is_some_and(|lease| d.hold(Holding::Lease(lease))) {
                    applied.held.push(state.defender.clone());
                }
            }
            Msg::Command(command) => self.heard(&command.defender, at).command = Some(command.clone()),
            Msg::Lateness(report) => self.heard(&report.defender, at).lateness = Some(report.clone()),
            Msg::AgentAlarms(alarms) => self.heard(&alarms.defender, at).alarms = Some(alarms.clone()),
            Msg::Plan(plan) => applied.plan = self.take_plan(plan),
            Msg::Alarms(alarms) => applied.alarms = self.alarms_in_force(alarms.epoch, &alarms.alarms),
            Msg::Status(status) => self.status(status, &mut applied),
            Msg::Clock(clock) => self.run_time = Some(clock.time),
            Msg::Report(_) | Msg::Forgotten(_) => {}
        }
        applied
    }

    /// A defender's liveliness token appeared (`alive`) or vanished at `at`.
    pub fn liveliness(&mut self, id: &DefenderId, alive: bool, at: f64) {
        self.heard(id, at).token = Some(alive);
    }

    pub fn plan(&self) -> Option<&PlanAnnouncement> {
        self.plan.as_ref()
    }

    pub fn defender(&self, id: &DefenderId) -> Option<&DefenderSite> {
        self.defenders.get(id)
    }

    /// Every defender heard of, by id.
    pub fn defenders(&self) -> impl Iterator<Item = (&DefenderId, &DefenderSite)> {
        self.defenders.iter()
    }

    /// The whole lease `id` holds, when known.
    pub fn held_lease(&self, id: &DefenderId) -> Option<&Lease> {
        self.defenders.get(id)?.held.as_ref()?.lease()
    }

    /// The newest sample of every track, by intruder id.
    pub fn tracks(&self) -> impl Iterator<Item = (&IntruderId, &IntruderSample)> {
        self.tracks.iter()
    }

    /// The alarms in force, with the epoch they were measured against.
    pub fn alarms(&self) -> Option<(Epoch, &[Alarm])> {
        self.alarms.as_ref().map(|(epoch, alarms)| (*epoch, alarms.as_slice()))
    }

    pub fn run_time(&self) -> Option<f64> {
        self.run_time
    }

    fn entry(&mut self, id: &DefenderId) -> &mut DefenderSite {
        self.defenders.entry(id.clone()).or_default()
    }

    /// The defender `id`, heard from at `at`.
    fn heard(&mut self, id: &DefenderId, at: f64) -> &mut DefenderSite {
        let d = self.entry(id);
        d.heard_at = Some(at);
        d
    }

    fn track(&mut self, sample: &IntruderSample) {
        self.run_time = Some(sample.time);
        self.tracks.insert(sample.intruder.clone(), sample.clone());
    }

    /// An accepted acknowledgement makes the offered lease of its epoch held.
    fn ack(&mut self, ack: &LeaseAck, at: f64, applied: &mut Applied) {
        let d = self.heard(&ack.defender, at);
        let Some(lease) = d.offered.clone().filter(|l| ack.accepted && l.epoch == ack.epoch) else { return };
        if d.hold(Holding::Lease(lease)) {
            applied.held.push(ack.defender.clone());
        }
    }

    fn take_plan(&mut self, plan: &PlanAnnouncement) -> bool {
        if self.plan.as_ref().is_some_and(|known| known.epoch > plan.epoch) {
            return false;
        }
        for stretch in &plan.assignments {
            self.entry(&stretch.defender);
        }
        let changed = self.plan.as_ref() != Some(plan);
        self.plan = Some(plan.clone());
        changed
    }

    /// Takes a set of alarms measured against a plan at least as new as the known one's;
    /// whether the alarms in force changed.
    fn alarms_in_force(&mut self, epoch: Epoch, alarms: &[Alarm]) -> bool {
        match &self.alarms {
            Some((known, _)) if epoch < *known => false,
            Some((_, known)) if known.as_slice() == alarms => {
                self.alarms = Some((epoch, alarms.to_vec()));
                false
            }
            _ => {
                self.alarms = Some((epoch, alarms.to_vec()));
                true
            }
        }
    }

    /// The coordinator's whole view: its roster, the leases it saw acknowledged, its alarms.
    fn status(&mut self, status: &StatusReport, applied: &mut Applied) {
        for s in &status.defenders {
            let d = self.entry(&s.defender);
            d.reported = Some(s.clone());
            let acknowledged = s.lease.clone().filter(|_| s.acknowledged);
            if acknowledged.is_some_and(|summary| d.hold(Holding::Reported(summary))) {
                applied.held.push(s.defender.clone());
            }
        }
        let epoch = Epoch { term: status.term, seq: status.seq };
        applied.alarms = self.alarms_in_force(epoch, &status.alarms);
    }
}

#[cfg(test)]
#[path = "site_tests.rs"]
mod tests;
