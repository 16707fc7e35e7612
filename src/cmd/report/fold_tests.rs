use super::*;
use crate::cmd::recording::{schema_name, Origin, POSTCARD};
use protocol::messages::{Command, Epoch, IntruderSample, Lease, LeaseAck, Pose, SimClock};
use protocol::{encode, IntruderId, Message};
use world::motion::IntruderMotion;
use world::simulation::Simulation;

const STEPS: u64 = 1500;
const DT: f64 = 1e-3;

fn id(name: &str) -> DefenderId {
    DefenderId::new(name).expect("valid id")
}

/// Recorded frames, one millisecond of log time apart.
#[derive(Default)]
struct Tape {
    entries: Vec<Entry>,
}

impl Tape {
    fn put<M: Message>(&mut self, topic: &str, msg: &M) {
        let log_time = 1_000_000 * self.entries.len() as u64;
        let data = encode(msg);
        let schema = schema_name(M::KIND);
        let (topic, encoding) = (topic.to_string(), POSTCARD.to_string());
        self.entries.push(Entry { topic, schema, encoding, origin: Origin::Put, log_time, data });
    }
}

/// The paper scenario run offline for [`STEPS`] steps, recorded as a lockstep bridge, the
/// coordinator and the agents publish it: the plan, the leases and their acknowledgements,
/// then each tick's world followed by every defender's command, and the clock at the end.
fn recorded_paper_run() -> (Simulation, Tape) {
    let scenario = planner::Scenario::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.toml"),
    )
    .expect("paper.toml loads");
    let plan = planner::plan::plan(&scenario).expect("the paper scenario plans");
    let motion = scenario.motion.clone().expect("the paper scenario has a motion");
    let intruder = IntruderMotion::new(&motion).expect("a valid motion");
    let mut sim = Simulation::new(&scenario.polygon, &plan, intruder, DT).expect("a valid run");
    let mut tape = Tape::default();
    let epoch = Epoch { term: 1, seq: 1 };
    tape.put(
        "plan",
        &coordinator::announcement(epoch, &plan, &coordinator::layers::Layers::new(1, Vec::new())),
    );
    for a in &plan.assignments {
        let lease = Lease {
            defender: id(&a.defender),
            epoch,
            grant: Some(coordinator::grant_of(a, IntruderId::first())),
        };
        tape.put("lease", &lease);
        tape.put("ack", &LeaseAck { defender: id(&a.defender), epoch, accepted: true, reason: None });
    }
    for _ in 0..STEPS {
        let u = sim.law_controls();
        let (tick, time) = (sim.tick(), sim.time());
        let position = sim.intruder().position().into();
        let sample = IntruderSample {
            tick,
            time,
            position,
            velocity: None,
            stamp_ns: 0,
            lockstep: true,
            intruder: IntruderId::first(),
        };
        let poses = sim
            .defenders()
            .iter()
            .map(|d| Pose { defender: id(&d.id), tick, time, position: d.position.into() })
            .collect();
        tape.put("sim/world", &World { sample, poses, others: Vec::new() });
        for (d, &u) in sim.defenders().iter().zip(&u) {
            tape.put("command", &command(&d.id, tick, u));
        }
        sim.advance(&u).expect("the law's controls are finite");
    }
    tape.put("sim/clock", &SimClock { tick: STEPS, time: STEPS as f64 * DT, done: true });
    (sim, tape)
}

fn command(defender: &str, tick: u64, u: f64) -> Command {
    Command {
        defender: id(defender),
        tick,
        pose_tick: tick,
        u,
        h_l: 0.0,
        h_r: 0.0,
        epoch: None,
        degraded: false,
        sample_age: 0.0,
        sample_time: 0.0,
        sample_stamp_ns: 0,
        tolerance: None,
        alarms: Vec::new(),
    }
}

#[test]
fn a_recorded_lockstep_run_is_judged_as_the_simulator_judged_it() {
    let (sim, tape) = recorded_paper_run();
    let expected = sim.report(STEPS as f64 * DT);
    let folded = fold(&tape.entries).expect("the recording folds");
    let report = &folded.judged.report;
    assert!(folded.lockstep && folded.first_tick == 0 && folded.missing_commands == 0);
    assert_eq!(folded.judged.unjudged_steps, 1, "the last step's motion is not recorded");
    assert!(expected.crossings > 0);
    assert_eq!(report.crossing_events, expected.crossing_events);
    assert_eq!((report.dt, report.steps, report.duration), (expected.dt, expected.steps, expected.duration));
    assert_eq!(
        (report.crossings, report.intercepted, report.missed),
        (expected.crossings, expected.intercepted, expected.missed)
    );
    assert_eq!(report.initially_safe, expected.initially_safe);
    for (r, e) in report.defenders.iter().zip(&expected.defenders) {
        assert_eq!(
            (&r.defender, r.max_u_ratio, r.interceptions),
            (&e.defender, e.max_u_ratio, e.interceptions)
        );
        assert!(r.min_h >= e.min_h && r.min_h - e.min_h < 1e-2, "{}: {} vs {}", r.defender, r.min_h, e.min_h);
    }
}

