//! The bridge driven by hand, without a network: lockstep waits and retries, membership
//! changes, the classification of misses, and the real-time hold and watchdog.

use links::Links;
use planner::{MotionSpec, Plan};
use protocol::messages::{Alarm, AlarmReason, Alarms, Command, Epoch, Lease, LeaseAck};
use protocol::{DefenderId, IntruderId};
use world::motion::IntruderMotion;
use world::testing::{assignment, bottom_plan, plan, square, v};

use super::*;
use crate::roster::{ChangeKind, SILENCE_GRACE};

const DT: f64 = 1e-3;

fn id(name: &str) -> DefenderId {
    DefenderId::new(name).expect("a valid id")
}

fn at(mono: f64) -> Now {
    Now { mono, unix_ns: 1_000_000_000_000 + (mono * 1e9) as u64 }
}

fn settings(mode: Mode, duration: f64) -> Settings {
    Settings {
        mode,
        duration,
        steps: (duration / DT).round() as u64,
        dt: DT,
        period: 0.004,
        control_period: DT,
        steps_per_command: 1,
        links: Links::PERFECT,
        tick_timeout: 1.0,
        command_timeout: 0.25,
        pace: None,
        robot_accel: None,
    }
}

fn leases_of(plan: &Plan) -> Vec<Lease> {
    plan.assignments
        .iter()
        .map(|a| Lease {
            defender: id(&a.defender),
            epoch: Epoch { term: 1, seq: 1 },
            grant: Some(coordinator::grant_of(a, IntruderId::first())),
        })
        .collect()
}

fn start_of(plan: Plan) -> Start {
    Start { leases: leases_of(&plan), plan, alarms: Vec::new() }
}

/// The square's bottom side held by `a` and `b`, each on half of it.
fn two_on_the_bottom() -> Plan {
    plan(vec![
        assignment("a", 0, v(0.0, 0.0), v(2.0, 0.0), (8.5, 0.5), v(1.0, 0.0)),
        assignment("b", 0, v(2.0, 0.0), v(4.0, 0.0), (8.5, 0.5), v(3.0, 0.0)),
    ])
}

fn still_intruder() -> IntruderMotion {
    IntruderMotion::new(&MotionSpec::Still { position: v(2.0, -3.0) }).expect("a still intruder")
}

/// An intruder that crosses the square's bottom at x and goes on through its top.
fn crossing_at(x: f64) -> IntruderMotion {
    let points = vec![v(x, -1.0), v(x, 5.0)];
    IntruderMotion::new(&MotionSpec::Waypoints { points, speed: 10.0, repeat: false }).expect("a path")
}

fn bridge(plan: Plan, intruder: IntruderMotion, settings: Settings) -> Bridge {
    Bridge::new(&square(), start_of(plan), first_only(intruder), settings).expect("a valid bridge")
}

/// `intruder` as the run's only intruder, `i1`.
fn first_only(intruder: IntruderMotion) -> Vec<(String, IntruderMotion)> {
    vec![named(IntruderId::first().as_str(), intruder)]
}

/// `defender`'s command `u` answering the sample of `tick` (taken at `tick * DT`).
fn command(defender: &str, tick: u64, u: f64) -> Command {
    Command {
        defender: id(defender),
        tick,
        pose_tick: tick,
        u,
        h_l: 0.1,
        h_r: 0.1,
        epoch: Some(Epoch { term: 1, seq: 1 }),
        degraded: false,
        sample_age: 0.0,
        sample_time: tick as f64 * DT,
        sample_stamp_ns: 0,
        tolerance: None,
        alarms: Vec::new(),
    }
}

fn samples(actions: &[Action]) -> Vec<u64> {
    actions.iter().filter_map(|a| if let Action::World(w) = a { Some(w.sample.tick) } else { None }).collect()
}

/// The defenders whose poses the last world published carries.
fn poses(actions: &[Action]) -> Vec<String> {
    let last = actions.iter().rev().find_map(|a| if let Action::World(w) = a { Some(w) } else { None });
    last.map_or_else(Vec::new, |w| w.poses.iter().map(|p| p.defender.to_string()).collect())
}

fn wake(actions: &[Action]) -> Option<f64> {
    actions.iter().rev().find_map(|a| if let Action::WakeAt(t) = a { Some(*t) } else { None })
}

