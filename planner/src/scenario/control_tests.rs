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
