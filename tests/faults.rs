//! Faults the distributed runtime survives, each injected into a real run: router,
//! coordinator, nine agent processes and the sim bridge. Every test asserts on the bridge's
//! report (`missed_unexpected == 0`), on `perimeter status --json` and on the alarms.
//!
//! The bridge runs in lockstep paced to the wall clock (`--pace`): faults land at chosen wall
//! times, and every tick still waits for every live defender's command, so what is judged is
//! the runtime's handling of the fault, not the scheduling noise of two shared cores.
//!
//! The tests take turns (one fleet at a time): they measure wall-clock behaviour, and two
//! fleets on two cores would measure each other.

mod common;

use std::sync::Mutex;
use std::time::{Duration, Instant, SystemTime};

use common::*;
use serde_json::Value;

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// The agents' liveliness lease (ms) and staleness bound: short, so a hang is noticed within
/// a second. The trade-off: a lease this short declares an agent lost after a 1 s stall of
/// its process or link, and costs a keep-alive every 250 ms. The agents age their data on the
/// wall clock, as deployed ones do: the faults here are deployment faults, though a (paced)
/// lockstep bridge stands in for the world.
fn agent_flags() -> Vec<String> {
    args(&[
        "--age-clock",
        "wall",
        "--cfg",
        "transport/link/tx/lease:1000",
        "--cfg",
        "transport/link/tx/keep_alive:4",
        "--stale-after",
        "0.3",
    ])
}

/// A fleet with the bridge running in real time for `duration` seconds.
struct Run {
    fleet: Fleet,
    sim: Proc,
    paper: std::path::PathBuf,
}

impl Run {
    fn start(scenario: std::path::PathBuf, duration: &str) -> Run {
        let fleet = start_fleet(RouterKind::Perimeter, &scenario, &agent_flags());
        wait_all_leased(&fleet.router.endpoint, defenders_of(&scenario).len(), Duration::from_secs(60));
        let paced = ["--lockstep", "--pace", "0.001", "--dt", "0.001", "--json", "--duration", duration];
        let mut a = args(&["sim", &scenario.to_string_lossy()]);
        a.extend(args(&paced));
        a.extend(client_flags(&fleet.router.endpoint));
        let mut sim = Proc::spawn("sim", perimeter_bin(), &a);
        wait_log(&mut sim, "starting the run", Duration::from_secs(60));
        Run { fleet, sim, paper: scenario }
    }

    fn endpoint(&self) -> String {
        self.fleet.router.endpoint.clone()
    }

    fn agent(&mut self, id: &str) -> &mut Proc {
        self.fleet.agents.iter_mut().find(|a| a.name == format!("agent-{id}")).expect("a started agent")
    }

    /// Waits until `perimeter status --json` satisfies `pred`.
    fn wait_status(&self, what: &str, timeout: Duration, pred: impl Fn(&Value) -> bool) -> Value {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(s) = status(&self.endpoint()) {
                if pred(&s) {
                    return s;
                }
                assert!(Instant::now() < deadline, "timed out waiting for {what}; last status {s}");
            } else {
                assert!(Instant::now() < deadline, "timed out waiting for {what}; no status");
            }
            std::thread::sleep(Duration::from_millis(200));
        }
    }

    fn report(mut self) -> Value {
        let (code, out) = self.sim.wait_exit(Duration::from_secs(120));
        assert_eq!(code, Some(0), "the bridge failed: {}", self.sim.stderr_tail());
        let report: Value = serde_json::from_str(&out).expect("the bridge prints JSON");
        assert_eq!(report["missed_unexpected"], 0, "a miss on a stretch that was not alarmed: {report}");
        report
    }
}

