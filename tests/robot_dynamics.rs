//! Robots that cannot change their speed at once, offline and through the runtime: the
//! offline simulator and a lockstep sim bridge executing the commands of real agent processes
//! both move the defenders at most at the acceleration they are given (docs/robust-control.md
//! Part II), and must give the same report, alarm for alarm.
//!
//! Under the paper's plan, robots limited to 40 or 15 m/s² (`--robot-accel`, a limit no lease
//! knows) fall behind the paper's law on its reversals and miss crossings; the bridge publishes
//! no lateness (nothing is late in lockstep), so what announces each miss is the agents' own
//! monitors: every missed crossing must carry the alarms its defender raised with the command
//! the bridge executed (`not_following`, `outside`). The plans made for the declared limits
//! (scenarios/accel-40.toml and accel-15.toml) miss nothing.

mod kit;

use kit::lockstep::{assert_same_report, distributed_report};
use kit::*;
use serde_json::Value;

/// Both simulators: four seconds of the scenario's intruder at a millisecond step.
const RUN: [&str; 4] = ["--dt", "0.001", "--duration", "4"];

/// The offline and the lockstep report of `scenario` with `flags`, checked equal.
fn both(scenario: &str, flags: &[&str]) -> Value {
    let path = kit::scenario(scenario);
    let flags = [RUN.as_slice(), flags].concat();
    let offline = offline_report(&path, &flags);
    let distributed =
        distributed_report(RouterKind::Perimeter, &path, &[flags.as_slice(), &["--lockstep"]].concat());
    assert_same_report(&distributed, &offline);
    distributed
}

#[test]
fn the_papers_plan_on_limited_robots_misses_only_under_its_agents_alarms() {
    for accel in ["40", "15"] {
        let report = both("paper.toml", &["--robot-accel", accel]);
        let missed = report["missed"].as_u64().expect("missed");
        eprintln!(
            "robots at {accel} m/s^2 under the paper's plan: {missed} of {} crossings missed, alarms {:?}",
            report["crossings"],
            episode_reasons(&report)
        );
        assert!(missed > 0, "{accel}: the paper's law cannot be followed: {report}");
        assert_eq!(report["missed_unexpected"], 0, "{accel}: every miss under an alarm");
        assert_eq!(
            report["late"],
            serde_json::json!([]),
            "{accel}: nothing was late, no lateness was published"
        );
        for miss in report["crossing_events"]
            .as_array()
            .expect("crossings")
            .iter()
            .filter(|c| c["defender"].is_null())
        {
            let alarms = miss["alarms"].as_array().expect("a crossing's alarms");
            assert!(
                miss["unguaranteed"] == true && alarms.iter().any(|a| a == "not_following" || a == "outside"),
                "{accel}: the miss is announced by the defender's own monitors: {miss}"
            );
        }
        assert!(
            episode_reasons(&report).contains(&"not_following".to_string()),
            "{accel}: {:?}",
            episode_reasons(&report)
        );
    }
}

#[test]
fn plans_made_for_the_declared_limits_miss_nothing() {
    for name in ["accel-40.toml", "accel-15.toml"] {
        let report = both(name, &[]);
        assert!(report["crossings"].as_u64() > Some(0), "{name}: the intruder crosses");
        assert_eq!(report["missed"], 0, "{name}: {report}");
        assert_eq!(report["alarms"], serde_json::json!([]), "{name}: robots that follow raise nothing");
    }
}

/// The plan for 40 m/s² on robots that reach only 15: the agents notice that their robots do
/// not follow, and the alarm stands on their stretches.
#[test]
fn robots_weaker_than_declared_are_noticed() {
    let report = both("accel-40.toml", &["--robot-accel", "15"]);
    assert_eq!(report["missed_unexpected"], 0, "{report}");
    assert!(
        episode_reasons(&report).contains(&"not_following".to_string()),
        "{:?}",
        episode_reasons(&report)
    );
}
