use super::*;
use protocol::messages::{
    AlarmReason, Alarms, Epoch, IntruderSample, PlannedStretch, Pose, StretchMsg, World,
};
use protocol::{DefenderId, IntruderId};

fn id(name: &str) -> DefenderId {
    DefenderId::new(name).expect("valid id")
}

/// The 4 x 4 square: d1 on the bottom side, the other three sides uncovered.
fn square_plan() -> Msg {
    let corners = [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]];
    let uncovered = (1..4)
        .map(|k| StretchMsg { side: k as u32, from: corners[k], to: corners[(k + 1) % 4], since: None })
        .collect();
    let assignments =
        vec![PlannedStretch { defender: id("d1"), side: 0, from: corners[0], to: corners[1], layer: 0 }];
    Msg::Plan(PlanAnnouncement {
        epoch: Epoch { term: 1, seq: 1 },
        assignments,
        uncovered,
        layers: Vec::new(),
    })
}

fn world(x: f64) -> Msg {
    let sample = IntruderSample {
        tick: 0,
        time: 0.0,
        position: [2.0, -3.0],
        velocity: None,
        stamp_ns: 0,
        lockstep: true,
        intruder: IntruderId::first(),
    };
    Msg::World(World {
        sample,
        poses: vec![Pose { defender: id("d1"), tick: 0, time: 0.0, position: [x, 0.0] }],
        others: Vec::new(),
    })
}

#[test]
fn the_scene_draws_the_perimeter_the_stretches_the_guards_and_the_intruder() {
    let mut scene = Scene::default();
    scene.feed(&square_plan(), 0);
    scene.feed(
        &Msg::Announce(protocol::messages::Announce {
            defender: id("d1"),
            max_speed: 8.5,
            guard: 0.5,
            leaving: false,
            max_accel: None,
            position_error: 0.0,
        }),
        0,
    );
    scene.feed(&world(2.0), 0);
    let update = scene.update_due(1_500_000_000).expect("a first update is due");
    let entity = &update["entities"][0];
    assert_eq!(entity["frame_id"], "perimeter");
    assert_eq!(entity["timestamp"], json!({ "sec": 1, "nsec": 500_000_000 }));
    let lines = entity["lines"].as_array().unwrap();
    let perimeter = lines.iter().find(|l| l["type"] == 1).expect("the perimeter is a loop");
    assert_eq!(perimeter["points"].as_array().unwrap().len(), 4);
    assert_eq!(perimeter["points"][2], json!({ "x": 4.0, "y": 4.0, "z": 0.0 }));
    let bar = json!([{ "x": 1.5, "y": 0.0, "z": 0.0 }, { "x": 2.5, "y": 0.0, "z": 0.0 }]);
    assert!(lines.iter().any(|l| l["points"] == bar), "the guard span x_D ± s: {lines:?}");
    assert_eq!(lines.len(), 1 + 3 + 1 + 1, "perimeter, 3 uncovered, d1's stretch, d1's guard");
    let spheres = entity["spheres"].as_array().unwrap();
    assert!(spheres.iter().any(|s| s["pose"]["position"] == json!({ "x": 2.0, "y": -3.0, "z": 0.0 })));
    assert_eq!(entity["texts"][0]["text"], "d1");
}

#[test]
fn updates_come_at_most_every_50_ms_and_only_after_a_change() {
    let mut scene = Scene::default();
    scene.feed(&world(1.0), 0);
    assert!(scene.update_due(1_000).is_some());
    assert!(scene.update_due(2_000).is_none(), "nothing changed");
    scene.feed(&world(1.1), 10_000_000);
    assert!(scene.update_due(10_000_000).is_none(), "too soon");
    assert!(scene.update_due(1_000 + SCENE_EVERY_NS).is_some());
    let clock = Msg::Clock(protocol::messages::SimClock { tick: 1, time: 0.001, done: false });
    scene.feed(&clock, 3 * SCENE_EVERY_NS);
    assert!(scene.update_due(3 * SCENE_EVERY_NS).is_none(), "the clock changes nothing drawn");
}

#[test]
fn each_change_of_the_alarms_is_one_log() {
    let alarm = Alarm {
        side: 3,
        from: [0.0, 4.0],
        to: [0.0, 0.0],
        since: Some(1.25),
        reason: AlarmReason::Unguarded,
        defender: None,
        intruder: None,
    };
    let alarms = |list: Vec<Alarm>| Msg::Alarms(Alarms { epoch: Epoch::default(), alarms: list });
    let mut scene = Scene::default();
    let raised = scene.feed(&alarms(vec![alarm.clone()]), 7).expect("a new alarm is logged");
    assert_eq!(raised["level"], 3);
    assert_eq!(
        raised["message"],
        "1 alarm(s): unguarded side 3 from (0.000, 4.000) to (0.000, 0.000) since 1.250 s"
    );
    assert!(scene.feed(&alarms(vec![alarm]), 8).is_none(), "the same alarms again are no change");
    let cleared = scene.feed(&alarms(vec![]), 9).expect("clearing is logged");
    assert_eq!(cleared["level"], 2);
}
