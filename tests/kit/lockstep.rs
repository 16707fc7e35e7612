//! The offline simulator against the distributed runtime: the same scenario and flags run by
//! `perimeter simulate` and by a fleet of processes under a lockstep `perimeter sim`, and the
//! comparison of their reports: the whole report, floats exactly ([`assert_same_report`]), or
//! the outcome only ([`assert_same_outcome`]).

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

/// The fields of a distributed run's report that the offline report has not, by definition,
/// each with the reason; everything else must be equal.
pub const ONLY_DISTRIBUTED: [(&str, &str); 1] = [(
    "bridge",
    "the sim bridge's own account of the run: its mode, wall time, command latency, tick timeouts, \
     dropped messages and fleet changes; an offline run has no bridge",
)];

/// The fields of the offline report that a distributed run's has not, each with the reason.
pub const ONLY_OFFLINE: [(&str, &str); 1] = [(
    "control",
    "the offline control loop's account of a run with its own period or emulated links (the \
     law, its budget and tolerance, each link's counts); the bridge gives its own account of its \
     emulated links in `bridge.network` instead, which counts the samples once a tick, not once \
     a defender: its commands, period, observed ages and holds and seed are compared below",
)];

/// What `bridge.network` and the offline `control` both hold, to the same meaning.
const NETWORK_AS_CONTROL: [&str; 4] = ["commands", "control_period", "observed", "seed"];

/// The whole report equal to the offline run's, every field but [`ONLY_DISTRIBUTED`] and
/// [`ONLY_OFFLINE`], floats exactly (JSON numbers read back exactly as written: serde_json's
/// `float_roundtrip`); of the offline `control`, what `bridge.network` also holds; and in the
/// bridge's account, no lockstep tick timed out and nothing was undecodable.
pub fn assert_same_report(distributed: &Value, offline: &Value) {
    let mut shared = distributed.clone();
    let fields = shared.as_object_mut().expect("a report is a JSON object");
    for (field, _why) in ONLY_DISTRIBUTED {
        assert!(fields.remove(field).is_some(), "the distributed report has its {field}");
    }
    let mut reference = offline.clone();
    let offline_fields = reference.as_object_mut().expect("a report is a JSON object");
    for (field, _why) in ONLY_OFFLINE {
        if let Some(control) = offline_fields.remove(field) {
            let network = &distributed["bridge"]["network"];
            for part in NETWORK_AS_CONTROL {
                assert_eq!(
                    network[part], control[part],
                    "bridge.network.{part} vs the offline control.{part}"
                );
            }
        }
    }
    let differences = differences(&shared, &reference, "");
    assert!(
        differences.is_empty(),
        "lockstep vs offline: {} fields differ:\n{}\nbridge {}",
        differences.len(),
        differences.iter().take(20).cloned().collect::<Vec<_>>().join("\n"),
        distributed["bridge"]
    );
    assert_eq!(distributed["bridge"]["tick_timeouts"], 0, "no tick may time out in lockstep");
    assert_eq!(distributed["bridge"]["dropped"], 0);
}

/// Where `a` and `b` differ, as JSON paths with both values; empty when they are equal.
pub fn differences(a: &Value, b: &Value, at: &str) -> Vec<String> {
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
            let missing = Value::String("(absent)".into());
            keys.into_iter()
                .flat_map(|k| {
                    let (p, q) = (x.get(k).unwrap_or(&missing), y.get(k).unwrap_or(&missing));
                    differences(p, q, &format!("{at}.{k}"))
                })
                .collect()
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => x
            .iter()
            .zip(y)
            .enumerate()
            .flat_map(|(i, (p, q))| differences(p, q, &format!("{at}[{i}]")))
            .collect(),
        _ if a == b => Vec::new(),
        _ => vec![format!("{at}: {a} vs {b}")],
    }
}

/// The outcome only, for runs that are not the offline run's twin (a secured or containerised
/// fleet, a run with forgeries): same steps, crossings, interceptions and misses, and each
/// defender (matched by id) with the same interceptions and `min_h`, `max_u_ratio` within
/// 1e-9; `what` names the comparison.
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
