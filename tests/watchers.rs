//! Watching never hurts the defense: the real-time paper run keeps its loop latency and misses
//! nothing while outside clients watch every key of the site, whether they read slowly, never
//! read, hang (SIGSTOP), or are many.
//!
//! Each test starts one fleet (router, coordinator, nine agents), measures a real-time run with
//! no watcher, then the same run with the watchers attached, against the same fleet: the loop
//! latency with watchers is compared with the one measured minutes before on the same machine.
//! The watchers are plain Python clients of the stock `eclipse-zenoh` package
//! (`tests/fixtures/watcher.py`), the kind of client a dashboard or a recorder is.

mod kit;

use std::sync::Mutex;

use kit::*;

/// One fleet at a time: each test measures real time on the same cores.
static ONE_FLEET: Mutex<()> = Mutex::new(());

/// How much slower the loop may be with watchers than without (p99 of sample to all commands).
const LATENCY_RATIO: f64 = 2.0;

/// The share of the samples a watched run may leave unanswered by some agent.
const UNANSWERED_SHARE: f64 = 0.01;

/// Runs 10 s without watchers, then `seconds` with `attach`'s watchers, and checks that the
/// second run missed nothing, answered all but [`UNANSWERED_SHARE`] of its samples and kept its
/// p99 latency within [`LATENCY_RATIO`] of the first.
fn watched_run_keeps_the_loop(what: &str, seconds: &str, attach: impl FnOnce(&str) -> Vec<Proc>) {
    let _turn = take_turn(&ONE_FLEET);
    let fleet = Fleet::start(RouterKind::Perimeter, &scenario("paper.toml"), &[]);
    let alone = realtime_run(fleet.endpoint(), &paper(), "10");
    let watchers = attach(fleet.endpoint());
    let watched = realtime_run(fleet.endpoint(), &paper(), seconds);
    eprintln!("{}", latency_summary("no watcher", &alone));
    eprintln!("{}", latency_summary(what, &watched));
    drop(watchers);
    for report in [&alone, &watched] {
        assert!(report["crossings"].as_u64().unwrap_or(0) > 0, "the intruder crossed: {report}");
    }
    assert_eq!(watched["missed"], 0, "{what}: a crossing was missed: {watched}");
    let samples = watched["bridge"]["network"]["samples"]["sent"].as_f64().unwrap_or(0.0);
    let unanswered = watched["bridge"]["unanswered_samples"].as_f64().unwrap_or(f64::INFINITY);
    assert!(
        samples > 0.0 && unanswered <= UNANSWERED_SHARE * samples,
        "{what}: {unanswered} of {samples} samples unanswered by some agent"
    );
    let (p99_alone, p99_watched) = (command_latency(&alone).1, command_latency(&watched).1);
    assert!(
        p99_watched <= LATENCY_RATIO * p99_alone,
        "{what}: p99 {:.2} ms, more than {LATENCY_RATIO} x the {:.2} ms without a watcher",
        p99_watched * 1e3,
        p99_alone * 1e3
    );
}

#[test]
fn a_passive_watcher_does_not_delay_the_loop() {
    watched_run_keeps_the_loop("one passive watcher", "10", |endpoint| vec![watcher(endpoint, "passive")]);
}

/// Hung for a minute: a router on one Zenoh worker stalled every link partway into such a run
/// (its agents' liveliness lapsed and crossings were missed, each under an alarm), which a
/// 10 s run never showed (`src/net/threads.rs`; the figures: docs/performance.md, "A watcher
/// hung for a minute").
#[test]
fn a_hung_watcher_does_not_delay_the_loop() {
    watched_run_keeps_the_loop("one hung watcher", "60", |endpoint| {
        let hung = watcher(endpoint, "count");
        hung.signal("STOP");
        vec![hung]
    });
}

#[test]
fn five_watchers_do_not_delay_the_loop() {
    watched_run_keeps_the_loop("five watchers", "10", |endpoint| {
        let modes = ["count", "count", "slow", "passive", "passive"];
        modes.iter().map(|mode| watcher(endpoint, mode)).collect()
    });
}
