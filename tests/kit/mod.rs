//! The test kit: everything the tests and benches share, in one place.
//!
//! Each test binary includes it with `mod kit;` (the bench with
//! `#[path = "../tests/kit/mod.rs"] mod kit;`). It owns:
//!
//! - where things are: the binary under test, the repository, its scenarios ([`bin`],
//!   [`repo_root`], [`scenario`]);
//! - temp dirs, removed on drop ([`TempDir`]);
//! - child processes that are always killed, and commands run to their end ([`proc`]);
//! - the one wait of the kit: poll with a deadline ([`poll()`]); its async twin, a deadline
//!   on every await of the test's own Zenoh client ([`client`]);
//! - free ports and the client flags every process of a test gets ([`net`]);
//! - routers, `zenohd` and `perimeter router` ([`router`]);
//! - the fleet: a coordinator and one agent per defender of a scenario ([`fleet`]);
//! - `perimeter status --json` and what it says ([`status`]), timestamps of the logs ([`logs`]);
//! - runs of the sim bridge against a running fleet ([`runs`]); what a run's report must say
//!   of its misses ([`report`]);
//! - fixtures: scenario variants, the Python watcher and MCAP reader, the offline reference
//!   run ([`fixtures`]);
//! - seeded fault schedules for the endurance test ([`schedule`]).
//!
//! And, for the tests that need them: a headless Chromium over the DevTools protocol
//! ([`browser`]), the comparison of a distributed run with the offline
//! simulator ([`lockstep`]), the secured deployment's PKI and clients ([`secured`]), and hosts
//! made of network namespaces ([`hosts`]).
//!
//! Every child is killed when its [`Proc`] is dropped, also when a test fails (drop runs on
//! unwind), and by the kernel when the test process dies without dropping it. Every wait has a
//! deadline. Multicast scouting is off everywhere, so tests running in parallel never see each
//! other.

#![allow(dead_code, unused_imports)] // each test binary uses a different part of the kit

pub mod browser;
pub mod client;
pub mod fixtures;
pub mod fleet;
pub mod hosts;
pub mod lockstep;
pub mod logs;
pub mod net;
pub mod poll;
pub mod proc;
pub mod report;
pub mod router;
pub mod runs;
pub mod schedule;
pub mod secured;
pub mod status;
mod temp;

use std::path::PathBuf;
use std::sync::{Mutex, MutexGuard};
use std::time::Duration;

pub use client::{agent_state, default_site, defender_id, open_client, runtime, step, within};
pub use fixtures::{
    edited, has_python_zenoh, offline_report, python_mcap_stream, python_world, require_python_mcap,
    require_python_zenoh, ring_scenario, scenario_edited, watcher,
};
pub use fleet::{agent_args, defenders_of, here, json_commands, paper_ids, Crew, Fleet, Member};
pub use net::{
    client_config, client_flags, free_port, free_udp_and_tcp_port, wait_port, wait_udp_port, wait_unix_socket,
};
pub use poll::{poll, try_poll, Text, Timeout};
pub use proc::{assert_refused, cli, plan, run, run_program, tool_works, Output, Proc};
pub use report::{assert_misses_announced_late, command_latency, episode_reasons, latency_summary};
pub use router::{Router, RouterKind};
pub use runs::{assert_short_lockstep_run_matches_offline, realtime_run};
pub use status::{
    alarms, bridge_changed, coordinator_alarms, defender, epochs, leased, status, unguarded_alarms,
    wait_all_leased, wait_status,
};
pub use temp::TempDir;

/// The workspace binary under test.
pub fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_perimeter")
}

/// The repository root.
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A scenario of the repository's `scenarios/` directory.
pub fn scenario(name: &str) -> PathBuf {
    repo_root().join("scenarios").join(name)
}

/// The paper's scenario (its Fig. 2: nine defenders of Table I), the one most tests run.
pub fn paper() -> PathBuf {
    scenario("paper.toml")
}

/// Waits for `turn`, the lock of the tests of one file that must not share the cores (each
/// measures real time), and holds it; a test that failed holding it does not stop the others.
pub fn take_turn(turn: &'static Mutex<()>) -> MutexGuard<'static, ()> {
    turn.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Converts string slices to owned arguments.
pub fn args(items: &[&str]) -> Vec<String> {
    items.iter().map(|s| s.to_string()).collect()
}

/// `Duration::from_secs`, short.
pub fn secs(s: u64) -> Duration {
    Duration::from_secs(s)
}

/// `Duration::from_millis`, short.
pub fn ms(ms: u64) -> Duration {
    Duration::from_millis(ms)
}
