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

mod kit;

use std::sync::Mutex;
use std::time::{Duration, Instant, SystemTime};

use kit::logs::{line_with, logged_at, ms_between};
use kit::*;
use serde_json::Value;

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// The agents' liveliness lease, ms (`transport/link/tx/lease` of [`agent_flags`]).
const LEASE_MS: f64 = 1000.0;

/// The coordinator's grace of a vanished token, ms: a member is lost, and re-planned, once its
/// token has stayed away this long (docs/design.md, "Leases, terms and re-planning").
const GRACE_MS: f64 = coordinator::GONE_GRACE * 1e3;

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

/// A fleet, and the bridge running a paced lockstep run of `duration` seconds against it.
struct Run {
    fleet: Fleet,
    sim: Proc,
}

impl Run {
    fn start(scenario: &std::path::Path, duration: &str) -> Run {
        let fleet = Fleet::start(RouterKind::Perimeter, scenario, &agent_flags());
        wait_all_leased(fleet.endpoint(), defenders_of(scenario).len(), Duration::from_secs(60));
        let paced = ["--lockstep", "--pace", "0.001", "--dt", "0.001", "--json", "--duration", duration];
        let mut a = args(&["sim", &scenario.to_string_lossy()]);
        a.extend(args(&paced));
        a.extend(client_flags(fleet.endpoint()));
        let sim = Proc::spawn("sim", bin(), &a);
        sim.wait_log(&["starting the run"], Duration::from_secs(60));
        Run { fleet, sim }
    }

    fn endpoint(&self) -> String {
        self.fleet.endpoint().to_string()
    }

    /// Waits until `perimeter status --json` satisfies `pred`.
    fn wait_status(&self, what: &str, timeout: Duration, pred: impl Fn(&Value) -> bool) -> Value {
        wait_status(what, timeout, ms(200), || status(&self.endpoint()), pred)
    }

    fn report(mut self) -> Value {
        let (code, out) = self.sim.wait_exit(Duration::from_secs(120));
        assert_eq!(code, Some(0), "the bridge failed: {}", self.sim.stderr_tail());
        let report: Value = serde_json::from_str(&out).expect("the bridge prints JSON");
        assert_eq!(report["missed_unexpected"], 0, "a miss on a stretch that was not alarmed: {report}");
        report
    }
}

/// The time a line of the log was written.
fn stamp(line: &str) -> SystemTime {
    logged_at(line).unwrap_or_else(|| panic!("a timestamped line: {line}"))
}

/// What the coordinator saw of a lost agent: the status once it was out of the roster, and the
/// milliseconds from the signal (sent at `sent`) to the coordinator's log lines that saw its
/// token vanish and that dropped it from the roster.
struct Loss {
    after: Value,
    sent: SystemTime,
    vanished_ms: f64,
    left_ms: f64,
}

/// Kills (or stops) `id`, waits for the coordinator to drop it and for the neighbours'
/// leases; prints the measured times.
fn lose(run: &mut Run, id: &str, signal: &str) -> Loss {
    let before = status(&run.endpoint()).expect("status before");
    let sent = SystemTime::now();
    run.fleet.agent(id).signal(signal);
    let after = run.wait_status(&format!("{id} to leave the roster"), Duration::from_secs(10), |s| {
        defender(s, id).is_none()
    });
    let coordinator = &run.fleet.coordinator;
    let wait = Duration::from_secs(5);
    let whose = format!("defender={id}");
    let seen = stamp(&coordinator.wait_log(&["token vanished", &whose], wait));
    let gone = stamp(&coordinator.wait_log(&["left the roster", &whose], wait));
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
    Loss { after, sent, vanished_ms: ms_between(sent, seen), left_ms: ms_between(sent, gone) }
}

#[test]
fn a_killed_agent_is_detected_before_its_lease_lost_after_the_grace_and_replanned_or_alarmed() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let mut run = Run::start(&scenario("paper.toml"), "6");
    let Loss { after, vanished_ms, left_ms, .. } = lose(&mut run, "d5", "KILL");
    // Over TCP a killed process's socket closes with it: the router drops its token without
    // waiting for the liveliness lease to run out.
    assert!(
        vanished_ms < LEASE_MS,
        "a {LEASE_MS} ms lease, but the kill was noticed after {vanished_ms:.0} ms"
    );
    // The coordinator loses a member once its token has stayed away for the grace, not before
    // (both times from the coordinator's log, to the log's resolution).
    assert!(
        left_ms - vanished_ms >= GRACE_MS - 1.0,
        "out of the roster {:.0} ms after its token vanished, within the {GRACE_MS} ms grace",
        left_ms - vanished_ms
    );
    // d4 and d6 stretch over d5's 2 m as far as 0.99 l* allows; the rest of it is alarmed.
    let alarm = alarms(&after).into_iter().find(|a| a["side"] == 2);
    let alarm = alarm.unwrap_or_else(|| panic!("part of d5's stretch is alarmed: {after}"));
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
    let left = line_with(&log, &["left the roster", "defender=d5"]).map(stamp);
    let acked =
        log.lines().filter(|l| l.contains("lease acknowledged")).map(stamp).filter(|t| Some(*t) > left).max();
    let (left, acked) =
        (left.expect("the coordinator logged the loss"), acked.expect("new leases were acknowledged"));
    eprintln!("re-plan -> neighbours' new leases acknowledged: {:.1} ms", ms_between(left, acked));
    let report = run.report();
    assert!(bridge_changed(&report, "d5", "left"), "{}", report["bridge"]);
}

