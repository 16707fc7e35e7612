//! The offline simulator against a plain reference, in the same run: `perimeter simulate
//! scenarios/paper.toml --json` (the paper's 10 s at dt 1e-4, 100,000 steps; start-up, planning
//! and the report included) against `benches/reference/simulate.py`, the same run written
//! plainly in Python (the same law, a fixed-step RK4 intruder, a simple oracle), runs of the
//! two interleaved so that both see the same load.
//!
//! It prints each one's median wall time and their ratio, and checks that both found the same
//! crossings. Run with `cargo bench --bench offline` (`BENCH_RUNS`, default 15 runs of the
//! simulator; the reference runs a third as often, at least three times).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

use serde_json::Value;

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let scenario = root.join("scenarios/paper.toml");
    let reference = root.join("benches/reference/simulate.py");
    let runs: usize = std::env::var("BENCH_RUNS").ok().and_then(|v| v.parse().ok()).unwrap_or(15).max(1);

    let plan_file = std::env::temp_dir().join(format!("perimeter-offline-bench-{}.json", std::process::id()));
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
    for field in ["crossings", "intercepted"] {
        assert_eq!(report[field], found[field], "the two runs disagree on {field}");
    }
    println!("both: {} crossings, {} intercepted", report["crossings"], report["intercepted"]);

    let (mut ours, mut theirs) = (Vec::new(), Vec::new());
    for k in 0..runs {
        ours.push(timed(simulate()));
        if k % 3 == 0 {
            theirs.push(timed(python()));
        }
    }
    let _ = std::fs::remove_file(&plan_file);
    let (ours, theirs) = (median(ours), median(theirs));
    println!("perimeter simulate: median {:.1} ms of {runs} runs", ours * 1e3);
    println!("python reference:   median {:.0} ms of {} runs", theirs * 1e3, runs.div_ceil(3));
    println!("ratio: {:.0}x", theirs / ours);
}

fn perimeter(args: &[&str]) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_perimeter"));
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
