//! One test per transition of the agent's state machine.

use super::*;
use crate::lease::tests::{id, lease};
use protocol::messages::{Epoch, Tolerance};
use protocol::IntruderId;

/// Defender d1 (v_D = 8.5, s = 0.5), ages on the wall clock.
pub(super) fn agent() -> Agent {
    agent_on(AgeClock::Wall)
}

pub(super) fn agent_on(age_clock: AgeClock) -> Agent {
    Agent::new(AgentConfig {
        id: id("d1"),
        max_speed: 8.5,
        guard: 0.5,
        stale_after: 1.0,
        age_clock,
        max_accel: None,
        position_error: 0.0,
    })
}

fn pose(name: &str, x: f64) -> AgentEvent {
    AgentEvent::Pose(Pose { defender: id(name), tick: 0, time: 0.0, position: [x, 0.0] })
}

/// A tracker's sample of the first intruder at `position`, taken at `time`.
pub(super) fn sample(tick: u64, position: [f64; 2], time: f64) -> IntruderSample {
    IntruderSample {
        tick,
        time,
        position,
        velocity: None,
        stamp_ns: 0,
        lockstep: false,
        intruder: IntruderId::first(),
    }
}

/// The sample of [`sample`] taken at `time`, as it arrives (to be handled at `time` too).
fn intruder(tick: u64, position: [f64; 2], time: f64) -> AgentEvent {
    AgentEvent::Intruder { sample: sample(tick, position, time), age: 0.002 }
}

fn commands(actions: Vec<AgentAction>) -> Vec<Command> {
    actions
        .into_iter()
        .filter_map(|a| match a {
            AgentAction::Command(c) => Some(c),
            _ => None,
        })
        .collect()
}

fn one(mut commands: Vec<Command>) -> Command {
    assert_eq!(commands.len(), 1, "{commands:?}");
    commands.remove(0)
}

/// An agent holding lease (1, 1) on [0, 6] x {0}, at x = 3.
fn leased() -> Agent {
    let mut a = agent();
    a.handle(AgentEvent::Lease(lease("d1", 1, 1)), Now::at(0.0));
    a.handle(pose("d1", 3.0), Now::at(0.0));
    a
}

/// Samples of another track on the intruder key are dropped and counted: the law follows one
/// intruder, the first, and is not pulled towards a second one.
#[test]
fn samples_of_another_intruder_are_dropped_and_counted() {
    let mut a = leased();
    let AgentEvent::Intruder { mut sample, age } = intruder(1, [3.0, 1.0], 0.1) else { unreachable!() };
    sample.intruder = IntruderId::new("i2").unwrap();
    assert!(commands(a.handle(AgentEvent::Intruder { sample, age }, Now::at(0.1))).is_empty());
    assert_eq!(a.counters().samples_of_other_intruders, 1);
    let answer = one(commands(a.handle(intruder(2, [3.0, 1.0], 0.2), Now::at(0.2))));
    assert_eq!(answer.tick, 2, "the first intruder's sample is answered");
}

#[test]
fn start_and_shutdown_announce() {
    let mut a = agent();
    let started = a.handle(AgentEvent::Started, Now::at(0.0));
    let [AgentAction::Announce(hello)] = started.as_slice() else { panic!("start announces") };
    let hello = hello.clone();
    assert!(!hello.leaving && hello.max_speed == 8.5 && hello.guard == 0.5);
    let stopped = a.handle(AgentEvent::Shutdown, Now::at(0.0));
    let [AgentAction::Announce(bye)] = stopped.as_slice() else { panic!("shutdown announces") };
    let bye = bye.clone();
    assert!(bye.leaving);
}

#[test]
fn a_valid_lease_is_acknowledged_and_held() {
    let mut a = agent();
    let actions = a.handle(AgentEvent::Lease(lease("d1", 1, 1)), Now::at(0.0));
    assert_eq!(
        actions,
        vec![AgentAction::Ack(LeaseAck {
            defender: id("d1"),
            epoch: Epoch { term: 1, seq: 1 },
            accepted: true,
            reason: None
        })]
    );
    assert_eq!(a.held().map(|h| h.epoch()), Some(Epoch { term: 1, seq: 1 }));
}

#[test]
fn a_lease_for_another_defender_is_ignored_and_counted() {
    let mut a = agent();
    assert!(a.handle(AgentEvent::Lease(lease("d2", 1, 1)), Now::at(0.0)).is_empty());
    assert!(a.held().is_none());
    assert_eq!(a.counters().leases_not_addressed, 1);
}

