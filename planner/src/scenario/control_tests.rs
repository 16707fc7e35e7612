//! The optional `[control]` table: the agents' timing budget, validated like the rest.

use super::*;

const BASE: &str = r#"
[intruder]
max_speed = 10.0
epsilon = 0.001

[perimeter]
vertices = [[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0]]
"#;

fn with_control(table: &str) -> Result<Scenario, ScenarioError> {
    Scenario::parse(&format!("{BASE}\n[control]\n{table}\n"), "test.toml")
}

fn error(table: &str) -> String {
    match with_control(table) {
        Ok(s) => panic!("accepted an invalid [control]: {:?}", s.control),
        Err(ScenarioError::Invalid(message)) => {
            assert!(!message.contains('\n'), "not one line: {message}");
            assert!(message.starts_with("test.toml: "), "{message}");
            message
        }
    }
}

#[test]
fn control_is_optional_and_parses_into_a_budget() {
    assert_eq!(Scenario::parse(BASE, "test.toml").unwrap().control, None);
    let s = with_control("period = 0.001\nlatency_budget = 0.004").unwrap();
    let budget = s.control.expect("a budget");
    assert_eq!((budget.period(), budget.latency(), budget.pose_error()), (0.001, 0.004, 0.0));
    let zero = with_control("period = 0.002\nlatency_budget = 0.0").unwrap().control.unwrap();
    assert_eq!(zero.latency(), 0.0, "a zero latency budget is allowed");
}

#[test]
fn control_errors_name_the_field() {
    let cases = [
        ("period = 0.0\nlatency_budget = 0.004", "control.period must be positive, got 0"),
        ("period = -0.001\nlatency_budget = 0.004", "control.period must be positive, got -0.001"),
        ("period = nan\nlatency_budget = 0.004", "control.period must be a finite number, got NaN"),
        (
            "period = 0.001\nlatency_budget = -0.004",
            "control.latency_budget must not be negative, got -0.004",
        ),
        ("period = 0.001\nlatency_budget = inf", "control.latency_budget must be a finite number, got inf"),
        ("period = 0.001\nlatency_budget = 0.004\njitter = 0.1", "unknown field `jitter`"),
        ("period = 0.001", "missing field `latency_budget`"),
        ("latency_budget = 0.004", "missing field `period`"),
        ("period = \"1 ms\"\nlatency_budget = 0.004", "invalid type"),
    ];
    for (table, expected) in cases {
        let message = error(table);
        assert!(message.contains(expected), "{table:?}: expected {expected:?} in {message:?}");
    }
}

/// A scenario whose first intruder table gets `intruder` and whose one defender gets
/// `defender`, with `control` after.
fn dynamics(intruder: &str, defender: &str, control: &str) -> Result<Scenario, ScenarioError> {
    let text = BASE.replace("epsilon = 0.001", &format!("epsilon = 0.001\n{intruder}"));
    let text =
        format!("{text}\n[[defender]]\nid = \"d1\"\nmax_speed = 5.0\nguard = 1.0\n{defender}\n{control}\n");
    Scenario::parse(&text, "test.toml")
}

fn dynamics_error(intruder: &str, defender: &str, control: &str) -> String {
    match dynamics(intruder, defender, control) {
        Ok(s) => panic!("accepted: {:?} {:?}", s.position_error, s.defenders),
        Err(ScenarioError::Invalid(message)) => {
            assert!(!message.contains('\n'), "not one line: {message}");
            message
        }
    }
}

#[test]
fn max_accel_and_the_trackers_error_are_optional_and_validated() {
    let s = dynamics("", "", "").expect("valid");
    assert_eq!((s.position_error, s.defenders[0].max_accel), (0.0, None));
    let s = dynamics(
        "position_error = 0.05",
        "max_accel = 15.0",
        "[control]\nperiod = 0.004\nlatency_budget = 0.01",
    )
    .expect("valid");
    assert_eq!((s.position_error, s.defenders[0].max_accel), (0.05, Some(15.0)));
    let budget = s.control.expect("a budget");
    assert_eq!(budget.intruder_error(), 0.05);
    assert!((budget.tightening(5.0) - 0.015).abs() < 1e-15, "10 ms + 5 cm at 10 m/s");
    let cases = [
        ("", "max_accel = 0.0", "", "defender d1: max_accel must be positive, got 0"),
        ("", "max_accel = -3.0", "", "defender d1: max_accel must be positive, got -3"),
        ("", "max_accel = inf", "", "defender d1: max_accel must be a finite number, got inf"),
        ("", "max_accel = \"fast\"", "", "invalid type"),
        (
            "position_error = -0.1",
            "",
            "[control]\nperiod = 0.004\nlatency_budget = 0.01",
            "intruder.position_error must not be negative, got -0.1",
        ),
        (
            "position_error = nan",
            "",
            "[control]\nperiod = 0.004\nlatency_budget = 0.01",
            "intruder.position_error must be a finite number",
        ),
        ("position_error = 0.05", "", "", "intruder.position_error = 0.05 needs a [control] section"),
    ];
    for (intruder, defender, control, expected) in cases {
        let message = dynamics_error(intruder, defender, control);
        assert!(
            message.contains(expected),
            "{intruder:?} {defender:?}: expected {expected:?} in {message:?}"
        );
    }
}
