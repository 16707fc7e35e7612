//! `perimeter plan` with the robust guarantee (`docs/robust-control.md`) as a process: the
//! paper fleet's largest tolerable latency with and without a `[control]` budget, the
//! scenario's `[control]` errors, and the refusal of a period the law cannot run at.

mod kit;

use kit::{assert_refused, paper, plan, scenario, TempDir};

/// The paper's scenario with `table` appended, in a file of its own (removed on drop).
struct Variant {
    _dir: TempDir,
    path: std::path::PathBuf,
}

impl Variant {
    fn paper_with(table: &str) -> Self {
        let dir = TempDir::new("robust");
        let paper = std::fs::read_to_string(paper()).expect("read paper.toml");
        let path = dir.write("scenario.toml", &format!("{paper}\n{table}\n"));
        Self { _dir: dir, path }
    }
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// robust-control.md section 9: the largest latency of each placement at a 1 ms period, ms.
const TAU_MAX_AT_1_MS: [(&str, f64); 9] = [
    ("d1", 4.7824),
    ("d2", 6.0429),
    ("d3", 6.0429),
    ("d4", 7.9910),
    ("d5", 7.9910),
    ("d6", 7.9910),
    ("d7", 16.1500),
    ("d8", 8.9000),
    ("d9", 6.1500),
];

#[test]
fn the_robust_paper_scenario_reports_4_78_ms_and_both_capacities() {
    let output = plan(&scenario("paper-robust.toml"), true);
    assert_eq!(output.code, Some(0), "{}", output.stderr);
    let report = output.stdout_json();
    assert_eq!(report["feasible"], true);
    assert_eq!(report["control"]["period"], 0.001);
    assert_eq!(report["control"]["latency_budget"], 0.004);
    let fleet = report["max_latency"].as_f64().unwrap();
    assert!(close(fleet, 4.7824e-3, 5e-8), "the fleet tolerates {fleet} s");
    let assignments = report["assignments"].as_array().unwrap();
    for (id, tau_ms) in TAU_MAX_AT_1_MS {
        let a = assignments.iter().find(|a| a["defender"] == id).unwrap_or_else(|| panic!("{id} missing"));
        let tau = a["max_latency"].as_f64().unwrap();
        assert!(close(tau * 1e3, tau_ms, 2e-4), "{id}: {tau} s");
        let (nominal, robust) = (a["capacity"].as_f64().unwrap(), a["robust_capacity"].as_f64().unwrap());
        assert!(robust < nominal && a["length"].as_f64().unwrap() < robust, "{id}: {a}");
        let (gamma, gamma_max) = (a["gamma"].as_f64().unwrap(), a["gamma_max"].as_f64().unwrap());
        assert!(gamma <= gamma_max && gamma_max == 1000.0, "{id}: {a}");
    }
    let d1 = assignments.iter().find(|a| a["defender"] == "d1").unwrap();
    assert!(close(d1["robust_capacity"].as_f64().unwrap(), 6.0887, 5e-5), "{d1}");
    assert!(close(d1["capacity"].as_f64().unwrap(), 6.6553, 5e-5), "{d1}");

    let output = plan(&scenario("paper-robust.toml"), false);
    assert_eq!(output.code, Some(0));
    let text = &output.stdout;
    assert!(text.contains("control: period 1 ms, latency budget 4 ms"), "{text}");
    assert!(text.contains("l* robust") && text.contains("6.0887"), "{text}");
    let verdict = text.lines().last().unwrap();
    assert!(verdict.starts_with("verdict: feasible: 9 defender(s)"), "{verdict}");
    assert!(verdict.ends_with("largest tolerable latency 4.7824 ms at the 1 ms period (d1)"), "{verdict}");
}

#[test]
fn the_paper_scenario_reports_its_tolerable_latency_for_a_vanishing_period() {
    let output = plan(&scenario("paper.toml"), true);
    assert_eq!(output.code, Some(0));
    let report = output.stdout_json();
    assert!(report["control"].is_null(), "{}", report["control"]);
    let fleet = report["max_latency"].as_f64().unwrap();
    // δ_max of robot 1: 4.7824 ms of latency at a 1 ms period, or any split of 5.7824 ms.
    assert!(close(fleet, 5.7824e-3, 5e-8), "{fleet}");
    for a in report["assignments"].as_array().unwrap() {
        assert_eq!(a["capacity"], a["robust_capacity"], "{a}");
        assert!(a["gamma_max"].is_null());
    }
    let text = plan(&scenario("paper.toml"), false).stdout;
    assert!(text.contains("control: none: the paper's continuous-time law"), "{text}");
    let verdict = text.lines().last().unwrap();
    assert!(
        verdict
            .ends_with("largest tolerable latency 5.7824 ms for a period -> 0, less the control period (d1)"),
        "{verdict}"
    );
}

#[test]
fn a_period_the_law_cannot_run_at_is_refused_naming_the_largest_admissible_one() {
    let variant = Variant::paper_with("[control]\nperiod = 0.002\nlatency_budget = 0.004");
    assert_refused(
        "a 2 ms period",
        &plan(&variant.path, true),
        &[
            "defender d1: stretch length 6 is not below its robust capacity l* = 5.9753",
            "control.period = 0.002 s",
            "(nominal l* = 6.6553)",
            "the largest admissible period is 1.7824 ms",
        ],
    );
}

#[test]
fn a_latency_budget_no_period_can_accommodate_is_refused() {
    let variant = Variant::paper_with("[control]\nperiod = 0.001\nlatency_budget = 0.009");
    assert_refused(
        "a 9 ms budget",
        &plan(&variant.path, false),
        &["defender d1:", "robust capacity l* = 5.522", "no period is admissible", "delta_max = 5.7824 ms"],
    );
}

#[test]
fn control_errors_are_one_line_naming_the_field() {
    for (table, expected) in [
        ("[control]\nperiod = 0.0\nlatency_budget = 0.004", "control.period must be positive, got 0"),
        ("[control]\nperiod = 0.001\nlatency_budget = -1.0", "control.latency_budget must not be negative"),
        ("[control]\nperiod = 0.001", "missing field `latency_budget`"),
        ("[control]\nperiod = 0.001\nlatency_budget = 0.0\ndelay = 1.0", "unknown field `delay`"),
    ] {
        let variant = Variant::paper_with(table);
        assert_refused(table, &plan(&variant.path, false), &[expected]);
    }
}