#[test]
fn a_hung_agent_is_detected_within_its_liveliness_lease() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let mut run = Run::start(&scenario("paper.toml"), "6");
    // Timed by the coordinator's log, not by the test's clock: the status queries around the
    // loss take most of a second each on a loaded machine. The router declares a silent link
    // gone after the lease; the margin is one keep-alive interval (a quarter of the lease) and
    // the log's own delay.
    let loss = lose(&mut run, "d5", "STOP");
    let bound = LEASE_MS * 1.25 + 500.0;
    assert!(
        loss.vanished_ms <= bound,
        "a {LEASE_MS} ms lease, but the hang was noticed after {:.0} ms",
        loss.vanished_ms
    );
    run.report();
}

#[test]
fn an_agent_stopped_with_sigterm_leaves_cleanly_and_at_once() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let mut run = Run::start(&scenario("paper.toml"), "5");
    let loss = lose(&mut run, "d2", "TERM");
    // At once: it leaves by its own announcement, not once its token has stayed away for the
    // grace (both times from the coordinator's log).
    assert!(
        loss.left_ms - loss.vanished_ms < GRACE_MS,
        "out of the roster {:.0} ms after its token vanished: by the grace, not by its leaving",
        loss.left_ms - loss.vanished_ms
    );
    let (code, _) = run.fleet.agent("d2").wait_exit(Duration::from_secs(5));
    assert_eq!(code, Some(0), "SIGTERM exits 0");
    run.fleet.agent("d2").wait_log(&["agent left"], Duration::from_secs(1));
    let report = run.report();
    let bridge = &report["bridge"];
    assert!(
        bridge_changed(&report, "d2", "left"),
        "the bridge stops simulating a defender that said it leaves: {bridge}"
    );
    assert_eq!(bridge["tick_timeouts"], 0, "no tick waits for a defender that left: {bridge}");
}

#[test]
fn a_spare_that_joins_is_given_the_alarmed_stretch_and_the_alarm_clears() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let mut run = Run::start(&scenario("paper.toml"), "8");
    let Loss { after, .. } = lose(&mut run, "d5", "KILL");
    assert!(!unguarded_alarms(&after).is_empty(), "d5's stretch is alarmed: {after}");
    let raised = Instant::now();
    run.fleet.start_agent("d10", 5.5, 0.5, &agent_flags());
    // The spare covers what was unguarded. (The neighbours stretched towards their capacity may
    // stay alarmed as `late`: a stretch near ℓ* tolerates a hold of less than the run's 1 ms
    // step, and the paper's plan declares no control period. And these agents measure ages on
    // the wall clock, which the paper's law, tolerating none, never admits: each holds its own
    // `stale_sample` alarm throughout.)
    let cleared = run.wait_status("the spare to cover the alarmed stretch", Duration::from_secs(20), |s| {
        unguarded_alarms(s).is_empty()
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
    assert!(epochs(&cleared).iter().any(|(d, _, _)| d == "d10"), "d10 holds a lease: {cleared}");
    eprintln!("alarms left: {:?}", alarms(&cleared));
    let report = run.report();
    assert_eq!(report["missed_unexpected"], 0, "{report}");
    assert!(bridge_changed(&report, "d10", "joined"), "{}", report["bridge"]);
}

#[test]
fn a_restarted_coordinator_learns_the_leases_takes_a_higher_term_and_changes_nothing() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let mut run = Run::start(&scenario("paper.toml"), "6");
    let before = status(&run.endpoint()).expect("status");
    assert_eq!(before["term"], 1);
    run.fleet.coordinator.signal("KILL");
    run.fleet.coordinator.wait_exit(Duration::from_secs(5));
    assert!(status(&run.endpoint()).is_none(), "nobody answers while no coordinator runs");
    run.fleet.coordinator = run.fleet.start_coordinator("coordinator-2");
    // The new term's first status may come before the coordinator learnt every agent's lease
    // (it asks them for half a second, then learns a late one when its token shows): compare
    // once every defender holds its lease again.
    let ids = kit::paper_ids();
    let after = run.wait_status("the new coordinator, every lease learnt", Duration::from_secs(20), |s| {
        s["term"] == 2 && ids.iter().all(|id| leased(s, id))
    });
    assert_eq!(epochs(&after), epochs(&before), "nothing changed, so no lease changed");
    // Nothing the coordinator decides is alarmed (the agents' own `stale_sample`, from their
    // wall-clock ages, comes and goes with their reports).
    assert!(coordinator_alarms(&after).is_empty(), "nothing else is alarmed: {after}");
    run.report();
}

