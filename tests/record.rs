//! `perimeter record`, `report` and `replay` against a real fleet: a lockstep run recorded
//! from before the fleet starts to after the bridge's report, stopped with SIGINT; the file
//! read back with the `mcap` crate (valid, indexed, one channel per key, the Foxglove
//! channels); its recomputed report equal to the bridge's; the recording replayed onto another
//! router, where a second recorder and `status` see the run again. Also: `--duration` and
//! SIGTERM end a recording with a valid file, and a missing or corrupt file is a one-line error.
//!
//! And a recorder killed (SIGKILL) mid-run: its file read by an independent reader (the Python
//! `mcap` package's stream reader) to a record's end, the report of the recorded part (marked
//! truncated, up to a second before the kill, its crossings the bridge's up to there), the
//! replay of that part, and a recorder started again that records the rest; a recorder killed
//! as soon as it records leaves an MCAP file too.

mod kit;

use std::collections::BTreeMap;
use std::path::Path;
use std::time::{SystemTime, UNIX_EPOCH};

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
fn report_of(file: &Path) -> Value {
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
    let recomputed = report_of(&file);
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
    let again = report_of(&copy);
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
    // What the first half holds is read (no run: no report), and the error says it is cut.
    assert_refused("cut", &cli(&["report", &cut.to_string_lossy()]), &["cut.mcap", "truncated"]);
    assert_refused(
        "cut channels",
        &cli(&["report", &cut.to_string_lossy(), "--channels"]),
        &["no readable summary"],
    );
    assert_refused("no run", &cli(&["report", &whole.to_string_lossy()]), &["no run"]);
    assert_refused(
        "bad duration",
        &cli(&["record", &whole.to_string_lossy(), "--duration", "0"]),
        &["--duration"],
    );
    assert_refused("bad speed", &cli(&["replay", &whole.to_string_lossy(), "--speed", "0"]), &["--speed"]);
}

/// Nanoseconds since the UNIX epoch, the recording's log time.
fn unix_ns() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).expect("after 1970").as_nanos() as u64
}

/// The size of `file`, 0 while it does not exist.
fn size_of(file: &Path) -> u64 {
    std::fs::metadata(file).map_or(0, |m| m.len())
}

/// The independent reader read `file` to the end of its last record, without error, and it has
/// no footer: what a killed recorder leaves.
fn assert_read_to_a_records_end(file: &Path, stream: &Value) {
    assert_eq!(stream["ended"], "end of file", "{}: {stream}", file.display());
    assert_eq!(stream["records_end"], stream["file_bytes"], "no record is cut: {stream}");
    assert_eq!(stream["library"], "perimeter record");
}