#[test]
fn an_older_lease_is_refused_and_the_held_one_kept() {
    let mut a = agent();
    a.handle(AgentEvent::Lease(lease("d1", 2, 3)), Now::at(0.0));
    let actions = a.handle(AgentEvent::Lease(lease("d1", 1, 9)), Now::at(0.0));
    let [AgentAction::Ack(ack)] = actions.as_slice() else { panic!("one ack") };
    assert!(!ack.accepted && ack.reason.as_deref().is_some_and(|r| r.contains("term")));
    assert_eq!(a.held().map(|h| h.epoch()), Some(Epoch { term: 2, seq: 3 }));
    assert_eq!(a.counters().leases_refused, 1);
}

#[test]
fn no_command_without_a_lease_or_a_pose() {
    let mut a = agent();
    assert!(commands(a.handle(intruder(0, [3.0, 5.0], 0.0), Now::at(0.0))).is_empty(), "no lease");
    a.handle(AgentEvent::Lease(lease("d1", 1, 1)), Now::at(0.0));
    assert!(commands(a.handle(intruder(1, [3.0, 5.0], 0.0), Now::at(0.0))).is_empty(), "no pose");
}

#[test]
fn a_pose_of_another_defender_is_ignored() {
    let mut a = agent();
    a.handle(AgentEvent::Lease(lease("d1", 1, 1)), Now::at(0.0));
    a.handle(pose("d2", 3.0), Now::at(0.0));
    assert!(commands(a.handle(intruder(0, [3.0, 5.0], 0.0), Now::at(0.0))).is_empty());
    assert_eq!(a.counters().poses_not_addressed, 1);
}

#[test]
fn each_sample_gets_the_clamped_law_under_the_held_lease() {
    let mut a = leased();
    let law = *a.held().and_then(|h| h.law).expect("lease has a law").nominal();
    // Intruder close to the right end: the defender must move right.
    let x_a = [5.9, 0.3];
    let c = one(commands(a.handle(intruder(7, x_a, 0.1), Now::at(0.1))));
    let b = law.barriers(&Vec2::new(3.0, 0.0), &Vec2::from(x_a));
    assert_eq!((c.tick, c.u, c.h_l, c.h_r), (7, law.control(&b), b.h_l, b.h_r));
    assert!(c.u > 0.0 && c.u <= 8.5);
    assert_eq!(c.epoch, Some(Epoch { term: 1, seq: 1 }));
    assert!(!c.degraded);
}

#[test]
fn an_out_of_order_sample_is_ignored() {
    let mut a = leased();
    assert_eq!(commands(a.handle(intruder(5, [3.0, 5.0], 0.0), Now::at(0.0))).len(), 1);
    assert!(commands(a.handle(intruder(4, [3.0, 5.0], 0.0), Now::at(0.0))).is_empty());
}

#[test]
fn stale_data_degrades_to_the_midpoint_and_fresh_data_recovers() {
    let mut a = leased();
    a.handle(pose("d1", 1.0), Now::at(0.0));
    a.handle(intruder(1, [3.0, 5.0], 0.0), Now::at(0.0));
    assert!(commands(a.handle(AgentEvent::Tick, Now::at(0.5))).is_empty(), "still fresh");
    let c = one(commands(a.handle(AgentEvent::Tick, Now::at(1.5))));
    assert!(c.degraded && a.degraded());
    assert!(c.u > 0.0, "from x = 1 the midpoint x = 3 is to the right: u = {}", c.u);
    assert!((c.sample_age - 1.5).abs() < 1e-12);
    let c = one(commands(a.handle(intruder(2, [3.0, 5.0], 1.6), Now::at(1.6))));
    assert!(!c.degraded && !a.degraded());
}

#[test]
fn a_revoked_lease_holds_still() {
    let mut a = leased();
    let revoke = Lease { defender: id("d1"), epoch: Epoch { term: 1, seq: 2 }, grant: None };
    a.handle(AgentEvent::Lease(revoke), Now::at(0.0));
    let c = one(commands(a.handle(intruder(3, [5.9, 0.3], 0.0), Now::at(0.0))));
    assert_eq!(c.u, 0.0);
    assert_eq!(c.epoch, Some(Epoch { term: 1, seq: 2 }));
}

#[test]
fn state_reports_lease_barriers_and_ages() {
    let mut a = leased();
    a.handle(intruder(1, [3.0, 5.0], 0.0), Now::at(0.0));
    let s = a.state(4);
    assert_eq!(s.lease.map(|l| l.epoch), Some(Epoch { term: 1, seq: 1 }));
    assert!(s.h.is_some() && !s.degraded);
    assert_eq!((s.sample_age_p50, s.sample_age_max, s.dropped), (0.002, 0.002, 4));
}

