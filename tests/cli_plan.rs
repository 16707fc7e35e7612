//! `perimeter plan` as a process: the paper's scenario reproduced, automatic placement, the
//! exit statuses (0 feasible, 3 infeasible, 1 invalid), and a few refusals checking that bad
//! input becomes one line on stderr (each kind of bad input is unit-tested in `planner`).

mod kit;

use kit::{assert_refused, plan, scenario, TempDir};
use serde_json::Value;

/// A valid scenario to break: a 4 x 4 square, one placed defender and one for the planner.
const BASE: &str = r#"name = "square"

[intruder]
max_speed = 10.0
epsilon = 0.001

[intruder.motion]
kind = "still"
position = [2.0, 9.0]

[perimeter]
vertices = [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]]

[[defender]]
id = "a"
max_speed = 8.5
guard = 0.5
segment = [[3.0, 0.0], [1.0, 0.0]]
position = [2.0, 0.0]

[[defender]]
id = "b"
max_speed = 7.0
guard = 0.5
"#;

fn replaced(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "{from:?} is not in BASE");
    BASE.replacen(from, to, 1)
}

/// Runs `perimeter plan` on `text` and checks: exit 1, stderr one line starting with
/// `error: `, naming `expected`, no panic, nothing on stdout.
fn assert_invalid(case: &str, text: &str, expected: &str) {
    let dir = TempDir::new("invalid");
    let path = dir.write("scenario.toml", text);
    assert_refused(case, &plan(&path, false), &[expected]);
}

#[test]
fn the_paper_scenario_reproduces_table_one_and_is_accepted() {
    let output = plan(&scenario("paper.toml"), true);
    assert_eq!(output.code, Some(0), "{}", output.stderr);
    let report = output.stdout_json();
    assert_eq!(report["feasible"], true);
    assert_eq!(report["intruder"]["max_speed"], 10.0);
    assert_eq!(report["intruder"]["epsilon"], 0.001);
    assert_eq!(report["uncovered"].as_array().unwrap().len(), 0);
    assert_eq!(report["unused"].as_array().unwrap().len(), 0);
    let table_one = [
        ("d1", 6.6553),
        ("d2", 3.3287),
        ("d3", 3.3287),
        ("d4", 2.2198),
        ("d5", 2.2198),
        ("d6", 2.2198),
        ("d7", 6.6642),
        ("d8", 4.4420),
        ("d9", 2.2198),
    ];
    let assignments = report["assignments"].as_array().unwrap();
    assert_eq!(assignments.len(), 9);
    for (id, capacity) in table_one {
        let a = assignments.iter().find(|a| a["defender"] == id).unwrap_or_else(|| panic!("{id} missing"));
        let got = a["capacity"].as_f64().unwrap();
        assert!((got - capacity).abs() < 5e-5, "{id}: l* = {got}, Table I says {capacity}");
        assert_eq!(a["initially_safe"], true, "{id}");
        assert!(a["gamma"].as_f64().unwrap() > 0.0 && a["detection_distance"].as_f64().unwrap() > 0.0);
        for key in ["side", "from", "to", "length", "position"] {
            assert!(!a[key].is_null(), "{id}: {key} missing");
        }
    }
    // The paper's lengths: 6, 3, 3, 2, 2, 2, 6.245, 4.2, 2.045.
    let length =
        |id: &str| assignments.iter().find(|a| a["defender"] == id).unwrap()["length"].as_f64().unwrap();
    for (id, expected) in [("d1", 6.0), ("d2", 3.0), ("d4", 2.0), ("d7", 6.245), ("d8", 4.2), ("d9", 2.045)] {
        assert!((length(id) - expected).abs() < 1e-3, "{id}: {}", length(id));
    }
}

#[test]
fn the_paper_table_ends_with_a_feasible_verdict() {
    let output = plan(&scenario("paper.toml"), false);
    assert_eq!(output.code, Some(0));
    let text = &output.stdout;
    assert!(text.contains("6.6553") && text.contains("4.442"), "{text}");
    let verdict = text.lines().last().unwrap();
    assert!(verdict.starts_with("verdict: feasible: 9 defender(s)"), "{verdict}");
}