#[test]
fn of_two_coordinators_one_is_in_charge_and_the_other_takes_over_when_it_dies() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let mut run = Run::start(&scenario("paper.toml"), "6");
    let second = run.fleet.start_coordinator("coordinator-2");
    second.wait_log(&["standing by"], Duration::from_secs(10));
    let before = status(&run.endpoint()).expect("status");
    assert_eq!(before["term"], 1, "the first coordinator is still in charge");
    assert!(
        !second.stderr_text().contains("in charge term="),
        "the second one must not take charge while the first lives:\n{}",
        second.stderr_text()
    );
    run.fleet.coordinator.signal("KILL");
    let ids = kit::paper_ids();
    let after = run.wait_status("the second coordinator to take over, every lease learnt", secs(20), |s| {
        s["term"] == 2 && ids.iter().all(|id| leased(s, id))
    });
    assert_eq!(epochs(&after), epochs(&before), "no agent changed lease: one term at a time");
    run.fleet.coordinator = second;
    run.report();
}

#[test]
fn after_a_router_restart_everyone_reconnects_and_stale_agents_degrade_then_recover() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    // An intruder that stands still outside the polygon: this test is about reconnection and
    // degradation, not interception (with no network nothing can be guaranteed).
    let lissajous = "kind = \"lissajous\"\namplitude = [5.0, 5.0]\nfrequency = [5.0, 6.0]\n\
                     center = [0.0, 2.7713]\ntheta0 = 0.23\nspeed = 10.0\n";
    let still = scenario_edited("paper.toml", &[(lissajous, "kind = \"still\"\nposition = [0.0, 9.0]\n")]);
    let dir = TempDir::new("router-restart");
    let mut run = Run::start(&dir.write("paper-still.toml", &still), "8");
    let port = run.fleet.router.port;
    // Every agent logged `degraded` and `recovered` once already, leased before the run's
    // first sample and then given it: only lines written after the router went count.
    run.fleet.agent("d1").wait_log(&["recovered"], Duration::from_secs(10));
    let mark = run.fleet.agent("d1").stderr_text().len();
    run.fleet.router.proc.signal("KILL");
    run.fleet.router.proc.wait_exit(Duration::from_secs(5));
    run.fleet.agent("d1").wait_log_after(mark, &["degraded"], Duration::from_secs(10));
    let mark = run.fleet.agent("d1").stderr_text().len();
    run.fleet.router = Router::start_on(RouterKind::Perimeter, port);
    let back = run.wait_status("everyone to reconnect", Duration::from_secs(30), |s| {
        s["defenders"].as_array().is_some_and(|d| {
            d.len() == 9 && d.iter().all(|d| d["alive"] == true && d["acknowledged"] == true)
        })
    });
    // Every stretch held again (the agents' own `stale_sample` stands: their wall-clock ages
    // are more than the paper's law tolerates).
    assert!(coordinator_alarms(&back).is_empty(), "{back}");
    run.fleet.agent("d1").wait_log_after(mark, &["recovered"], Duration::from_secs(30));
    let report = run.report();
    assert_eq!(report["crossings"], 0);
    // The bridge lost the defenders with the router, and simulates every one of them again.
    let changes = report["bridge"]["changes"].as_array().expect("the bridge's fleet changes").clone();
    for d in report["defenders"].as_array().expect("defenders") {
        let id = &d["defender"];
        let last = changes.iter().rfind(|c| &c["defender"] == id);
        assert!(last.is_none_or(|c| c["what"] == "returned"), "{id} was not simulated again: {changes:?}");
    }
}

/// `id`'s entry in the status's `departed` list, if it is listed.
fn departed<'a>(status: &'a Value, id: &str) -> Option<&'a Value> {
    status["departed"].as_array()?.iter().find(|d| d["defender"] == id)
}

/// `t` in seconds since the UNIX epoch, as `since_unix` gives it.
fn unix_secs(t: SystemTime) -> f64 {
    t.duration_since(std::time::UNIX_EPOCH).expect("the clock is past 1970").as_secs_f64()
}

