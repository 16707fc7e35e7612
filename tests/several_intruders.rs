//! Several intruders through the distributed runtime (docs/multi-intruder.md), as separate OS
//! processes: a router, the coordinator, one agent per defender and the sim bridge.
//!
//! - Two layers against two intruders: the lockstep run gives exactly the offline report, with
//!   nothing missed.
//! - Two layers over the bridge's delaying links: `simulate` with the same flags.
//! - One layer against two intruders: the second is outnumbered, and every miss it makes is
//!   one the coordinator announced for it beforehand.
//! - A partial layer: the second intruder is intercepted on its stretches, and every miss
//!   elsewhere was announced (`unguarded` for that intruder).
//! - A coordinated attack on both ends of one stretch gets through one layer, announced, and
//!   not through two.
//! - Tracks that appear and vanish at runtime: a track with no layer is alarmed as
//!   outnumbered; when the first track vanishes its layer switches to the new one, and the
//!   agents answer the new track's samples.

mod kit;

use std::sync::{Arc, Mutex};
use std::time::Duration;

use kit::client::{self, close};
use kit::lockstep::{self, assert_same_report};
use kit::*;
use protocol::messages::{Command, IntruderSample, Pose};
use protocol::{decode, encode, keys, IntruderId, Site};
use serde_json::Value;

const FLAGS: [&str; 4] = ["--dt", "0.001", "--duration", "10"];

/// The per-intruder lines of a report: `(id, crossings, missed)`.
fn per_intruder(report: &Value) -> Vec<(String, u64, u64)> {
    let lines = report["intruders"].as_array().cloned().unwrap_or_default();
    lines
        .iter()
        .map(|i| {
            let n = |f: &str| i[f].as_u64().unwrap_or(u64::MAX);
            (i["id"].as_str().unwrap_or_default().to_string(), n("crossings"), n("missed"))
        })
        .collect()
}

#[test]
fn two_layers_guard_two_intruders_through_the_runtime_exactly_as_offline() {
    let doubled = scenario("paper-two-intruders.toml");
    let offline = offline_report(&doubled, &FLAGS);
    let lines = per_intruder(&offline);
    assert_eq!(lines.len(), 2, "{offline}");
    assert!(lines.iter().all(|(_, crossings, missed)| *crossings > 0 && *missed == 0), "{lines:?}");
    let mut flags = FLAGS.to_vec();
    flags.push("--lockstep");
    let distributed = lockstep::distributed_report(RouterKind::Zenohd, &doubled, &flags);
    assert_same_report(&distributed, &offline);
    assert_eq!(distributed["intruders"], offline["intruders"]);
    assert_eq!(distributed["missed"], 0);
}

#[test]
fn one_layer_against_two_intruders_announces_every_miss_of_the_outnumbered_one() {
    let dir = TempDir::new("outnumbered");
    let extra = "\n[[intruder.extra]]\nid = \"i2\"\n\n[intruder.extra.motion]\nkind = \"lissajous\"\n\
                 amplitude = [5.0, 5.0]\nfrequency = [5.0, 6.0]\ncenter = [0.0, 2.7713]\ntheta0 = 3.9\nspeed = 10.0\n";
    let text = scenario_edited("paper.toml", &[("\n[perimeter]", &format!("{extra}\n[perimeter]"))]);
    let once = dir.write("paper-and-i2.toml", &text);
    let offline = offline_report(&once, &FLAGS);
    let lines = per_intruder(&offline);
    assert!(lines[0].2 == 0 && lines[1].2 > 0, "offline, i1 is guarded and i2 gets through: {lines:?}");
    let mut flags = FLAGS.to_vec();
    flags.push("--lockstep");
    let distributed = lockstep::distributed_report(RouterKind::Perimeter, &once, &flags);
    println!(
        "distributed: {:?}, {} of {} missed unexpected",
        per_intruder(&distributed),
        distributed["missed_unexpected"],
        distributed["missed"]
    );
    lockstep::assert_same_outcome("one layer, two intruders", &distributed, &offline);
    assert_eq!(distributed["intruders"], offline["intruders"]);
    assert_eq!(distributed["missed_unexpected"], 0, "every miss of i2 was under its outnumbered alarm");
    let misses = distributed["crossing_events"].as_array().cloned().unwrap_or_default();
    assert!(misses.iter().filter(|c| c["defender"].is_null()).all(|c| c["intruder"] == "i2"));
}

