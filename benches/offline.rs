//! The offline simulator against a plain reference, in the same run: `perimeter simulate
//! scenarios/paper.toml --json` (the paper's 10 s at dt 1e-4, 100,000 steps) against
//! `benches/reference/simulate.py`, the same run written plainly in Python (the same law, a
//! fixed-step RK4 intruder, a simple oracle), runs of the two interleaved so that both see the
//! same load.
//!
//! First it checks that the two computed the same run, on everything the reference computes:
//! the same crossings, each of the same side by the same defender (or missed) at the same time
//! and point, and each defender's interceptions, least barrier value and largest `|u| / v_D`.
//! Times, points and values agree to [`AGREE`], not exactly: the simulator's intruder steps RK4
//! with step doubling, the reference's plain RK4, and the two sum in different orders.
//!
//! Then it prints each one's median wall time and their ratio. The ratio is of two whole
//! processes' wall times: the simulator's includes its start-up, reading and planning the
//! scenario and writing the report; the reference's its start-up (the Python interpreter),
//! reading the scenario and the plan `perimeter plan` made for it beforehand, and the run.
//! Run with `cargo bench --bench offline` (`BENCH_RUNS`, default 15 runs of the simulator; the
//! reference runs a third as often, at least three times).

#[path = "../tests/kit/mod.rs"]
mod kit;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Instant;

use serde_json::Value;

/// How far the simulator's and the reference's times (s), points (m) and values may differ.
const AGREE: f64 = 1e-6;

fn main() {
    let scenario = kit::scenario("paper.toml");
    let reference = kit::repo_root().join("benches/reference/simulate.py");
    let runs: usize = std::env::var("BENCH_RUNS").ok().and_then(|v| v.parse().ok()).unwrap_or(15).max(1);

    let plan_dir = kit::TempDir::new("offline-bench");
    let plan_file = plan_dir.join("plan.json");
    let plan = output(perimeter(&["plan", path(&scenario), "--json"]));
    std::fs::write(&plan_file, &plan).expect("the plan is written to the temporary directory");

    let simulate = || perimeter(&["simulate", path(&scenario), "--json"]);
    let python = || {
        let mut command = Command::new("python3");
        command.args([path(&reference), path(&scenario), path(&plan_file)]);
        command
    };
    let report: Value = serde_json::from_slice(&output(simulate())).expect("simulate --json prints JSON");
    let found: Value = serde_json::from_slice(&output(python())).expect("the reference prints JSON");
    assert_same_run(&report, &found);
    println!(
        "both: {} crossings, {} intercepted; every crossing, interception and defender's least h and \
         largest |u|/v_D agree to {AGREE:e}",
        report["crossings"], report["intercepted"]
    );

    let (mut ours, mut theirs) = (Vec::new(), Vec::new());
    for k in 0..runs {
        ours.push(timed(simulate()));
        if k % 3 == 0 {
            theirs.push(timed(python()));
        }
    }
    let (ours, theirs) = (median(ours), median(theirs));
    println!("perimeter simulate (whole process): median {:.1} ms of {runs} runs", ours * 1e3);
    println!(
        "python reference (whole process):   median {:.0} ms of {} runs",
        theirs * 1e3,
        runs.div_ceil(3)
    );
    println!("ratio of the medians: {:.0}x", theirs / ours);
}

/// The simulator's report and the reference's agree on everything the reference computes.
fn assert_same_run(report: &Value, found: &Value) {
    for field in ["crossings", "intercepted"] {
        assert_eq!(report[field], found[field], "the two runs disagree on {field}");
    }
    let number = |v: &Value, what: &str| v.as_f64().unwrap_or_else(|| panic!("{what}: a number, not {v}"));
    let close = |a: &Value, b: &Value, what: &str| {
        let (a, b) = (number(a, what), number(b, what));
        assert!((a - b).abs() <= AGREE, "{what}: {a} against the reference's {b}");
    };
    let events = |v: &Value| v["crossing_events"].as_array().cloned().expect("crossing_events");
    let (ours, theirs) = (events(report), events(found));
    assert_eq!(ours.len(), theirs.len(), "not the same number of crossing events");
    for (k, (a, b)) in ours.iter().zip(&theirs).enumerate() {
        let what = format!("crossing {k}");
        assert_eq!(a["side"], b["side"], "{what}: side");
        assert_eq!(a["defender"], b["defender"], "{what}: who intercepted it");
        close(&a["time"], &b["time"], &format!("{what}: time"));
        for i in 0..2 {
            close(&a["point"][i], &b["point"][i], &format!("{what}: point"));
        }
    }
    let defenders = |v: &Value| v["defenders"].as_array().cloned().expect("defenders");
    let (ours, theirs) = (defenders(report), defenders(found));
    assert_eq!(ours.len(), theirs.len(), "not the same defenders");
    for b in &theirs {
        let id = &b["id"];
        let a = ours.iter().find(|a| &a["defender"] == id).unwrap_or_else(|| panic!("{id} in the report"));
        assert_eq!(a["interceptions"], b["interceptions"], "{id}: interceptions");
        for field in ["min_h", "max_u_ratio"] {
            close(&a[field], &b[field], &format!("{id}: {field}"));
        }
    }
}

fn perimeter(args: &[&str]) -> Command {
    let mut command = Command::new(kit::bin());
    command.args(args);
    command
}

fn path(p: &Path) -> &str {
    p.to_str().expect("the repository's paths are UTF-8")
}

/// Runs `command` to its end and returns what it printed; a failure ends the bench.
fn output(mut command: Command) -> Vec<u8> {
    let out = command.stderr(Stdio::inherit()).output().expect("the command starts");
    assert!(out.status.success(), "{command:?} failed: {}", out.status);
    out.stdout
}

/// The wall time of one run of `command`, its output discarded.
fn timed(mut command: Command) -> f64 {
    let start = Instant::now();
    let status = command.stdout(Stdio::null()).status().expect("the command starts");
    assert!(status.success(), "{command:?} failed: {status}");
    start.elapsed().as_secs_f64()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}
