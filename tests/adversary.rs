//! The adversarial intruder against the distributed runtime with injected latency: agent
//! processes, the coordinator and a lockstep sim bridge that delays, jitters and drops the
//! samples and commands it exchanges with them (the same model as `perimeter simulate`).
//!
//! The adversary must get through the paper's law once samples are a couple of milliseconds
//! old (so it is a real adversary), and must not get through the robust plan whose budget
//! covers the latency. Where it gets through, it does so on stretches the bridge had measured
//! late, with the alarm in force: no miss is unexpected. With a fixed sample delay the
//! bridge's network is the offline simulator's, so each run must also give exactly the offline
//! report for the same flags.

mod kit;

use kit::lockstep::{assert_same_report, distributed_report};
use kit::*;
use serde_json::Value;

/// The run both simulators make: the adversary from where the scenario's intruder starts.
const RUN: [&str; 6] = ["--dt", "0.001", "--duration", "3", "--motion", "adversarial"];

/// The robust plan's law, as `simulate` must be told it (the scenario's `[control]`).
const ROBUST_LAW: [&str; 6] = ["--law", "robust", "--budget-latency", "4ms", "--budget-period", "1ms"];

fn first_miss(report: &Value) -> Option<f64> {
    report["crossing_events"].as_array()?.iter().find(|e| e["defender"].is_null())?["time"].as_f64()
}

#[test]
fn the_adversary_beats_the_papers_law_through_a_delaying_network() {
    let paper = scenario("paper.toml");
    let network = ["--latency", "2ms", "--command-jitter", "1ms", "--command-loss", "0.05", "--seed", "7"];
    let distributed = distributed_report(
        RouterKind::Perimeter,
        &paper,
        &[RUN.as_slice(), &network, &["--lockstep"]].concat(),
    );
    let offline = offline_report(&paper, &[RUN.as_slice(), &network].concat());
    assert_same_report(&distributed, &offline);
    let missed = distributed["missed"].as_u64().unwrap();
    eprintln!(
        "paper's law, 2 ms samples: {missed} of {} crossings missed, first at {:?} s",
        distributed["crossings"],
        first_miss(&distributed)
    );
    assert!(missed > 0, "the adversary gets through the paper's law with 2 ms old samples");
    assert_announced(&distributed);
    let emulated = &distributed["bridge"]["network"];
    assert!(emulated["commands"]["lost"].as_u64().unwrap() > 0, "commands were dropped: {emulated}");
    assert_eq!(emulated["samples"]["latency"], 0.002);
}

#[test]
fn the_adversary_does_not_beat_the_robust_plan_within_its_budget() {
    let robust = scenario("paper-robust.toml");
    // 2 + 1 ms: the sample behind each command is 3 ms old when it acts, and the pose behind it
    // up to 1 ms of the defender's motion off (A4): the budget's 4 ms.
    let network = ["--latency", "2ms", "--command-latency", "1ms"];
    let distributed = distributed_report(
        RouterKind::Perimeter,
        &robust,
        &[RUN.as_slice(), &network, &["--lockstep"]].concat(),
    );
    let offline = offline_report(&robust, &[RUN.as_slice(), &network, &ROBUST_LAW].concat());
    assert_same_report(&distributed, &offline);
    assert!(distributed["crossings"].as_u64().unwrap() > 0, "the adversary crosses");
    assert_eq!(distributed["missed"], 0, "within its budget the robust plan intercepts every crossing");
    // Late only for the first millisecond, before the first command crossed its 1 ms link.
    for e in distributed["late"].as_array().expect("late episodes") {
        assert!(e["from"] == 0.0 && e["to"].as_f64() <= Some(0.0011) && e["uncommanded"] == true, "{e}");
    }
    let observed = &distributed["bridge"]["network"]["observed"];
    let age = observed["max_sample_age"].as_f64().unwrap();
    eprintln!(
        "robust plan, 2 + 1 ms: {} crossings, none missed; oldest sample at a command's effect {:.3} ms",
        distributed["crossings"],
        age * 1e3
    );
    assert!((age - 0.003).abs() < 1e-9, "the emulated network delays by 3 ms in all: {observed}");
    assert_eq!(distributed["bridge"]["degraded_commands"], 0, "every sample was within the lease's budget");
}

#[test]
fn beyond_its_budget_the_robust_plans_agents_raise_the_alarm_and_the_adversary_gets_through() {
    let robust = scenario("paper-robust.toml");
    let network = ["--latency", "8ms"];
    let distributed = distributed_report(
        RouterKind::Perimeter,
        &robust,
        &[RUN.as_slice(), &network, &["--lockstep"]].concat(),
    );
    let degraded = distributed["bridge"]["degraded_commands"].as_u64().unwrap();
    eprintln!(
        "robust plan, 8 ms samples: {} missed of {}, {degraded} degraded commands",
        distributed["missed"], distributed["crossings"]
    );
    assert!(degraded > 0, "8 ms old samples are over the 4 ms budget: the agents say so");
    assert!(distributed["missed"].as_u64().unwrap() > 0, "outside its budget the plan can be beaten");
    assert_announced(&distributed);
}

/// Every miss of `report` was expected, on a stretch measured late, and the late episodes
/// cover every defender.
fn assert_announced(report: &Value) {
    assert_misses_announced_late(report);
    let late = report["late"].as_array().expect("late episodes");
    let mut who: Vec<&str> = late.iter().filter_map(|e| e["defender"].as_str()).collect();
    who.dedup();
    assert_eq!(who.len(), 9, "every defender was late: {late:?}");
}

/// The late loop on the run's clock: 30 ms on every command under the paper's law.
#[test]
fn a_late_loop_on_the_run_clock_announces_every_miss() {
    let paper = scenario("paper.toml");
    let network = ["--command-latency", "30ms"];
    let distributed = distributed_report(
        RouterKind::Perimeter,
        &paper,
        &[RUN.as_slice(), &network, &["--lockstep"]].concat(),
    );
    let offline = offline_report(&paper, &[RUN.as_slice(), &network].concat());
    assert_same_report(&distributed, &offline);
    assert_eq!(distributed["late"], offline["late"], "the same late episodes as offline");
    assert!(distributed["missed"].as_u64().unwrap() > 0, "30 ms is plenty for the adversary");
    assert_announced(&distributed);
}
