//! The distributed runtime as separate OS processes: a real router (`zenohd` or
//! `perimeter router`), the coordinator, one agent process per defender and the sim bridge.
//!
//! The lockstep run must give the offline simulator's whole report, every field but the
//! bridge's own account, floats exactly (`kit::lockstep::assert_same_report`); the real-time
//! run must miss nothing (in `tests/realtime.rs`, alone, since it measures time); and
//! `perimeter status` must show what the coordinator knows.

mod kit;

use std::time::Duration;

use kit::lockstep::{self, assert_same_report};
use kit::*;
use serde_json::Value;

const DT: &str = "0.001";
const DURATION: &str = "10";

fn offline_report() -> Value {
    kit::offline_report(&scenario("paper.toml"), &["--dt", DT, "--duration", DURATION])
}

pub fn distributed_report(kind: RouterKind, mode: &[&str]) -> Value {
    let mut flags = vec!["--dt", DT, "--duration", DURATION];
    flags.extend_from_slice(mode);
    lockstep::distributed_report(kind, &scenario("paper.toml"), &flags)
}

#[test]
fn lockstep_gives_the_whole_offline_report_through_zenohd() {
    let offline = offline_report();
    assert!(offline["crossings"].as_u64().unwrap() > 0, "the paper run crosses the perimeter");
    assert_same_report(&distributed_report(RouterKind::Zenohd, &["--lockstep"]), &offline);
}

#[test]
fn lockstep_gives_the_whole_offline_report_through_perimeter_router() {
    let offline = offline_report();
    assert_same_report(&distributed_report(RouterKind::Perimeter, &["--lockstep"]), &offline);
}

#[test]
fn status_shows_the_roster_the_leases_and_the_coverage() {
    let paper = scenario("paper.toml");
    let fleet = Fleet::start(RouterKind::Perimeter, &paper, &[]);
    let status = wait_all_leased(fleet.endpoint(), 9, Duration::from_secs(60));
    assert_eq!(status["term"], 1);
    assert!(status["seq"].as_u64().unwrap() >= 1);
    for d in status["defenders"].as_array().unwrap() {
        assert_eq!(d["alive"], true, "{d}");
        let epoch = d["lease"]["epoch"].as_array().expect("epoch is [term, seq]");
        assert_eq!(epoch[0], 1);
    }
    assert_eq!(status["uncovered"].as_array().map(Vec::len), Some(0), "the paper fleet covers everything");
    // No tracker and no driver run: each agent, which has heard nothing since its lease, says
    // so on its stretch, and the table does not call the perimeter guarded.
    let silent = |s: &Value| {
        s["defenders"].as_array().is_some_and(|d| {
            d.iter().all(|d| {
                d["raised"].as_array().is_some_and(|r| r.iter().any(|a| a["reason"] == "stale_sample"))
            })
        })
    };
    let endpoint = fleet.endpoint();
    wait_status(
        "every agent's stale_sample",
        Duration::from_secs(20),
        Duration::from_millis(100),
        || kit::status(endpoint),
        silent,
    );
    let mut table = args(&["status"]);
    table.extend(client_flags(fleet.endpoint()));
    let out = run(&table, Duration::from_secs(20));
    assert_eq!(out.code, Some(0), "{}", out.stderr_tail());
    assert!(out.stdout.contains("d7") && out.stdout.contains("alarm (stale_sample (d7))"), "{}", out.stdout);
    assert!(!out.stdout.contains("every stretch is covered"), "{}", out.stdout);
}

#[test]
fn status_and_forget_without_a_coordinator_are_a_clear_error() {
    let router = Router::start(RouterKind::Perimeter);
    for command in [&["status"][..], &["forget", "d5"]] {
        let mut a = args(command);
        a.extend(args(&["--timeout", "0.5"]));
        a.extend(client_flags(&router.endpoint));
        let out = run(&a, Duration::from_secs(20));
        assert_eq!(out.code, Some(1), "{command:?}: {}", out.stdout);
        assert!(out.stderr.contains("no coordinator answered"), "{command:?}: {}", out.stderr);
    }
}
