//! Many defenders on one machine: a generated ring of 81 sides, one agent process per side,
//! in real time at a 20 ms period. On two cores the loop is then slower than its period (81
//! processes woken every tick; docs/performance.md, "Scale"), so loops run late: what must hold
//! is the system's promise, every crossing intercepted or missed under an alarm in force for
//! its stretch. (This test found two ways a late loop went unannounced: a command taking effect a
//! period after the pose it used, and an agent's degraded command; `sim::lateness` counts both.) (What 9, 27 and 81 agents cost: `cargo bench --bench scale`.)

mod kit;

use std::time::Duration;

use kit::*;

#[test]
fn eighty_one_agent_processes_in_real_time_at_a_20_ms_period_miss_nothing_unannounced() {
    const N: usize = 81;
    let dir = TempDir::new("scale");
    let ring = dir.write("ring-81.toml", &ring_scenario(N));
    let offline = offline_report(&ring, &["--duration", "20"]);
    assert!(offline["crossings"].as_u64().unwrap() > 0, "the ring's intruder crosses: {offline}");
    let fleet = Fleet::start(RouterKind::Perimeter, &ring, &[]);
    wait_all_leased(fleet.endpoint(), N, Duration::from_secs(180));
    let mut a = args(&["sim", &ring.to_string_lossy(), "--period", "0.02", "--duration", "20", "--json"]);
    a.extend(client_flags(fleet.endpoint()));
    let report = run(&a, Duration::from_secs(240)).json("the sim bridge");
    assert_eq!(report["bridge"]["mode"], "realtime");
    assert_eq!(report["defenders"].as_array().map(Vec::len), Some(N));
    assert!(report["crossings"].as_u64().unwrap() > 0, "{report}");
    assert_misses_announced_late(&report);
    // Each intercepted crossing was intercepted by one defender.
    let interceptions: u64 = report["defenders"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d["interceptions"].as_u64().unwrap_or(0))
        .sum();
    assert_eq!(Some(interceptions), report["intercepted"].as_u64(), "{report}");
    let late = report["late"].as_array().map_or(0, Vec::len);
    eprintln!(
        "81 agents: {} of {} crossings missed, all announced; sample -> all commands {}; {late} late episodes",
        report["missed"],
        report["crossings"],
        report["bridge"]["command_latency"]
    );
}
