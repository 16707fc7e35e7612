//! What a run's report (`perimeter simulate --json`, `perimeter sim --json`) must say of its
//! misses and its alarms.

use serde_json::Value;

/// Every miss of `report` was announced by a `late` alarm in force for its stretch: none is
/// unexpected, and each missed crossing is marked late.
pub fn assert_misses_announced_late(report: &Value) {
    assert_eq!(report["missed_unexpected"], 0, "a miss nothing announced: {}", report["crossing_events"]);
    for crossing in report["crossing_events"].as_array().expect("crossing events") {
        if crossing["defender"].is_null() {
            assert_eq!(crossing["late"], true, "a miss outside a late alarm: {crossing}");
        }
    }
}

/// `(p50, p99)` of a real-time report's sample-to-all-commands latency, s.
pub fn command_latency(report: &Value) -> (f64, f64) {
    let l = &report["bridge"]["command_latency"];
    let at = |q: &str| l[q].as_f64().unwrap_or_else(|| panic!("no command_latency.{q}: {l}"));
    (at("p50"), at("p99"))
}

/// One line for a real-time run called `what`: its misses and its loop latency.
pub fn latency_summary(what: &str, report: &Value) -> String {
    let (p50, p99) = command_latency(report);
    format!(
        "{what}: missed {} of {} ({} unexpected), {} of {} samples unanswered, sample -> all commands p50 {:.2} ms, p99 {:.2} ms",
        report["missed"],
        report["crossings"],
        report["missed_unexpected"],
        report["bridge"]["unanswered_samples"],
        report["bridge"]["network"]["samples"]["sent"],
        p50 * 1e3,
        p99 * 1e3
    )
}

/// The reasons of a report's alarm episodes (`alarms`: the agents' own monitors), each once,
/// sorted.
pub fn episode_reasons(report: &Value) -> Vec<String> {
    let episodes = report["alarms"].as_array().unwrap_or_else(|| panic!("no alarm episodes: {report}"));
    let mut seen: Vec<String> =
        episodes.iter().filter_map(|e| e["reason"].as_str().map(str::to_owned)).collect();
    seen.sort();
    seen.dedup();
    seen
}
