use super::*;

/// A valid scenario: a 4 x 2 rectangle, two defenders (one placed, one not).
const BASE: &str = r#"
name = "rect"

[intruder]
max_speed = 10.0
epsilon = 0.001

[intruder.motion]
kind = "still"
position = [2.0, 5.0]

[perimeter]
vertices = [[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0]]

[[defender]]
id = "a"
max_speed = 8.5
guard = 0.5
segment = [[3.0, 0.0], [1.0, 0.0]]
position = [2.0, 0.0005]

[[defender]]
id = "b"
max_speed = 7.0
guard = 0.5
"#;

fn parse(text: &str) -> Result<Scenario, ScenarioError> {
    Scenario::parse(text, "test.toml")
}

/// The error message for `text`, which must be invalid, checked to be one line.
fn error(text: &str) -> String {
    match parse(text) {
        Ok(s) => panic!("accepted an invalid scenario: {s:?}"),
        Err(ScenarioError::Invalid(message)) => {
            assert!(!message.contains('\n'), "not one line: {message}");
            assert!(message.starts_with("test.toml: "), "{message}");
            message
        }
    }
}

fn assert_error(text: &str, expected: &str) {
    let message = error(text);
    assert!(message.contains(expected), "expected {expected:?} in {message:?}");
}

fn replaced(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "{from:?} is not in BASE");
    BASE.replacen(from, to, 1)
}

#[test]
fn parses_the_base_scenario() {
    let s = parse(BASE).unwrap();
    assert_eq!(s.name.as_deref(), Some("rect"));
    assert_eq!(s.polygon.side_count(), 4);
    assert_eq!(s.defenders.len(), 2);
    assert_eq!(s.sim, SimSettings { duration: 10.0, dt: 0.0001 });
    assert_eq!(s.motion, Some(MotionSpec::Still { position: Vec2::new(2.0, 5.0) }));
    let placement = s.defenders[0].placement.unwrap();
    assert_eq!(placement.side, 0);
    // Given right to left, oriented like side 0 (left to right).
    assert_eq!(placement.segment, Segment::new(Vec2::new(1.0, 0.0), Vec2::new(3.0, 0.0)));
    // Projected onto the segment.
    assert_eq!(placement.position, Some(Vec2::new(2.0, 0.0)));
    assert_eq!(s.defenders[1].placement, None);
}

#[test]
fn placements_are_projected_and_snapped_to_vertices() {
    let segment = "segment = [[3.0, 0.0], [1.0, 0.0]]";
    let text = replaced(segment, "segment = [[4.0005, 1.0], [3.9995, 2.0008]]")
        .replace("position = [2.0, 0.0005]", "position = [4.0, 1.5]");
    let placement = parse(&text).unwrap().defenders[0].placement.unwrap();
    assert_eq!(placement.side, 1);
    // (3.9995, 2.0008) is within the tolerance of vertex 2 = (4, 2): snapped onto it.
    assert_eq!(placement.segment, Segment::new(Vec2::new(4.0, 1.0), Vec2::new(4.0, 2.0)));
    assert_eq!(placement.position, Some(Vec2::new(4.0, 1.5)));
}

#[test]
fn sim_and_motion_are_optional() {
    let text = replaced("[intruder.motion]\nkind = \"still\"\nposition = [2.0, 5.0]\n", "");
    assert_eq!(parse(&text).unwrap().motion, None);
    let s = parse(&format!("{BASE}\n[sim]\nduration = 2.0\n")).unwrap();
    assert_eq!(s.sim, SimSettings { duration: 2.0, dt: 0.0001 });
}

#[test]
fn initial_positions_of_the_motions() {
    let lissajous = MotionSpec::Lissajous {
        amplitude: [5.0, 5.0],
        frequency: [5.0, 6.0],
        center: Vec2::new(0.0, 2.7713),
        theta0: 0.23,
        speed: 10.0,
    };
    let p = lissajous.initial_position();
    assert!(
        (p.x - 5.0 * 1.15f64.cos()).abs() < 1e-12 && (p.y - (5.0 * 1.38f64.sin() + 2.7713)).abs() < 1e-12
    );
    let waypoints = MotionSpec::Waypoints {
        points: vec![Vec2::new(1.0, 2.0), Vec2::new(3.0, 4.0)],
        speed: 1.0,
        repeat: false,
    };
    assert_eq!(waypoints.initial_position(), Vec2::new(1.0, 2.0));
}

#[test]
fn every_motion_kind_parses() {
    let lissajous = "kind = \"lissajous\"\namplitude = [5.0, 5.0]\nfrequency = [5, 6]\ncenter = [0.0, 2.7713]\ntheta0 = 0.23\nspeed = 10\n";
    let s = parse(&replaced("kind = \"still\"\nposition = [2.0, 5.0]\n", lissajous)).unwrap();
    assert!(matches!(s.motion, Some(MotionSpec::Lissajous { .. })));
    let waypoints = "kind = \"waypoints\"\npoints = [[0.0, 5.0], [4.0, 5.0]]\nspeed = 3.0\nrepeat = true\n";
    let s = parse(&replaced("kind = \"still\"\nposition = [2.0, 5.0]\n", waypoints)).unwrap();
    assert!(matches!(s.motion, Some(MotionSpec::Waypoints { repeat: true, .. })));
}

