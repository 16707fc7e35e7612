//! JSON for outside programs, against the real fleet: the Python tracker-and-driver world of
//! `examples/python/world.py` (only `eclipse-zenoh`) moves the intruder and the robots for nine
//! agents that command in JSON and judges the crossings itself; a lockstep sim bridge executes
//! the same agents' JSON commands exactly as frames; bad JSON on the intruder's key is
//! dropped and counted while the agent keeps answering good JSON; and a tracker that publishes
//! two tracks on the intruder's key has the agents answer the first intruder's samples only.

mod kit;

use std::time::Duration;

use kit::client::close;
use kit::*;
use protocol::codec::json::{intruder_json, pose_json};
use protocol::messages::{Command, IntruderSample, Pose};
use protocol::{decode_payload, keys, DefenderId, Encoding, IntruderId, Received, Site};
use zenoh::bytes::Encoding as ZenohEncoding;

#[test]
fn a_python_world_is_defended_by_nine_agents_commanding_in_json() {
    require_python_zenoh();
    let paper = paper();
    let fleet = Fleet::start(RouterKind::Perimeter, &paper, &json_commands());
    wait_all_leased(fleet.endpoint(), 9, Duration::from_secs(60));
    let figures = python_world(fleet.endpoint(), &paper, 10.0, &[]);
    println!("world.py figures: {figures}");

    for id in paper_ids() {
        let commands = figures["commands"][&id].as_u64().unwrap_or(0);
        assert!(commands > 0, "no JSON command from {id}: {figures}");
    }
    assert_eq!(figures["ignored_commands"], 0, "every command was valid JSON for its own key: {figures}");
    assert!(figures["crossings"].as_u64().unwrap_or(0) > 0, "the intruder crossed the perimeter: {figures}");
    assert_eq!(figures["missed"], 0, "every crossing intercepted in real time over Python: {figures}");
}

/// The sim bridge reads JSON commands as it reads frames: a short lockstep run of agents that
/// command in JSON gives the offline simulator's report.
#[test]
fn a_lockstep_bridge_executes_json_commands_as_the_offline_simulator() {
    let fleet = Fleet::start(RouterKind::Perimeter, &paper(), &json_commands());
    wait_all_leased(fleet.endpoint(), 9, Duration::from_secs(60));
    assert_short_lockstep_run_matches_offline(fleet.endpoint(), &paper());
}

/// Payloads sent as `application/json` on the intruder's key that must all be refused.
fn bad_json() -> Vec<&'static str> {
    vec![
        "",
        "not json",
        r#"{"time": 1.0, "position": [0.0, 0.0]"#,
        r#"{"time": 1.0}"#,
        r#"{"time": 1.0, "position": [0.0, 0.0], "speed": 3.0}"#,
        r#"{"time": "1.0", "position": [0.0, 0.0]}"#,
        r#"{"time": 1.0, "position": [0.0]}"#,
        r#"{"time": NaN, "position": [0.0, 0.0]}"#,
        r#"{"time": 1e400, "position": [0.0, 0.0]}"#,
        r#"[1.0, [0.0, 0.0]]"#,
        r#"{"time": 1.0, "time": 2.0, "position": [0.0, 0.0]}"#,
        r#"{"time": 1.0, "position": [0.0, 0.0]} trailing"#,
    ]
}

/// Publishes a good JSON sample at `time` and `d1`'s JSON pose until d1 answers that sample
/// with a JSON command; that command.
async fn json_command_answering(
    session: &zenoh::Session,
    site: &Site,
    d1: &DefenderId,
    time: f64,
) -> Command {
    let commands =
        step("the subscription to d1's commands", session.declare_subscriber(keys::agent_command(site, d1)))
            .await;
    let sample = tracker_sample(IntruderId::first(), time, [-4.0, 6.0]);
    let pose = Pose { defender: d1.clone(), tick: 0, time, position: [-4.5, 2.5981] };
    let what = format!("a JSON command of d1 answering the sample at {time}");
    within(&what, Duration::from_secs(30), async {
        loop {
            let json = ZenohEncoding::APPLICATION_JSON;
            let put = session.put(keys::pose(site, d1), pose_json(&pose).into_bytes()).encoding(json.clone());
            step("d1's pose", put).await;
            let put = session.put(keys::intruder(site), intruder_json(&sample).into_bytes()).encoding(json);
            step("the intruder's sample", put).await;
            while let Ok(Some(got)) =
                tokio::time::timeout(Duration::from_millis(100), commands.recv_async()).await.map(Result::ok)
            {
                let command = json_command(&got);
                if command.sample_time == time {
                    return command;
                }
            }
        }
    })
    .await
}

