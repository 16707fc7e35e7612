//! The offline simulator against the distributed runtime: the same scenario and flags run by
//! `perimeter simulate` and by a fleet of processes under a lockstep `perimeter sim`, and the
//! comparison of their reports.

use std::path::Path;
use std::time::Duration;

use serde_json::Value;

use super::{args, client_flags, run, Fleet, RouterKind};

/// A fleet for `scenario` through a router of `kind`, and `perimeter sim SCENARIO FLAGS
/// --json` against it; the bridge's report, parsed.
/// The agents run with their default age clock, which a lockstep bridge's samples put on the
/// run's clock (see `perimeter agent --help`).
pub fn distributed_report(kind: RouterKind, scenario: &Path, flags: &[&str]) -> Value {
    let fleet = Fleet::start(kind, scenario, &[]);
    let mut a = args(&["sim", &scenario.to_string_lossy(), "--json"]);
    a.extend(args(flags));
    a.extend(client_flags(fleet.endpoint()));
    let report = run(&a, Duration::from_secs(240)).json("the sim bridge");
    drop(fleet);
    report
}

/// Same crossings, same interceptions, and every defender's `min_h` and `max_u_ratio` equal
/// to the offline run to 1e-9, the same alarm episodes of the agents' monitors; no lockstep tick timed out and nothing was undecodable.
pub fn assert_same_report(distributed: &Value, offline: &Value) {
    assert_same_outcome("lockstep vs offline", distributed, offline);
    assert_eq!(distributed["missed_unexpected"], offline["missed_unexpected"]);
    assert_eq!(distributed["crossing_events"], offline["crossing_events"]);
    assert_eq!(distributed["alarms"], offline["alarms"], "the agents' own alarms, episode by episode");
    assert_eq!(distributed["bridge"]["tick_timeouts"], 0, "no tick may time out in lockstep");
    assert_eq!(distributed["bridge"]["dropped"], 0);
}

/// Same crossings, interceptions and misses, and each defender (matched by id) with the same
/// interceptions and `min_h`, `max_u_ratio` within 1e-9; `what` names the comparison.
pub fn assert_same_outcome(what: &str, run: &Value, reference: &Value) {
    for field in ["steps", "initially_safe", "crossings", "intercepted", "missed"] {
        assert_eq!(run[field], reference[field], "{what}: field {field} differs; bridge {}", run["bridge"]);
    }
    let defenders = |v: &Value| {
        let mut d = v["defenders"].as_array().expect("a defenders array").clone();
        d.sort_by_key(|x| x["defender"].as_str().unwrap_or_default().to_string());
        d
    };
    let (a, b) = (defenders(run), defenders(reference));
    assert_eq!(a.len(), b.len(), "{what}: not the same defenders");
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x["defender"], y["defender"], "{what}");
        assert_eq!(x["interceptions"], y["interceptions"], "{what}: {}", x["defender"]);
        for f in ["min_h", "max_u_ratio"] {
            let (p, q) = (x[f].as_f64().expect("a number"), y[f].as_f64().expect("a number"));
            assert!(
                (p - q).abs() <= 1e-9,
                "{what}: {} {f} {p} vs {q}; bridge {}",
                x["defender"],
                run["bridge"]
            );
        }
    }
}