#[test]
fn before_the_first_sample_the_agent_is_degraded_but_silent() {
    let mut a = leased();
    assert!(
        commands(a.handle(AgentEvent::Tick, Now::at(5.0))).is_empty(),
        "no sample yet: no tick to answer"
    );
    assert!(a.degraded());
    let c = one(commands(a.handle(intruder(0, [3.0, 5.0], 5.1), Now::at(5.1))));
    assert!(!c.degraded && !a.degraded(), "the first sample is answered normally");
}

#[test]
fn a_command_names_the_pose_it_was_computed_from() {
    let mut a = leased();
    assert_eq!(one(commands(a.handle(intruder(7, [3.0, 3.0], 0.0), Now::at(0.0)))).pose_tick, 0);
    a.handle(
        AgentEvent::Pose(Pose { defender: id("d1"), tick: 8, time: 0.008, position: [3.1, 0.0] }),
        Now::at(0.0),
    );
    let answer = one(commands(a.handle(intruder(8, [3.0, 3.0], 0.008), Now::at(0.008))));
    assert_eq!((answer.tick, answer.pose_tick), (8, 8));
}

#[test]
fn a_new_run_of_the_source_is_followed_though_its_ticks_start_again() {
    let mut a = leased();
    let sample = |tick, stamp_ns| AgentEvent::Intruder {
        sample: IntruderSample {
            tick,
            time: 0.0,
            position: [3.0, 3.0],
            velocity: None,
            stamp_ns,
            lockstep: false,
            intruder: IntruderId::first(),
        },
        age: 0.001,
    };
    assert_eq!(commands(a.handle(sample(5000, 10), Now::at(1.0))).len(), 1);
    assert!(
        commands(a.handle(sample(4999, 9), Now::at(1.0))).is_empty(),
        "reordered: older tick, older stamp"
    );
    assert_eq!(
        one(commands(a.handle(sample(0, 11), Now::at(1.0)))).tick,
        0,
        "a new run: tick 0, stamped later"
    );
}

#[test]
fn on_the_run_clock_data_goes_stale_only_as_run_time_passes() {
    let mut a = agent_on(AgeClock::Run);
    a.handle(AgentEvent::Lease(lease("d1", 1, 1)), Now::at(0.0));
    let pose_at = |tick: u64, time: f64| {
        AgentEvent::Pose(Pose { defender: id("d1"), tick, time, position: [1.0, 0.0] })
    };
    a.handle(pose_at(0, 0.0), Now::at(0.0));
    a.handle(intruder(0, [3.0, 5.0], 0.0), Now::at(0.0));
    // A lockstep world that waits ten wall-clock seconds (a reconnecting link) has not moved.
    assert!(commands(a.handle(AgentEvent::Tick, Now::at(10.0))).is_empty(), "no run time has passed");
    assert!(!a.degraded());
    // Poses go on without samples (they are lost): 1.5 s of run time later the data is stale.
    a.handle(pose_at(1500, 1.5), Now::at(0.0));
    let c = one(commands(a.handle(AgentEvent::Tick, Now::at(10.001))));
    assert!(c.degraded && a.degraded());
    assert!((c.sample_age - 1.5).abs() < 1e-12, "the age is on the run clock: {}", c.sample_age);
}

#[test]
fn by_default_the_sample_says_which_clock_its_age_is_on() {
    let mut a = agent_on(AgeClock::Source);
    a.handle(AgentEvent::Lease(lease("d1", 1, 1)), Now::at(0.0));
    a.handle(
        AgentEvent::Pose(Pose { defender: id("d1"), tick: 5, time: 0.005, position: [3.0, 0.0] }),
        Now::at(0.0),
    );
    let sample = |lockstep| IntruderSample {
        tick: 3,
        time: 0.003,
        position: [3.0, 5.0],
        velocity: None,
        stamp_ns: 0,
        lockstep,
        intruder: IntruderId::first(),
    };
    // A tracker's sample: the age measured on arrival (wall clock) stands.
    let tracked = AgentEvent::Intruder { sample: sample(false), age: 0.25 };
    assert!((one(commands(a.handle(tracked, Now::at(1.0)))).sample_age - 0.25).abs() < 1e-12);
    // A lockstep bridge's: its world waited, so the age is the run time since the sample.
    let mut a = agent_on(AgeClock::Source);
    a.handle(AgentEvent::Lease(lease("d1", 1, 1)), Now::at(0.0));
    a.handle(
        AgentEvent::Pose(Pose { defender: id("d1"), tick: 5, time: 0.005, position: [3.0, 0.0] }),
        Now::at(0.0),
    );
    let asked = AgentEvent::Intruder { sample: sample(true), age: 0.25 };
    assert!((one(commands(a.handle(asked, Now::at(1.0)))).sample_age - 0.002).abs() < 1e-12);
    assert!(
        commands(a.handle(AgentEvent::Tick, Now::at(30.0))).is_empty(),
        "and it does not go stale while the world waits"
    );
}

