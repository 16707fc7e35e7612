//! `perimeter record`, `report` and `replay` against a real fleet: a lockstep run recorded
//! from before the fleet starts to after the bridge's report, stopped with SIGINT; the file
//! read back with the `mcap` crate (valid, indexed, one channel per key, the Foxglove
//! channels); its recomputed report equal to the bridge's; the recording replayed onto another
//! router, where a second recorder and `status` see the run again. Also: `--duration` and
//! SIGTERM end a recording with a valid file, and a missing or corrupt file is a one-line error.

mod kit;

use std::collections::BTreeMap;
use std::path::Path;

use kit::*;
use serde_json::Value;

const DT: &str = "0.001";
const DURATION: &str = "2";

/// `perimeter record FILE FLAGS` on `endpoint`, once it says it records.
fn recorder(file: &Path, endpoint: &str, flags: &[&str]) -> Proc {
    let mut a = args(&["record", &file.to_string_lossy()]);
    a.extend(args(flags));
    a.extend(client_flags(endpoint));
    let mut p = Proc::spawn("record", bin(), &a);
    p.wait_line(secs(30), |l| l.starts_with("recording perimeter/default/** into"));
    p
}

/// Stops a recorder with `signal` and returns its summary line.
fn stop(mut recorder: Proc, signal: &str) -> String {
    recorder.signal(signal);
    let (code, stdout) = recorder.wait_exit(secs(30));
    assert_eq!(code, Some(0), "the recorder ends cleanly on SIG{signal}: {}", recorder.stderr_tail());
    stdout.lines().last().unwrap_or_default().to_string()
}

/// A recording's summary (it must have one: the file is finished and indexed) and its bytes.
fn summary_of(file: &Path) -> (mcap::Summary, Vec<u8>) {
    let bytes = std::fs::read(file).expect("the recording exists");
    let summary = mcap::Summary::read(&bytes).expect("a valid MCAP file").expect("with a summary section");
    assert!(summary.stats.is_some(), "the summary has statistics");
    (summary, bytes)
}

/// Each channel: topic -> (schema name, schema encoding, message encoding, messages).
fn channels_of(summary: &mcap::Summary) -> BTreeMap<String, (String, String, String, u64)> {
    let counts = summary.stats.as_ref().map(|s| s.channel_message_counts.clone()).unwrap_or_default();
    summary
        .channels
        .values()
        .map(|c| {
            let (name, encoding) = c
                .schema
                .as_ref()
                .map_or((String::new(), String::new()), |s| (s.name.clone(), s.encoding.clone()));
            let n = counts.get(&c.id).copied().unwrap_or(0);
            (c.topic.clone(), (name, encoding, c.message_encoding.clone(), n))
        })
        .collect()
}

/// `perimeter report FILE --json`.
fn report(file: &Path) -> Value {
    run(&args(&["report", &file.to_string_lossy(), "--json"]), secs(120)).json("perimeter report")
}

/// The recomputed report says what the bridge said, for every field both have.
fn assert_same_run(recomputed: &Value, bridge: &Value) {
    for field in [
        "dt",
        "steps",
        "initially_safe",
        "crossings",
        "intercepted",
        "missed",
        "missed_expected",
        "missed_unexpected",
    ] {
        assert_eq!(recomputed[field], bridge[field], "field {field}");
    }
    let close = |a: &Value, b: &Value, what: &str| {
        let (a, b) = (a.as_f64().expect("a number"), b.as_f64().expect("a number"));
        assert!((a - b).abs() <= 1e-9 * b.abs().max(1.0), "{what}: {a} vs {b}");
    };
    close(&recomputed["duration"], &bridge["duration"], "duration");
    close(&recomputed["max_intruder_speed"], &bridge["max_intruder_speed"], "max_intruder_speed");
    let (ours, theirs) =
        (recomputed["defenders"].as_array().unwrap(), bridge["defenders"].as_array().unwrap());
    assert_eq!(ours.len(), theirs.len());
    for (a, b) in ours.iter().zip(theirs) {
        assert_eq!((&a["defender"], &a["interceptions"]), (&b["defender"], &b["interceptions"]));
        close(&a["min_h"], &b["min_h"], &format!("{} min_h", b["defender"]));
        close(&a["max_u_ratio"], &b["max_u_ratio"], &format!("{} max_u_ratio", b["defender"]));
    }
    let (ours, theirs) =
        (recomputed["crossing_events"].as_array().unwrap(), bridge["crossing_events"].as_array().unwrap());
    assert_eq!(ours.len(), theirs.len());
    for (a, b) in ours.iter().zip(theirs) {
        for field in ["side", "direction", "defender", "covered", "late"] {
            assert_eq!(a[field], b[field], "crossing at {}: {field}", b["time"]);
        }
        close(&a["time"], &b["time"], "crossing time");
    }
    assert_eq!(recomputed["late"], bridge["late"]);
}