/// `perimeter ARGS` against the run's router, to its end.
fn perimeter(run: &Run, a: &[&str]) -> Output {
    let mut a = args(a);
    a.extend(client_flags(&run.endpoint()));
    run_program(bin(), &a, &[("RUST_LOG", None)], secs(20))
}

/// Checks `id`'s departure in `after`: listed for `reason`, at a wall-clock time after the
/// signal (`sent`; for a loss, the grace later still) and before the status was asked, with the
/// lease it held (from `before`). The text status names it too.
fn assert_departed(run: &Run, before: &Value, loss: &Loss, id: &str, reason: &str) {
    let after = &loss.after;
    let entry = departed(after, id).unwrap_or_else(|| panic!("{id} is listed as departed: {after}"));
    assert_eq!(entry["reason"], reason, "{entry}");
    let since_unix = entry["since_unix"].as_f64().unwrap_or_else(|| panic!("a wall-clock time: {entry}"));
    let after_signal = match reason {
        "lost" => {
            assert_eq!(entry["grace"].as_f64(), Some(coordinator::GONE_GRACE), "{entry}");
            unix_secs(loss.sent) + coordinator::GONE_GRACE
        }
        _ => {
            assert!(entry["grace"].is_null(), "a defender that left has no grace: {entry}");
            unix_secs(loss.sent)
        }
    };
    assert!(
        since_unix >= after_signal && since_unix <= unix_secs(SystemTime::now()),
        "{id} departed at {since_unix}, signalled at {}: {entry}",
        unix_secs(loss.sent)
    );
    assert!(entry["since"].as_f64().is_some_and(|t| t > 0.0), "a run time: {entry}");
    let held = &defender(before, id).unwrap_or_else(|| panic!("{id} was in the roster: {before}"))["lease"];
    assert!(held.is_object(), "{id} held a lease: {before}");
    assert_eq!(&entry["held"], held, "what {id} held when it went");
    let text = perimeter(run, &["status"]);
    assert!(text.success(), "perimeter status: {}", text.stderr_tail());
    let line = format!("departed: {id} {reason}");
    assert!(text.stdout.lines().any(|l| l.starts_with(&line)), "{line} in:\n{}", text.stdout);
}

#[test]
fn the_status_names_the_departed_until_they_come_back_or_are_forgotten() {
    let _turn = take_turn(&ONE_AT_A_TIME);
    let mut run = Run::start(&scenario("paper.toml"), "5");
    let before = status(&run.endpoint()).expect("status before");
    assert_eq!(before["departed"], serde_json::json!([]), "nobody departed yet: {before}");
    let killed = lose(&mut run, "d5", "KILL");
    assert_departed(&run, &before, &killed, "d5", "lost");
    let before = status(&run.endpoint()).expect("status before d2 stops");
    let stopped = lose(&mut run, "d2", "TERM");
    assert_departed(&run, &before, &stopped, "d2", "left");
    assert!(departed(&stopped.after, "d5").is_some(), "d5 is still listed: {}", stopped.after);
    // d5 starts again: back in the roster, and no longer departed.
    let (_, v_d, s) =
        defenders_of(&scenario("paper.toml")).into_iter().find(|(d, _, _)| d == "d5").expect("d5");
    run.fleet.start_agent("d5", v_d, s, &agent_flags());
    let back = run.wait_status("d5 back and no longer departed", secs(20), |s| {
        departed(s, "d5").is_none() && defender(s, "d5").is_some()
    });
    assert!(departed(&back, "d2").is_some(), "d2 is still listed: {back}");
    // An operator forgets d2: told what was forgotten, and the status no longer lists it.
    let forgot = perimeter(&run, &["forget", "d2"]);
    assert!(forgot.success(), "perimeter forget d2: {}", forgot.stderr_tail());
    assert!(forgot.stdout.starts_with("forgot d2 left at run time"), "{}", forgot.stdout);
    let after = status(&run.endpoint()).expect("status after forgetting");
    assert_eq!(after["departed"], serde_json::json!([]), "nobody is listed any more: {after}");
    // Forgetting it again, or one that never departed, is a one-line error.
    for id in ["d2", "d7"] {
        let again = perimeter(&run, &["forget", id]);
        assert_eq!(again.code, Some(1), "forget {id}: {}", again.stdout);
        let expected = format!("error: {id} is not departed");
        assert!(
            again.stderr.trim().lines().count() == 1 && again.stderr.starts_with(&expected),
            "{}",
            again.stderr
        );
    }
    let report = run.report();
    eprintln!("the bridge's 5 s run took {} s of wall time", report["bridge"]["wall_time"]);
}