fn finished(actions: &[Action]) -> bool {
    actions.contains(&Action::Finished)
}

fn handle(b: &mut Bridge, event: Event, now: f64) -> Vec<Action> {
    b.handle(event, at(now)).expect("the bridge handles the event")
}

#[test]
fn a_lockstep_tick_asks_with_the_poses_first_and_waits_for_every_command() {
    let mut b = bridge(two_on_the_bottom(), still_intruder(), settings(Mode::Lockstep, 0.003));
    let first = handle(&mut b, Event::Start, 0.0);
    assert_eq!(poses(&first), ["a", "b"]);
    assert!(matches!(first[0], Action::World(ref w) if w.sample.tick == 0 && w.sample.lockstep), "{first:?}");
    assert_eq!(wake(&first), Some(1.0), "woken at the tick's deadline");
    let after_a = handle(&mut b, Event::Command(command("a", 0, 1.0)), 0.001);
    assert!(samples(&after_a).is_empty(), "still waiting for b: {after_a:?}");
    assert_eq!(b.simulation().tick(), 0);
    let after_b = handle(&mut b, Event::Command(command("b", 0, -1.0)), 0.002);
    assert_eq!(b.simulation().tick(), 1, "both in: one step");
    assert_eq!(samples(&after_b), [1], "and the next tick is asked");
    for tick in 1..3 {
        handle(&mut b, Event::Command(command("a", tick, 1.0)), 0.003);
        let last = handle(&mut b, Event::Command(command("b", tick, -1.0)), 0.003);
        assert_eq!(finished(&last), tick == 2, "{last:?}");
    }
    let outcome = b.finish(at(0.004));
    let x: Vec<f64> =
        outcome.run.trace.defenders.iter().map(|d| d.position.last().expect("traced").x).collect();
    assert!(x[0] > 1.0 && x[1] < 3.0, "a moved right and b left: {x:?}");
    assert_eq!(outcome.stats.tick_timeouts, 0);
}

#[test]
fn a_missing_command_is_asked_again_twice_and_then_held() {
    let mut b = bridge(two_on_the_bottom(), still_intruder(), settings(Mode::Lockstep, 0.002));
    handle(&mut b, Event::Start, 0.0);
    handle(&mut b, Event::Command(command("a", 0, 1.0)), 0.1);
    let early = handle(&mut b, Event::Timer, 0.5);
    assert!(samples(&early).is_empty(), "before the deadline nothing is asked again");
    for attempt in 1..=lockstep::RETRIES {
        let retry = handle(&mut b, Event::Timer, attempt as f64);
        assert_eq!(samples(&retry), [0], "attempt {attempt} publishes tick 0 again");
        assert_eq!(poses(&retry), ["a", "b"]);
        assert_eq!(b.stats().tick_retries, attempt as u64);
    }
    let held = handle(&mut b, Event::Timer, 1.0 + lockstep::RETRIES as f64);
    assert_eq!(samples(&held), [1], "b's command is held and the run goes on");
    assert_eq!((b.stats().tick_timeouts, b.stats().missing_commands), (1, 1));
}

#[test]
fn a_tick_takes_only_answers_to_itself_from_its_own_pose() {
    let mut b = bridge(bottom_plan(2.0), still_intruder(), settings(Mode::Lockstep, 0.002));
    handle(&mut b, Event::Start, 0.0);
    let stale_pose = Command { pose_tick: 7, ..command("d1", 0, 1.0) };
    assert!(samples(&handle(&mut b, Event::Command(stale_pose), 0.1)).is_empty());
    assert!(samples(&handle(&mut b, Event::Command(command("d1", 5, 1.0)), 0.1)).is_empty());
    assert_eq!(b.stats().stale_pose_answers, 1);
    assert_eq!(samples(&handle(&mut b, Event::Command(command("d1", 0, 1.0)), 0.1)), [1]);
}