/// The coordinated attack of `scenarios/pincer-*.toml` (both ends of robot 1's stretch at
/// once, 0.6 s in), through the runtime: the lockstep runs give the offline reports; one layer
/// lets the second intruder through, under the outnumbered alarm the coordinator raised for it;
/// two layers intercept both.
/// `(layer, intercepted)` of each crossing of `intruder`.
fn crossings_of(report: &Value, intruder: &str) -> Vec<(Value, bool)> {
    let events = report["crossing_events"].as_array().cloned().unwrap_or_default();
    events
        .iter()
        .filter(|c| c["intruder"] == intruder)
        .map(|c| (c["layer"].clone(), !c["defender"].is_null()))
        .collect()
}

#[test]
fn a_partial_layer_intercepts_the_second_intruder_on_its_stretches_and_announces_the_rest() {
    let partial = scenario("paper-partial-layer.toml");
    let offline = offline_report(&partial, &FLAGS);
    let second = crossings_of(&offline, "i2");
    let on_partial = second.iter().filter(|(layer, _)| *layer == 1).count();
    assert!(on_partial > 0, "some of i2's crossings are on the partial layer's stretches: {second:?}");
    assert!(second.iter().filter(|(layer, _)| *layer == 1).all(|(_, hit)| *hit), "each of them intercepted");
    assert!(second.iter().any(|(_, hit)| !hit), "and i2 gets through elsewhere: {second:?}");
    assert_eq!(offline["missed_unexpected"], 0);
    let mut flags = FLAGS.to_vec();
    flags.push("--lockstep");
    let distributed = lockstep::distributed_report(RouterKind::Zenohd, &partial, &flags);
    println!("distributed: {:?}, i2 on the partial layer {on_partial} times", per_intruder(&distributed));
    lockstep::assert_same_outcome("a partial layer", &distributed, &offline);
    assert_eq!(distributed["intruders"], offline["intruders"]);
    assert_eq!(crossings_of(&distributed, "i2"), second, "the same crossings, judged alike");
    assert_eq!(distributed["missed_unexpected"], 0, "every miss of i2 was under its unguarded alarm");
}

#[test]
fn a_pincer_through_the_runtime_gets_through_one_layer_under_its_alarm_and_not_two() {
    let flags = ["--dt", "0.001", "--duration", "1", "--lockstep"];
    for (file, i2_missed) in [("pincer-one-layer.toml", 1), ("pincer-two-layers.toml", 0)] {
        let path = scenario(file);
        let offline = offline_report(&path, &flags[..4]);
        let distributed = lockstep::distributed_report(RouterKind::Zenohd, &path, &flags);
        lockstep::assert_same_outcome(file, &distributed, &offline);
        assert_eq!(distributed["intruders"], offline["intruders"], "{file}");
        let lines = per_intruder(&distributed);
        assert_eq!(lines, [("i1".to_string(), 1, 0), ("i2".to_string(), 1, i2_missed)], "{file}");
        assert_eq!(distributed["missed_unexpected"], 0, "{file}: the miss was announced");
    }
}

/// Two layers against two intruders over the bridge's emulated links: 20 ms of sample latency
/// at a 50 ms control period, the paper's law. The lockstep run is `simulate` with the same
/// flags; both intruders get through, and every miss was on a stretch the bridge measured
/// late, so none is unannounced.
#[test]
fn two_layers_over_delaying_links_are_simulate_with_the_same_flags() {
    let doubled = scenario("paper-two-intruders.toml");
    let flags = [&FLAGS[..], &["--control-period", "50ms", "--latency", "20ms"]].concat();
    let offline = offline_report(&doubled, &flags);
    let distributed = lockstep::distributed_report(
        RouterKind::Perimeter,
        &doubled,
        &[&flags[..], &["--lockstep"]].concat(),
    );
    assert_same_report(&distributed, &offline);
    assert_eq!(distributed["intruders"], offline["intruders"]);
    let lines = per_intruder(&distributed);
    println!("20 ms late at 50 ms, two layers: {lines:?}");
    assert!(lines.iter().all(|(_, _, missed)| *missed > 0), "{lines:?}");
    assert_eq!(distributed["missed_unexpected"], 0, "every miss was under a late alarm");
}

/// `perimeter demo` starts every process of a two-layer scenario itself and reports what
/// `simulate` does.
#[test]
fn the_demo_runs_two_layers_against_the_pincer() {
    let out = TempDir::new("demo-pincer");
    let path = scenario("pincer-two-layers.toml");
    let flags = ["--dt", "0.001", "--duration", "1"];
    let mut a = args(&["demo", &path.to_string_lossy(), "--out", &out.path().to_string_lossy(), "--json"]);
    a.extend(args(&flags));
    let demo = run(&a, Duration::from_secs(120)).json("the demo");
    let offline = offline_report(&path, &flags);
    lockstep::assert_same_outcome("demo vs offline", &demo, &offline);
    assert_eq!(per_intruder(&demo), [("i1".to_string(), 1, 0), ("i2".to_string(), 1, 0)]);
    assert!(out.join("perimeter.svg").exists(), "the demo draws the run");
}

