//! `perimeter simulate` as a user runs it: the paper's scenario is defended as the paper
//! claims, a defender placed too late is seen to miss, the figures are written, and bad
//! input is a one-line error with exit status 1.

mod kit;

use kit::{assert_refused, cli, paper, scenario, TempDir};

#[test]
fn the_papers_scenario_is_defended_for_ten_seconds() {
    let report =
        cli(&["simulate", &paper().to_string_lossy(), "--duration", "10", "--json"]).json("simulate");
    assert_eq!(report["steps"], 100_000, "10 s at the scenario's dt = 1e-4");
    assert_eq!(report["initially_safe"], true);
    assert!(report["crossings"].as_u64().unwrap() > 0, "{report}");
    assert_eq!(report["missed"], 0, "{report}");
    assert_eq!(report["intercepted"], report["crossings"]);
    let speed = report["max_intruder_speed"].as_f64().unwrap();
    assert!((speed - 10.0).abs() < 1e-6, "max intruder speed {speed}");
    let defenders = report["defenders"].as_array().unwrap();
    assert_eq!(defenders.len(), 9);
    for d in defenders {
        assert!(d["min_h"].as_f64().unwrap() >= 0.0, "{d}");
        assert!(d["max_u_ratio"].as_f64().unwrap() <= 1.0, "{d}");
    }
    let interceptions: u64 = defenders.iter().map(|d| d["interceptions"].as_u64().unwrap()).sum();
    assert_eq!(Some(interceptions), report["intercepted"].as_u64());
}

#[test]
fn the_text_report_lists_every_defender() {
    let output = cli(&["simulate", &paper().to_string_lossy(), "--duration", "1"]);
    assert!(output.success(), "{}", output.stderr);
    let text = &output.stdout;
    assert!(text.contains("initially safe:     yes"), "{text}");
    for k in 1..=9 {
        assert!(text.lines().any(|l| l.starts_with(&format!("d{k} "))), "d{k} in {text}");
    }
}

#[test]
fn plots_writes_the_three_figures() {
    let tmp = TempDir::new("plots");
    let dir = tmp.join("figures");
    let output = cli(&[
        "simulate",
        &paper().to_string_lossy(),
        "--duration",
        "2",
        "--plots",
        &dir.display().to_string(),
    ]);
    assert!(output.success(), "{}", output.stderr);
    for name in ["perimeter.svg", "barriers.svg", "controls.svg"] {
        let svg = std::fs::read_to_string(dir.join(name)).expect("the figure exists");
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"), "{name} is an SVG document");
        assert!(svg.contains("d9"), "{name} shows the ninth defender");
    }
}

/// The square with a defender on its bottom side, placed at the far end of the side from
/// where the intruder crosses: from x = 0.5 at 8.5 m/s its guard reaches x = 3.9 only after
/// 0.34 s, the intruder is there after 0.3 s.
const TOO_LATE: &str = r#"
name = "too-late"
[intruder]
max_speed = 10.0
epsilon = 0.001
[intruder.motion]
kind = "waypoints"
points = [[3.9, -3.0], [3.9, 2.0]]
speed = 10.0
[perimeter]
vertices = [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]]
[[defender]]
id = "late"
max_speed = 8.5
guard = 0.5
segment = [[0.0, 0.0], [4.0, 0.0]]
position = [0.5, 0.0]
[sim]
duration = 1.0
dt = 0.0001
"#;

#[test]
fn a_defender_that_starts_too_far_misses() {
    let dir = TempDir::new("too-late");
    let path = dir.write("too-late.toml", TOO_LATE);
    let output = cli(&["simulate", &path.display().to_string(), "--json"]);
    assert!(output.stderr.contains("infeasible"), "the infeasible plan is announced: {}", output.stderr);
    let report = output.json("simulate");
    assert_eq!(report["initially_safe"], false);
    assert_eq!(report["crossings"], 1, "{report}");
    assert_eq!(report["missed"], 1, "{report}");
    assert!(report["defenders"][0]["min_h"].as_f64().unwrap() < 0.0);
    // Outside its safe set from the start, the defender's own monitor says so before the
    // crossing: the miss is on a covered stretch, but announced.
    assert_eq!(report["crossing_events"][0]["alarms"], serde_json::json!(["outside"]), "{report}");
    assert_eq!(report["alarms"][0]["from"], 0.0, "{report}");
    assert_eq!(report["missed_unexpected"], 0, "the outside alarm announced the miss");
}