#[test]
fn a_silent_defender_without_its_token_stops_guarding_after_the_grace_and_comes_back() {
    let mut b = bridge(two_on_the_bottom(), still_intruder(), settings(Mode::Lockstep, 0.01));
    handle(&mut b, Event::Start, 0.0);
    let gone = handle(&mut b, Event::Liveliness { defender: id("b"), alive: false }, 0.01);
    assert_eq!(wake(&gone), Some(0.01 + SILENCE_GRACE), "woken when b's grace ends");
    handle(&mut b, Event::Command(command("a", 0, 0.0)), 0.02);
    assert!(
        b.stats().changes.is_empty() && b.roster.guarding_count() == 2,
        "b still guards within the grace"
    );
    let lost = handle(&mut b, Event::Timer, 0.01 + SILENCE_GRACE);
    assert_eq!(samples(&lost), [1], "the tick no longer waits for b");
    assert_eq!(poses(&lost), ["a"], "and b's pose is no longer published");
    assert_eq!(b.roster.changes.last().map(|c| c.what), Some(ChangeKind::Left));
    let back = handle(&mut b, Event::Liveliness { defender: id("b"), alive: true }, 0.2);
    assert!(b.roster.is_guarding(1), "b is back with the lease it held");
    assert_eq!(b.roster.changes.last().map(|c| c.what), Some(ChangeKind::Returned));
    assert!(samples(&back).is_empty(), "the tick in hand now waits for b again");
}

#[test]
fn a_defender_that_answers_keeps_guarding_while_its_token_flaps() {
    let mut b = bridge(bottom_plan(2.0), still_intruder(), settings(Mode::Lockstep, 0.01));
    handle(&mut b, Event::Start, 0.0);
    handle(&mut b, Event::Liveliness { defender: id("d1"), alive: false }, 0.0);
    for tick in 0..5 {
        handle(&mut b, Event::Command(command("d1", tick, 0.0)), 0.9 * SILENCE_GRACE * (tick + 1) as f64);
    }
    handle(&mut b, Event::Liveliness { defender: id("d1"), alive: true }, 5.0 * SILENCE_GRACE);
    handle(&mut b, Event::Timer, 10.0 * SILENCE_GRACE);
    assert!(b.roster.is_guarding(0) && b.roster.changes.is_empty(), "{:?}", b.roster.changes);
}

#[test]
fn a_leaving_defender_stops_at_once_and_a_spare_joins_with_its_first_lease() {
    let mut b = bridge(two_on_the_bottom(), still_intruder(), settings(Mode::Lockstep, 0.01));
    handle(&mut b, Event::Start, 0.0);
    handle(&mut b, Event::Command(command("a", 0, 0.0)), 0.001);
    let left = handle(&mut b, Event::Leaving(id("b")), 0.002);
    assert_eq!(samples(&left), [1], "tick 0 no longer waits for b");
    let spare = plan(vec![assignment("c", 0, v(2.0, 0.0), v(4.0, 0.0), (8.5, 0.5), v(3.0, 0.0))]);
    let lease = Lease { epoch: Epoch { term: 1, seq: 2 }, ..leases_of(&spare).remove(0) };
    handle(&mut b, Event::Lease(lease.clone()), 0.003);
    let ack = LeaseAck { defender: id("c"), epoch: lease.epoch, accepted: true, reason: None };
    handle(&mut b, Event::Ack(ack), 0.003);
    let kinds: Vec<ChangeKind> = b.roster.changes.iter().map(|c| c.what).collect();
    assert_eq!(kinds, [ChangeKind::Left, ChangeKind::Joined]);
    handle(&mut b, Event::Command(command("a", 1, 0.0)), 0.004);
    let next = handle(&mut b, Event::Command(command("c", 1, 0.0)), 0.004);
    assert_eq!(poses(&next), ["a", "c"], "the spare is asked from the next tick");
}

/// Runs a lockstep bridge to its end, every guarding defender answering `u = 0`.
fn run_still(mut b: Bridge) -> Outcome {
    let actions = handle(&mut b, Event::Start, 0.0);
    answer_still(b, actions, 0.0)
}

/// Goes on from `actions` to the end of the run, every guarding defender answering `u = 0`.
fn answer_still(mut b: Bridge, mut actions: Vec<Action>, mut now: f64) -> Outcome {
    while !finished(&actions) {
        let tick = samples(&actions).last().copied().expect("a tick is asked");
        let defenders = poses(&actions);
        actions = Vec::new();
        for d in defenders {
            now += 1e-6;
            actions.extend(handle(&mut b, Event::Command(command(&d, tick, 0.0)), now));
        }
    }
    b.finish(at(now))
}