/// What a tracker sends of `intruder` at `time`: no tick, stamp or velocity (the JSON form's
/// receiver fills in the first two).
fn tracker_sample(intruder: IntruderId, time: f64, position: [f64; 2]) -> IntruderSample {
    IntruderSample { tick: 0, time, position, velocity: None, stamp_ns: 0, lockstep: false, intruder }
}

/// An agent's command as it arrived: JSON, decoded.
fn json_command(got: &zenoh::sample::Sample) -> Command {
    assert_eq!(got.encoding().to_string(), "application/json", "the agent commands in JSON");
    let received = Received { key: got.key_expr().as_str(), at_ns: 0 };
    decode_payload(&got.payload().to_bytes(), Encoding::Json, &received)
        .expect("the agent's JSON command decodes")
}

/// The paper's fleet commanding in JSON, every defender leased, with a runtime for the test's
/// own client, the default site and d1.
fn json_fleet() -> (Fleet, tokio::runtime::Runtime, Site, DefenderId) {
    let fleet = Fleet::start(RouterKind::Perimeter, &paper(), &json_commands());
    wait_all_leased(fleet.endpoint(), 9, Duration::from_secs(60));
    (fleet, runtime(), default_site(), defender_id("d1"))
}

#[test]
fn bad_json_on_the_intruder_key_is_dropped_counted_and_the_agent_keeps_working() {
    let (fleet, runtime, site, d1) = json_fleet();
    runtime.block_on(async {
        let session = open_client(fleet.endpoint()).await;
        let before = agent_state(&session, &site, &d1).await;
        for payload in bad_json() {
            let put = session.put(keys::intruder(&site), payload).encoding(ZenohEncoding::APPLICATION_JSON);
            step(&format!("the put of {payload:?}"), put).await;
        }
        // Good JSON, but of an encoding nobody reads, and JSON for a type that has no JSON form.
        let good = r#"{"time": 1.0, "position": [0.0, 0.0]}"#;
        let put = session.put(keys::intruder(&site), good).encoding(ZenohEncoding::TEXT_PLAIN);
        step("the put of a text/plain sample", put).await;
        let put = session.put(keys::lease(&site, &d1), "{}").encoding(ZenohEncoding::APPLICATION_JSON);
        step("the put of a JSON lease", put).await;
        let refused = bad_json().len() as u64 + 2;

        let command = json_command_answering(&session, &site, &d1, 1234.5).await;
        assert_eq!(command.defender, d1);
        assert!(command.epoch.is_some(), "d1 answers under its lease: {command:?}");
        let after = agent_state(&session, &site, &d1).await;
        assert_eq!(after.lease, before.lease, "d1's lease changed");
        assert!(
            after.dropped >= before.dropped + refused,
            "d1 counted {} drops, {} before and {refused} refused payloads sent",
            after.dropped,
            before.dropped
        );
        close(session).await;
    });
    let status = status(fleet.endpoint()).expect("the coordinator still answers");
    let intruder_payloads = bad_json().len() as u64 + 1;
    assert!(
        status["dropped"].as_u64().unwrap_or(0) >= intruder_payloads,
        "the coordinator (an intruder subscriber too) counted the bad payloads: {status}"
    );
}

/// A tracker following two intruders publishes both tracks on the intruder key, `i2`'s named,
/// `i1`'s without an id (the form of a single-intruder tracker). The agent answers every
/// sample of `i1` and none of `i2`: no command is computed from the second track.
#[test]
fn of_two_tracks_on_the_intruder_key_the_agents_answer_the_first_only() {
    let (fleet, runtime, site, d1) = json_fleet();
    runtime.block_on(async {
        let session = open_client(fleet.endpoint()).await;
        let subscribe = session.declare_subscriber(keys::agent_command(&site, &d1));
        let commands = step("the subscription to d1's commands", subscribe).await;
        // i2's samples carry times from 1000 s on, i1's from 0: a command names the time of the
        // sample it answers.
        let second = |time| {
            intruder_json(&tracker_sample(IntruderId::new("i2").unwrap(), time, [-4.5, 3.0])).into_bytes()
        };
        let mut answered_first = 0;
        for k in 0..20 {
            let time = 1.0 + k as f64 * 0.01;
            let json = ZenohEncoding::APPLICATION_JSON;
            let put = session.put(keys::intruder(&site), second(1000.0 + time)).encoding(json.clone());
            step("the second track's sample", put).await;
            let command = json_command_answering(&session, &site, &d1, time).await;
            answered_first += usize::from(command.sample_time == time);
            while let Ok(Some(got)) =
                tokio::time::timeout(Duration::from_millis(20), commands.recv_async()).await.map(Result::ok)
            {
                let command = json_command(&got);
                assert!(command.sample_time < 1000.0, "d1 answered the second track's sample: {command:?}");
            }
        }
        assert_eq!(answered_first, 20, "d1 answers every sample of the first track");
        close(session).await;
    });
}
