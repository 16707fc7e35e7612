//! What the bridge follows while it runs: the leases the agents accept, the agents that come
//! and go, and the alarms the coordinator raises. It applies them to the simulated world as a
//! robot fleet would experience them: a defender that accepts a new lease guards its new
//! stretch from where it stands, a spare that accepts its first lease is deployed at its
//! planned position, a lost defender stops (it guards nothing until it is back), and a miss is
//! *expected* only on a stretch the coordinator had alarmed at that instant.
//!
//! Time is an input: `now` is the bridge's own clock in seconds (monotonic, from its start),
//! for the silence grace; the world's run time comes from the simulation.

use std::collections::HashMap;

use barrier::{Segment, Vec2};
use judge::oracle::ON_STRETCH;
use judge::report::Report;
use judge::stats::DefenderStats;
use protocol::messages::{Alarm, AlarmReason, Alarms, Lease, LeaseAck};
use protocol::site::SiteState;
use protocol::{DefenderId, Msg};
use serde::Serialize;
use world::simulation::Simulation;

/// How long a defender whose liveliness token disappeared may stay silent before it counts
/// as lost, s. A token also disappears when this bridge's own link to the router flaps; a
/// defender whose commands keep coming is not lost.
pub const SILENCE_GRACE: f64 = 0.05;

/// What changed in the fleet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ChangeKind {
    /// A spare accepted its first lease and was deployed.
    Joined,
    /// A defender accepted a lease for another stretch.
    Switched,
    /// A defender stopped guarding: it said it was leaving, or went silent with its token gone.
    Left,
    /// A stopped defender's token came back, with the lease it held.
    Returned,
    /// A defender accepted a lease that takes its stretch away.
    Revoked,
}

/// A change of the fleet, with the run time it took effect.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Change {
    pub time: f64,
    pub defender: String,
    pub what: ChangeKind,
}

/// Whether a simulated defender guards.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Presence {
    /// It guards its stretch.
    Guarding,
    /// It guards, but its token vanished; it has been silent since `silent_since` (bridge
    /// clock) and is stopped once that lasts [`SILENCE_GRACE`].
    Suspect { silent_since: f64 },
    /// Its token is gone and it stayed silent: its driver executes nothing for it, it guards
    /// nothing, and it holds its lease until its token comes back (or the coordinator gives
    /// it another). The bridge measures it late ([`crate::late`]): no command.
    Silent { frozen: Option<DefenderStats> },
    /// It guards nothing (it left, or its lease was revoked) until it holds a lease again.
    Stopped { frozen: Option<DefenderStats> },
}

impl Presence {
    fn guards(&self) -> bool {
        matches!(self, Presence::Guarding | Presence::Suspect { .. })
    }

    fn frozen(&self) -> Option<DefenderStats> {
        match self {
            Presence::Silent { frozen } | Presence::Stopped { frozen } => *frozen,
            Presence::Guarding | Presence::Suspect { .. } => None,
        }
    }
}

/// The fleet as the bridge simulates it.
#[derive(Default)]
pub struct Roster {
    /// The leases offered and held, under the site's one epoch rule.
    site: SiteState,
    /// Simulation index of each defender ever deployed.
    index: HashMap<DefenderId, usize>,
    /// Whether each simulated defender guards now (by index).
    presence: Vec<Presence>,
    /// The alarm sets received, with the run time they arrived.
    alarms: Vec<(f64, Vec<Alarm>)>,
    pub changes: Vec<Change>,
}

impl Roster {
    /// The roster of a run that starts with `ids` deployed and guarding, the leases they hold,
    /// and the alarms in force.
    pub fn new(ids: &[DefenderId], held: Vec<Lease>, alarms: Vec<Alarm>) -> Self {
        Self {
            index: ids.iter().cloned().enumerate().map(|(i, id)| (id, i)).collect(),
            presence: vec![Presence::Guarding; ids.len()],
            site: SiteState::holding(held),
            alarms: vec![(0.0, alarms)],
            ..Self::default()
        }
    }

    /// The simulation index of `id` if it guards now.
    pub fn guarding(&self, id: &DefenderId) -> Option<usize> {
        self.index.get(id).copied().filter(|&i| self.is_guarding(i))
    }

    /// Whether the simulated defender `i` guards now.
    pub fn is_guarding(&self, i: usize) -> bool {
        self.presence.get(i).is_some_and(Presence::guards)
    }

