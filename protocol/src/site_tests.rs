use proptest::prelude::*;

use super::*;
use crate::messages::AlarmReason;

fn id(name: &str) -> DefenderId {
    DefenderId::new(name).expect("valid id")
}

fn epoch(term: u64, seq: u64) -> Epoch {
    Epoch { term, seq }
}

fn lease(defender: &str, at: Epoch, from_x: f64) -> Lease {
    let grant = crate::fixtures::grant([from_x, 0.0], [from_x + 1.0, 0.0]);
    Lease { defender: id(defender), epoch: at, grant: Some(grant) }
}

fn ack(defender: &str, at: Epoch, accepted: bool) -> Msg {
    Msg::LeaseAck(LeaseAck { defender: id(defender), epoch: at, accepted, reason: None })
}

fn held_epoch(site: &SiteState, defender: &str) -> Option<Epoch> {
    site.defender(&id(defender))?.held.as_ref().map(Holding::epoch)
}

fn status(term: u64, seq: u64, lease: Option<LeaseSummary>, acknowledged: bool, alarms: Vec<Alarm>) -> Msg {
    Msg::Status(StatusReport {
        term,
        seq,
        defenders: vec![DefenderStatus {
            defender: id("d1"),
            alive: true,
            degraded: false,
            lease,
            acknowledged,
            h: Some([0.5, 0.5]),
            sample_age: None,
            sample_age_max: None,
            budget_exceeded: None,
            over_budget_samples: None,
            late: None,
            raised: Vec::new(),
        }],
        alarms,
        pending: Vec::new(),
        uncovered: Vec::new(),
        dropped: 0,
        departed: Vec::new(),
    })
}

fn summary(at: Epoch) -> LeaseSummary {
    LeaseSummary { epoch: at, side: 1, from: [0.0, 0.0], to: [1.0, 0.0] }
}

fn alarm(side: u32) -> Alarm {
    Alarm {
        side,
        from: [0.0, 0.0],
        to: [1.0, 0.0],
        reason: AlarmReason::Unguarded,
        since: None,
        defender: None,
        intruder: None,
    }
}

#[test]
fn an_offered_lease_is_held_once_its_epoch_is_acknowledged() {
    let mut site = SiteState::default();
    site.apply(&Msg::Lease(lease("d1", epoch(1, 1), 0.0)), 0.0);
    assert_eq!(held_epoch(&site, "d1"), None, "offered is not held");
    assert_eq!(site.apply(&ack("d1", epoch(1, 0), true), 0.1).held, Vec::<DefenderId>::new());
    assert_eq!(site.apply(&ack("d1", epoch(1, 1), false), 0.1).held, Vec::<DefenderId>::new());
    assert_eq!(held_epoch(&site, "d1"), None, "a refusal or another epoch holds nothing");
    assert_eq!(site.apply(&ack("d1", epoch(1, 1), true), 0.2).held, vec![id("d1")]);
    assert_eq!(site.held_lease(&id("d1")), Some(&lease("d1", epoch(1, 1), 0.0)));
    assert_eq!(site.apply(&ack("d1", epoch(1, 1), true), 0.3).held, Vec::<DefenderId>::new(), "once");
}

#[test]
fn an_older_lease_replaces_neither_the_offered_nor_the_held_one() {
    let mut site = SiteState::default();
    site.apply(&Msg::Lease(lease("d1", epoch(2, 0), 0.0)), 0.0);
    site.apply(&Msg::Lease(lease("d1", epoch(1, 5), 3.0)), 0.0);
    assert_eq!(site.defender(&id("d1")).and_then(|d| d.offered.as_ref()).map(|l| l.epoch), Some(epoch(2, 0)));
    site.apply(&ack("d1", epoch(2, 0), true), 0.0);
    let stale = AgentState {
        defender: id("d1"),
        max_speed: 7.0,
        guard: 0.5,
        lease: Some(lease("d1", epoch(1, 5), 3.0)),
        degraded: false,
        h: None,
        sample_age_p50: 0.0,
        sample_age_max: 0.0,
        dropped: 0,
        budget_exceeded: false,
        over_budget_samples: 0,
        max_accel: None,
        position_error: 0.0,
        raised: Vec::new(),
    };
    assert!(site.apply(&Msg::AgentState(stale), 0.0).held.is_empty());
    assert_eq!(held_epoch(&site, "d1"), Some(epoch(2, 0)));
}

