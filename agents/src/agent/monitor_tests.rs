//! The agent's watch over its own guarantee: each monitor raised by what it breaks, carried on
//! every command and published as `AgentAlarms`, and cleared once its cause is gone and the
//! state is certified inside; and the acceleration-limited law run on the agent's own estimate
//! of its velocity.

use barrier::dynamics::bounds::actuate;
use barrier::monitors::FOLLOWED_FOR;
use barrier::{Law, Monitor};

use super::tests::sample;
use super::*;
use crate::lease::tests::{grant, id};
use crate::lease::{law_of, Robot};
use protocol::messages::{AlarmReason, Epoch, Grant, Tolerance};

/// Robot 7 of Table I at 15 m/s^2 on [0, 3.1] x {0} (its capacity there is about 3.19), with
/// the acceleration-limited law at a 1.2 m/s cruise speed and the lowest gain of its window.
fn accel_grant() -> Grant {
    let robot = Robot { max_speed: 5.5, guard: 1.5, max_accel: Some(15.0), position_error: 0.0 };
    let base = Grant {
        to: [3.1, 0.0],
        max_speed: 5.5,
        guard: 1.5,
        max_accel: Some(15.0),
        cruise_speed: Some(1.2),
        gamma: 1e9,
        position: Some([1.55, 0.0]),
        ..grant()
    };
    // The lowest gain: the bound the law reports for a gain that is too small.
    let gamma = match law_of(&Grant { gamma: 1e-9, ..base.clone() }, &robot) {
        Err(reason) => reason
            .split("= ")
            .last()
            .and_then(|x| x.split(' ').next())
            .and_then(|x| x.parse::<f64>().ok())
            .expect("the bound in the refusal"),
        Ok(law) => panic!("a tiny gain was accepted: {law:?}"),
    };
    let law = law_of(&Grant { gamma, ..base.clone() }, &robot).expect("the lowest gain is in the window");
    Grant { gamma, tolerance: tolerance_of(&law), ..base }
}

fn tolerance_of(law: &Law) -> Tolerance {
    let t = law.tolerance();
    Tolerance { age: t.age, hold: t.hold }
}

fn accel_agent(age_clock: AgeClock) -> Agent {
    let mut a = Agent::new(AgentConfig {
        id: id("d1"),
        max_speed: 5.5,
        guard: 1.5,
        stale_after: 1.0,
        age_clock,
        max_accel: Some(15.0),
        position_error: 0.0,
    });
    let lease = Lease { defender: id("d1"), epoch: Epoch { term: 1, seq: 1 }, grant: Some(accel_grant()) };
    a.handle(AgentEvent::Lease(lease), Now::at(0.0));
    a
}

/// One lockstep tick of a world at `dt`: the pose at `x`, then a sample at `x_a`; the command.
fn tick(a: &mut Agent, k: u64, dt: f64, x: f64, x_a: [f64; 2]) -> (Command, Vec<AgentAction>) {
    let time = k as f64 * dt;
    let pose = Pose { defender: id("d1"), tick: k, time, position: [x, 0.0] };
    let sample = IntruderSample { lockstep: true, ..sample(k, x_a, time) };
    let actions =
        a.handle(AgentEvent::World { pose: Some(pose), samples: vec![sample], age: 0.0 }, Now::at(time));
    let command = actions
        .iter()
        .find_map(|action| match action {
            AgentAction::Command(c) => Some(c.clone()),
            _ => None,
        })
        .expect("a command");
    (command, actions)
}

fn published(actions: &[AgentAction]) -> Option<&AgentAlarms> {
    actions.iter().find_map(|action| match action {
        AgentAction::Alarms { alarms, .. } => Some(alarms),
        _ => None,
    })
}

/// When a run first raised `not_following`, when it last cleared it, and the first tick whose
/// step a robot of the declared acceleration would have taken otherwise.
struct Dash {
    raised: Option<f64>,
    cleared: Option<f64>,
    parted: Option<f64>,
    agent: Agent,
}