/// The bridge's own report as recorded on `sim/report` (the report command does not read it).
fn recorded_bridge_report(file: &Path) -> Value {
    let bytes = std::fs::read(file).expect("the recording exists");
    let stream = mcap::MessageStream::new(&bytes).expect("a valid MCAP file");
    let message = stream
        .map(|m| m.expect("a valid message"))
        .find(|m| m.channel.topic.ends_with("/sim/report"))
        .expect("the bridge's report was recorded");
    let msg: protocol::messages::SimReportMsg = protocol::decode(&message.data).expect("a report frame");
    serde_json::from_str(&msg.json).expect("the report is JSON")
}

#[test]
fn a_recorded_lockstep_run_has_its_channels_and_the_bridges_report_and_replays() {
    let dir = TempDir::new("record");
    let file = dir.join("run.mcap");
    let paper = scenario("paper.toml");
    let router = Router::start(RouterKind::Perimeter);
    let rec = recorder(&file, &router.endpoint, &[]);
    let crew = Crew::start(&paper, |_| client_flags(&router.endpoint), here, &[]);
    let mut sim =
        args(&["sim", &paper.to_string_lossy(), "--lockstep", "--json", "--dt", DT, "--duration", DURATION]);
    sim.extend(client_flags(&router.endpoint));
    let bridge = run(&sim, secs(240)).json("the sim bridge");
    let line = stop(rec, "INT");
    drop(crew);
    assert!(line.starts_with("recorded ") && line.contains(" 0 dropped"), "{line}");

    let (summary, _) = summary_of(&file);
    assert!(!summary.chunk_indexes.is_empty(), "the file is indexed");
    let channels = channels_of(&summary);
    let world = &channels["perimeter/default/sim/world"];
    assert_eq!((world.0.as_str(), world.1.as_str(), world.2.as_str()), ("perimeter.World", "", "postcard"));
    assert!(world.3 >= 2000, "every tick's world: {world:?}");
    assert_eq!(channels["perimeter/default/agent/d1/command"].0, "perimeter.Command");
    assert_eq!(channels["perimeter/default/lease/d1"].0, "perimeter.Lease");
    assert_eq!(channels["perimeter/default/alive/agent/d9"].0, "perimeter.Liveliness");
    let scene = &channels["foxglove/scene"];
    assert_eq!(
        (scene.0.as_str(), scene.1.as_str(), scene.2.as_str()),
        ("foxglove.SceneUpdate", "jsonschema", "json")
    );
    assert_eq!(channels["foxglove/alarms"].0, "foxglove.Log");
    assert!(channels.contains_key("perimeter/default/status"), "the recorder asked the status");

    let recorded = recorded_bridge_report(&file);
    assert_eq!(recorded["crossings"], bridge["crossings"], "the bridge published what it printed");
    let recomputed = report(&file);
    assert!(bridge["crossings"].as_u64().unwrap() > 0, "the run crosses the perimeter");
    assert_same_run(&recomputed, &bridge);
    assert_eq!(recomputed["recording"]["mode"], "lockstep");
    assert_eq!(
        recomputed["recording"]["unjudged_steps"], 0,
        "the bridge publishes the state after the last step"
    );

    // The recording again, onto a router of its own, with a second recorder and `status`.
    let other = Router::start(RouterKind::Perimeter);
    let copy = dir.join("copy.mcap");
    let rec = recorder(&copy, &other.endpoint, &[]);
    let mut replay = args(&["replay", &file.to_string_lossy()]);
    replay.extend(client_flags(&other.endpoint));
    let mut replaying = Proc::spawn("replay", bin(), &replay);
    // The replay serves the newest status recorded so far, one a second from before the fleet
    // formed: one may list all nine while the last of them is still being planned. Wait for the
    // formed fleet's, every defender leased.
    let formed = |s: &Value| {
        s["defenders"].as_array().is_some_and(|d| {
            d.len() == 9 && d.iter().all(|d| leased(s, d["defender"].as_str().unwrap_or_default()))
        })
    };
    let status = wait_status(
        "the replayed status of the formed fleet",
        secs(60),
        ms(200),
        || kit::status(&other.endpoint),
        formed,
    );
    assert_eq!(status["uncovered"].as_array().map(Vec::len), Some(0), "{status}");
    let (code, out) = replaying.wait_exit(secs(120));
    assert_eq!(code, Some(0), "{}", replaying.stderr_tail());
    assert!(out.contains("replayed "), "{out}");
    stop(rec, "TERM");
    let (copied, _) = summary_of(&copy);
    let copied = channels_of(&copied);
    for (topic, (schema, _, encoding, _)) in &channels {
        if encoding == "postcard" && topic != "perimeter/default/status" && !topic.ends_with("/state") {
            assert_eq!(copied.get(topic).map(|c| &c.0), Some(schema), "{topic} was replayed on its key");
        }
    }
    // Replay publishes with the kinds' QoS (dropped under congestion, never blocking), so a
    // burst may lose worlds towards the second recorder: the copy is a run, not the same run.
    let again = report(&copy);
    assert_eq!(again["recording"]["mode"], "lockstep");
    eprintln!(
        "replayed copy: {} of {} steps observed",
        again["recording"]["observed_steps"], bridge["steps"]
    );
}