#[test]
fn the_status_reports_a_stretch_that_the_whole_lease_of_its_epoch_completes() {
    let mut site = SiteState::default();
    assert!(site.apply(&status(1, 1, Some(summary(epoch(1, 1))), false, vec![]), 0.0).held.is_empty());
    assert_eq!(held_epoch(&site, "d1"), None, "not acknowledged: not held");
    assert_eq!(site.apply(&status(1, 1, Some(summary(epoch(1, 1))), true, vec![]), 0.0).held, vec![id("d1")]);
    assert_eq!(site.held_lease(&id("d1")), None, "only its stretch is known");
    site.apply(&Msg::Lease(lease("d1", epoch(1, 1), 0.0)), 0.0);
    assert_eq!(site.apply(&ack("d1", epoch(1, 1), true), 0.0).held, vec![id("d1")]);
    assert!(site.held_lease(&id("d1")).is_some(), "the whole lease completes the stretch");
    let again = site.apply(&status(1, 1, Some(summary(epoch(1, 1))), true, vec![]), 0.0);
    assert!(again.held.is_empty(), "and a summary of the same epoch does not replace it");
    assert_eq!(
        site.defender(&id("d1"))
            .and_then(|d| d.held.as_ref())
            .and_then(Holding::stretch)
            .and_then(|s| s.guard),
        Some(0.5)
    );
}

#[test]
fn alarms_of_an_older_epoch_are_ignored_and_a_repeat_changes_nothing() {
    let mut site = SiteState::default();
    let alarms = |term, sides: &[u32]| {
        Msg::Alarms(crate::messages::Alarms {
            epoch: epoch(term, 0),
            alarms: sides.iter().map(|&s| alarm(s)).collect(),
        })
    };
    assert!(site.apply(&alarms(2, &[1]), 0.0).alarms);
    assert!(!site.apply(&alarms(2, &[1]), 0.0).alarms, "a repeat");
    assert!(!site.apply(&alarms(1, &[]), 0.0).alarms, "older");
    assert_eq!(site.alarms().map(|(_, a)| a.len()), Some(1));
    assert!(site.apply(&status(2, 0, None, false, vec![]), 0.0).alarms, "the status's alarms, same epoch");
    assert_eq!(site.alarms().map(|(_, a)| a.len()), Some(0));
}

#[test]
fn a_token_overrides_the_coordinators_word_and_is_heard() {
    let mut site = SiteState::default();
    site.apply(&status(1, 0, None, false, vec![]), 0.0);
    assert!(site.defender(&id("d1")).is_some_and(DefenderSite::alive));
    site.liveliness(&id("d1"), false, 4.0);
    let d = site.defender(&id("d1")).expect("known");
    assert!(!d.alive());
    assert_eq!(d.heard_at, Some(4.0));
    assert_eq!(d.h(), Some([0.5, 0.5]), "the status's barrier values until a command");
}

fn message() -> impl Strategy<Value = Msg> {
    let at = (0u64..3, 0u64..3).prop_map(|(term, seq)| epoch(term, seq));
    prop_oneof![
        (at.clone(), 0.0..5.0).prop_map(|(e, x)| Msg::Lease(lease("d1", e, x))),
        (at.clone(), any::<bool>()).prop_map(|(e, ok)| ack("d1", e, ok)),
        (at, any::<bool>()).prop_map(|(e, ok)| status(e.term, e.seq, Some(summary(e)), ok, vec![])),
    ]
}

proptest! {
    /// Whatever order leases, acknowledgements and statuses arrive in, the held epoch never
    /// goes back, and a lease is held only at an epoch that was offered or reported.
    #[test]
    fn the_held_epoch_never_goes_back(messages in proptest::collection::vec(message(), 1..40)) {
        let mut site = SiteState::default();
        let mut last: Option<Epoch> = None;
        for msg in &messages {
            site.apply(msg, 0.0);
            let now = held_epoch(&site, "d1");
            prop_assert!(now >= last, "held {now:?} after {last:?}");
            last = now;
        }
    }
}