/// Runs 0.6 s of lockstep at 1 ms against an intruder dashing right along the line and then
/// gone far away (so that the law asks nothing more), on a robot of acceleration `actual` (the
/// lease declares 15 m/s^2).
fn dash(actual: f64) -> Dash {
    let mut a = accel_agent(AgeClock::Source);
    let (dt, mut x, mut v) = (0.001, 1.55, 0.0);
    let (mut raised, mut cleared, mut parted) = (None, None, None);
    let mut was = false;
    for k in 0..600u64 {
        let time = k as f64 * dt;
        let x_a = if time < 0.3 { [(1.55 + 6.0 * time).min(3.05), 0.8] } else { [1.55, 12.0] };
        let (command, _) = tick(&mut a, k, dt, x, x_a);
        let now = command.alarms.contains(&AlarmReason::NotFollowing);
        if now && !was {
            raised.get_or_insert(time);
        }
        if was && !now {
            cleared = Some(time);
        }
        was = now;
        let (dx, v1) = actuate(v, command.u, actual, dt);
        let (declared, _) = actuate(v, command.u, 15.0, dt);
        if (dx - declared).abs() > 1e-6 * dt {
            parted.get_or_insert(time);
        }
        x += dx;
        v = v1;
    }
    Dash { raised, cleared, parted, agent: a }
}

#[test]
fn an_acceleration_limited_grant_gives_the_acceleration_limited_law_and_its_robot_must_match() {
    let robot = Robot { max_speed: 5.5, guard: 1.5, max_accel: Some(15.0), position_error: 0.0 };
    let law = law_of(&accel_grant(), &robot).expect("a valid grant");
    assert!(matches!(law, Law::Accel(l) if l.cruise_speed() == 1.2 && l.max_accel() == 15.0), "{law:?}");
    let instant = Robot { max_accel: None, ..robot };
    let reason = law_of(&accel_grant(), &instant).expect_err("planned for another robot");
    assert!(reason.contains("max_accel 15 m/s^2") && reason.contains("none (instant velocity)"), "{reason}");
    let sloppy = Robot { position_error: 0.05, ..robot };
    let reason = law_of(&accel_grant(), &sloppy).expect_err("planned for a better tracker");
    assert!(reason.contains("accurate to 0 m") && reason.contains("0.05 m"), "{reason}");
    let lenient = Grant { position_error: 0.05, ..accel_grant() };
    assert!(law_of(&lenient, &robot).is_ok(), "a plan for a worse tracker than ours is fine");
}

#[test]
fn a_robot_that_follows_its_declared_acceleration_raises_nothing() {
    let run = dash(15.0);
    assert_eq!((run.raised, run.parted), (None, None));
    assert!(run.agent.raised().is_empty());
}

#[test]
fn a_robot_slower_than_declared_is_found_not_following_and_clears_once_it_follows_again() {
    let run = dash(5.0);
    let parted = run.parted.expect("the law asks more than 5 m/s^2 of it");
    let raised = run.raised.expect("a 5 m/s^2 robot cannot follow a law planned for 15");
    assert!(
        (raised - (parted + 0.001)).abs() < 1e-9,
        "found at the next pose: parted {parted}, raised {raised}"
    );
    // Once the intruder is gone the law asks for rest, the robot gets there and follows; the
    // alarm clears after it has followed for FOLLOWED_FOR.
    let cleared = run.cleared.expect("it clears once the robot follows again");
    assert!(cleared - raised >= FOLLOWED_FOR, "{raised} -> {cleared}");
    assert!(run.agent.raised().is_empty());
}

#[test]
fn every_change_is_published_at_once_and_the_alarms_again_every_half_second() {
    let mut a = accel_agent(AgeClock::Source);
    let (dt, mut x, mut v) = (0.001, 1.55, 0.0);
    let mut publications = Vec::new();
    let mut before = Raised::default();
    for k in 0..1200u64 {
        let time = k as f64 * dt;
        let x_a = [(1.55 + 6.0 * time).min(3.05), 0.8];
        let (command, actions) = tick(&mut a, k, dt, x, x_a);
        if let Some(alarms) = published(&actions) {
            assert_eq!(alarms.epoch, Some(Epoch { term: 1, seq: 1 }));
            let reasons: Vec<AlarmReason> = alarms.raised.iter().map(|r| r.reason).collect();
            assert_eq!(reasons, command.alarms, "the command carries what is published");
            let now = crate::alarms::raised_of(&reasons);
            let changes = actions.iter().find_map(|action| match action {
                AgentAction::Alarms { raised, cleared, .. } => Some((*raised, *cleared)),
                _ => None,
            });
            assert_eq!(
                changes,
                Some((now.without(before), before.without(now))),
                "the changes since the last"
            );
            before = now;
            publications.push((time, reasons));
        }
        let (dx, v1) = actuate(v, command.u, 5.0, dt);
        x += dx;
        v = v1;
    }
    assert!(publications.iter().any(|(_, r)| r.contains(&AlarmReason::NotFollowing)), "raised and published");
    for pair in publications.windows(2) {
        assert!(pair[1].0 - pair[0].0 <= ALARMS_AGAIN_AFTER + 1e-9, "{pair:?}");
    }
}

