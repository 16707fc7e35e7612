//! The distributed runtime in real time: the bridge publishes every 2 ms of wall time and
//! holds the latest command of each agent process. It runs in a test binary of its own, so no
//! other fleet competes with it for the CPU while it measures real time.

mod common;

use std::time::Duration;

use common::*;

#[test]
fn realtime_misses_no_crossing_and_reports_its_latency() {
    let paper = scenario("paper.toml");
    let fleet = start_fleet(RouterKind::Perimeter, &paper, &[]);
    let mut a = args(&[
        "sim",
        &paper.to_string_lossy(),
        "--dt",
        "0.0001",
        "--period",
        "0.002",
        "--duration",
        "10",
        "--json",
    ]);
    a.extend(client_flags(&fleet.router.endpoint));
    let (code, out, err) = run(&a, Duration::from_secs(120));
    assert_eq!(code, Some(0), "the sim bridge failed: {err}");
    let report: serde_json::Value = serde_json::from_str(&out).expect("sim prints JSON");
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
