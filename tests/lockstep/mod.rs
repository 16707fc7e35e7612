//! The offline simulator against the distributed runtime: the same scenario and flags run by
//! `perimeter simulate` and by a fleet of processes under a lockstep `perimeter sim`, and the
//! comparison of their reports.

#![allow(dead_code)] // each test binary uses a different part of this module

use std::path::Path;
use std::time::Duration;

use serde_json::Value;

use crate::common::*;

/// `perimeter simulate SCENARIO FLAGS --json`, parsed.
pub fn offline_report(scenario: &Path, flags: &[&str]) -> Value {
    let mut a = args(&["simulate", &scenario.to_string_lossy(), "--json"]);
    a.extend(args(flags));
    let (code, out, err) = run(&a, Duration::from_secs(120));
    assert_eq!(code, Some(0), "offline simulate failed: {err}");
    serde_json::from_str(&out).expect("simulate prints JSON")
}

/// A fleet for `scenario` through a router of `kind`, and `perimeter sim SCENARIO FLAGS
/// --json` against it; the bridge's report, parsed.
/// The agents measure sample ages on the run's clock, as lockstep agents must (see
/// `perimeter agent --help`).
pub fn distributed_report(kind: RouterKind, scenario: &Path, flags: &[&str]) -> Value {
    let fleet = start_fleet(kind, scenario, &args(&["--age-clock", "run"]));
    let mut a = args(&["sim", &scenario.to_string_lossy(), "--json"]);
    a.extend(args(flags));
    a.extend(client_flags(&fleet.router.endpoint));
    let (code, out, err) = run(&a, Duration::from_secs(240));
    assert_eq!(code, Some(0), "the sim bridge failed: {err}");
    drop(fleet);
    serde_json::from_str(&out).expect("sim prints JSON")
}

/// Same crossings, same interceptions, and every defender's `min_h` and `max_u_ratio` equal
/// to the offline run to 1e-9; no lockstep tick timed out and nothing was undecodable.
pub fn assert_same_report(distributed: &Value, offline: &Value) {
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