#[test]
fn syntax_and_type_errors_carry_line_and_column() {
    assert_error(&replaced("max_speed = 10.0", "max_speed = 10.0.0"), "line 5, column 17");
    assert_error(
        &replaced("max_speed = 10.0", "max_speed = \"fast\""),
        "line 5, column 13: invalid type: string \"fast\", expected f64",
    );
    assert_error(
        &replaced("[[0.0, 0.0], [4.0, 0.0]", "[[0.0, 0.0], [4.0, 0.0, 1.0]"),
        "line 13, column 12: a point is [x, y], got 3 numbers",
    );
}

#[test]
fn unknown_keys_are_named() {
    assert_error(&replaced("epsilon = 0.001", "epsilon = 0.001\nspeed = 3"), "unknown field `speed`");
    assert_error(
        &replaced("guard = 0.5\nsegment", "guard = 0.5\ncolour = 1\nsegment"),
        "unknown field `colour`",
    );
    assert_error(&format!("{BASE}\n[sim]\nsteps = 3\n"), "unknown field `steps`");
    assert_error(&format!("extra = 1\n{BASE}"), "unknown field `extra`");
    assert_error(
        &replaced("position = [2.0, 5.0]", "position = [2.0, 5.0]\nspeed = 2.0"),
        "unknown field `speed`",
    );
    assert_error(&replaced("kind = \"still\"", "kind = \"teleport\""), "unknown variant `teleport`");
}

#[test]
fn missing_fields_are_named() {
    assert_error(
        &replaced("epsilon = 0.001\n", ""),
        "line 4, column 1: missing field `epsilon` in [intruder]",
    );
    assert_error(&replaced("id = \"b\"\n", ""), "missing field `id` in [[defender]]");
    assert_error(&replaced("kind = \"still\"\n", ""), "missing field `kind` in [intruder.motion]");
}

#[test]
fn bad_polygons_are_refused_with_the_field() {
    let vertices = "vertices = [[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0]]";
    let cases = [
        (
            "vertices = [[0.0, 0.0], [4.0, 0.0]]",
            "perimeter.vertices: the perimeter needs at least 3 vertices",
        ),
        (
            "vertices = [[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [4.0, 0.0]]",
            "perimeter.vertices: vertices 1 and 3",
        ),
        (
            "vertices = [[0.0, 0.0], [2.0, 0.0], [4.0, 0.0], [4.0, 2.0]]",
            "perimeter.vertices: vertex 1 is collinear",
        ),
        (
            "vertices = [[0.0, 0.0], [4.0, 2.0], [4.0, 0.0], [0.0, 2.0]]",
            "perimeter.vertices: the perimeter crosses itself",
        ),
        (
            "vertices = [[0.0, 0.0], [4.0, nan], [4.0, 2.0], [0.0, 2.0]]",
            "perimeter.vertices[1] must be a finite point",
        ),
    ];
    for (bad, expected) in cases {
        assert_error(&replaced(vertices, bad), expected);
    }
}

#[test]
fn non_finite_numbers_are_refused_everywhere() {
    let cases = [
        ("max_speed = 10.0", "max_speed = inf", "intruder.max_speed must be a finite number, got inf"),
        ("epsilon = 0.001", "epsilon = nan", "intruder.epsilon must be a finite number, got NaN"),
        ("max_speed = 8.5", "max_speed = nan", "defender a: max_speed must be a finite number"),
        ("guard = 0.5\nsegment", "guard = -inf\nsegment", "defender a: guard must be a finite number"),
        (
            "[[3.0, 0.0], [1.0, 0.0]]",
            "[[3.0, 0.0], [inf, 0.0]]",
            "defender a: segment end must be a finite point",
        ),
        ("position = [2.0, 0.0005]", "position = [nan, 0.0]", "defender a: position must be a finite point"),
        ("position = [2.0, 5.0]", "position = [2.0, inf]", "intruder.motion.position must be a finite point"),
    ];
    for (from, to, expected) in cases {
        assert_error(&replaced(from, to), expected);
    }
    assert_error(&format!("{BASE}\n[sim]\nduration = nan\n"), "sim.duration must be a finite number");
}