/// The alarm on the square's top side, which nobody holds.
fn top_side_unguarded() -> Alarm {
    Alarm {
        side: 2,
        from: [4.0, 4.0],
        to: [0.0, 4.0],
        since: Some(0.0),
        reason: AlarmReason::Unguarded,
        defender: None,
        intruder: None,
    }
}

#[test]
fn a_miss_is_expected_only_on_a_stretch_alarmed_at_that_instant() {
    // One defender on the bottom, standing at its left end: the intruder crosses at x = 3.9.
    let lone = plan(vec![assignment("d1", 0, v(0.0, 0.0), v(4.0, 0.0), (8.5, 0.5), v(0.0, 0.0))]);
    let unalarmed = run_still(bridge(lone.clone(), crossing_at(3.9), settings(Mode::Lockstep, 0.7)));
    let r = &unalarmed.run.report;
    assert_eq!((r.crossings, r.missed), (2, 2), "in at the bottom, out at the top: {r}");
    assert_eq!((r.missed_expected, r.missed_unexpected), (0, 2), "nothing was alarmed");

    let mut b = bridge(lone, crossing_at(3.9), settings(Mode::Lockstep, 0.7));
    b.handle(Event::Alarms(Alarms { epoch: Epoch::default(), alarms: vec![top_side_unguarded()] }), at(0.0))
        .expect("alarms");
    let alarmed = run_still(b);
    let r = &alarmed.run.report;
    assert_eq!((r.missed_expected, r.missed_unexpected), (1, 1), "the top was alarmed, the bottom not: {r}");
    let by_side: Vec<(usize, bool)> = r.crossing_events.iter().map(|c| (c.side, c.covered)).collect();
    assert_eq!(by_side, [(0, true), (2, false)]);
}

#[test]
fn lockstep_keeps_the_pace_it_is_given() {
    let mut s = settings(Mode::Lockstep, 0.003);
    s.pace = Some(0.01);
    let mut b = bridge(bottom_plan(2.0), still_intruder(), s);
    handle(&mut b, Event::Start, 0.0);
    let paced = handle(&mut b, Event::Command(command("d1", 0, 0.0)), 0.001);
    assert!(samples(&paced).is_empty(), "tick 1 waits for its slot");
    assert_eq!(wake(&paced), Some(0.01));
    assert!(samples(&handle(&mut b, Event::Timer, 0.005)).is_empty(), "an early wake-up changes nothing");
    assert_eq!(samples(&handle(&mut b, Event::Timer, 0.01)), [1]);
}

#[test]
fn real_time_holds_commands_measures_their_latency_and_stops_a_silent_defender() {
    let mut s = settings(Mode::Realtime, 1.0);
    s.period = 0.004;
    s.command_timeout = 0.02;
    let mut b = bridge(bottom_plan(2.0), still_intruder(), s);
    let first = handle(&mut b, Event::Start, 0.0);
    assert_eq!(samples(&first), [0, 4], "the first sample, and the first period at once");
    assert_eq!(b.simulation().tick(), 4);
    handle(&mut b, Event::Command(command("d1", 4, 8.5)), 0.003);
    let x0 = b.simulation().defenders()[0].position.x;
    let second = handle(&mut b, Event::Timer, 0.004);
    assert_eq!(samples(&second), [8]);
    assert_eq!(wake(&second), Some(0.008));
    let x1 = b.simulation().defenders()[0].position.x;
    assert!((x1 - x0 - 8.5 * 0.004).abs() < 1e-12, "the command was held for a period: {x0} -> {x1}");
    for k in 3..10 {
        handle(&mut b, Event::Timer, 0.004 * k as f64);
    }
    let x2 = b.simulation().defenders()[0].position.x;
    handle(&mut b, Event::Timer, 0.040);
    assert_eq!(b.simulation().defenders()[0].position.x, x2, "silent for over 20 ms: stopped");
    let outcome = b.finish(at(0.04));
    let latency = outcome.stats.command_latency.expect("one sample was answered");
    assert_eq!(latency.samples, 1);
    assert!((latency.p50 - 0.003).abs() < 1e-9, "{latency:?}");
}

