//! `perimeter plan` as a process: the paper's scenario reproduced, automatic placement, the
//! exit statuses (0 feasible, 3 infeasible, 1 invalid), and one test per kind of bad input,
//! each checking the one-line message on stderr.

mod plan_cli;

use plan_cli::{assert_refused, json_of, plan, scenario_path, TempDir};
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
    let output = plan(&scenario_path("paper.toml"), true);
    assert_eq!(output.status.code(), Some(0), "{}", String::from_utf8_lossy(&output.stderr));
    let report = json_of(&output);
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
    let output = plan(&scenario_path("paper.toml"), false);
    assert_eq!(output.status.code(), Some(0));
    let text = String::from_utf8_lossy(&output.stdout);
    assert!(text.contains("6.6553") && text.contains("4.442"), "{text}");
    let verdict = text.lines().last().unwrap();
    assert!(verdict.starts_with("verdict: feasible: 9 defender(s)"), "{verdict}");
}

/// Every side of `vertices` is tiled, in order, by the report's subsegments and uncovered
/// stretches; every subsegment satisfies `2s <= ℓ < ℓ*`; each defender appears once.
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
    let output = plan(&scenario_path("paper-auto.toml"), true);
    assert_eq!(output.status.code(), Some(0), "{}", String::from_utf8_lossy(&output.stderr));
    let report = json_of(&output);
    assert_eq!(report["feasible"], true);
    let vertices = [[-6.0, 5.196152], [-3.0, 0.0], [3.0, 0.0], [6.0, 5.196152], [0.0, 3.464102]];
    check_cover(&report, &vertices);
    assert_eq!(report["search"]["method"], "exact");
    assert!(report["assignments"].as_array().unwrap().iter().all(|a| a["initially_safe"] == true));
}

