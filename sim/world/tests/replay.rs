//! A replayed track (`kind = "replay"`) as a tracker would log it: the paper's intruder
//! sampled every 10 ms to a CSV file next to a scenario that names it. The replay is judged
//! like the original (same crossings, none missed, never faster than `v_A`), and a track
//! that outruns `v_A` is refused, naming the file and the line.

use std::fmt::Write as _;
use std::path::PathBuf;

use planner::{MotionSpec, Scenario, ScenarioError};
use world::motion::IntruderMotion;
use world::run::{run_offline, RunSettings};

const PAPER: &str = include_str!("../../../scenarios/paper.toml");
const LISSAJOUS: &str = "kind = \"lissajous\"\namplitude = [5.0, 5.0]\nfrequency = [5.0, 6.0]\ncenter = [0.0, 2.7713]\ntheta0 = 0.23\nspeed = 10.0\n";

/// The paper's intruder every `every` s for 10 s, as `t,x,y` lines on a Unix-time clock,
/// with positions scaled by `scale` about the curve's centre.
fn track(every: f64, scale: f64) -> String {
    let scenario = Scenario::parse(PAPER, "scenarios/paper.toml").expect("the paper's scenario parses");
    let mut intruder = IntruderMotion::new(scenario.motion.as_ref().expect("a motion")).expect("valid");
    let centre = barrier::Vec2::new(0.0, 2.7713);
    let mut csv = String::from("# the paper's intruder, logged\nt,x,y\n");
    let steps = (10.0 / every).round() as usize;
    for k in 0..=steps {
        let p = centre + (intruder.position() - centre) * scale;
        writeln!(csv, "{:.6},{:.9},{:.9}", 1.7e9 + k as f64 * every, p.x, p.y).expect("writing to a string");
        intruder.advance(every);
    }
    csv
}

/// A directory with the paper's scenario replaying `csv` from `tracks/paper.csv`.
fn scenario_with(tag: &str, csv: &str) -> (PathBuf, Result<Scenario, ScenarioError>) {
    let dir = std::env::temp_dir().join(format!("sim-replay-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("tracks")).expect("a temp dir");
    std::fs::write(dir.join("tracks/paper.csv"), csv).expect("the track is written");
    assert!(PAPER.contains(LISSAJOUS), "the paper's scenario has the lissajous motion");
    let text = PAPER.replace(LISSAJOUS, "kind = \"replay\"\nfile = \"tracks/paper.csv\"\n");
    let origin = dir.join("replay.toml");
    let parsed = Scenario::parse(&text, &origin.display().to_string());
    (dir, parsed)
}

#[test]
fn the_papers_intruder_replayed_is_judged_like_the_original() {
    let (dir, scenario) = scenario_with("ok", &track(0.01, 1.0));
    let scenario = scenario.expect("the replay scenario parses");
    let motion = scenario.motion.as_ref().expect("a motion");
    assert!(matches!(motion, MotionSpec::Replay { track, .. } if track.len() == 1_001));
    let plan = planner::plan::plan(&scenario).expect("the scenario plans");
    let intruder = IntruderMotion::new(motion).expect("a valid replay");
    let settings = RunSettings::new(10.0, 1e-4).expect("valid settings");
    let report =
        run_offline(&scenario.polygon, &plan, intruder, settings, &mut |_, _| {}).expect("a run").report;
    assert_eq!((report.crossings, report.missed), (14, 0), "{report}");
    assert!(report.initially_safe);
    // Chords of the curve are shorter than its arcs: never faster than v_A, but for the
    // rounding of the logged positions (the parser's slack, one part in a million).
    assert!(report.max_intruder_speed <= 10.0 * (1.0 + 1e-6) && report.max_intruder_speed > 9.9, "{report}");
    std::fs::remove_dir_all(&dir).expect("cleanup");
}

#[test]
fn a_track_faster_than_the_intruder_can_go_is_refused_naming_the_line() {
    // Scaled by 1.1, the curve is 10 % faster than v_A = 10 everywhere: line 4 (the first
    // sample after the header) already breaks it.
    let (dir, scenario) = scenario_with("fast", &track(0.01, 1.1));
    let ScenarioError::Invalid(message) = scenario.expect_err("too fast");
    assert!(
        message.contains("intruder.motion.file tracks/paper.csv: line 4: the intruder moves"),
        "{message}"
    );
    assert!(message.contains("above intruder.max_speed = 10") && !message.contains('\n'), "{message}");
    std::fs::remove_dir_all(&dir).expect("cleanup");
}
