//! Acceleration-limited robots in real time, outside the sim bridge: the Python world of
//! `examples/python/world.py` (stock `eclipse-zenoh`, JSON only) drives robots that change
//! their speed at most at `--accel` m/s² and publishes nothing but the intruder's samples and
//! the robots' poses: no lateness, no velocity. It judges every crossing itself and counts a
//! miss announced only when the command its defender's agent last sent carried an alarm.
//!
//! The scenarios are the project's with a `[control]` budget a 100 Hz world keeps to (10 ms
//! period, samples up to 20 ms old where they take effect: a command acts from the world's next
//! tick), so that `stale_sample` stays quiet and what announces a miss is the monitor made for
//! robots that cannot follow. While the world runs, `perimeter status --json` is asked for the
//! alarms the coordinator holds: the agents' own reasons must be there, on their stretches.

mod kit;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::Duration;

use kit::*;
use serde_json::Value;

/// One real-time world at a time: two would share the two cores, and the samples' ages would
/// measure each other.
static ONE_WORLD: Mutex<()> = Mutex::new(());

/// The budget a 100 Hz world keeps to.
const CONTROL: &str = "[control]\nperiod = 0.01\nlatency_budget = 0.02\n\n[sim]";

/// Table I's nine twice (ids `e1`.. for the copies), placed by the planner, with [`CONTROL`].
fn doubled_paper() -> String {
    let text = scenario_edited("paper-auto.toml", &[]);
    let (head, sim) = text.split_at(text.find("[sim]").expect("paper-auto.toml has [sim]"));
    let fleet = &head[head.find("[[defender]]").expect("defenders")..];
    format!("{head}{}{}", fleet.replace("id = \"d", "id = \"e"), edited(sim, "[sim]", CONTROL))
}

/// `perimeter plan FILE --json` into `plan.json` beside it: the world places the defenders the
/// coordinator will (the planner is deterministic).
fn plan_file(dir: &TempDir, scenario: &std::path::Path) -> String {
    let plan = cli(&["plan", &scenario.to_string_lossy(), "--json"]);
    assert!(plan.success(), "the scenario is planned: {}", plan.stderr);
    dir.write("plan.json", &plan.stdout).display().to_string()
}

/// The fleet of `scenario` (agents commanding in JSON, told the declared dynamics) against the
/// Python world with `world_flags`, for 10 s; the world's figures and every alarm reason
/// `status` showed on a stretch, or among a defender's own alarms, while it ran.
fn run(dir: &TempDir, scenario: &std::path::Path, world_flags: &[&str]) -> (Value, Vec<String>) {
    require_python_zenoh();
    let _turn = take_turn(&ONE_WORLD);
    let plan = plan_file(dir, scenario);
    let fleet = Fleet::start(RouterKind::Perimeter, scenario, &json_commands());
    let defenders = defenders_of(scenario).len();
    wait_all_leased(fleet.endpoint(), defenders, Duration::from_secs(60));
    let endpoint = fleet.endpoint().to_string();
    let done = AtomicBool::new(false);
    let mut seen = Vec::new();
    let figures = std::thread::scope(|scope| {
        let watcher = scope.spawn(|| {
            let mut reasons = Vec::new();
            while !done.load(Ordering::Relaxed) {
                if let Some(s) = status(&endpoint) {
                    reasons.extend(held_reasons(&s));
                }
                // Every 0.25 s, as an operator's dashboard would ask.
                std::thread::sleep(Duration::from_millis(250));
            }
            reasons
        });
        let flags = [&["--plan", plan.as_str()], world_flags].concat();
        let figures = python_world(&endpoint, scenario, 10.0, &flags);
        done.store(true, Ordering::Relaxed);
        seen = watcher.join().expect("the status watcher");
        figures
    });
    seen.sort();
    seen.dedup();
    println!("world.py figures: {figures}\nreasons in status: {seen:?}");
    (figures, seen)
}

/// The reasons of the alarms on stretches and of every defender's own, in one status.
fn held_reasons(status: &Value) -> Vec<String> {
    let on_stretches = status["alarms"].as_array().into_iter().flatten().filter_map(|a| a["reason"].as_str());
    let own = status["defenders"]
        .as_array()
        .into_iter()
        .flatten()
        .flat_map(|d| d["raised"].as_array().into_iter().flatten())
        .filter_map(|r| r["reason"].as_str());
    on_stretches.chain(own).map(str::to_owned).collect()
}

fn count(figures: &Value, field: &str) -> u64 {
    figures[field].as_u64().unwrap_or_else(|| panic!("{field} in {figures}"))
}

/// The doubled fleet (smallest margin 30% under this budget) on robots of 15 m/s², a limit
/// its plan does not know: it misses crossings, and every miss comes under the alarms its
/// defender's agent raised; the coordinator holds them.
#[test]
fn robots_slower_than_the_plan_knows_miss_only_under_their_agents_alarms() {
    let dir = TempDir::new("doubled-15");
    let scenario = dir.write("doubled.toml", &doubled_paper());
    let (figures, seen) = run(&dir, &scenario, &["--accel", "15"]);
    assert!(count(&figures, "crossings") > 0, "the intruder crossed");
    assert!(count(&figures, "missed") > 0, "the paper's law cannot be followed at 15 m/s^2: {figures}");
    assert_eq!(count(&figures, "missed_unannounced"), 0, "a miss no alarm announced: {figures}");
    for miss in figures["misses"].as_array().expect("misses") {
        let alarms = miss["alarms"].as_array().expect("alarms");
        assert!(
            alarms.iter().any(|a| a == "not_following" || a == "outside"),
            "announced by the monitors of the robot's dynamics: {miss}"
        );
    }
    assert!(figures["alarms_raised"]["not_following"].as_u64() > Some(0), "{figures}");
    assert!(seen.iter().any(|r| r == "not_following"), "the coordinator held the agents' alarms: {seen:?}");
}

/// scenarios/accel-40.toml with the budget, on robots of exactly the 40 m/s² it declares: the
/// acceleration-limited law intercepts every crossing.
#[test]
fn with_the_limit_declared_nothing_is_missed() {
    let dir = TempDir::new("accel-40");
    let text = scenario_edited("accel-40.toml", &[("[sim]", CONTROL)]);
    let scenario = dir.write("accel-40.toml", &text);
    let (figures, _) = run(&dir, &scenario, &["--accel", "40"]);
    assert!(count(&figures, "crossings") > 0, "the intruder crossed");
    assert_eq!(count(&figures, "missed"), 0, "{figures}");
    assert_eq!(count(&figures, "ignored_commands"), 0, "{figures}");
}
