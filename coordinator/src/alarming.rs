//! The alarms in force, recomputed from the state: the stretches that no live defender holds
//! against each intruder a layer follows (`unguarded`, or `unfit` where the last re-plan found
//! no lease its neighbours' loops tolerate, `crate::fit`), the held ones whose driver reports
//! them `late`, the held ones whose own agent raises an alarm about its guarantee (`outside`,
//! `stale_sample`, `stale_pose`, `not_following`, one alarm each), and, over the whole
//! perimeter, every track a layer is still switching to (`switching`) or that no layer follows
//! at all (`outnumbered`).
//!
//! Each alarm is logged once when it is raised (`warn`) and once when it clears (`info`).
//!
//! In a plan of one layer the `unguarded` and `late` alarms name no intruder: they hold
//! against every one, as they always did. In a plan of several layers each names the
//! intruder of the layer it is about, and a crossing by another intruder is not covered by it.

use barrier::Segment;
use protocol::messages::{Alarm, AlarmReason, Alarms};
use protocol::IntruderId;

use crate::coverage::{self, Interval, Subject};
use crate::{Coordinator, CoordinatorAction, ALARMS_AGAIN_AFTER};

impl Coordinator {
    /// Recomputes the alarms; publishes them when they changed, and every
    /// [`ALARMS_AGAIN_AFTER`] of the coordinator's clock in any case (a watcher that missed
    /// one, or joined late, has them again).
    pub(crate) fn update_alarms(&mut self, now: f64) -> Vec<CoordinatorAction> {
        self.alarms.update(self.alarm_subjects(), self.now);
        let alarms = self.alarm_messages();
        let changed = alarms != self.published_alarms;
        if !changed && now - self.alarms_sent_at < ALARMS_AGAIN_AFTER {
            return Vec::new();
        }
        if changed {
            log_changes(&self.published_alarms, &alarms, self.now);
        }
        self.alarms_sent_at = now;
        self.published_alarms = alarms.clone();
        vec![CoordinatorAction::Alarms(Alarms { epoch: self.epoch(), alarms })]
    }

    /// The stretches without the guarantee, subject by subject.
    fn alarm_subjects(&self) -> Vec<(Subject, Vec<Interval>)> {
        let polygon = &self.scenario.polygon;
        let mut subjects = Vec::new();
        let mut unheld = |intruder: Option<IntruderId>, gaps: Vec<Interval>| {
            let (unfit, unguarded) = coverage::split(polygon, gaps, &self.unfit_against(intruder.as_ref()));
            subjects.push(((intruder.clone(), AlarmReason::Unguarded), unguarded));
            subjects.push(((intruder, AlarmReason::Unfit), unfit));
        };
        if self.layers.count() == 1 {
            unheld(None, coverage::uncovered(polygon, &self.held_against(None)));
        } else {
            for intruder in self.layers.followed() {
                let gaps = coverage::uncovered(polygon, &self.held_against(Some(&intruder)));
                unheld(Some(intruder), gaps);
            }
        }
        for intruder in self.layers.pending_arrivals() {
            subjects.push(((Some(intruder), AlarmReason::Switching), coverage::whole(polygon)));
        }
        for intruder in self.layers.outnumbered() {
            subjects.push(((Some(intruder), AlarmReason::Outnumbered), coverage::whole(polygon)));
        }
        subjects
    }

    /// The stretches the last re-plan left unfit in the layer that follows `intruder` (`None`:
    /// the one layer).
    fn unfit_against(&self, intruder: Option<&IntruderId>) -> Vec<(usize, Segment)> {
        let in_layer = |layer: usize| intruder.is_none_or(|x| self.layers.following(layer) == *x);
        self.unfit.iter().filter(|g| in_layer(g.layer)).map(|g| (g.side, g.segment)).collect()
    }

    /// The stretches live defenders hold (have accepted a lease for) against `intruder`
    /// (`None`: whichever intruder their lease names).
    fn held_against(&self, intruder: Option<&IntruderId>) -> Vec<(usize, Segment)> {
        self.members
            .values()
            .filter(|m| m.token_present())
            .filter_map(|m| m.held.as_ref()?.grant.as_ref())
            .filter(|g| intruder.is_none_or(|x| g.intruder == *x))
            .map(coverage::stretch_of)
            .collect()
    }

    /// The alarms in force: the sets of [`Coordinator::alarm_subjects`], then every held
    /// stretch whose driver reports its defender late, then every one its own agent alarms.
    pub(crate) fn alarm_messages(&self) -> Vec<Alarm> {
        let layered = self.layers.count() > 1;
        let mut alarms = self.alarms.messages(&self.scenario.polygon);
        for (id, m) in self.members.iter().filter(|(_, m)| m.token_present()) {
            let Some(grant) = m.held.as_ref().and_then(|l| l.grant.as_ref()) else { continue };
            let on_stretch = |reason, since| Alarm {
                side: grant.side,
                from: grant.from,
                to: grant.to,
                since: Some(since),
                reason,
                defender: Some(id.clone()),
                intruder: layered.then(|| grant.intruder.clone()),
            };
            if let Some((report, _)) = m.lateness.as_ref().filter(|(l, _)| l.late) {
                alarms.push(on_stretch(AlarmReason::Late, report.since));
            }
            if let Some(report) = m.alarms_in_force() {
                alarms.extend(report.raised.iter().map(|r| on_stretch(r.reason, r.since)));
            }
        }
        alarms
    }
}

/// Logs each alarm of `now` that was not in `before` (raised) and each of `before` that is not
/// in `now` (cleared), once. An alarm is the same one while its stretch, reason, defender and
/// intruder are (its `since` is when it was raised).
fn log_changes(before: &[Alarm], now: &[Alarm], time: f64) {
    let same = |a: &Alarm, b: &Alarm| {
        (a.side, a.from, a.to, a.reason, &a.defender, &a.intruder)
            == (b.side, b.from, b.to, b.reason, &b.defender, &b.intruder)
    };
    let name = |a: &Alarm| a.intruder.as_ref().map(IntruderId::as_str).map(str::to_owned);
    for a in now.iter().filter(|a| !before.iter().any(|b| same(a, b))) {
        tracing::warn!(
            side = a.side,
            from = ?a.from,
            to = ?a.to,
            since = ?a.since,
            reason = %a.reason,
            defender = ?a.defender.as_ref().map(|d| d.as_str()),
            intruder = ?name(a),
            "alarm raised"
        );
    }
    for a in before.iter().filter(|b| !now.iter().any(|a| same(a, b))) {
        tracing::info!(
            side = a.side,
            from = ?a.from,
            to = ?a.to,
            reason = %a.reason,
            defender = ?a.defender.as_ref().map(|d| d.as_str()),
            intruder = ?name(a),
            time,
            "alarm cleared"
        );
    }
    if now.is_empty() && !before.is_empty() {
        tracing::info!(time, "every stretch is covered");
    }
}