#[test]
fn the_run_ends_when_its_steps_are_done() {
    let mut b = bridge(bottom_plan(2.0), still_intruder(), settings(Mode::Realtime, 0.008));
    assert!(!finished(&handle(&mut b, Event::Start, 0.0)));
    assert!(finished(&handle(&mut b, Event::Timer, 0.004)));
    assert!(handle(&mut b, Event::Timer, 0.008).is_empty(), "nothing after the end");
}

fn lateness_reports(actions: &[Action]) -> Vec<protocol::messages::Lateness> {
    actions.iter().filter_map(|a| if let Action::Lateness(l) = a { Some(l.clone()) } else { None }).collect()
}

#[test]
fn on_time_lockstep_is_never_late() {
    let lone = plan(vec![assignment("d1", 0, v(0.0, 0.0), v(4.0, 0.0), (8.5, 0.5), v(2.0, 0.0))]);
    let outcome = run_still(bridge(lone, crossing_at(3.9), settings(Mode::Lockstep, 0.7)));
    assert!(outcome.run.report.late.is_empty(), "{:?}", outcome.run.report.late);
}

#[test]
fn a_late_loop_raises_late_at_once_and_every_miss_on_it_is_expected() {
    let lone = plan(vec![assignment("d1", 0, v(0.0, 0.0), v(4.0, 0.0), (8.5, 0.5), v(0.0, 0.0))]);
    let mut s = settings(Mode::Lockstep, 0.7);
    s.links.commands = links::impair::Impairment::new(0.03, 0.0, 0.0).expect("a 30 ms link");
    let mut b = bridge(lone.clone(), crossing_at(3.9), s);
    let first = handle(&mut b, Event::Start, 0.0);
    assert!(lateness_reports(&first).is_empty(), "the first tick is asked before any step");
    let after = handle(&mut b, Event::Command(command("d1", 0, 0.0)), 0.001);
    let reports = lateness_reports(&after);
    assert_eq!(reports.len(), 1, "{after:?}");
    assert!(
        reports[0].late && reports[0].since == 0.0 && reports[0].age.is_none(),
        "no command yet: {reports:?}"
    );
    let mut b = bridge(lone, crossing_at(3.9), s);
    b.handle(Event::Alarms(Alarms { epoch: Epoch::default(), alarms: vec![top_side_unguarded()] }), at(0.0))
        .expect("alarms");
    let outcome = run_still(b);
    let r = &outcome.run.report;
    assert_eq!(r.missed, 2, "{r}");
    assert!(r.crossing_events[0].late, "the bottom, d1's stretch, was crossed while d1 was late: {r}");
    assert_eq!(r.missed_unexpected, 0, "late below, unguarded and alarmed above: {r}");
    assert_eq!(r.late.len(), 1);
    let e = &r.late[0];
    assert!(e.to.is_none() && e.uncommanded && e.worst_age.is_some_and(|a| (a - 0.03).abs() < 1e-9), "{e:?}");
}

#[test]
fn real_time_measures_the_age_on_the_worlds_clock_and_recovers_inside_the_safe_set() {
    let mut s = settings(Mode::Realtime, 1.0);
    s.period = 0.004;
    let mut b = bridge(bottom_plan(2.0), still_intruder(), s);
    let first = handle(&mut b, Event::Start, 0.0);
    let reports = lateness_reports(&first);
    assert!(reports[0].late, "no command in the first period: {reports:?}");
    // The answer to the sample of tick 4 arrives in time: it acts from tick 4, fresh.
    handle(&mut b, Event::Command(command("d1", 4, 0.0)), 0.003);
    let on_time = handle(&mut b, Event::Timer, 0.004);
    let back = lateness_reports(&on_time);
    assert!(back.iter().any(|l| !l.late && l.since == 0.004), "within again: {back:?}");
    // The answer to tick 8 comes a period late: it acts from tick 12 on a sample 4 ms old.
    handle(&mut b, Event::Timer, 0.008);
    handle(&mut b, Event::Command(command("d1", 8, 0.0)), 0.0105);
    let late = handle(&mut b, Event::Timer, 0.012);
    let reports = lateness_reports(&late);
    assert!(reports.iter().any(|l| l.late && l.age == Some(0.004)), "4 ms old at effect: {reports:?}");
    let outcome = b.finish(at(0.012));
    let episodes = &outcome.run.report.late;
    assert_eq!(episodes.len(), 2, "{episodes:?}");
    assert!((episodes[1].from - 0.012).abs() < 1e-12, "{episodes:?}");
}