    /// How many defenders guard now.
    pub fn guarding_count(&self) -> usize {
        self.presence.iter().filter(|p| p.guards()).count()
    }

    /// The ids of the defenders that guard now, in index order.
    pub fn guarding_ids(&self) -> Vec<(usize, DefenderId)> {
        let mut ids: Vec<(usize, DefenderId)> =
            self.index.iter().filter(|(_, &i)| self.is_guarding(i)).map(|(id, &i)| (i, id.clone())).collect();
        ids.sort();
        ids
    }

    /// The lease defender `i` holds, while it guards or is silent (its stretch is its own and
    /// its lateness is measured), with whether it is silent.
    pub fn lease_of(&self, i: usize) -> Option<(&Lease, bool)> {
        let silent = matches!(self.presence.get(i)?, Presence::Silent { .. });
        if !(silent || self.is_guarding(i)) {
            return None;
        }
        let (id, _) = self.index.iter().find(|(_, &j)| j == i)?;
        self.site.held_lease(id).map(|lease| (lease, silent))
    }

    /// A lease offered at `now`.
    pub fn on_lease(&mut self, lease: Lease, now: f64) {
        self.site.apply(&Msg::Lease(lease), now);
    }

    /// An acknowledgement at `now`: the lease it accepts, if the site now holds it, takes
    /// effect in the world.
    pub fn on_ack(&mut self, ack: LeaseAck, now: f64, sim: &mut Simulation) {
        for id in self.site.apply(&Msg::LeaseAck(ack), now).held {
            if let Some(lease) = self.site.held_lease(&id).cloned() {
                self.apply(&id, &lease, sim);
            }
        }
    }

    fn apply(&mut self, id: &DefenderId, lease: &Lease, sim: &mut Simulation) {
        let time = sim.time();
        let Some(grant) = &lease.grant else {
            if let Some(i) = self.guarding(id) {
                self.stop(i, sim);
                self.log(time, id, ChangeKind::Revoked);
            }
            return;
        };
        // The world judges with the law's own barriers: the paper's for the robust law (the
        // agent tightens them), (D3) for the acceleration-limited one.
        let law = match agents::lease::law_of(grant, &agents::Robot::granted(grant)) {
            Ok(granted) => granted,
            Err(reason) => {
                tracing::warn!(defender = %id, reason, "an accepted lease the bridge cannot simulate");
                return;
            }
        };
        let side = grant.side as usize;
        match self.index.get(id).copied() {
            Some(i) => {
                sim.reassign(i, side, &law);
                self.resume(i, sim);
                self.log(time, id, ChangeKind::Switched);
            }
            None => {
                let position =
                    grant.position.map(Vec2::from).unwrap_or_else(|| law.nominal().neutral_position());
                let i = sim.add_defender(id.to_string(), side, &law, position);
                self.index.insert(id.clone(), i);
                self.presence.push(Presence::Guarding);
                self.log(time, id, ChangeKind::Joined);
            }
        }
    }

    /// A defender's liveliness changed at `now`. A disappearance makes a guarding defender a
    /// suspect: stopped once it has also been silent for [`SILENCE_GRACE`] (see
    /// [`Roster::settle`]); a reappearance clears that, or brings a stopped defender back
    /// with the lease it held.
    pub fn on_liveliness(&mut self, id: &DefenderId, alive: bool, now: f64, sim: &mut Simulation) {
        let Some(i) = self.index.get(id).copied() else { return };
        match (alive, self.presence[i]) {
            (false, Presence::Guarding) => self.presence[i] = Presence::Suspect { silent_since: now },
            (true, Presence::Suspect { .. }) => self.presence[i] = Presence::Guarding,
            (true, Presence::Silent { .. } | Presence::Stopped { .. }) => {
                if let Some(lease) = self.site.held_lease(id).filter(|l| l.grant.is_some()).cloned() {
                    self.apply(id, &lease, sim);
                    self.log(sim.time(), id, ChangeKind::Returned);
                }
            }
            _ => {}
        }
    }

    /// A command from defender `i` at `now`: a suspect's silence starts again. It counts as
    /// lost only once it has been silent for [`SILENCE_GRACE`] with its token gone. (Clearing
    /// the suspicion would keep an agent that answered one last tick on its way out guarding
    /// forever.)
    pub fn heard_from(&mut self, i: usize, now: f64) {
        if let Some(Presence::Suspect { silent_since }) = self.presence.get_mut(i) {
            *silent_since = now;
        }
    }