/// Every side of `vertices` is tiled, in order, by the report's stretches and uncovered
/// stretches; every stretch satisfies `2s <= ℓ < ℓ*`; each defender appears once.
fn check_cover(report: &Value, vertices: &[[f64; 2]]) {
    let point = |v: &Value| [v[0].as_f64().unwrap(), v[1].as_f64().unwrap()];
    let mut seen = std::collections::HashSet::new();
    let mut pieces: Vec<(usize, [f64; 2], [f64; 2])> = Vec::new();
    for a in report["assignments"].as_array().unwrap() {
        assert!(seen.insert(a["defender"].as_str().unwrap().to_string()), "{} twice", a["defender"]);
        let length = a["length"].as_f64().unwrap();
        assert!(length >= 2.0 * a["guard"].as_f64().unwrap(), "{a}");
        if let Some(capacity) = a["capacity"].as_f64() {
            assert!(length < capacity, "{a}");
        }
        pieces.push((a["side"].as_u64().unwrap() as usize, point(&a["from"]), point(&a["to"])));
    }
    for s in report["uncovered"].as_array().unwrap() {
        pieces.push((s["side"].as_u64().unwrap() as usize, point(&s["from"]), point(&s["to"])));
    }
    let n = vertices.len();
    for side in 0..n {
        let (start, end) = (vertices[side], vertices[(side + 1) % n]);
        let along = |p: [f64; 2]| ((p[0] - start[0]).powi(2) + (p[1] - start[1]).powi(2)).sqrt();
        let mut on_side: Vec<_> =
            pieces.iter().filter(|p| p.0 == side).map(|p| (along(p.1), along(p.2))).collect();
        on_side.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut reached = 0.0;
        for (from, to) in on_side {
            assert!(
                (from - reached).abs() < 1e-6,
                "side {side}: gap or overlap at {from} (reached {reached})"
            );
            reached = to;
        }
        assert!((reached - along(end)).abs() < 1e-6, "side {side}: covered to {reached}");
    }
}

#[test]
fn the_paper_fleet_without_placements_gets_a_valid_cover() {
    let output = plan(&scenario("paper-auto.toml"), true);
    assert_eq!(output.code, Some(0), "{}", output.stderr);
    let report = output.stdout_json();
    assert_eq!(report["feasible"], true);
    let vertices = [[-6.0, 5.196152], [-3.0, 0.0], [3.0, 0.0], [6.0, 5.196152], [0.0, 3.464102]];
    check_cover(&report, &vertices);
    assert_eq!(report["search"]["method"], "exact");
    assert!(report["assignments"].as_array().unwrap().iter().all(|a| a["initially_safe"] == true));
}