#[test]
fn a_sample_older_than_the_tolerance_raises_stale_sample_until_a_fresh_one_certifies() {
    let mut a = accel_agent(AgeClock::Wall);
    let hold = a.held().and_then(|h| h.law).map(|l| l.tolerance()).expect("a law");
    assert_eq!(hold.age, 0.0, "without a budget the law tolerates no sample age");
    a.handle(
        AgentEvent::Pose(Pose { defender: id("d1"), tick: 0, time: 0.0, position: [1.55, 0.0] }),
        Now::at(0.0),
    );
    let stale = AgentEvent::Intruder { sample: sample(1, [1.55, 9.0], 0.0), age: 0.01 };
    let actions = a.handle(stale, Now::at(0.0));
    assert!(a.raised().contains(Monitor::StaleSample), "{actions:?}");
    let fresh = AgentEvent::Intruder { sample: sample(2, [1.55, 9.0], 0.0), age: 0.0 };
    a.handle(fresh, Now::at(0.0));
    assert!(!a.raised().contains(Monitor::StaleSample));
}

#[test]
fn poses_that_stop_raise_stale_pose_on_a_tick() {
    let mut a = accel_agent(AgeClock::Wall);
    a.handle(
        AgentEvent::Pose(Pose { defender: id("d1"), tick: 0, time: 0.0, position: [1.55, 0.0] }),
        Now::at(0.0),
    );
    a.handle(AgentEvent::Intruder { sample: sample(1, [1.55, 9.0], 0.0), age: 0.0 }, Now::at(0.0));
    let silence = {
        let t = a.held().and_then(|h| h.law).map(|l| l.tolerance()).expect("a law");
        t.age + t.hold
    };
    a.handle(AgentEvent::Tick, Now::at(0.5 * silence));
    assert!(!a.raised().contains(Monitor::StalePose), "within the tolerance");
    let actions = a.handle(AgentEvent::Tick, Now::at(2.0 * silence));
    assert!(a.raised().contains(Monitor::StalePose));
    let alarms = published(&actions).expect("published at once");
    assert!(alarms.raised.iter().any(|r| r.reason == AlarmReason::StalePose));
}

/// A tracker and a driver that never start: the agent holds a lease and has heard nothing, so
/// it guarantees nothing; its first look at the clock starts the silence, and past the
/// tolerance both alarms stand, until the world's first pose and sample clear them.
#[test]
fn a_world_never_heard_raises_stale_sample_and_stale_pose_once_the_tolerance_passes() {
    let mut a = accel_agent(AgeClock::Source);
    let silence = {
        let t = a.held().and_then(|h| h.law).map(|l| l.tolerance()).expect("a law");
        t.age + t.hold
    };
    a.handle(AgentEvent::Tick, Now::at(100.0));
    assert!(a.raised().is_empty(), "the silence starts at the first look: {:?}", a.raised());
    let actions = a.handle(AgentEvent::Tick, Now::at(100.0 + 2.0 * silence));
    assert!(a.raised().contains(Monitor::StaleSample) && a.raised().contains(Monitor::StalePose));
    let alarms = published(&actions).expect("published at once");
    assert_eq!(alarms.raised.len(), 2, "{alarms:?}");
    let (command, _) = tick(&mut a, 0, 0.001, 1.55, [1.55, 9.0]);
    assert!(command.alarms.is_empty(), "a first fresh pose and sample, inside its set: {command:?}");
    assert!(a.raised().is_empty());
}

#[test]
fn a_state_the_data_put_outside_the_safe_set_raises_outside() {
    let mut a = accel_agent(AgeClock::Source);
    // At the left end, with the intruder about to cross at the right end: far outside.
    let (command, _) = tick(&mut a, 0, 0.001, 0.2, [3.05, 0.01]);
    assert!(command.h_r < 0.0, "{command:?}");
    assert!(command.alarms.contains(&AlarmReason::Outside), "{:?}", command.alarms);
}