#[test]
fn a_recorder_killed_mid_run_leaves_a_file_every_reader_reads_and_a_new_one_records() {
    require_python_mcap();
    let dir = TempDir::new("record");
    let killed = dir.join("killed.mcap");
    let paper = scenario("paper.toml");
    let router = Router::start(RouterKind::Perimeter);
    let mut rec = recorder(&killed, &router.endpoint, &[]);
    let crew = Crew::start(&paper, |_| client_flags(&router.endpoint), here, &[]);
    let mut sim =
        args(&["sim", &paper.to_string_lossy(), "--lockstep", "--json", "--dt", DT, "--duration", "6"]);
    sim.extend(client_flags(&router.endpoint));
    let mut bridge = Proc::spawn("sim", bin(), &sim);
    // Well into the run: a megabyte of it in closed chunks (about 2 s of the 6 s run).
    poll("a megabyte of the run in the file", secs(180), ms(20), || {
        let bytes = size_of(&killed);
        if bytes >= 1_000_000 {
            Ok(bytes)
        } else {
            Err(bytes)
        }
    });
    // The file grew when a chunk was closed: kill the recorder well into the next one (a
    // moment of our choosing, not an event to wait for), so that it loses its open chunk.
    std::thread::sleep(ms(700));
    assert!(bridge.is_running(), "the run goes on when the recorder is killed");
    let killed_at = unix_ns();
    rec.signal("KILL");
    let (code, _) = rec.wait_exit(secs(10));
    assert_eq!(code, None, "SIGKILL ended the recorder");
    let again = dir.join("again.mcap");
    let restarted = recorder(&again, &router.endpoint, &[]);
    let (code, out) = bridge.wait_exit(secs(240));
    assert_eq!(code, Some(0), "{}", bridge.stderr_tail());
    let run: Value = serde_json::from_str(&out).expect("the bridge's report");
    let line = stop(restarted, "INT");
    drop(crew);
    assert!(line.starts_with("recorded "), "{line}");

    // (a) The independent reader reads it to a record's end.
    let stream = python_mcap_stream(&killed);
    assert_read_to_a_records_end(&killed, &stream);
    let worlds = stream["by_topic"]["perimeter/default/sim/world"].as_u64().expect("worlds were read");
    assert!(worlds >= 1000, "a second of the run or more: {stream}");

    // (b) The report of the recorded part, which says it is truncated, and where.
    let reported =
        run_program(bin(), &args(&["report", &killed.to_string_lossy(), "--json"]), &[], secs(120));
    let report = reported.json("perimeter report");
    let warning: Vec<&str> = reported.stderr.lines().filter(|l| l.starts_with("warning: ")).collect();
    assert_eq!(warning.len(), 1, "one warning: {}", reported.stderr);
    assert!(warning[0].contains("is truncated"), "{}", warning[0]);
    let recording = &report["recording"];
    eprintln!("the killed recording's report: {recording}");
    assert_eq!(recording["truncated"], true);
    assert_eq!(recording["file_bytes"], stream["file_bytes"]);
    assert_eq!(recording["bytes_read"], stream["records_end"], "both readers stop at the same byte");
    assert_eq!(recording["messages"], stream["messages"], "both readers read the same messages");
    assert_eq!(recording["last_log_time_ns"], stream["last_log_time"]);
    assert!(
        recording["truncation"].as_str().is_some_and(|t| t.contains("without its data end")),
        "{recording}"
    );
    let last = recording["last_log_time_ns"].as_u64().expect("a last log time");
    let lost = killed_at as f64 * 1e-9 - last as f64 * 1e-9;
    eprintln!("the last readable message was logged {lost:.3} s before the kill");
    assert!(lost > -0.1 && lost < 2.0, "the last second (a chunk's) and the writer's lag only: {lost} s");
    let dt: f64 = DT.parse().unwrap();
    let until = recording["last_world_time"].as_f64().expect("the last world's time");
    assert!(until > 1.0 && until < 6.0 - dt, "the run is cut in its middle: {until}");
    assert!((report["duration"].as_f64().unwrap() - (until + dt)).abs() < 1e-9, "{}", report["duration"]);
    // The crossings up to the cut are the bridge's, and the defenders' interceptions theirs.
    let crossings = report["crossing_events"].as_array().unwrap();
    let before: Vec<&Value> = run["crossing_events"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["time"].as_f64().unwrap() <= until)
        .collect();
    assert!(!before.is_empty(), "the recorded part crosses the perimeter");
    assert_eq!(crossings.len(), before.len(), "{crossings:?}");
    for (a, b) in crossings.iter().zip(&before) {
        for field in ["side", "direction", "defender", "covered", "late"] {
            assert_eq!(a[field], b[field], "crossing at {}: {field}", b["time"]);
        }
        assert!((a["time"].as_f64().unwrap() - b["time"].as_f64().unwrap()).abs() < 1e-9);
    }
    let (ours, theirs) = (report["defenders"].as_array().unwrap(), run["defenders"].as_array().unwrap());
    assert_eq!(ours.len(), theirs.len());
    for (a, b) in ours.iter().zip(theirs) {
        assert_eq!(a["defender"], b["defender"]);
        let caught = crossings.iter().filter(|c| c["defender"] == a["defender"]).count() as u64;
        assert_eq!(a["interceptions"], caught, "{}", a["defender"]);
    }

    // (c) It replays (what it holds), with the same notice.
    let other = Router::start(RouterKind::Perimeter);
    let mut replay = args(&["replay", &killed.to_string_lossy()]);
    replay.extend(client_flags(&other.endpoint));
    let replayed = run_program(bin(), &replay, &[], secs(120));
    assert_eq!(replayed.code, Some(0), "{}", replayed.stderr_tail());
    assert!(replayed.stdout.contains("replayed "), "{}", replayed.stdout);
    assert!(replayed.stderr.contains("is truncated"), "{}", replayed.stderr);

    // The recorder started again records the rest of the run, and finishes its file.
    let (summary, _) = summary_of(&again);
    let channels = channels_of(&summary);
    assert!(
        channels["perimeter/default/sim/world"].3 >= 1000,
        "{:?}",
        channels["perimeter/default/sim/world"]
    );
    let rest = report_of(&again);
    assert_eq!(rest["recording"]["truncated"], false);
    assert!(rest["recording"]["first_tick"].as_u64().unwrap() > 0, "it starts mid-run");
    assert_eq!(python_mcap_stream(&again)["ended"], "footer");
}

#[test]
fn a_recorder_killed_as_soon_as_it_records_leaves_an_mcap_file() {
    require_python_mcap();
    let dir = TempDir::new("record");
    let router = Router::start(RouterKind::Perimeter);
    let mut coordinator = args(&["coordinator", &scenario("paper.toml").to_string_lossy()]);
    coordinator.extend(client_flags(&router.endpoint));
    let _coordinator = Proc::spawn("coordinator", bin(), &coordinator);
    wait_status("the coordinator to answer", secs(60), ms(100), || kit::status(&router.endpoint), |_| true);
    let file = dir.join("instant.mcap");
    let mut rec = recorder(&file, &router.endpoint, &[]);
    rec.signal("KILL");
    let (code, _) = rec.wait_exit(secs(10));
    assert_eq!(code, None, "SIGKILL ended the recorder");
    // The magic and the header are there (written before the recorder says it records), and
    // what came in less than a second may not be.
    let stream = python_mcap_stream(&file);
    assert_read_to_a_records_end(&file, &stream);
    eprintln!(
        "a recorder killed at once left {} bytes, {} messages",
        stream["file_bytes"], stream["messages"]
    );
    let reported = cli(&["report", &file.to_string_lossy(), "--json"]);
    if stream["messages"] == 0 {
        assert_refused("no message", &reported, &["instant.mcap", "no readable message", "truncated"]);
    } else {
        assert_refused("no run", &reported, &["instant.mcap", "no run", "truncated"]);
    }
}