#[test]
fn duration_and_sigterm_end_a_recording_with_a_valid_file() {
    let dir = TempDir::new("record");
    let router = Router::start(RouterKind::Perimeter);
    let mut coordinator = args(&["coordinator", &scenario("paper.toml").to_string_lossy()]);
    coordinator.extend(client_flags(&router.endpoint));
    let _coordinator = Proc::spawn("coordinator", bin(), &coordinator);
    // Its token must be up before the 1.5 s recording starts: once it answers the status, it is.
    wait_status("the coordinator to answer", secs(60), ms(100), || kit::status(&router.endpoint), |_| true);
    let timed = dir.join("timed.mcap");
    let mut rec = recorder(&timed, &router.endpoint, &["--duration", "1.5"]);
    let (code, out) = rec.wait_exit(secs(30));
    assert_eq!(code, Some(0), "{}", rec.stderr_tail());
    assert!(out.contains("recorded "), "{out}");
    let has_coordinator = |file: &Path| {
        let (summary, _) = summary_of(file);
        channels_of(&summary).keys().any(|t| t.starts_with("perimeter/default/alive/coordinator/"))
    };
    assert!(has_coordinator(&timed), "the coordinator's token is recorded");
    let termed = dir.join("termed.mcap");
    let rec = recorder(&termed, &router.endpoint, &[]);
    stop(rec, "TERM");
    assert!(has_coordinator(&termed));
}

#[test]
fn a_missing_or_corrupt_recording_is_a_one_line_error() {
    let dir = TempDir::new("record");
    let missing = dir.join("missing.mcap");
    assert_refused("missing", &cli(&["report", &missing.to_string_lossy()]), &["missing.mcap"]);
    let garbage = dir.join("garbage.mcap");
    std::fs::write(&garbage, b"this is not an mcap file at all").unwrap();
    assert_refused(
        "garbage",
        &cli(&["report", &garbage.to_string_lossy(), "--json"]),
        &["garbage.mcap", "MCAP"],
    );
    assert_refused("replay garbage", &cli(&["replay", &garbage.to_string_lossy()]), &["garbage.mcap"]);
    let router = Router::start(RouterKind::Perimeter);
    let mut coordinator = args(&["coordinator", &scenario("paper.toml").to_string_lossy()]);
    coordinator.extend(client_flags(&router.endpoint));
    let _coordinator = Proc::spawn("coordinator", bin(), &coordinator);
    let whole = dir.join("whole.mcap");
    let mut rec = recorder(&whole, &router.endpoint, &["--duration", "1.2"]);
    rec.wait_exit(secs(30));
    let bytes = std::fs::read(&whole).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    assert_refused("cut", &cli(&["report", &cut.to_string_lossy()]), &["cut.mcap"]);
    assert_refused("no run", &cli(&["report", &whole.to_string_lossy()]), &["no run"]);
    assert_refused(
        "bad duration",
        &cli(&["record", &whole.to_string_lossy(), "--duration", "0"]),
        &["--duration"],
    );
    assert_refused("bad speed", &cli(&["replay", &whole.to_string_lossy(), "--speed", "0"]), &["--speed"]);
}