#[test]
fn a_recording_cut_short_is_judged_up_to_its_last_world() {
    let (sim, tape) = recorded_paper_run();
    let whole = sim.report(STEPS as f64 * DT);
    assert!(whole.crossing_events.len() >= 2, "the run crosses more than once");
    // A cut just after each world of a stride: what a truncated file reads (its whole chunks)
    // is a prefix of what was recorded, ending anywhere.
    let worlds: Vec<usize> =
        tape.entries.iter().enumerate().filter(|(_, e)| e.topic == "sim/world").map(|(i, _)| i).collect();
    for &at in worlds.iter().skip(2).step_by(97) {
        let folded = fold(&tape.entries[..=at]).expect("a cut recording folds");
        let Ok(Msg::World(last)) = decode_any(&tape.entries[at].data) else { panic!("a world frame") };
        assert_eq!(folded.last_world_time, last.sample.time);
        let report = &folded.judged.report;
        assert_eq!(folded.judged.unjudged_steps, 1, "the cut's last step is not judged");
        // The crossings of the steps the cut holds whole, as the whole run judged them.
        let before: Vec<_> =
            whole.crossing_events.iter().filter(|c| c.time <= last.sample.time).cloned().collect();
        assert_eq!(report.crossing_events, before, "cut after the world at {}", last.sample.time);
        assert_eq!(report.defenders.len(), whole.defenders.len());
        for d in &report.defenders {
            let covered = before.iter().filter(|c| c.defender.as_deref() == Some(d.defender.as_str()));
            assert_eq!(d.interceptions, covered.count(), "{}", d.defender);
        }
    }
}

#[test]
fn a_recording_of_several_intruders_is_refused_rather_than_judged_for_the_first() {
    let (_, mut tape) = recorded_paper_run();
    let at = tape.entries.iter().position(|e| e.topic == "sim/world").expect("a world");
    let Ok(Msg::World(mut world)) = decode_any(&tape.entries[at].data) else { panic!("a world frame") };
    world.others.push(IntruderSample {
        intruder: IntruderId::new("i2").expect("a valid id"),
        ..world.sample.clone()
    });
    tape.entries[at].data = encode(&world);
    assert_eq!(fold(&tape.entries).map(|_| ()), Err(FoldError::SeveralIntruders(2)));
}

#[test]
fn a_recording_without_a_world_or_a_plan_is_refused() {
    let (_, tape) = recorded_paper_run();
    let no_world: Vec<Entry> = tape.entries.iter().filter(|e| e.topic != "sim/world").cloned().collect();
    assert_eq!(fold(&no_world), Err(FoldError::NoWorld));
    let no_plan: Vec<Entry> = tape.entries.iter().filter(|e| e.topic != "plan").cloned().collect();
    assert_eq!(fold(&no_plan), Err(FoldError::NoPlan));
    let mut garbage = tape.entries.clone();
    garbage[0].data = vec![1, 2];
    assert_eq!(fold(&garbage).map(|_| ()), Err(FoldError::NoPlan), "an undecodable plan is no plan");
}

#[test]
fn a_late_report_makes_the_misses_on_its_stretch_expected_and_an_episode() {
    let lateness = |time: f64, late: bool, since: f64| Lateness {
        defender: id("d1"),
        time,
        late,
        since,
        age: Some(0.002),
        held: Some(0.001),
        tolerance: protocol::messages::Tolerance { age: 0.0, hold: 0.005 },
    };
    let mut frames =
        vec![(0, Msg::Lateness(lateness(0.1, true, 0.1))), (1, Msg::Lateness(lateness(0.6, false, 0.55)))];
    frames.push((2, Msg::Lateness(lateness(0.05, false, 0.0))));
    let late = Late::of(&frames);
    assert!(!late.at("d1", 0.05) && late.at("d1", 0.1) && late.at("d1", 0.59) && !late.at("d1", 0.6));
    assert!(!late.at("d2", 0.3));
    let episodes = late.episodes(&protocol::site::SiteState::default());
    assert_eq!(episodes.len(), 1);
    assert_eq!((episodes[0].from, episodes[0].to, episodes[0].worst_age), (0.1, Some(0.55), Some(0.002)));
}