/// Waits until a process's log has a line containing every one of `needles` (space
/// separated: `tracing` prints the message, then the fields); returns that line.
fn wait_log(p: &mut Proc, needles: &str, timeout: Duration) -> String {
    let deadline = Instant::now() + timeout;
    let parts: Vec<&str> = needles.split(" & ").collect();
    loop {
        if let Some(line) = p.stderr_text().lines().find(|l| parts.iter().all(|n| l.contains(n))) {
            return line.to_string();
        }
        assert!(Instant::now() < deadline, "{}: no log line with {needles:?}:\n{}", p.name, p.stderr_tail());
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The UTC time at the start of a `tracing` log line (`2026-12-12T01:02:03.456789Z ...`).
fn logged_at(line: &str) -> SystemTime {
    let stamp = line.split_whitespace().next().unwrap_or("");
    let (date, time) = stamp.trim_end_matches('Z').split_once('T').expect("a timestamped line");
    let ymd: Vec<i64> = date.split('-').map(|x| x.parse().unwrap()).collect();
    let (hms, frac) = time.split_once('.').unwrap_or((time, "0"));
    let hms: Vec<u64> = hms.split(':').map(|x| x.parse().unwrap()).collect();
    let days = days_from_civil(ymd[0], ymd[1], ymd[2]) as u64;
    let secs = days * 86_400 + hms[0] * 3600 + hms[1] * 60 + hms[2];
    let nanos: u64 = format!("{frac:0<9}")[..9].parse().unwrap();
    SystemTime::UNIX_EPOCH + Duration::new(secs, nanos as u32)
}

/// Days since 1970-01-01 of a proleptic Gregorian date.
fn days_from_civil(y: i64, m: i64, d: i64) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let doy = (153 * (m + if m > 2 { -3 } else { 9 }) + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

fn ms_between(a: SystemTime, b: SystemTime) -> f64 {
    b.duration_since(a).map(|d| d.as_secs_f64() * 1e3).unwrap_or(0.0)
}

fn in_roster(status: &Value, id: &str) -> bool {
    status["defenders"].as_array().is_some_and(|ds| ds.iter().any(|d| d["defender"] == id))
}

fn alarms(status: &Value) -> Vec<Value> {
    status["alarms"].as_array().cloned().unwrap_or_default()
}

fn epochs(status: &Value) -> Vec<(String, u64, u64)> {
    let mut out: Vec<(String, u64, u64)> = status["defenders"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|d| !d["lease"].is_null())
        .map(|d| {
            let e = &d["lease"]["epoch"];
            (d["defender"].as_str().unwrap().to_string(), e[0].as_u64().unwrap(), e[1].as_u64().unwrap())
        })
        .collect();
    out.sort();
    out
}

/// Kills (or stops) `id`, waits for the coordinator to drop it and for the neighbours'
/// leases; prints the measured times. Returns the status then.
fn lose(run: &mut Run, id: &str, signal: &str) -> Value {
    let before = status(&run.endpoint()).expect("status before");
    let sent = SystemTime::now();
    run.agent(id).signal(signal);
    let after =
        run.wait_status(&format!("{id} to leave the roster"), Duration::from_secs(10), |s| !in_roster(s, id));
    let coordinator = &mut run.fleet.coordinator;
    let wait = Duration::from_secs(5);
    let (vanished, left) =
        (format!("token vanished & defender={id}"), format!("left the roster & defender={id}"));
    let seen = logged_at(&wait_log(coordinator, &vanished, wait));
    let gone = logged_at(&wait_log(coordinator, &left, wait));
    eprintln!(
        "{signal} {id}: detected after {:.1} ms, out of the roster after {:.1} ms",
        ms_between(sent, seen),
        ms_between(sent, gone)
    );
    for (d, term, seq) in epochs(&after) {
        let old =
            epochs(&before).into_iter().find(|(x, _, _)| *x == d).map(|(_, t, s)| (t, s)).unwrap_or((0, 0));
        assert!((term, seq) >= old, "{d}'s epoch went back: {old:?} -> {:?}", (term, seq));
    }
    after
}

#[test]
fn a_killed_agent_is_detected_at_once_and_its_stretch_replanned_or_alarmed() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let mut run = Run::start(scenario("paper.toml"), "6");
    let after = lose(&mut run, "d5", "KILL");
    // d4 and d6 stretch over d5's 2 m as far as 0.99 l* allows; the rest of it is alarmed.
    let alarm = alarms(&after).into_iter().find(|a| a["side"] == 2).expect("part of d5's stretch is alarmed");
    assert!(alarm["since"].is_f64(), "{alarm}");
    let switched = run.wait_status("d4 and d6 to hold their stretched leases", Duration::from_secs(5), |s| {
        s["pending"].as_array().is_some_and(|p| p.is_empty())
            && s["defenders"].as_array().unwrap().iter().all(|d| d["acknowledged"] == true)
    });
    assert!(
        epochs(&switched).iter().any(|(d, _, seq)| d == "d4" && *seq > 9),
        "d4 took a new lease: {switched}"
    );
    let log = run.fleet.coordinator.stderr_text();
    let left =
        log.lines().find(|l| l.contains("left the roster") && l.contains("defender=d5")).map(logged_at);
    let acked = log
        .lines()
        .filter(|l| l.contains("lease acknowledged"))
        .map(logged_at)
        .filter(|t| Some(*t) > left)
        .max();
    let (left, acked) =
        (left.expect("the coordinator logged the loss"), acked.expect("new leases were acknowledged"));
    eprintln!("re-plan -> neighbours' new leases acknowledged: {:.1} ms", ms_between(left, acked));
    let report = run.report();
    assert!(report["bridge"]["changes"]
        .as_array()
        .unwrap()
        .iter()
        .any(|c| c["defender"] == "d5" && c["what"] == "left"));
}

#[test]
fn a_hung_agent_is_detected_within_its_liveliness_lease() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let mut run = Run::start(scenario("paper.toml"), "6");
    let sent = Instant::now();
    lose(&mut run, "d5", "STOP");
    assert!(sent.elapsed() < Duration::from_secs(3), "a 1 s lease, but detected after {:?}", sent.elapsed());
    run.report();
}

#[test]
fn an_agent_stopped_with_sigterm_leaves_cleanly_and_at_once() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let mut run = Run::start(scenario("paper.toml"), "5");
    lose(&mut run, "d2", "TERM");
    let (code, _) = run.agent("d2").wait_exit(Duration::from_secs(5));
    assert_eq!(code, Some(0), "SIGTERM exits 0");
    wait_log(run.agent("d2"), "agent left", Duration::from_secs(1));
    let report = run.report();
    let bridge = &report["bridge"];
    assert!(
        bridge["changes"].as_array().unwrap().iter().any(|c| c["defender"] == "d2" && c["what"] == "left"),
        "the bridge stops simulating a defender that said it leaves: {bridge}"
    );
    assert_eq!(bridge["tick_timeouts"], 0, "no tick waits for a defender that left: {bridge}");
}