#[test]
fn the_mixed_square_is_feasible() {
    let output = plan(&scenario("square-mixed.toml"), true);
    assert_eq!(output.code, Some(0), "{}", output.stderr);
    let report = output.stdout_json();
    check_cover(&report, &[[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]);
    let sprinter =
        report["assignments"].as_array().unwrap().iter().find(|a| a["defender"] == "sprinter").unwrap();
    assert!(sprinter["capacity"].is_null(), "v_D = v_A has no capacity limit");
}

#[test]
fn an_infeasible_fleet_exits_3_and_reports_the_uncovered_stretches() {
    let output = plan(&scenario("infeasible.toml"), true);
    assert_eq!(output.code, Some(3), "{}", output.stderr);
    let report = output.stdout_json();
    assert_eq!(report["feasible"], false);
    let uncovered = report["uncovered"].as_array().unwrap();
    assert!(!uncovered.is_empty());
    for s in uncovered {
        for key in ["side", "from", "to", "length"] {
            assert!(!s[key].is_null(), "{key} missing in {s}");
        }
    }
    let table = plan(&scenario("infeasible.toml"), false);
    assert_eq!(table.code, Some(3));
    let text = &table.stdout;
    assert!(text.contains("more capacity: one more defender with l* >"), "{text}");
    assert!(text.lines().last().unwrap().starts_with("verdict: INFEASIBLE"), "{text}");
}

#[test]
fn an_over_capacity_stretch_is_refused_naming_the_defender_its_length_and_capacity() {
    let text = replaced(
        "segment = [[3.0, 0.0], [1.0, 0.0]]\nposition = [2.0, 0.0]",
        "segment = [[0.0, 0.0], [6.8, 0.0]]",
    )
    .replace("[4.0, 0.0], [4.0, 4.0], [0.0, 4.0]]", "[6.8, 0.0], [6.8, 6.8], [0.0, 6.8]]");
    assert_invalid(
        "over capacity",
        &text,
        "defender a: stretch length 6.8 is not below its capacity l* = 6.6553",
    );
}

/// One refusal per stage of reading a scenario, through the process: TOML, validation, the
/// fleet. Every kind of bad input is tested where it is detected, in the planner's unit tests
/// (`planner/src/scenario/tests.rs`, `planner/src/plan/tests.rs`); here only that the binary
/// turns each into exit 1 and one `error: ` line naming the problem.
#[test]
fn bad_scenarios_are_refused_in_one_line() {
    let cases = [
        ("syntax", replaced("max_speed = 10.0", "max_speed = 10.0.0"), "line 4, column 17:"),
        ("unknown key", format!("colour = 1\n{BASE}"), "unknown field `colour`"),
        (
            "non-finite number",
            replaced("epsilon = 0.001", "epsilon = nan"),
            "intruder.epsilon must be a finite number, got NaN",
        ),
        (
            "bad polygon",
            replaced("[4.0, 0.0], [4.0, 4.0], [0.0, 4.0]]", "[4.0, 4.0], [4.0, 0.0], [0.0, 4.0]]"),
            "perimeter.vertices: the perimeter crosses itself",
        ),
        (
            "duplicate id",
            replaced("id = \"b\"", "id = \"a\""),
            "defender id a is used twice (defenders #1 and #2)",
        ),
    ];
    for (case, text, expected) in cases {
        assert_invalid(case, &text, expected);
    }
}

#[test]
fn an_unreadable_file_is_named() {
    let dir = TempDir::new("missing");
    let path = dir.join("absent.toml");
    let output = plan(&path, false);
    assert_eq!(output.code, Some(1));
    let stderr = output.stderr;
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    assert!(stderr.contains(&format!("error: cannot read {}", path.display())), "{stderr}");
}

/// The report's assignments and uncovered stretches of one layer, as a report of their own.
fn layer_of(report: &Value, layer: u64) -> Value {
    let of = |key: &str| -> Vec<Value> {
        report[key].as_array().unwrap().iter().filter(|a| a["layer"] == layer).cloned().collect()
    };
    serde_json::json!({ "assignments": of("assignments"), "uncovered": of("uncovered") })
}

const PENTAGON: [[f64; 2]; 5] = [[-6.0, 5.196152], [-3.0, 0.0], [3.0, 0.0], [6.0, 5.196152], [0.0, 3.464102]];

#[test]
fn two_intruders_at_once_are_planned_in_two_complete_layers() {
    let output = plan(&scenario("paper-two-intruders.toml"), true);
    assert_eq!(output.code, Some(0), "{}", output.stderr);
    let report = output.stdout_json();
    assert_eq!((report["layers"].as_u64(), report["guaranteed"].as_u64()), (Some(2), Some(2)));
    assert_eq!(report["intruder"]["starts"].as_array().map(Vec::len), Some(2));
    for layer in 0..2 {
        let alone = layer_of(&report, layer);
        assert_eq!(alone["assignments"].as_array().map(Vec::len), Some(9), "layer {layer}");
        check_cover(&alone, &PENTAGON);
    }
    let table = plan(&scenario("paper-two-intruders.toml"), false);
    assert_eq!(table.code, Some(0));
    assert!(table.stdout.contains("layers: 2 (one complete cover per intruder at once)"), "{}", table.stdout);
    let verdict = table.stdout.lines().last().unwrap();
    assert!(
        verdict.contains("18 defender(s) guard the whole perimeter 2 times over, in 2 layers"),
        "{verdict}"
    );
}

#[test]
fn one_fleet_asked_for_two_intruders_exits_3_and_says_it_guarantees_one() {
    let dir = TempDir::new("layers");
    let path = dir.join("two-of-nine.toml");
    let text = kit::scenario_edited(
        "paper-auto.toml",
        &[("epsilon = 0.001\n", "epsilon = 0.001\nsimultaneous = 2\n")],
    );
    std::fs::write(&path, text).unwrap();
    let output = plan(&path, true);
    assert_eq!(output.code, Some(3), "{}", output.stderr);
    let report = output.stdout_json();
    assert_eq!((report["layers"].as_u64(), report["guaranteed"].as_u64()), (Some(2), Some(1)));
    let uncovered = report["uncovered"].as_array().unwrap();
    assert!(!uncovered.is_empty() && uncovered.iter().all(|s| s["shortfall"].as_f64() > Some(0.0)));
    let table = plan(&path, false);
    assert_eq!(table.code, Some(3));
    let verdict = table.stdout.lines().last().unwrap();
    assert!(verdict.starts_with("verdict: INFEASIBLE"), "{verdict}");
    assert!(verdict.contains("2 intruders at once need 2 complete layers (layer "), "{verdict}");
    assert!(verdict.contains("capacity short"), "{verdict}");
    assert!(verdict.contains("this fleet guarantees 1 at once"), "{verdict}");
}

#[test]
fn a_partial_layer_is_reported_as_the_stretches_covered_more_than_k_times() {
    let path = scenario("paper-partial-layer.toml");
    let output = plan(&path, true);
    assert_eq!(output.code, Some(0), "{}", output.stderr);
    let report = output.stdout_json();
    assert_eq!((report["layers"].as_u64(), report["partial_layer"].as_bool()), (Some(1), Some(true)));
    check_cover(&layer_of(&report, 0), &PENTAGON);
    let partial = layer_of(&report, 1);
    let held: f64 =
        partial["assignments"].as_array().unwrap().iter().map(|a| a["length"].as_f64().unwrap()).sum();
    let beyond = report["beyond"].as_array().unwrap();
    let reported: f64 = beyond.iter().map(|s| s["length"].as_f64().unwrap()).sum();
    assert!(held > 0.0 && (held - reported).abs() < 1e-9, "{held} held, {reported} reported beyond k");
    for a in report["assignments"].as_array().unwrap() {
        assert!(a["margin"].as_f64() >= Some(0.2 - 1e-9), "cover_margin = 0.2: {a}");
    }
    let table = plan(&path, false);
    assert!(table.stdout.contains("beyond 1 intruder(s): one more is guaranteed on "), "{}", table.stdout);
    let verdict = table.stdout.lines().last().unwrap();
    assert!(verdict.contains("guard the whole perimeter, and one intruder more on "), "{verdict}");
    // Without a partial layer nothing is covered twice, and the field says so.
    let plain = plan(&scenario("paper-auto.toml"), true).stdout_json();
    assert_eq!(
        (plain["partial_layer"].as_bool(), plain["beyond"].as_array().map(Vec::len)),
        (Some(false), Some(0))
    );
}
