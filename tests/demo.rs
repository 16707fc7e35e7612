//! `perimeter demo`: the README's main command. Run as the README runs it (the built-in paper
//! scenario, 10 s in 10,000 lockstep ticks of 1 ms), it gives the whole report of the offline
//! simulator's run of the same scenario at the same step; and it leaves no process behind: not
//! after a normal run, not after Ctrl-C, and not even when it is killed outright.

mod kit;

use std::time::Duration;

use kit::*;

/// PIDs of running processes whose command line contains `needle` (zombies excluded).
fn processes_with(needle: &str) -> Vec<u32> {
    let mut found = Vec::new();
    for entry in std::fs::read_dir("/proc").expect("/proc is readable").flatten() {
        let Some(pid) = entry.file_name().to_str().and_then(|s| s.parse::<u32>().ok()) else { continue };
        let cmdline = std::fs::read(entry.path().join("cmdline")).unwrap_or_default();
        let stat = std::fs::read_to_string(entry.path().join("stat")).unwrap_or_default();
        let zombie = stat.rsplit(')').next().is_some_and(|rest| rest.trim_start().starts_with('Z'));
        if !zombie && String::from_utf8_lossy(&cmdline).replace('\0', " ").contains(needle) {
            found.push(pid);
        }
    }
    found
}

/// The endpoint the demo's router listens on, from the demo's stderr.
fn demo_endpoint(demo: &mut Proc, timeout: Duration) -> String {
    poll("the demo to say where its router listens", timeout, ms(50), || {
        let log = demo.stderr_tail();
        match log.split("router listening on ").nth(1) {
            Some(rest) => Ok(rest.split(';').next().unwrap_or("").trim().to_string()),
            None => Err(Text(log)),
        }
    })
}

/// Waits until no process has `needle` on its command line.
fn wait_all_gone(timeout: Duration, what: &str, needle: &str) {
    poll(what, timeout, ms(50), || {
        let left = processes_with(needle);
        if left.is_empty() {
            Ok(())
        } else {
            Err(left)
        }
    });
}

/// The demo with its defaults (`extra` added), its output in `out`, the report as JSON.
fn start_demo(out: &std::path::Path, extra: &[&str]) -> Proc {
    let mut a = args(&["demo", "--out", &out.to_string_lossy(), "--json"]);
    a.extend(args(extra));
    Proc::spawn("demo", bin(), &a)
}

#[test]
fn the_readmes_demo_gives_the_offline_report_writes_its_plots_and_leaves_no_process() {
    let out = TempDir::new("demo");
    let mut demo = start_demo(out.path(), &[]);
    let endpoint = demo_endpoint(&mut demo, Duration::from_secs(30));
    let (code, stdout) = demo.wait_exit(Duration::from_secs(300));
    assert_eq!(code, Some(0), "the demo failed: {}", demo.stderr_tail());
    let report: serde_json::Value =
        serde_json::from_str(&stdout).expect("the demo prints the report as JSON");
    assert_eq!(report["defenders"].as_array().map(Vec::len), Some(9));
    assert_eq!(report["dt"], 0.001, "the built-in scenario runs at the demo's step");
    assert_eq!(report["duration"], 10.0, "the paper's 10 s");
    assert_eq!(report["steps"], 10_000, "10,000 ticks");
    assert_eq!(report["bridge"]["mode"], "lockstep", "{}", report["bridge"]);
    assert!(report["crossings"].as_u64().unwrap() > 0);
    assert_eq!(report["missed"], 0);
    // The built-in scenario is scenarios/paper.toml; the demo's step is 1 ms.
    let offline = offline_report(&scenario("paper.toml"), &["--dt", "0.001"]);
    lockstep::assert_same_report(&report, &offline);
    for plot in ["perimeter.svg", "barriers.svg", "controls.svg"] {
        assert!(out.join(plot).metadata().is_ok_and(|m| m.len() > 0), "{plot} was not written");
    }
    let port = endpoint.rsplit(':').next().unwrap().to_string();
    wait_all_gone(Duration::from_secs(5), "the demo's children to be gone", &format!("127.0.0.1:{port}"));
}

/// Starts a long demo and waits until its router, coordinator, nine agents and bridge run.
fn running_demo() -> (Proc, String, TempDir) {
    let out = TempDir::new("demo-stop");
    let mut demo = start_demo(out.path(), &["--duration", "600"]);
    let endpoint = demo_endpoint(&mut demo, Duration::from_secs(30));
    let needle = format!("127.0.0.1:{}", endpoint.rsplit(':').next().unwrap());
    poll("12 child processes", Duration::from_secs(60), ms(50), || {
        let running = processes_with(&needle);
        if running.len() == 12 {
            Ok(())
        } else {
            Err(running)
        }
    });
    (demo, needle, out)
}

#[test]
fn demo_stops_every_child_on_sigint() {
    let (mut demo, needle, _out) = running_demo();
    demo.signal("INT");
    let (code, _) = demo.wait_exit(Duration::from_secs(30));
    assert_ne!(code, Some(0), "an interrupted demo does not report success");
    assert!(processes_with(&needle).is_empty(), "children left after SIGINT: {:?}", processes_with(&needle));
}

#[test]
fn demo_children_die_with_it_even_on_sigkill() {
    let (mut demo, needle, _out) = running_demo();
    demo.signal("KILL");
    demo.wait_exit(Duration::from_secs(10));
    wait_all_gone(Duration::from_secs(10), "the orphans to die", &needle);
}