#[test]
fn a_spare_that_joins_is_given_the_alarmed_stretch_and_the_alarm_clears() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let mut run = Run::start(scenario("paper.toml"), "8");
    let after = lose(&mut run, "d5", "KILL");
    assert!(!alarms(&after).is_empty());
    let raised = Instant::now();
    let spare = agent_args(&run.endpoint(), "d10", 5.5, 0.5, &agent_flags());
    run.fleet.agents.push(Proc::spawn("agent-d10", perimeter_bin(), &spare));
    let cleared = run.wait_status("the spare to cover the alarmed stretch", Duration::from_secs(20), |s| {
        alarms(s).is_empty()
            && s["defenders"]
                .as_array()
                .unwrap()
                .iter()
                .any(|d| d["defender"] == "d10" && d["acknowledged"] == true)
    });
    eprintln!(
        "alarm lasted about {:.0} ms (until the spare's lease was accepted)",
        raised.elapsed().as_secs_f64() * 1e3
    );
    assert!(epochs(&cleared).iter().any(|(d, _, _)| d == "d10"));
    let report = run.report();
    assert!(report["bridge"]["changes"]
        .as_array()
        .unwrap()
        .iter()
        .any(|c| c["defender"] == "d10" && c["what"] == "joined"));
}

fn start_coordinator(run: &Run, name: &str) -> Proc {
    let mut c = args(&["coordinator", &run.paper.to_string_lossy()]);
    c.extend(client_flags(&run.endpoint()));
    Proc::spawn(name, perimeter_bin(), &c)
}