    /// A defender said it is leaving: it stops guarding now, without waiting for silence.
    pub fn on_leaving(&mut self, id: &DefenderId, sim: &mut Simulation) {
        let Some(i) = self.guarding(id) else { return };
        self.stop(i, sim);
        self.log(sim.time(), id, ChangeKind::Left);
    }

    /// Stops the suspects that stayed silent past the grace at `now`; returns when the next
    /// one is due.
    pub fn settle(&mut self, now: f64, sim: &mut Simulation) -> Option<f64> {
        let overdue: Vec<usize> = (0..self.presence.len())
            .filter(|&i| {
                matches!(self.presence[i], Presence::Suspect { silent_since } if now - silent_since >= SILENCE_GRACE)
            })
            .collect();
        for i in overdue {
            self.presence[i] = Presence::Silent { frozen: sim.retire(i) };
            if let Some(id) = self.index.iter().find(|(_, &j)| j == i).map(|(id, _)| id.clone()) {
                self.log(sim.time(), &id, ChangeKind::Left);
            }
        }
        self.presence
            .iter()
            .filter_map(|p| match p {
                Presence::Suspect { silent_since } => Some(silent_since + SILENCE_GRACE),
                _ => None,
            })
            .min_by(f64::total_cmp)
    }

    fn stop(&mut self, i: usize, sim: &mut Simulation) {
        self.presence[i] = Presence::Stopped { frozen: sim.retire(i) };
    }

    fn resume(&mut self, i: usize, sim: &mut Simulation) {
        if let Some(stats) = self.presence[i].frozen() {
            sim.restore_stats(i, stats);
        }
        self.presence[i] = Presence::Guarding;
    }

    pub fn on_alarms(&mut self, alarms: Alarms, run_time: f64) {
        self.alarms.push((run_time, alarms.alarms));
    }

    fn log(&mut self, time: f64, id: &DefenderId, what: ChangeKind) {
        tracing::info!(time, defender = %id, ?what, "fleet change");
        self.changes.push(Change { time, defender: id.to_string(), what });
    }

    /// The report, with the frozen records of defenders that stopped guarding, and each miss
    /// classified: expected on a stretch the coordinator had alarmed as unguarded, on one
    /// whose guarding defender the bridge measured late or whose agent had an alarm of its own
    /// raised with the command the bridge executed (the oracle's `unguaranteed`), or on no
    /// guarding defender's stretch but on a silent one's, which the bridge was executing
    /// nothing for (`report.late`'s episodes).
    pub fn finish(&self, mut report: Report) -> Report {
        for (i, presence) in self.presence.iter().enumerate() {
            let (Some(stats), Some(d)) = (presence.frozen(), report.defenders.get_mut(i)) else { continue };
            (d.min_h, d.max_u_ratio, d.interceptions) = (stats.min_h, stats.max_u_ratio, stats.interceptions);
        }
        let late = report.late.clone();
        let mut expected = 0;
        for c in report.crossing_events.iter_mut().filter(|c| c.defender.is_none()) {
            let point = Vec2::from(c.point);
            c.late |= !c.covered && late.iter().any(|e| e.covers(c.time, c.side, point));
            let alarmed = self.alarmed_at(c.time, c.side, point, &c.intruder);
            c.covered = !alarmed;
            expected += usize::from(alarmed || c.late || c.unguaranteed);
        }
        report.missed_expected = expected;
        report.missed_unexpected = report.missed - expected;
        report
    }

    /// Whether `point` on `side` was on a stretch alarmed at run time `time` against
    /// `intruder`: unguarded, or with no layer following that intruder (outnumbered, or its
    /// layer still switching). (The coordinator's `late` alarms echo the bridge's own
    /// measurement, and its agents' own alarms the ones each command the bridge executes
    /// carries; both classify each step at once, `CrossingRecord::late` and `unguaranteed`,
    /// where the coordinator's relay lags by a network hop.)
    fn alarmed_at(&self, time: f64, side: usize, point: Vec2, intruder: &str) -> bool {
        let in_force =
            self.alarms.iter().rev().find(|(at, _)| *at <= time).map(|(_, a)| a.as_slice()).unwrap_or(&[]);
        in_force.iter().any(|a| {
            a.reason != AlarmReason::Late
                && !a.reason.raised_by_agents()
                && a.applies_to(intruder)
                && a.side as usize == side
                && Segment::new(Vec2::from(a.from), Vec2::from(a.to)).distance_to(&point) <= ON_STRETCH
        })
    }
}
