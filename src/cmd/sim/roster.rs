//! What the bridge follows while it runs: the leases the agents accept, the agents that come
//! and go, and the alarms the coordinator raises. It applies them to the simulated world as a
//! robot fleet would experience them: a defender that accepts a new lease guards its new
//! stretch from where it stands, a spare that accepts its first lease is deployed at its
//! planned position, a lost defender stops (it guards nothing until it is back), and a miss is
//! *expected* only on a stretch the coordinator had alarmed at that instant.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use barrier::{Segment, Vec2};
use protocol::messages::{Alarms, Lease, LeaseAck, StretchMsg};
use protocol::DefenderId;
use serde::Serialize;
use sim::report::Report;
use sim::stats::DefenderStats;
use sim::world::Simulation;

/// How long a defender whose liveliness token disappeared may stay silent before it counts
/// as lost. A token also disappears when this bridge's own link to the router flaps; a
/// defender whose commands keep coming is not lost.
pub const SILENCE_GRACE: Duration = Duration::from_millis(50);

/// Distance (m) within which a crossing point lies on an alarmed stretch.
const ON_STRETCH: f64 = 1e-6;

/// A change of the fleet, with the run time it took effect.
#[derive(Debug, Clone, Serialize)]
pub struct Change {
    pub time: f64,
    pub defender: String,
    /// `joined`, `switched`, `left`, `returned` or `revoked`.
    pub what: &'static str,
}

/// The fleet as the bridge simulates it.
#[derive(Default)]
pub struct Roster {
    /// The newest lease seen for each defender.
    offered: HashMap<DefenderId, Lease>,
    /// The lease each defender accepted last.
    held: HashMap<DefenderId, Lease>,
    /// Simulation index of each defender ever deployed.
    index: HashMap<DefenderId, usize>,
    /// Whether each simulated defender guards now (index order).
    active: Vec<bool>,
    /// Statistics frozen when a defender stopped guarding.
    frozen: HashMap<usize, DefenderStats>,
    /// Guarding defenders whose token disappeared, since when; lost if they stay silent.
    suspect: HashMap<usize, Instant>,
    /// The alarm sets received, with the run time they arrived.
    alarms: Vec<(f64, Vec<StretchMsg>)>,
    pub changes: Vec<Change>,
}

impl Roster {
    /// The roster of a run that starts with `ids` deployed and guarding, the leases they hold,
    /// and the alarms in force.
    pub fn new(ids: &[DefenderId], held: Vec<Lease>, alarms: Vec<StretchMsg>) -> Self {
        Self {
            index: ids.iter().cloned().enumerate().map(|(i, id)| (id, i)).collect(),
            active: vec![true; ids.len()],
            held: held.into_iter().map(|l| (l.defender.clone(), l)).collect(),
            alarms: vec![(0.0, alarms)],
            ..Self::default()
        }
    }

    /// The simulation index of `id` if it guards now.
    pub fn guarding(&self, id: &DefenderId) -> Option<usize> {
        self.index.get(id).copied().filter(|&i| self.active[i])
    }

    /// Whether the simulated defender `i` guards now.
    pub fn is_guarding(&self, i: usize) -> bool {
        self.active.get(i).copied().unwrap_or(false)
    }

    /// How many defenders guard now.
    pub fn guarding_count(&self) -> usize {
        self.active.iter().filter(|a| **a).count()
    }

    /// The ids of the defenders that guard now, in index order.
    pub fn guarding_ids(&self) -> Vec<(usize, DefenderId)> {
        let mut ids: Vec<(usize, DefenderId)> =
            self.index.iter().filter(|(_, &i)| self.active[i]).map(|(id, &i)| (i, id.clone())).collect();
        ids.sort();
        ids
    }

    pub fn on_lease(&mut self, lease: Lease) {
        if self.offered.get(&lease.defender).is_none_or(|l| lease.epoch > l.epoch) {
            self.offered.insert(lease.defender.clone(), lease);
        }
    }

    /// An accepted lease takes effect in the world.
    pub fn on_ack(&mut self, ack: &LeaseAck, sim: &mut Simulation) {
        if !ack.accepted {
            return;
        }
        let Some(lease) = self.offered.get(&ack.defender).filter(|l| l.epoch == ack.epoch).cloned() else {
            return;
        };
        if self.held.get(&ack.defender).is_some_and(|h| h.epoch >= lease.epoch) {
            return;
        }
        self.held.insert(ack.defender.clone(), lease.clone());
        self.apply(&ack.defender, &lease, sim);
    }

