//! The distributed runtime as separate OS processes: a real router (`zenohd` or
//! `perimeter router`), the coordinator, one agent process per defender and the sim bridge.
//!
//! The lockstep run must give exactly the offline simulator's report; the real-time run must
//! miss nothing (in `tests/realtime.rs`, alone, since it measures time); and `perimeter status` must show what the coordinator knows.

mod common;

use std::time::Duration;

use common::*;
use serde_json::Value;

const DT: &str = "0.001";
const DURATION: &str = "10";

fn offline_report() -> Value {
    let paper = scenario("paper.toml");
    let (code, out, err) = run(
        &args(&["simulate", &paper.to_string_lossy(), "--dt", DT, "--duration", DURATION, "--json"]),
        Duration::from_secs(60),
    );
    assert_eq!(code, Some(0), "offline simulate failed: {err}");
    serde_json::from_str(&out).expect("simulate prints JSON")
}

pub fn distributed_report(kind: RouterKind, mode: &[&str]) -> Value {
    let paper = scenario("paper.toml");
    let fleet = start_fleet(kind, &paper, &[]);
    let mut a = args(&["sim", &paper.to_string_lossy(), "--dt", DT, "--duration", DURATION, "--json"]);
    a.extend(mode.iter().map(|s| s.to_string()));
    a.extend(client_flags(&fleet.router.endpoint));
    let (code, out, err) = run(&a, Duration::from_secs(240));
    assert_eq!(code, Some(0), "the sim bridge failed: {err}");
    drop(fleet);
    serde_json::from_str(&out).expect("sim prints JSON")
}

/// Same crossings, same interceptions, and every defender's `min_h` and `max_u_ratio` equal
/// to the offline run to 1e-9.
fn assert_same_report(distributed: &Value, offline: &Value) {
    for field in [
        "steps",
        "initially_safe",
        "crossings",
        "intercepted",
        "missed",
        "missed_unexpected",
        "crossing_events",
    ] {
        assert_eq!(distributed[field], offline[field], "field {field} differs");
    }
    let (d, o) = (distributed["defenders"].as_array().unwrap(), offline["defenders"].as_array().unwrap());
    assert_eq!(d.len(), o.len());
    for (x, y) in d.iter().zip(o) {
        assert_eq!(x["defender"], y["defender"]);
        assert_eq!(x["interceptions"], y["interceptions"]);
        for f in ["min_h", "max_u_ratio"] {
            let (a, b) = (x[f].as_f64().unwrap(), y[f].as_f64().unwrap());
            assert!((a - b).abs() <= 1e-9, "{} {f}: distributed {a} vs offline {b}", x["defender"]);
        }
    }
    assert_eq!(distributed["bridge"]["tick_timeouts"], 0, "no tick may time out in lockstep");
    assert_eq!(distributed["bridge"]["dropped"], 0);
}

#[test]
fn lockstep_matches_offline_through_zenohd() {
    let offline = offline_report();
    assert!(offline["crossings"].as_u64().unwrap() > 0, "the paper run crosses the perimeter");
    assert_same_report(&distributed_report(RouterKind::Zenohd, &["--lockstep"]), &offline);
}

#[test]
fn lockstep_matches_offline_through_perimeter_router() {
    let offline = offline_report();
    assert_same_report(&distributed_report(RouterKind::Perimeter, &["--lockstep"]), &offline);
}

#[test]
fn status_shows_the_roster_the_leases_and_the_coverage() {
    let paper = scenario("paper.toml");
    let fleet = start_fleet(RouterKind::Perimeter, &paper, &[]);
    let status = wait_all_leased(&fleet.router.endpoint, 9, Duration::from_secs(60));
    assert_eq!(status["term"], 1);
    assert!(status["seq"].as_u64().unwrap() >= 1);
    for d in status["defenders"].as_array().unwrap() {
        assert_eq!(d["alive"], true, "{d}");
        let epoch = d["lease"]["epoch"].as_array().expect("epoch is [term, seq]");
        assert_eq!(epoch[0], 1);
    }
    assert_eq!(status["uncovered"].as_array().map(Vec::len), Some(0), "the paper fleet covers everything");
    let mut table = args(&["status"]);
    table.extend(client_flags(&fleet.router.endpoint));
    let (code, out, err) = run(&table, Duration::from_secs(20));
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("d7") && out.contains("every stretch is covered"), "{out}");
}

#[test]
fn status_without_a_coordinator_is_a_clear_error() {
    let router = start_router(RouterKind::Perimeter, &[]);
    let mut a = args(&["status", "--timeout", "0.5"]);
    a.extend(client_flags(&router.endpoint));
    let (code, _, err) = run(&a, Duration::from_secs(20));
    assert_eq!(code, Some(1));
    assert!(err.contains("no coordinator answered"), "{err}");
}