#[test]
fn a_restarted_coordinator_learns_the_leases_takes_a_higher_term_and_changes_nothing() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let mut run = Run::start(scenario("paper.toml"), "6");
    let before = status(&run.endpoint()).expect("status");
    assert_eq!(before["term"], 1);
    run.fleet.coordinator.signal("KILL");
    run.fleet.coordinator.wait_exit(Duration::from_secs(5));
    assert!(status(&run.endpoint()).is_none(), "nobody answers while no coordinator runs");
    run.fleet.coordinator = start_coordinator(&run, "coordinator-2");
    let after = run.wait_status("the new coordinator", Duration::from_secs(20), |s| s["term"] == 2);
    assert_eq!(epochs(&after), epochs(&before), "nothing changed, so no lease changed");
    assert!(alarms(&after).is_empty());
    run.report();
}

#[test]
fn of_two_coordinators_one_is_in_charge_and_the_other_takes_over_when_it_dies() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let mut run = Run::start(scenario("paper.toml"), "6");
    let mut second = start_coordinator(&run, "coordinator-2");
    wait_log(&mut second, "standing by", Duration::from_secs(10));
    let before = status(&run.endpoint()).expect("status");
    assert_eq!(before["term"], 1, "the first coordinator is still in charge");
    assert!(
        !second.stderr_text().contains("service: in charge"),
        "the second one must not take charge while the first lives:\n{}",
        second.stderr_text()
    );
    run.fleet.coordinator.signal("KILL");
    let after =
        run.wait_status("the second coordinator to take over", Duration::from_secs(20), |s| s["term"] == 2);
    assert_eq!(epochs(&after), epochs(&before), "no agent changed lease: one term at a time");
    run.fleet.coordinator = second;
    run.report();
}

#[test]
fn after_a_router_restart_everyone_reconnects_and_stale_agents_degrade_then_recover() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    // An intruder that stands still outside the polygon: this test is about reconnection and
    // degradation, not interception (with no network nothing can be guaranteed).
    let text = std::fs::read_to_string(scenario("paper.toml")).unwrap();
    let start = text.find("[intruder.motion]").unwrap();
    let end = start + text[start..].find("\n[").map_or(text.len() - start, |i| i + 1);
    let still = format!(
        "{}[intruder.motion]\nkind = \"still\"\nposition = [0.0, 9.0]\n\n{}",
        &text[..start],
        &text[end..]
    );
    let path = temp_dir("router-restart").join("paper-still.toml");
    std::fs::write(&path, still).unwrap();
    let mut run = Run::start(path, "8");
    let port = run.fleet.router.port;
    run.fleet.router.proc.signal("KILL");
    run.fleet.router.proc.wait_exit(Duration::from_secs(5));
    wait_log(run.agent("d1"), "degraded", Duration::from_secs(10));
    run.fleet.router = start_router_on(RouterKind::Perimeter, port, &[]);
    let back = run.wait_status("everyone to reconnect", Duration::from_secs(30), |s| {
        s["defenders"].as_array().is_some_and(|d| {
            d.len() == 9 && d.iter().all(|d| d["alive"] == true && d["acknowledged"] == true)
        })
    });
    assert!(alarms(&back).is_empty(), "{back}");
    wait_log(run.agent("d1"), "recovered", Duration::from_secs(10));
    let report = run.report();
    assert_eq!(report["crossings"], 0);
}