#[test]
fn a_command_says_which_sample_it_answers_and_the_tolerance_of_its_lease() {
    let mut a = leased();
    let sample = IntruderSample {
        tick: 42,
        time: 1.25,
        position: [3.0, 5.0],
        velocity: None,
        stamp_ns: 987_654_321,
        lockstep: false,
        intruder: IntruderId::first(),
    };
    let c = one(commands(a.handle(AgentEvent::Intruder { sample, age: 0.002 }, Now::at(1.3))));
    assert_eq!((c.tick, c.sample_time, c.sample_stamp_ns), (42, 1.25, 987_654_321));
    assert_eq!(c.tolerance, Some(Tolerance { age: 0.0, hold: 0.0057824 }), "the grant's tolerance");
    // Stale data: the degraded command still names the sample it was last computed from.
    let stale = one(commands(a.handle(AgentEvent::Tick, Now::at(3.0))));
    assert!(stale.degraded);
    assert_eq!((stale.tick, stale.sample_time), (42, 1.25));
}

#[test]
fn a_world_is_its_pose_then_its_sample() {
    let mut apart = leased();
    let mut together = leased();
    let pose = Pose { defender: id("d1"), tick: 7, time: 0.7, position: [2.5, 0.0] };
    let sample = IntruderSample {
        tick: 7,
        time: 0.7,
        position: [4.0, 3.0],
        velocity: None,
        stamp_ns: 0,
        lockstep: true,
        intruder: IntruderId::first(),
    };
    apart.handle(AgentEvent::Pose(pose.clone()), Now::at(1.0));
    let one_by_one = apart.handle(AgentEvent::Intruder { sample: sample.clone(), age: 0.0 }, Now::at(1.0));
    let at_once = together
        .handle(AgentEvent::World { pose: Some(pose), samples: vec![sample], age: 0.0 }, Now::at(1.0));
    assert_eq!(at_once, one_by_one);
    assert_eq!(one(commands(at_once)).pose_tick, 7);
}

fn of(intruder: &str, sample: IntruderSample) -> IntruderSample {
    IntruderSample { intruder: IntruderId::new(intruder).expect("a valid id"), ..sample }
}

/// Lease `(1, seq)` of [`lease`], for the layer that follows `intruder`.
fn following(intruder: &str, seq: u64) -> Lease {
    let mut lease = lease("d1", 1, seq);
    if let Some(grant) = lease.grant.as_mut() {
        grant.intruder = IntruderId::new(intruder).expect("a valid id");
    }
    lease
}

#[test]
fn of_a_world_of_several_intruders_the_agent_answers_its_leases_intruder() {
    let mut a = leased();
    a.handle(AgentEvent::Lease(following("i2", 2)), Now::at(0.0));
    assert_eq!(a.follows().as_str(), "i2");
    let mut alone = a.clone();
    let near = of("i1", sample(7, [3.2, 0.3], 1.0));
    let far = of("i2", sample(7, [-20.0, 9.0], 1.0));
    let world = AgentEvent::World { pose: None, samples: vec![near, far.clone()], age: 0.0 };
    let answered = one(commands(a.handle(world, Now::at(1.0))));
    let expected = one(commands(alone.handle(AgentEvent::Intruder { sample: far, age: 0.0 }, Now::at(1.0))));
    assert_eq!(answered, expected, "the command is i2's, as if i1 were not there");
    assert_eq!(a.counters().samples_of_other_intruders, 0, "a world's other samples are no stray tracks");
}

#[test]
fn a_lease_for_another_intruder_forgets_the_old_ones_sample_until_the_new_ones_arrives() {
    let mut a = leased();
    one(commands(a.handle(intruder(1, [3.0, 5.0], 1.0), Now::at(1.0))));
    a.handle(AgentEvent::Lease(following("i2", 2)), Now::at(0.0));
    assert!(commands(a.handle(AgentEvent::Tick, Now::at(1.1))).is_empty(), "nothing of i2 to answer yet");
    assert!(a.degraded(), "it holds its neutral point meanwhile");
    assert!(
        commands(a.handle(intruder(2, [3.0, 5.0], 1.2), Now::at(1.2))).is_empty(),
        "i1 is not followed any more"
    );
    assert_eq!(a.counters().samples_of_other_intruders, 1);
    let sample = of("i2", sample(3, [3.0, 5.0], 1.3));
    let c = one(commands(a.handle(AgentEvent::Intruder { sample, age: 0.002 }, Now::at(1.3))));
    assert!(!c.degraded && c.tick == 3);
}