#[test]
fn the_mixed_square_is_feasible() {
    let output = plan(&scenario_path("square-mixed.toml"), true);
    assert_eq!(output.status.code(), Some(0), "{}", String::from_utf8_lossy(&output.stderr));
    let report = json_of(&output);
    check_cover(&report, &[[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]);
    let sprinter =
        report["assignments"].as_array().unwrap().iter().find(|a| a["defender"] == "sprinter").unwrap();
    assert!(sprinter["capacity"].is_null(), "v_D = v_A has no capacity limit");
}

#[test]
fn an_infeasible_fleet_exits_3_and_reports_the_uncovered_stretches() {
    let output = plan(&scenario_path("infeasible.toml"), true);
    assert_eq!(output.status.code(), Some(3), "{}", String::from_utf8_lossy(&output.stderr));
    let report = json_of(&output);
    assert_eq!(report["feasible"], false);
    let uncovered = report["uncovered"].as_array().unwrap();
    assert!(!uncovered.is_empty());
    for s in uncovered {
        for key in ["side", "from", "to", "length"] {
            assert!(!s[key].is_null(), "{key} missing in {s}");
        }
    }
    let table = plan(&scenario_path("infeasible.toml"), false);
    assert_eq!(table.status.code(), Some(3));
    let text = String::from_utf8_lossy(&table.stdout);
    assert!(text.contains("more capacity: one more defender with l* >"), "{text}");
    assert!(text.lines().last().unwrap().starts_with("verdict: INFEASIBLE"), "{text}");
}

#[test]
fn an_over_capacity_subsegment_is_refused_naming_the_defender_its_length_and_capacity() {
    let text = replaced(
        "segment = [[3.0, 0.0], [1.0, 0.0]]\nposition = [2.0, 0.0]",
        "segment = [[0.0, 0.0], [6.8, 0.0]]",
    )
    .replace("[4.0, 0.0], [4.0, 4.0], [0.0, 4.0]]", "[6.8, 0.0], [6.8, 6.8], [0.0, 6.8]]");
    assert_invalid(
        "over capacity",
        &text,
        "defender a: subsegment length 6.8 is not below its capacity l* = 6.6553",
    );
}

#[test]
fn planner_refusals() {
    let segment = "segment = [[3.0, 0.0], [1.0, 0.0]]\nposition = [2.0, 0.0]";
    assert_invalid(
        "shorter than the span",
        &replaced(segment, "segment = [[1.0, 0.0], [1.8, 0.0]]"),
        "defender a: subsegment length 0.8 is shorter than its span 2s = 1",
    );
    let overlap = replaced(
        "max_speed = 7.0\nguard = 0.5\n",
        "max_speed = 7.0\nguard = 0.5\nsegment = [[2.5, 0.0], [4.0, 0.0]]\n",
    );
    assert_invalid("overlap", &overlap, "defenders a and b overlap on side 0");
}

#[test]
fn toml_errors_carry_line_and_column() {
    assert_invalid("syntax", &replaced("max_speed = 10.0", "max_speed = 10.0.0"), "line 4, column 17:");
    assert_invalid(
        "type",
        &replaced("max_speed = 10.0", "max_speed = \"fast\""),
        "line 4, column 13: invalid type",
    );
    assert_invalid(
        "three numbers for a point",
        &replaced("[4.0, 0.0], [4.0, 4.0]", "[4.0, 0.0, 1.0], [4.0, 4.0]"),
        "a point is [x, y], got 3 numbers",
    );
}

#[test]
fn unknown_keys_are_named() {
    assert_invalid("top level", &format!("colour = 1\n{BASE}"), "unknown field `colour`");
    assert_invalid(
        "intruder",
        &replaced("epsilon = 0.001", "epsilon = 0.001\nspeed = 3.0"),
        "unknown field `speed`",
    );
    assert_invalid("defender", &replaced("id = \"b\"", "id = \"b\"\nradius = 1.0"), "unknown field `radius`");
    assert_invalid("sim", &format!("{BASE}\n[sim]\nsteps = 10\n"), "unknown field `steps`");
    assert_invalid(
        "motion",
        &replaced("position = [2.0, 9.0]", "position = [2.0, 9.0]\nrepeat = true"),
        "unknown field `repeat`",
    );
    assert_invalid(
        "motion kind",
        &replaced("kind = \"still\"", "kind = \"teleport\""),
        "unknown variant `teleport`",
    );
}

#[test]
fn missing_fields_are_named() {
    assert_invalid("epsilon", &replaced("epsilon = 0.001\n", ""), "missing field `epsilon` in [intruder]");
    assert_invalid("id", &replaced("id = \"b\"\n", ""), "missing field `id` in [[defender]]");
    assert_invalid(
        "guard",
        &replaced("max_speed = 7.0\nguard = 0.5\n", "max_speed = 7.0\n"),
        "missing field `guard`",
    );
    let no_perimeter =
        replaced("[perimeter]\nvertices = [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]]\n", "");
    assert_invalid("perimeter", &no_perimeter, "missing field `perimeter`");
}

#[test]
fn bad_polygons_are_refused() {
    let vertices = "vertices = [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]]";
    let cases = [
        (
            "too few",
            "vertices = [[0.0, 0.0], [4.0, 0.0]]",
            "perimeter.vertices: the perimeter needs at least 3 vertices, got 2",
        ),
        (
            "repeated",
            "vertices = [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [4.0, 0.0]]",
            "perimeter.vertices: vertices 1 and 3 are the same point",
        ),
        (
            "collinear",
            "vertices = [[0.0, 0.0], [2.0, 0.0], [4.0, 0.0], [4.0, 4.0]]",
            "perimeter.vertices: vertex 1 is collinear",
        ),
        (
            "crossing",
            "vertices = [[0.0, 0.0], [4.0, 4.0], [4.0, 0.0], [0.0, 4.0]]",
            "perimeter.vertices: the perimeter crosses itself",
        ),
    ];
    for (case, bad, expected) in cases {
        assert_invalid(case, &replaced(vertices, bad), expected);
    }
}

#[test]
fn non_finite_numbers_are_refused() {
    let cases = [
        (
            "vertex",
            "[4.0, 4.0], [0.0, 4.0]",
            "[4.0, nan], [0.0, 4.0]",
            "perimeter.vertices[2] must be a finite point, got [4, NaN]",
        ),
        ("v_A", "max_speed = 10.0", "max_speed = inf", "intruder.max_speed must be a finite number, got inf"),
        ("epsilon", "epsilon = 0.001", "epsilon = nan", "intruder.epsilon must be a finite number, got NaN"),
        (
            "v_D",
            "max_speed = 7.0",
            "max_speed = nan",
            "defender b: max_speed must be a finite number, got NaN",
        ),
        (
            "guard",
            "max_speed = 7.0\nguard = 0.5",
            "max_speed = 7.0\nguard = -inf",
            "defender b: guard must be a finite number",
        ),
        (
            "segment",
            "[[3.0, 0.0], [1.0, 0.0]]",
            "[[3.0, 0.0], [inf, 0.0]]",
            "defender a: segment end must be a finite point",
        ),
        (
            "position",
            "position = [2.0, 0.0]",
            "position = [nan, 0.0]",
            "defender a: position must be a finite point",
        ),
        (
            "motion",
            "position = [2.0, 9.0]",
            "position = [2.0, -inf]",
            "intruder.motion.position must be a finite point",
        ),
    ];
    for (case, from, to, expected) in cases {
        assert_invalid(case, &replaced(from, to), expected);
    }
    assert_invalid("sim", &format!("{BASE}\n[sim]\ndt = nan\n"), "sim.dt must be a finite number, got NaN");
}

#[test]
fn bad_placements_are_refused() {
    let segment = "segment = [[3.0, 0.0], [1.0, 0.0]]";
    assert_invalid(
        "two sides",
        &replaced(segment, "segment = [[3.0, 0.0], [4.0, 1.0]]"),
        "defender a: segment [[3, 0], [4, 1]] does not lie on one side of the perimeter",
    );
    assert_invalid(
        "off the side",
        &replaced(segment, "segment = [[3.0, 0.01], [1.0, 0.0]]"),
        "does not lie on one side",
    );
    assert_invalid(
        "zero length",
        &replaced(segment, "segment = [[2.0, 0.0], [2.0005, 0.0]]"),
        "defender a: segment [[2, 0], [2.0005, 0]] has zero length",
    );
    assert_invalid(
        "position off",
        &replaced("position = [2.0, 0.0]", "position = [3.5, 0.0]"),
        "defender a: position [3.5, 0] is not on its segment",
    );
    let alone =
        replaced("max_speed = 7.0\nguard = 0.5\n", "max_speed = 7.0\nguard = 0.5\nposition = [1.0, 4.0]\n");
    assert_invalid("position without segment", &alone, "defender b: position needs a segment");
}

#[test]
fn fleet_errors_name_the_defender() {
    assert_invalid(
        "duplicate",
        &replaced("id = \"b\"", "id = \"a\""),
        "defender id a is used twice (defenders #1 and #2)",
    );
    assert_invalid("empty id", &replaced("id = \"b\"", "id = \"\""), "defender #2: id is empty");
    assert_invalid(
        "faster than the intruder",
        &replaced("max_speed = 7.0", "max_speed = 12.0"),
        "defender b: defender speed v_D = 12 exceeds the intruder speed v_A = 10",
    );
    assert_invalid(
        "guard too small",
        &replaced("max_speed = 7.0\nguard = 0.5", "max_speed = 7.0\nguard = 0.0005"),
        "defender b: guard s = 0.0005 must exceed epsilon * v_D / v_A",
    );
    assert_invalid(
        "zero speed",
        &replaced("max_speed = 7.0", "max_speed = 0.0"),
        "defender b: max_speed must be positive, got 0",
    );
}

#[test]
fn sim_settings_are_checked() {
    assert_invalid("dt zero", &format!("{BASE}\n[sim]\ndt = 0.0\n"), "sim.dt must be positive, got 0");
    assert_invalid(
        "duration negative",
        &format!("{BASE}\n[sim]\nduration = -1.0\n"),
        "sim.duration must be positive, got -1",
    );
    assert_invalid(
        "dt above duration",
        &format!("{BASE}\n[sim]\nduration = 1.0\ndt = 2.0\n"),
        "sim.dt = 2 exceeds sim.duration = 1",
    );
}

#[test]
fn motion_parameters_are_checked() {
    let still = "kind = \"still\"\nposition = [2.0, 9.0]\n";
    let waypoints = |body: &str| replaced(still, &format!("kind = \"waypoints\"\n{body}\n"));
    assert_invalid(
        "no waypoint",
        &waypoints("points = []\nspeed = 3.0"),
        "intruder.motion.points needs at least 1 waypoint",
    );
    assert_invalid(
        "zero speed",
        &waypoints("points = [[0.0, 9.0]]\nspeed = 0.0"),
        "intruder.motion.speed must be positive, got 0",
    );
    assert_invalid(
        "too fast",
        &waypoints("points = [[0.0, 9.0]]\nspeed = 12.0"),
        "intruder.motion.speed = 12 exceeds intruder.max_speed = 10",
    );
    let lissajous = |amplitude: &str, frequency: &str| {
        let body = format!(
            "kind = \"lissajous\"\namplitude = {amplitude}\nfrequency = {frequency}\ncenter = [2.0, 2.0]\ntheta0 = 0.0\nspeed = 5.0\n"
        );
        replaced(still, &body)
    };
    assert_invalid(
        "amplitude",
        &lissajous("[5.0, nan]", "[1.0, 1.0]"),
        "intruder.motion.amplitude must be a finite point",
    );
    assert_invalid(
        "frequency",
        &lissajous("[5.0, 5.0]", "[inf, 1.0]"),
        "intruder.motion.frequency must be a finite point",
    );
    assert_invalid("still curve", &lissajous("[0.0, 5.0]", "[1.0, 0.0]"), "the curve does not move");
}

#[test]
fn an_unreadable_file_is_named() {
    let dir = TempDir::new("missing");
    let path = dir.0.join("absent.toml");
    let output = plan(&path, false);
    assert_eq!(output.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    assert!(stderr.contains(&format!("error: cannot read {}", path.display())), "{stderr}");
}