    fn apply(&mut self, id: &DefenderId, lease: &Lease, sim: &mut Simulation) {
        let time = sim.time();
        let Some(grant) = &lease.grant else {
            if let Some(i) = self.guarding(id) {
                self.stop(i, sim);
                self.log(time, id, "revoked");
            }
            return;
        };
        // The world judges with the nominal barriers; the agent may act with the robust law.
        let law = match agents::lease::law_of(grant, grant.max_speed, grant.guard) {
            Ok(granted) => *granted.nominal(),
            Err(reason) => {
                tracing::warn!(defender = %id, reason, "an accepted lease the bridge cannot simulate");
                return;
            }
        };
        let side = grant.side as usize;
        match self.index.get(id).copied() {
            Some(i) => {
                sim.reassign(i, side, law);
                self.resume(i, sim);
                self.log(time, id, "switched");
            }
            None => {
                let position = grant.position.map(Vec2::from).unwrap_or_else(|| law.neutral_position());
                let i = sim.add_defender(id.to_string(), side, law, position);
                self.index.insert(id.clone(), i);
                self.active.push(true);
                self.log(time, id, "joined");
            }
        }
    }

    /// A defender's liveliness changed. A disappearance makes it a suspect: lost once it has
    /// also been silent for [`SILENCE_GRACE`] (see [`Roster::settle`]).
    pub fn on_liveliness(&mut self, id: &DefenderId, alive: bool, sim: &mut Simulation) {
        let Some(i) = self.index.get(id).copied() else { return };
        let time = sim.time();
        if !alive && self.active[i] {
            self.suspect.entry(i).or_insert_with(Instant::now);
        } else if alive {
            self.suspect.remove(&i);
        }
        if alive && !self.active[i] {
            if let Some(lease) = self.held.get(id).filter(|l| l.grant.is_some()).cloned() {
                self.apply(id, &lease, sim);
                self.log(time, id, "returned");
            }
        }
    }

    /// A command from a suspect restarts its silence: it counts as lost only once it has been
    /// silent for [`SILENCE_GRACE`] with its token gone. (Clearing the suspicion would keep an
    /// agent that answered one last tick on its way out guarding forever.)
    pub fn heard_from(&mut self, i: usize) {
        if let Some(since) = self.suspect.get_mut(&i) {
            *since = Instant::now();
        }
    }

    /// A defender said it is leaving: it stops guarding now, without waiting for silence.
    pub fn on_leaving(&mut self, id: &DefenderId, sim: &mut Simulation) {
        let Some(i) = self.guarding(id) else { return };
        self.suspect.remove(&i);
        self.stop(i, sim);
        self.log(sim.time(), id, "left");
    }

    /// Stops the suspects that stayed silent past the grace; returns when the next one is due.
    pub fn settle(&mut self, sim: &mut Simulation) -> Option<Instant> {
        let overdue: Vec<usize> =
            self.suspect.iter().filter(|(_, at)| at.elapsed() >= SILENCE_GRACE).map(|(i, _)| *i).collect();
        for i in overdue {
            self.suspect.remove(&i);
            if self.active[i] {
                self.stop(i, sim);
                let id = self.index.iter().find(|(_, &j)| j == i).map(|(id, _)| id.clone());
                if let Some(id) = id {
                    self.log(sim.time(), &id, "left");
                }
            }
        }
        self.suspect.values().min().map(|at| *at + SILENCE_GRACE)
    }

    fn stop(&mut self, i: usize, sim: &mut Simulation) {
        if let Some(stats) = sim.retire(i) {
            self.frozen.insert(i, stats);
        }
        self.active[i] = false;
    }

    fn resume(&mut self, i: usize, sim: &mut Simulation) {
        if let Some(stats) = self.frozen.remove(&i) {
            sim.restore_stats(i, stats);
        }
        self.active[i] = true;
    }

    pub fn on_alarms(&mut self, alarms: Alarms, now: f64) {
        self.alarms.push((now, alarms.alarms));
    }

    fn log(&mut self, time: f64, id: &DefenderId, what: &'static str) {
        tracing::info!(time, defender = %id, what, "fleet change");
        self.changes.push(Change { time, defender: id.to_string(), what });
    }

    /// The report, with the frozen records of defenders that stopped guarding, and each miss
    /// classified against the alarms in force at its instant.
    pub fn finish(&self, mut report: Report) -> Report {
        for (&i, stats) in &self.frozen {
            if let Some(d) = report.defenders.get_mut(i) {
                (d.min_h, d.max_u_ratio, d.interceptions) =
                    (stats.min_h, stats.max_u_ratio, stats.interceptions);
            }
        }
        let mut expected = 0;
        for c in report.crossing_events.iter_mut().filter(|c| c.defender.is_none()) {
            let alarmed = self.alarmed_at(c.time, c.side, Vec2::from(c.point));
            c.covered = !alarmed;
            expected += usize::from(alarmed);
        }
        report.missed_expected = expected;
        report.missed_unexpected = report.missed - expected;
        report
    }

    /// Whether `point` on `side` was on a stretch alarmed at run time `time`.
    fn alarmed_at(&self, time: f64, side: usize, point: Vec2) -> bool {
        let in_force =
            self.alarms.iter().rev().find(|(at, _)| *at <= time).map(|(_, a)| a.as_slice()).unwrap_or(&[]);
        in_force.iter().any(|a| {
            a.side as usize == side
                && Segment::new(Vec2::from(a.from), Vec2::from(a.to)).distance_to(&point) <= ON_STRETCH
        })
    }
}
