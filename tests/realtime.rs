//! The distributed runtime in real time: the bridge publishes every 4 ms of wall time and
//! holds the latest command of each agent process. It runs in a test binary of its own, so no
//! other fleet competes with it for the CPU while it measures real time. (What periods two
//! cores sustain: docs/performance.md.)

mod kit;

use std::sync::Mutex;
use std::time::Duration;

use kit::*;

/// One fleet at a time: each measures real time on the same two cores.
static ONE_FLEET: Mutex<()> = Mutex::new(());

#[test]
fn realtime_misses_no_crossing_and_reports_its_latency() {
    let _turn = take_turn(&ONE_FLEET);
    let paper = scenario("paper.toml");
    let fleet = Fleet::start(RouterKind::Perimeter, &paper, &[]);
    let mut a = args(&[
        "sim",
        &paper.to_string_lossy(),
        "--dt",
        "0.0001",
        "--period",
        "0.004",
        "--duration",
        "10",
        "--json",
    ]);
    a.extend(client_flags(fleet.endpoint()));
    let report = run(&a, Duration::from_secs(120)).json("the sim bridge");
    assert_eq!(report["bridge"]["mode"], "realtime");
    assert!(report["crossings"].as_u64().unwrap() > 0);
    assert_eq!(report["missed"], 0, "real time missed a crossing: {report}");
    for d in report["defenders"].as_array().unwrap() {
        assert!(d["min_h"].is_f64(), "{d}");
        let ratio = d["max_u_ratio"].as_f64().unwrap();
        assert!(ratio > 0.0 && ratio <= 1.0, "every defender acted, saturated at v_D: {d}");
    }
    let latency = &report["bridge"]["command_latency"];
    assert!(
        latency["p50"].as_f64().unwrap() > 0.0 && latency["samples"].as_u64().unwrap() > 1000,
        "{latency}"
    );
    eprintln!("sample -> all 9 commands: {latency}");
}

/// The bridge's emulated sample link in real time: a 6 ms delay is what the agents measure
/// (their median sample age, in `perimeter status`), over the robust leases' 4 ms budget, so
/// every agent raises the budget alarm (also in the status); and jitter larger than the period
/// reorders samples, which the agents must then put back in order.
#[test]
fn an_emulated_delay_is_the_age_the_agents_measure() {
    let _turn = take_turn(&ONE_FLEET);
    const DELAY: f64 = 0.006;
    let paper = scenario("paper-robust.toml");
    let fleet = Fleet::start(RouterKind::Perimeter, &paper, &[]);
    let mut a = args(&["sim", &paper.to_string_lossy(), "--dt", "0.0001", "--duration", "6", "--json"]);
    a.extend(args(&["--period", "4ms", "--latency", "6ms", "--jitter", "6ms", "--seed", "3"]));
    a.extend(client_flags(fleet.endpoint()));
    let mut bridge = Proc::spawn("sim", bin(), &a);
    let ages = poll("the agents to measure the delay", Duration::from_secs(60), Duration::ZERO, || {
        let Some(status) = status(fleet.endpoint()) else { return Err(Text("no status".into())) };
        let defenders = status["defenders"].as_array().unwrap();
        let ages: Vec<f64> = defenders.iter().filter_map(|d| d["sample_age"].as_f64()).collect();
        let alarmed = defenders
            .iter()
            .filter(|d| d["budget_exceeded"] == true && d["over_budget_samples"].as_u64() > Some(0))
            .count();
        if ages.len() == 9 && ages.iter().all(|&age| age >= DELAY) && alarmed == 9 {
            return Ok(ages);
        }
        assert!(bridge.is_running(), "the run ended before every agent measured the delay: {status}");
        Err(Text(status.to_string()))
    });
    eprintln!(
        "median sample ages with a 6 + U(0, 6) ms emulated delay, every agent over its 4 ms budget: {ages:?}"
    );
    let (code, out) = bridge.wait_exit(Duration::from_secs(60));
    assert_eq!(code, Some(0), "the sim bridge failed: {}", bridge.stderr_tail());
    let report: serde_json::Value = serde_json::from_str(&out).expect("sim prints JSON");
    let samples = &report["bridge"]["network"]["samples"];
    assert_eq!(samples["latency"], DELAY);
    assert!(
        samples["reordered"].as_u64().unwrap() > 0,
        "6 ms of jitter at a 4 ms period reorders: {samples}"
    );
    assert_eq!(
        report["bridge"]["network"]["observed"],
        serde_json::Value::Null,
        "no run-clock ages in real time"
    );
}

/// The late loop on the wall clock: the paper's (nominal) plan with every command
/// delayed 30 ms by the bridge's emulated link. The paper's law tolerates no latency, so every
/// defender is late from its first command on: the coordinator's status shows a `late` alarm on
/// every stretch while the run goes on, and every miss of the run is expected.
#[test]
fn a_late_loop_in_real_time_is_alarmed_in_the_status_and_announces_every_miss() {
    let _turn = take_turn(&ONE_FLEET);
    let paper = scenario("paper.toml");
    let fleet = Fleet::start(RouterKind::Perimeter, &paper, &[]);
    let mut a =
        args(&["sim", &paper.to_string_lossy(), "--duration", "8", "--command-latency", "30ms", "--json"]);
    a.extend(client_flags(fleet.endpoint()));
    let mut bridge = Proc::spawn("sim", bin(), &a);
    let late_alarms = poll("a late alarm on every stretch", Duration::from_secs(60), Duration::ZERO, || {
        assert!(bridge.is_running(), "the run ended before the late alarms showed: {}", bridge.stderr_tail());
        let Some(status) = status(fleet.endpoint()) else { return Err(Text("no status".into())) };
        let late: Vec<String> = status["alarms"]
            .as_array()
            .expect("alarms")
            .iter()
            .filter(|a| a["reason"] == "late")
            .filter_map(|a| a["defender"].as_str().map(str::to_string))
            .collect();
        let flagged =
            status["defenders"].as_array().expect("defenders").iter().filter(|d| d["late"] == true).count();
        if late.len() == 9 && flagged == 9 {
            return Ok(late);
        }
        Err(Text(status.to_string()))
    });
    eprintln!("late alarms in the status during the run: {late_alarms:?}");
    let (code, out) = bridge.wait_exit(Duration::from_secs(60));
    assert_eq!(code, Some(0), "the sim bridge failed: {}", bridge.stderr_tail());
    let report: serde_json::Value = serde_json::from_str(&out).expect("sim prints JSON");
    eprintln!(
        "30 ms commands in real time: {} crossings, {} missed, {} unexpected",
        report["crossings"], report["missed"], report["missed_unexpected"]
    );
    assert_eq!(report["missed_unexpected"], 0, "every miss was announced: {}", report["crossing_events"]);
    let late = report["late"].as_array().expect("late episodes");
    assert!(late.iter().any(|e| e["worst_age"].as_f64().is_some_and(|a| a >= 0.03)), "{late:?}");
}