#[test]
fn a_crossing_of_a_silent_defenders_stretch_is_expected() {
    // b holds [2, 4] of the bottom; its token vanishes and it stays silent: the bridge stops
    // it, and executes nothing for it. The intruder crosses at x = 3 at t = 0.1.
    let mut b = bridge(two_on_the_bottom(), crossing_at(3.0), settings(Mode::Lockstep, 0.3));
    handle(&mut b, Event::Start, 0.0);
    handle(&mut b, Event::Liveliness { defender: id("b"), alive: false }, 0.0);
    handle(&mut b, Event::Command(command("a", 0, 0.0)), 0.001);
    let actions = handle(&mut b, Event::Timer, SILENCE_GRACE);
    assert_eq!(poses(&actions), ["a"], "b is silent, not asked");
    let outcome = answer_still(b, actions, SILENCE_GRACE);
    let r = &outcome.run.report;
    let bottom = &r.crossing_events[0];
    assert_eq!((bottom.side, bottom.defender.clone(), bottom.late), (0, None, true), "{r}");
    assert_eq!(r.missed_unexpected, r.missed - r.missed_expected);
    assert!(r.missed_expected >= 1, "the silent defender's stretch was late: {r}");
    let silent: Vec<_> = r.late.iter().filter(|e| e.defender == "b").collect();
    assert!(silent.len() == 1 && silent[0].uncommanded && silent[0].to.is_none(), "{silent:?}");
}

/// A real-time bridge whose one defender's lease tolerates samples 4 ms old and holds of 8 ms.
fn tolerant_bridge() -> Bridge {
    let mut s = settings(Mode::Realtime, 1.0);
    s.period = 0.004;
    let plan = bottom_plan(2.0);
    let mut start = start_of(plan.clone());
    for lease in &mut start.leases {
        if let Some(grant) = lease.grant.as_mut() {
            grant.tolerance = protocol::messages::Tolerance { age: 0.004, hold: 0.008 };
        }
    }
    Bridge::new(&square(), start, first_only(still_intruder()), s).expect("a valid bridge")
}

/// Runs [`tolerant_bridge`] with a first command `u` in time, then the answer to tick 8 a
/// period late; the lateness reports of the period it takes effect in, and every episode.
fn a_period_late_after_moving_at(u: f64) -> (Vec<protocol::messages::Lateness>, Vec<judge::LateEpisode>) {
    let mut b = tolerant_bridge();
    handle(&mut b, Event::Start, 0.0);
    handle(&mut b, Event::Command(command("d1", 4, u)), 0.003);
    handle(&mut b, Event::Timer, 0.004);
    handle(&mut b, Event::Timer, 0.008);
    handle(&mut b, Event::Command(command("d1", 8, 0.0)), 0.0105);
    let reports = lateness_reports(&handle(&mut b, Event::Timer, 0.012));
    (reports, b.finish(at(0.012)).run.report.late)
}

#[test]
fn the_pose_behind_a_command_is_as_stale_as_the_defender_moved_since() {
    // Standing still, the pose of tick 8 is still exact at tick 12: 4 ms of sample age, within.
    let (_, episodes) = a_period_late_after_moving_at(0.0);
    assert_eq!(episodes.len(), 1, "only the first period, before any command: {episodes:?}");
    assert_eq!(episodes[0].to, Some(0.004));
    // At 8.5 m/s it moved 3.4 cm since the pose it answered: 4 ms more, 8 ms in all, late.
    let (reports, episodes) = a_period_late_after_moving_at(8.5);
    assert!(
        reports.iter().any(|l| l.late && l.age.is_some_and(|a| (a - 0.008).abs() < 1e-9)),
        "the sample's 4 ms and the pose's 3.4 cm at 8.5 m/s: {reports:?}"
    );
    assert_eq!(episodes.len(), 2, "{episodes:?}");
    assert!((episodes[1].from - 0.012).abs() < 1e-12, "{episodes:?}");
}

