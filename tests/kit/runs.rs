//! Runs of the sim bridge against a fleet that is already running (the tests that start one
//! fleet per run use [`lockstep`](super::lockstep)): a real-time run, and a short lockstep run
//! checked against the offline simulator, which tells a test that the fleet still defends
//! after what it did to it.

use std::path::Path;
use std::time::Duration;

use serde_json::Value;

use super::lockstep::assert_same_report;
use super::{args, client_flags, offline_report, run};

/// `perimeter sim SCENARIO --duration SECONDS --json` in real time, at the bridge's default
/// period, against the router at `endpoint`; its report.
pub fn realtime_run(endpoint: &str, scenario: &Path, seconds: &str) -> Value {
    let mut a = args(&["sim", &scenario.to_string_lossy(), "--duration", seconds, "--json"]);
    a.extend(client_flags(endpoint));
    run(&a, Duration::from_secs(120)).json("the sim bridge")
}

/// One second of `scenario` at a 1 ms step, in lockstep against the fleet at `endpoint`: the
/// whole report of `perimeter simulate` with those flags ([`assert_same_report`]).
pub fn assert_short_lockstep_run_matches_offline(endpoint: &str, scenario: &Path) {
    const FLAGS: [&str; 4] = ["--dt", "0.001", "--duration", "1"];
    let mut a = args(&["sim", &scenario.to_string_lossy(), "--json", "--lockstep"]);
    a.extend(args(&FLAGS));
    a.extend(client_flags(endpoint));
    let online = run(&a, Duration::from_secs(120)).json("the lockstep sim bridge");
    let offline = offline_report(scenario, &FLAGS);
    assert_same_report(&online, &offline);
}