/// Which tracks the test's tracker publishes, and where.
type Tracks = Arc<Mutex<Vec<(IntruderId, [f64; 2])>>>;

/// Publishes every track of `tracks` on the intruder key every 20 ms, with times from `t0` on,
/// until the session closes.
async fn tracker(session: zenoh::Session, site: Site, tracks: Tracks) {
    for k in 0u64.. {
        let now: Vec<(IntruderId, [f64; 2])> = tracks.lock().map(|t| t.clone()).unwrap_or_default();
        for (intruder, position) in now {
            let sample = IntruderSample {
                tick: 0,
                time: k as f64 * 0.02,
                position,
                velocity: None,
                stamp_ns: 0,
                lockstep: false,
                intruder,
            };
            // An error: the test closed the session, the tracker's end.
            if within("the tracker's put", client::STEP, session.put(keys::intruder(&site), encode(&sample)))
                .await
                .is_err()
            {
                return;
            }
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

fn alarm_reasons(status: &Value, intruder: &str) -> Vec<String> {
    alarms(status)
        .iter()
        .filter(|a| a["intruder"] == intruder)
        .map(|a| a["reason"].as_str().unwrap_or_default().to_string())
        .collect()
}

#[test]
fn a_track_without_a_layer_is_outnumbered_until_a_vanished_track_frees_one() {
    let fleet = Fleet::start(RouterKind::Perimeter, &scenario("paper.toml"), &[]);
    let before = wait_all_leased(fleet.endpoint(), 9, Duration::from_secs(60));
    let runtime = runtime();
    let site = default_site();
    let (i1, t7) = (IntruderId::first(), IntruderId::new("t7").unwrap());
    let tracks: Tracks = Arc::new(Mutex::new(vec![(i1, [0.0, 20.0]), (t7.clone(), [0.0, 25.0])]));
    let session = runtime.block_on(open_client(fleet.endpoint()));
    runtime.spawn(tracker(session.clone(), site.clone(), tracks.clone()));

    let outnumbered = wait_status(
        "t7 alarmed as outnumbered on all five sides",
        secs(20),
        ms(100),
        || status(fleet.endpoint()),
        |s| alarm_reasons(s, "t7") == vec!["outnumbered"; 5],
    );
    assert!(unguarded_alarms(&outnumbered).is_empty(), "the fleet still guards i1: {outnumbered}");

    // i1's track stops: its layer is free, every defender is safe against t7 far away, and the
    // layer switches to it under a new epoch.
    tracks.lock().unwrap().retain(|(id, _)| *id == t7);
    let switched = wait_status(
        "the layer switched to t7, every lease accepted",
        secs(20),
        ms(100),
        || status(fleet.endpoint()),
        // (The agents' own `stale_sample` stands: the test's tracker stamps samples on the wall
        // clock, and no sample is as fresh as the paper's law needs.)
        |s| {
            coordinator_alarms(s).is_empty()
                && s["seq"].as_u64() > before["seq"].as_u64()
                && s["pending"].as_array().is_some_and(Vec::is_empty)
        },
    );
    let seq = switched["seq"].as_u64().expect("a seq");
    let leases = epochs(&switched);
    assert!(
        leases.len() == 9 && leases.iter().all(|(_, _, s)| *s == seq),
        "every lease of the switch: {leases:?}"
    );

    // d1, told where it is, now answers t7's samples under the switched lease.
    let d1 = defender_id("d1");
    let lease = &defender(&switched, "d1").expect("d1 in the status")["lease"];
    let (from, to) = (&lease["from"], &lease["to"]);
    let mid = |k: usize| (from[k].as_f64().unwrap_or(0.0) + to[k].as_f64().unwrap_or(0.0)) / 2.0;
    let answered = runtime.block_on(async {
        let subscribe = session.declare_subscriber(keys::agent_command(&site, &d1));
        let commands = step("the subscription to d1's commands", subscribe).await;
        let pose = Pose { defender: d1.clone(), tick: 0, time: 0.0, position: [mid(0), mid(1)] };
        step("d1's pose", session.put(keys::pose(&site, &d1), encode(&pose))).await;
        within("a command of d1 under a lease, not degraded", secs(10), async {
            loop {
                let Ok(got) = commands.recv_async().await else { return None };
                let command: Command = decode(&got.payload().to_bytes()).ok()?;
                if command.epoch.is_some() && !command.degraded {
                    return Some(command);
                }
            }
        })
        .await
    });
    let command = answered.expect("d1 commands under its new lease");
    assert_eq!(command.epoch.map(|e| e.seq), Some(seq), "under the switched lease: {command:?}");
    runtime.block_on(close(session));
}
