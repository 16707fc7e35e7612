//! Several intruders: `intruder.simultaneous`, `[[intruder.extra]]` and a placement's `layer`.

use super::*;

/// A square with one placed defender `a` (its table ends the text, so a test can append
/// `layer = ...`), the first intruder still, and `intruder` added to `[intruder]`.
fn with(intruder: &str, extra: &str) -> String {
    format!(
        "[intruder]\nmax_speed = 10.0\nepsilon = 0.001\n{intruder}\n\n\
         [intruder.motion]\nkind = \"still\"\nposition = [2.0, 9.0]\n\n{extra}\n\
         [perimeter]\nvertices = [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]]\n\n\
         [[defender]]\nid = \"a\"\nmax_speed = 8.5\nguard = 0.5\nsegment = [[0.0, 0.0], [3.0, 0.0]]\n"
    )
}

fn error(text: &str) -> String {
    match Scenario::parse(text, "test.toml") {
        Ok(s) => panic!("accepted an invalid scenario: {s:?}"),
        Err(ScenarioError::Invalid(message)) => {
            assert!(!message.contains('\n'), "not one line: {message}");
            message
        }
    }
}

fn assert_error(text: &str, expected: &str) {
    let message = error(text);
    assert!(message.contains(expected), "expected {expected:?} in {message:?}");
}

const EXTRA_I2: &str =
    "[[intruder.extra]]\nid = \"i2\"\n\n[intruder.extra.motion]\nkind = \"still\"\nposition = [9.0, 2.0]\n";

#[test]
fn an_old_file_guards_one_intruder_in_one_layer() {
    let s = Scenario::parse(&with("", ""), "test.toml").unwrap();
    assert_eq!(s.simultaneous, 1);
    assert!(s.extra.is_empty());
    assert_eq!(s.intruders().len(), 1);
    assert_eq!(s.intruders()[0].0, FIRST_INTRUDER);
    assert_eq!(s.intruder_starts(), [Vec2::new(2.0, 9.0)]);
    assert_eq!(s.defenders[0].placement.map(|p| p.layer), Some(0));
}

#[test]
fn extra_intruders_follow_the_first_in_file_order() {
    let text = with("simultaneous = 2", EXTRA_I2)
        + "layer = 1\n"
        + "\n[[intruder.extra]]\nid = \"north-3\"\n\n[intruder.extra.motion]\nkind = \"adversarial\"\nstart = [2.0, 12.0]\n";
    let s = Scenario::parse(&text, "test.toml").unwrap();
    assert_eq!(s.simultaneous, 2);
    let ids: Vec<&str> = s.intruders().iter().map(|(id, _)| *id).collect();
    assert_eq!(ids, ["i1", "i2", "north-3"]);
    assert_eq!(s.intruder_starts(), [Vec2::new(2.0, 9.0), Vec2::new(9.0, 2.0), Vec2::new(2.0, 12.0)]);
    assert_eq!(s.defenders[0].placement.map(|p| p.layer), Some(1));
}

#[test]
fn the_number_of_simultaneous_intruders_is_a_whole_number_from_one() {
    for bad in ["0", "-2"] {
        assert_error(
            &with(&format!("simultaneous = {bad}"), ""),
            &format!("intruder.simultaneous must be a whole number of intruders, at least 1, got {bad}"),
        );
    }
    assert_error(&with("simultaneous = 1.5", ""), "line 4, column 16: invalid type: floating point `1.5`");
}

#[test]
fn extra_intruders_need_distinct_valid_ids_and_a_first_intruder() {
    let same = EXTRA_I2.replace("\"i2\"", "\"i1\"");
    assert_error(&with("", &same), "intruder.extra[0].id i1 is already used (the first intruder is i1)");
    let twice = format!("{EXTRA_I2}\n{EXTRA_I2}");
    assert_error(&with("", &twice), "intruder.extra[1].id i2 is already used");
    let bad = EXTRA_I2.replace("\"i2\"", "\"two words\"");
    assert_error(
        &with("", &bad),
        "intruder.extra[0].id must be 1 to 64 characters of [A-Za-z0-9_-], got \"two words\"",
    );
    let no_first =
        with("", EXTRA_I2).replace("[intruder.motion]\nkind = \"still\"\nposition = [2.0, 9.0]\n", "");
    assert_error(&no_first, "intruder.extra needs intruder.motion, the first intruder (i1)");
    let unknown = EXTRA_I2.replace("id = \"i2\"", "id = \"i2\"\nspeed = 3.0");
    assert_error(&with("", &unknown), "unknown field `speed`");
}

#[test]
fn an_extra_intruders_motion_errors_name_its_table() {
    let fast = EXTRA_I2.replace(
        "kind = \"still\"\nposition = [9.0, 2.0]",
        "kind = \"waypoints\"\npoints = [[9.0, 2.0]]\nspeed = 12.0",
    );
    assert_error(&with("", &fast), "intruder.extra[0].motion.speed = 12 exceeds intruder.max_speed = 10");
    let nan = EXTRA_I2.replace("position = [9.0, 2.0]", "position = [nan, 2.0]");
    assert_error(&with("", &nan), "intruder.extra[0].motion.position must be a finite point");
}

#[test]
fn a_layer_is_one_of_the_simultaneous_and_needs_a_segment() {
    assert_error(
        &(with("simultaneous = 2", "") + "layer = 2\n"),
        "defender a: layer must be from 0 to 1 (intruder.simultaneous = 2), got 2",
    );
    assert_error(&(with("", "") + "layer = -1\n"), "defender a: layer must be from 0 to 0");
    let unplaced =
        with("simultaneous = 2", "").replace("segment = [[0.0, 0.0], [3.0, 0.0]]\n", "") + "layer = 1\n";
    assert_error(&unplaced, "defender a: layer needs a segment");
}

#[test]
fn a_partial_layer_is_one_layer_more_with_a_cover_margin_between_0_and_1() {
    let s = Scenario::parse(&with("partial_layer = true\ncover_margin = 0.25", ""), "t.toml").unwrap();
    assert!(s.partial_layer);
    assert_eq!(s.cover_margin, Some(0.25));
    let plain = Scenario::parse(&with("", ""), "t.toml").unwrap();
    assert!(!plain.partial_layer && plain.cover_margin.is_none(), "off unless asked");
    let placed = Scenario::parse(&(with("partial_layer = true", "") + "layer = 1\n"), "t.toml").unwrap();
    assert_eq!(placed.defenders[0].placement.map(|p| p.layer), Some(1), "layer 1 is the partial one");
    assert_error(
        &(with("partial_layer = true", "") + "layer = 2\n"),
        "defender a: layer must be from 0 to 1 (intruder.simultaneous = 1, and the partial layer 1), got 2",
    );
    assert_error(
        &with("cover_margin = 0.25", ""),
        "intruder.cover_margin needs intruder.partial_layer = true",
    );
    for bad in ["0.0", "1.0", "-0.5", "nan"] {
        assert_error(
            &with(&format!("partial_layer = true\ncover_margin = {bad}"), ""),
            "intruder.cover_margin must be a fraction strictly between 0 and 1",
        );
    }
    assert_error(&with("partial_layer = 1", ""), "invalid type: integer `1`, expected a boolean");
}
