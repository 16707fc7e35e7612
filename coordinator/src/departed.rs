//! The defenders that left the roster: lost (their token stayed away for [`GONE_GRACE`]) or
//! left (they announced their departure), kept so that the status still names them.
//!
//! Once a defender leaves the roster the machine re-plans without it, and the status would
//! no longer list it: an operator asking who is gone would have only the view to ask. So each
//! departure is kept here with when (the run time and the wall clock), why, and the lease it
//! held, until one of three things: its agent is heard again (its token, an announcement or
//! its state: it is back, and in the roster again), an operator forgets it
//! ([`CoordinatorEvent::Forget`]), or it has been departed for [`DEPARTED_KEPT_FOR`] on the
//! coordinator's clock. The list is the machine's own state: a coordinator that takes over
//! starts with none.

use std::collections::BTreeMap;

use protocol::messages::{Departed, DepartureReason, Forgotten, Lease};
use protocol::{DefenderId, Now};

use crate::{report, Coordinator, CoordinatorEvent, GONE_GRACE};

/// How long a departed defender stays in the status, in seconds of the coordinator's clock,
/// unless it comes back or an operator forgets it first: one hour. Long enough that an
/// operator who looks at the status once in a while (after a break, at the next round of
/// checks) still sees who went and when; short enough that a site whose agents come and go
/// does not list every defender it ever had. Each defender is listed once (a new departure
/// replaces its old one), so the list never outgrows the ids that departed within the hour.
pub const DEPARTED_KEPT_FOR: f64 = 3600.0;

/// Why and when a member leaves the roster: what [`Departures::record`] needs besides the
/// member itself.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Departure {
    pub reason: DepartureReason,
    /// The coordinator's clocks at that instant.
    pub at: Now,
    /// The run time at that instant (the sim's clock when one was heard).
    pub run_time: f64,
}

impl Coordinator {
    /// A departure for `reason` at `at`, on the run time as the machine keeps it.
    pub(crate) fn departure(&self, reason: DepartureReason, at: Now) -> Departure {
        Departure { reason, at, run_time: self.run_clock.unwrap_or(at.mono) }
    }
}

/// The departed defenders, by id, each with the coordinator's clock of its departure.
#[derive(Debug, Clone, Default)]
pub(crate) struct Departures {
    listed: BTreeMap<DefenderId, (Departed, f64)>,
}

impl Departures {
    /// What `event`, handled at `now` (the coordinator's clock), changes here: departures
    /// past [`DEPARTED_KEPT_FOR`] go, a defender heard again is back, and a forget query is
    /// answered.
    pub fn heard(&mut self, event: &CoordinatorEvent, now: f64) -> Option<Forgotten> {
        self.expire(now);
        if let Some(id) = event.sign_of_life() {
            self.back(id);
        }
        match event {
            CoordinatorEvent::Forget(id) => Some(self.forget(id)),
            _ => None,
        }
    }

    /// `id` left the roster by `departure` (none: it is not listed), holding `held` (the
    /// lease it acted under, if any).
    pub fn record(&mut self, id: &DefenderId, departure: Option<Departure>, held: Option<&Lease>) {
        let Some(Departure { reason, at, run_time }) = departure else { return };
        let grace = matches!(reason, DepartureReason::Lost).then_some(GONE_GRACE);
        let departed = Departed {
            defender: id.clone(),
            reason,
            grace,
            since: run_time,
            since_unix: at.unix_ns as f64 * 1e-9,
            held: held.and_then(report::summary),
        };
        tracing::info!(defender = %id, %reason, "listed as departed");
        self.listed.insert(id.clone(), (departed, at.mono));
    }

    /// `id` was heard again: it is no longer departed.
    fn back(&mut self, id: &DefenderId) {
        if self.listed.remove(id).is_some() {
            tracing::info!(defender = %id, "back: no longer departed");
        }
    }

    /// An operator forgets `id`: what was listed of it, if it was departed.
    fn forget(&mut self, id: &DefenderId) -> Forgotten {
        let departed = self.listed.remove(id).map(|(d, _)| d);
        match &departed {
            Some(_) => tracing::info!(defender = %id, "forgotten by an operator"),
            None => tracing::info!(defender = %id, "asked to forget a defender that is not departed"),
        }
        Forgotten { defender: id.clone(), departed }
    }

    /// Drops the departures older than [`DEPARTED_KEPT_FOR`] at `now` (the coordinator's
    /// clock).
    fn expire(&mut self, now: f64) {
        self.listed.retain(|id, (_, at)| {
            let keep = now - *at < DEPARTED_KEPT_FOR;
            if !keep {
                tracing::info!(defender = %id, "departed for {DEPARTED_KEPT_FOR} s: no longer listed");
            }
            keep
        });
    }

    /// Every departed defender, by id.
    pub fn list(&self) -> Vec<Departed> {
        self.listed.values().map(|(d, _)| d.clone()).collect()
    }
}

impl CoordinatorEvent {
    /// The defender this event shows alive, if any: its token, its announcement (not of its
    /// departure) or its state. Such a defender is back, and no longer departed.
    fn sign_of_life(&self) -> Option<&DefenderId> {
        match self {
            CoordinatorEvent::AgentAlive(id) => Some(id),
            CoordinatorEvent::Announce(a) if !a.leaving => Some(&a.defender),
            CoordinatorEvent::AgentState(state) => Some(&state.defender),
            _ => None,
        }
    }
}

#[cfg(test)]
#[path = "departed_tests.rs"]
mod tests;