#[test]
fn bad_placements_are_refused_naming_the_defender() {
    let segment = "segment = [[3.0, 0.0], [1.0, 0.0]]";
    assert_error(
        &replaced(segment, "segment = [[3.0, 0.0], [4.0, 1.0]]"),
        "defender a: segment [[3, 0], [4, 1]] does not lie on one side",
    );
    assert_error(&replaced(segment, "segment = [[3.0, 0.01], [1.0, 0.0]]"), "does not lie on one side");
    assert_error(
        &replaced(segment, "segment = [[1.0, 0.0], [1.0005, 0.0]]"),
        "defender a: segment [[1, 0], [1.0005, 0]] has zero length",
    );
    assert_error(
        &replaced("position = [2.0, 0.0005]", "position = [3.5, 0.0]"),
        "defender a: position [3.5, 0] is not on its segment",
    );
    assert_error(&replaced("position = [2.0, 0.0005]", "position = [2.0, 0.01]"), "is not on its segment");
    assert_error(
        &replaced("max_speed = 7.0\nguard = 0.5\n", "max_speed = 7.0\nguard = 0.5\nposition = [1.0, 0.0]\n"),
        "defender b: position needs a segment",
    );
}

#[test]
fn fleet_errors_name_the_defender() {
    assert_error(&replaced("id = \"b\"", "id = \"a\""), "defender id a is used twice (defenders #1 and #2)");
    assert_error(&replaced("id = \"b\"", "id = \"\""), "defender #2: id is empty");
    assert_error(
        &replaced("max_speed = 7.0", "max_speed = 12.0"),
        "defender b: defender speed v_D = 12 exceeds the intruder speed v_A = 10",
    );
    assert_error(
        &replaced("max_speed = 7.0", "max_speed = 0.0"),
        "defender b: max_speed must be positive, got 0",
    );
    assert_error(
        &replaced("max_speed = 7.0\nguard = 0.5", "max_speed = 7.0\nguard = 0.0005"),
        "defender b: guard s = 0.0005 must exceed epsilon",
    );
}

#[test]
fn intruder_and_sim_errors() {
    assert_error(
        &replaced("max_speed = 10.0", "max_speed = 0.0"),
        "intruder.max_speed must be positive, got 0",
    );
    assert_error(&replaced("epsilon = 0.001", "epsilon = -0.1"), "intruder: epsilon must be non-negative");
    assert_error(&format!("{BASE}\n[sim]\ndt = 0.0\n"), "sim.dt must be positive, got 0");
    assert_error(&format!("{BASE}\n[sim]\nduration = -1.0\n"), "sim.duration must be positive");
    assert_error(
        &format!("{BASE}\n[sim]\nduration = 1.0\ndt = 2.0\n"),
        "sim.dt = 2 exceeds sim.duration = 1",
    );
}

#[test]
fn motion_errors() {
    let still = "kind = \"still\"\nposition = [2.0, 5.0]\n";
    let waypoints = |body: &str| replaced(still, &format!("kind = \"waypoints\"\n{body}\n"));
    assert_error(&waypoints("points = []\nspeed = 3.0"), "intruder.motion.points needs at least 1 waypoint");
    assert_error(&waypoints("points = [[0.0, 5.0]]\nspeed = 0.0"), "intruder.motion.speed must be positive");
    assert_error(
        &waypoints("points = [[0.0, 5.0]]\nspeed = 11.0"),
        "intruder.motion.speed = 11 exceeds intruder.max_speed = 10",
    );
    assert_error(
        &waypoints("points = [[0.0, nan]]\nspeed = 1.0"),
        "intruder.motion.points[0] must be a finite point",
    );
    let lissajous = |amplitude: &str, frequency: &str| {
        replaced(
            still,
            &format!("kind = \"lissajous\"\namplitude = {amplitude}\nfrequency = {frequency}\ncenter = [0.0, 0.0]\ntheta0 = 0.0\nspeed = 5.0\n"),
        )
    };
    assert_error(&lissajous("[5.0, nan]", "[1.0, 1.0]"), "intruder.motion.amplitude must be a finite point");
    assert_error(&lissajous("[5.0, 5.0]", "[inf, 1.0]"), "intruder.motion.frequency must be a finite point");
    assert_error(&lissajous("[0.0, 5.0]", "[1.0, 0.0]"), "the curve does not move");
}

#[test]
fn load_names_the_path_it_cannot_read() {
    let path = std::path::Path::new("/nonexistent/perimeter/scenario.toml");
    let Err(ScenarioError::Invalid(message)) = Scenario::load(path) else { panic!("loaded a missing file") };
    assert!(message.starts_with("cannot read /nonexistent/perimeter/scenario.toml: "), "{message}");
}

#[test]
fn a_missing_table_is_named() {
    let text = replaced("[perimeter]\nvertices = [[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0]]\n", "");
    assert_error(&text, "missing field `perimeter`");
}

#[test]
fn multi_line_toml_messages_are_folded_into_one() {
    assert_error("[intruder\nmax_speed = 1", "line 1, column 10: invalid table header; expected `.`, `]`");
    assert_error("a = 1\na = 2", "line 2, column 1: duplicate key `a`");
}
