//! The bridge as a driver that measures what it executes: over every step, whether the
//! command each guarding defender's actuator holds is within its lease's tolerance
//! ([`sim::lateness`]). A change is published at once as a `Lateness` report (the coordinator
//! alarms the stretch as `late`), and every defender's state again every
//! [`REPORT_EVERY`]; the late flags go to the oracle, so that a miss on a late stretch is
//! expected.
//!
//! The age is measured on the world's clock. In lockstep the actuators' clock is the world's.
//! In real time the actuators run on the wall clock and the world advances a period at a
//! time, so a command takes effect at the world time of the first step it acts in.

use barrier::Tolerance;
use barrier::{Segment, Vec2};
use judge::LateEpisode;
use links::lateness::{Held, InEffect, Transition, Watch};
use protocol::messages::{Lateness, Tolerance as WireTolerance};
use protocol::DefenderId;

use crate::{Action, Bridge};

/// How often every guarding defender's state is reported again, on the bridge's clock, s.
pub const REPORT_EVERY: f64 = 0.5;

/// The bridge's lateness bookkeeping, by simulation index.
#[derive(Debug, Default)]
pub(crate) struct Late {
    watches: Vec<Option<Watch>>,
    /// Real time: the command each defender executes, on the world's clock, and the links'
    /// time it took effect there (to notice a new one).
    effect: Vec<Option<(InEffect, f64)>>,
    /// When every state is reported again, on the bridge's clock.
    next_report: f64,
}

impl Late {
    /// Every episode, by defender.
    pub(crate) fn episodes(&self) -> Vec<LateEpisode> {
        self.watches.iter().flatten().flat_map(Watch::episodes).collect()
    }
}

fn tolerance_of(wire: &WireTolerance) -> Tolerance {
    Tolerance { age: wire.age, hold: wire.hold }
}

impl Bridge {
    /// Real time, after the actuators took what arrived: a command that took effect since
    /// the last period acts from the world's current time.
    pub(crate) fn note_effects(&mut self) {
        let now = self.sim.time();
        let n = self.sim.defenders().len();
        self.late.effect.resize(n, None);
        for i in 0..n {
            let held = self.network.in_effect(i);
            let entry = &mut self.late.effect[i];
            *entry = match (held, *entry) {
                (None, _) => None,
                (Some(h), Some((effect, since))) if since == h.since => Some((effect, since)),
                (Some(h), _) => Some((InEffect { since: now, ..h }, h.since)),
            };
        }
    }

    /// The late flags for the step from the world's current time, by simulation index, with
    /// the reports to publish (`mono`: the bridge's clock).
    pub(crate) fn late_over_step(&mut self, mono: f64, out: &mut Vec<Action>) -> Vec<bool> {
        let (t, dt) = (self.sim.time(), self.sim.dt());
        let n = self.sim.defenders().len();
        self.late.watches.resize_with(n, || None);
        let report_all = mono >= self.late.next_report;
        if report_all {
            self.late.next_report = mono + REPORT_EVERY;
        }
        let mut flags = vec![false; n];
        for (i, flag) in flags.iter_mut().enumerate() {
            let Some(held) = self.held_lease(i) else {
                if let Some(watch) = self.late.watches[i].as_mut() {
                    watch.stop(t);
                }
                continue;
            };
            // A silent defender executes nothing; a guarding one what its actuator holds.
            let command = match (held.silent, self.settings.mode) {
                (true, _) => None,
                (false, crate::stats::Mode::Lockstep) => self.network.in_effect(i),
                (false, crate::stats::Mode::Realtime) => {
                    self.late.effect.get(i).copied().flatten().map(|(e, _)| e)
                }
            };
            let in_safe_set = self.sim.barriers()[i].in_safe_set();
            let (id, tolerance, stretch, v_d) = (held.id, held.tolerance, held.stretch, held.top_speed);
            let watch = self.late.watches[i]
                .get_or_insert_with(|| Watch::new(id.to_string(), v_d, tolerance, stretch));
            watch.set_lease(v_d, tolerance, stretch);
            let changed = watch.observe(t, dt, command, in_safe_set);
            *flag = watch.is_late();
            if changed.is_some() || report_all {
                out.push(Action::Lateness(report(&id, watch, t, changed)));
            }
        }
        flags
    }

    /// What simulated defender `i` holds, if it guards or is silent under a lease.
    fn held_lease(&self, i: usize) -> Option<WatchedLease> {
        let (lease, silent) = self.roster.lease_of(i)?;
        let grant = lease.grant.as_ref()?;
        Some(WatchedLease {
            id: lease.defender.clone(),
            silent,
            tolerance: tolerance_of(&grant.tolerance),
            top_speed: grant.max_speed,
            stretch: Held {
                side: grant.side as usize,
                stretch: Segment::new(Vec2::from(grant.from), Vec2::from(grant.to)),
            },
        })
    }
}

/// A defender's lease as its lateness needs it.
struct WatchedLease {
    id: DefenderId,
    /// Its token is gone and it stayed silent: it executes nothing.
    silent: bool,
    tolerance: Tolerance,
    /// The top speed `v_D` of the lease, m/s.
    top_speed: f64,
    stretch: Held,
}

/// The report of `watch` at run time `t`.
fn report(id: &DefenderId, watch: &Watch, t: f64, changed: Option<Transition>) -> Lateness {
    let since = match changed {
        Some(Transition::Late { since } | Transition::Within { since }) => since,
        None => watch.since(),
    };
    let tolerance = watch.tolerance();
    Lateness {
        defender: id.clone(),
        time: t,
        late: watch.is_late(),
        since,
        age: watch.last().map(|(age, _)| age),
        held: watch.last().map(|(_, held)| held),
        tolerance: WireTolerance { age: tolerance.age, hold: tolerance.hold },
    }
}