#[test]
fn a_scenario_without_motion_is_refused() {
    let dir = TempDir::new("no-motion");
    let motion =
        "[intruder.motion]\nkind = \"waypoints\"\npoints = [[3.9, -3.0], [3.9, 2.0]]\nspeed = 10.0\n";
    let text = kit::edited(TOO_LATE, motion, "");
    assert!(!text.contains("motion"));
    let path = dir.write("still.toml", &text);
    assert_refused("simulate", &cli(&["simulate", &path.display().to_string()]), &["intruder.motion"]);
}

#[test]
fn bad_durations_and_steps_are_one_line_errors() {
    let paper = paper().display().to_string();
    let cases: [(&[&str], &str); 6] = [
        (&["--dt", "0"], "--dt"),
        (&["--dt", "-0.001"], "--dt"),
        (&["--dt", "NaN"], "--dt"),
        (&["--duration", "-1"], "--duration"),
        (&["--duration", "inf"], "--duration"),
        (&["--duration", "0.5", "--dt", "1"], "exceeds the duration"),
    ];
    for (flags, needle) in cases {
        let mut args = vec!["simulate", paper.as_str()];
        args.extend_from_slice(flags);
        assert_refused("simulate", &cli(&args), &[needle]);
    }
}

#[test]
fn a_missing_scenario_file_is_a_one_line_error() {
    assert_refused(
        "simulate",
        &cli(&["simulate", "/nonexistent/scenario.toml"]),
        &["/nonexistent/scenario.toml"],
    );
}

/// The sim bridge checks its emulated links and periods before it connects to anything.
#[test]
fn the_bridges_bad_network_flags_are_one_line_errors_before_it_connects() {
    let paper = paper().display().to_string();
    let cases: [(&[&str], &str); 5] = [
        (&["--lockstep", "--control-period", "1.5ms"], "--control-period"),
        (&["--loss", "2"], "--loss must be a probability"),
        (&["--command-latency", "-1ms"], "--command-latency must be a finite, non-negative"),
        (&["--period", "2ms", "--control-period", "4ms"], "disagree"),
        (&["--jitter", "soon"], "is not a time"),
    ];
    for (flags, needle) in cases {
        let mut args = vec!["sim", paper.as_str(), "--dt", "0.001", "--ready-timeout", "0.1"];
        args.extend_from_slice(flags);
        assert_refused("simulate", &cli(&args), &[needle]);
    }
}

#[test]
fn two_intruders_against_two_layers_are_both_intercepted_and_both_drawn() {
    let two = scenario("paper-two-intruders.toml").display().to_string();
    let tmp = TempDir::new("two-intruders");
    let dir = tmp.join("figures");
    let output = cli(&["simulate", &two, "--json", "--plots", &dir.display().to_string()]);
    let report = output.json("simulate");
    assert_eq!(report["missed"], 0, "{report}");
    let intruders = report["intruders"].as_array().expect("an intruders list");
    let ids: Vec<&str> = intruders.iter().filter_map(|i| i["id"].as_str()).collect();
    assert_eq!(ids, ["i1", "i2"]);
    for i in intruders {
        assert!(i["crossings"].as_u64() > Some(0), "{i}");
        assert_eq!(i["intercepted"], i["crossings"], "{i}");
    }
    let events = report["crossing_events"].as_array().unwrap();
    assert!(events.iter().any(|c| c["intruder"] == "i2") && events.iter().all(|c| c["outnumbered"] == false));
    let svg = std::fs::read_to_string(dir.join("perimeter.svg")).expect("the figure exists");
    assert!(svg.contains("intruder 2 (start and path)"), "both paths are drawn");
    let text = cli(&["simulate", &two, "--duration", "2"]);
    assert!(text.success(), "{}", text.stderr);
    assert!(text.stdout.lines().any(|l| l.starts_with("intruder i2:")), "{}", text.stdout);
}