#[test]
fn a_degraded_command_is_late_however_fresh() {
    let mut b = tolerant_bridge();
    handle(&mut b, Event::Start, 0.0);
    let degraded = Command { degraded: true, ..command("d1", 4, 0.0) };
    handle(&mut b, Event::Command(degraded), 0.003);
    let reports = lateness_reports(&handle(&mut b, Event::Timer, 0.004));
    assert!(reports.is_empty(), "late since the start, and still: {reports:?}");
    handle(&mut b, Event::Command(command("d1", 8, 0.0)), 0.007);
    let back = lateness_reports(&handle(&mut b, Event::Timer, 0.008));
    assert!(back.iter().any(|l| !l.late && l.since == 0.008), "within from the first law command: {back:?}");
    let episodes = b.finish(at(0.008)).run.report.late;
    assert!(episodes[0].degraded && episodes[0].to == Some(0.008), "{episodes:?}");
}

fn named(name: &str, motion: IntruderMotion) -> (String, IntruderMotion) {
    (name.to_string(), motion)
}

#[test]
fn a_world_carries_every_intruders_sample_of_the_tick() {
    let intruders = vec![named("i1", still_intruder()), named("i2", crossing_at(1.0))];
    let mut b =
        Bridge::new(&square(), start_of(two_on_the_bottom()), intruders, settings(Mode::Lockstep, 0.003))
            .expect("a valid bridge");
    let first = handle(&mut b, Event::Start, 0.0);
    let Some(Action::World(world)) = first.first() else { panic!("a world first: {first:?}") };
    assert_eq!(world.sample.intruder.as_str(), "i1");
    let others: Vec<(&str, u64, bool, [f64; 2])> =
        world.others.iter().map(|s| (s.intruder.as_str(), s.tick, s.lockstep, s.position)).collect();
    assert_eq!(others, [("i2", 0, true, [1.0, -1.0])], "i2's sample of the same tick, asked the same way");
}

#[test]
fn a_miss_by_one_intruder_is_expected_only_under_an_alarm_that_names_it() {
    // d1 stands at the bottom's left end; i1 stays away, i2 crosses the bottom at x = 3.9
    // and goes out through the top.
    let lone = plan(vec![assignment("d1", 0, v(0.0, 0.0), v(4.0, 0.0), (8.5, 0.5), v(0.0, 0.0))]);
    let run = |alarm: Alarm| {
        let intruders = vec![named("i1", still_intruder()), named("i2", crossing_at(3.9))];
        let mut b = Bridge::new(&square(), start_of(lone.clone()), intruders, settings(Mode::Lockstep, 0.7))
            .expect("a valid bridge");
        let alarms = Alarms { epoch: Epoch::default(), alarms: vec![alarm] };
        b.handle(Event::Alarms(alarms), at(0.0)).expect("alarms");
        run_still(b).run.report
    };
    let bottom = Alarm { side: 0, from: [0.0, 0.0], to: [4.0, 0.0], ..top_side_unguarded() };
    let i = |name: &str| Some(IntruderId::new(name).expect("a valid id"));
    let for_i1 = run(Alarm { reason: AlarmReason::Outnumbered, intruder: i("i1"), ..bottom.clone() });
    assert_eq!(
        (for_i1.missed, for_i1.missed_expected),
        (2, 0),
        "an alarm about i1 covers no i2 crossing: {for_i1}"
    );
    let for_i2 = run(Alarm { reason: AlarmReason::Outnumbered, intruder: i("i2"), ..bottom.clone() });
    assert_eq!(
        (for_i2.missed, for_i2.missed_expected),
        (2, 1),
        "the bottom crossing was announced: {for_i2}"
    );
    let for_all = run(Alarm { intruder: None, ..bottom.clone() });
    assert_eq!(for_all.missed_expected, 1, "an alarm naming no intruder is about every one");
    assert!(for_all.crossing_events.iter().all(|c| c.intruder == "i2"));
    // The coordinator's relay of an agent's own alarm, or its echo of a `late` report, does not
    // classify: the commands the bridge executed (here: none with an alarm) and its own lateness
    // measure do, each step at once, as offline.
    let d1 = DefenderId::new("d1").ok();
    for reason in [AlarmReason::NotFollowing, AlarmReason::Outside, AlarmReason::Late] {
        let relayed = run(Alarm { reason, defender: d1.clone(), intruder: None, ..bottom.clone() });
        assert_eq!(relayed.missed_expected, 0, "{reason}: {relayed}");
        assert!(relayed.crossing_events.iter().all(|c| c.covered), "{reason}: {relayed}");
    }
}
