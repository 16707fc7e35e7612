//! The secured paper fleet in containers on a real Docker engine, brought up as a user does it
//! (`deploy/compose-up.sh`: the registry-free image, the dev PKI, one agent container per
//! defender with its own parameters and login, each container with its own address on the
//! project's private network), and faults injected with the engine's own verbs: `docker kill`,
//! `docker pause`, `docker network disconnect`, a spare container started during a run, router
//! and coordinator containers restarted, a router of a mesh stopped.
//!
//! What each test asserts: the first, a run without a fault, that a lockstep run through the
//! containers misses nothing and gives the offline report's outcome, and what a real-time run
//! and the status after it say (its misses are printed, not judged: see below). Every test of a
//! fault asserts on `perimeter status --json` (roster, leases, alarms) and on the
//! coordinator's log (when it noticed), and all but one on the bridge's report: no crossing
//! missed off an alarm (`missed_unexpected == 0`). The exception,
//! `after_the_router_container_restarts_everyone_reconnects_and_the_gap_was_alarmed`, asserts
//! that the run went on to its end and prints its misses; the same restart's report is judged
//! by `after_a_router_restart_the_bridge_simulates_every_defender_again`. The faults
//! are injected into a lockstep run paced to the wall clock, as in `tests/faults.rs`: every
//! tick waits for every live defender's command, so what is judged is the runtime's handling of
//! the fault rather than the scheduling noise of two shared cores.
//!
//! One fleet at a time: each test brings up eleven or more containers on the same two cores, and
//! the figures they print (detection times, start-up) would measure each other. Without docker,
//! its daemon or a compose tool, every test fails and says so.

#[path = "containers/docker.rs"]
mod docker;
#[path = "containers/fleet.rs"]
mod fleet;
mod kit;

use std::collections::BTreeSet;
use std::sync::Mutex;
use std::time::{Duration, Instant, SystemTime};

use fleet::*;
use kit::logs::{log_times, logged_at, ms_between, tail};
use kit::{
    alarms, bridge_changed, coordinator_alarms, defender, defenders_of, epochs, leased, lockstep,
    offline_report, paper, paper_ids, secs, unguarded_alarms,
};
use serde_json::Value;

static ONE_FLEET: Mutex<()> = Mutex::new(());

/// `docker inspect` of one container, parsed.
fn inspect(id: &str) -> Value {
    let text = docker::docker_ok(&["inspect", id]);
    let all: Value = serde_json::from_str(&text).expect("docker inspect prints JSON");
    all[0].clone()
}

/// The run the user runs: `compose run --rm sim ARGS`, to its end; its report.
fn run_sim(fleet: &Fleet, args: &[&str]) -> Value {
    let mut sim = fleet.start_sim(args);
    sim.wait_started(secs(150));
    sim.report(secs(240))
}

#[test]
fn the_secured_paper_fleet_runs_in_containers_to_the_offline_report_and_in_real_time() {
    let _turn = kit::take_turn(&ONE_FLEET);
    let fleet = Fleet::up(Spec::default());
    eprintln!("compose up -> every lease acknowledged: {:.1} s", fleet.startup_seconds());

    // Each container its own address on the project's network; each agent its own parameters
    // (from the scenario) and only its own login: the CA and its own client file.
    let network = fleet.network();
    let network_name = docker::docker_ok(&["network", "inspect", "--format", "{{.Name}}", &network]);
    let mut addresses = BTreeSet::new();
    let defenders = defenders_of(&paper());
    let services: Vec<String> = ["router", "coordinator"]
        .iter()
        .map(|s| s.to_string())
        .chain(defenders.iter().map(|d| d.0.clone()))
        .collect();
    for service in &services {
        let c = inspect(&fleet.container(service));
        let ip = c["NetworkSettings"]["Networks"][&network_name]["IPAddress"]
            .as_str()
            .unwrap_or_default()
            .to_string();
        assert!(!ip.is_empty(), "{service} has an address on {network_name}: {}", c["NetworkSettings"]);
        assert!(addresses.insert(ip.clone()), "{service} shares its address {ip}");
    }
    for (id, v_d, s) in &defenders {
        let c = inspect(&fleet.container(id));
        let env: Vec<&str> =
            c["Config"]["Env"].as_array().unwrap().iter().filter_map(Value::as_str).collect();
        for (key, value) in [
            ("PERIMETER_AGENT_ID", id.clone()),
            ("PERIMETER_MAX_SPEED", format!("{v_d:?}")),
            ("PERIMETER_GUARD", format!("{s:?}")),
        ] {
            assert!(env.contains(&format!("{key}={value}").as_str()), "{id}: {key}={value} in {env:?}");
        }
        let mut mounted: Vec<String> = c["Mounts"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|m| m["Source"].as_str().map(str::to_string))
            .collect();
        mounted.sort();
        let own = |f: &str| fleet.secrets.join(f).to_string_lossy().into_owned();
        assert_eq!(
            mounted,
            [own("ca.pem"), own(&format!("zenoh/client-{id}.json5"))],
            "{id} mounts only its own login"
        );
    }

    // Through the containers the runtime computes exactly what the offline simulator does: a
    // lockstep run (every tick waits for every command) misses nothing and matches it.
    let exact = lockstep_report(&fleet, &[]);
    let offline = offline_report(&paper(), &["--dt", "0.001", "--duration", "2"]);
    assert!(exact["crossings"].as_u64().unwrap_or(0) > 0, "the run crosses the perimeter: {exact}");
    assert_eq!(exact["missed"], 0, "a crossing missed through the containers: {exact}");
    lockstep::assert_same_outcome("lockstep through containers vs offline", &exact, &offline);

    // What the user runs: the sim bridge in real time, then the status. Real time through the
    // containers is measured, not judged here: on two shared cores the containers' loop is
    // slower than the processes' and misses under load (docs/performance.md, "Containers", has
    // the figures); tests/realtime.rs judges real time with local processes.
    let out = fleet.compose(&["run", "--rm", "-T", "sim", "--json"], secs(240));
    assert_eq!(out.code, Some(0), "compose run --rm sim --json: {}", tail(&out.stderr, 40));
    let report: Value =
        serde_json::from_str(&out.stdout).unwrap_or_else(|e| panic!("no JSON report ({e}): {}", out.stdout));
    assert_eq!(report["bridge"]["mode"], "realtime", "{}", report["bridge"]);
    assert!(report["crossings"].as_u64().unwrap_or(0) > 0, "the paper run crosses the perimeter: {report}");
    assert!(report["bridge"]["command_latency"]["samples"].as_u64() > Some(0), "{}", report["bridge"]);
    eprintln!(
        "real time through containers: {} crossings, {} intercepted, {} missed; sample -> all commands {}",
        report["crossings"], report["intercepted"], report["missed"], report["bridge"]["command_latency"]
    );
    let out = fleet.compose(&["run", "--rm", "-T", "status", "--json"], secs(120));
    assert_eq!(out.code, Some(0), "compose run --rm status --json: {}", tail(&out.stderr, 20));
    let status: Value =
        serde_json::from_str(&out.stdout).unwrap_or_else(|e| panic!("no JSON status ({e}): {}", out.stdout));
    for (id, _, _) in &defenders {
        assert!(leased(&status, id), "{id} is alive with an acknowledged lease: {status}");
    }
    // A loop that ran late near the end of the real-time run is still alarmed `late` just after
    // it; the coordinator lets such an alarm go once the bridge's lateness reports have stopped.
    // Any other alarm of its own is a fault. The agents, whose world has stopped, say so on every
    // stretch: no sample and no pose for longer than their leases tolerate.
    let unexpected: Vec<Value> =
        coordinator_alarms(&status).into_iter().filter(|a| a["reason"] != "late").collect();
    assert!(unexpected.is_empty(), "nothing but lateness is alarmed: {status}");
    let (after, _) = fleet.wait_status(
        "the coordinator's alarms gone once the run is over",
        Instant::now(),
        secs(30),
        |s| coordinator_alarms(s).is_empty(),
    );
    let stopped = alarms(&after);
    for (id, _, _) in &defenders {
        let has =
            |reason: &str| stopped.iter().any(|a| a["defender"] == id.as_str() && a["reason"] == reason);
        assert!(has("stale_sample") && has("stale_pose"), "{id}: its world stopped: {after}");
    }
}

/// What a lost agent looked like: the status before the fault and once the agent was out of
/// the roster, and the milliseconds until the coordinator saw its token vanish and until it
/// dropped it from the roster.
struct Loss {
    before: Value,
    after: Value,
    vanished_ms: f64,
    left_ms: f64,
}

/// Kills (`docker kill`: SIGKILL) or hangs (`docker pause`: the cgroup freezer) `id`'s
/// container and waits until the coordinator drops it from the roster.
fn lose(fleet: &Fleet, id: &str, action: &str, timeout: Duration) -> Loss {
    let before = fleet.status().expect("a status before the fault");
    let sent = SystemTime::now();
    fleet.engine(action, id);
    let (after, _) = fleet.wait_status(&format!("{id} out of the roster"), Instant::now(), timeout, |s| {
        defender(s, id).is_none()
    });
    let vanished =
        fleet.wait_log("coordinator", &["token vanished", &format!("defender={id}")], sent, secs(10));
    let left = fleet.wait_log("coordinator", &["left the roster", &format!("defender={id}")], sent, secs(10));
    let loss =
        Loss { vanished_ms: ms_between(sent, vanished), left_ms: ms_between(sent, left), before, after };
    eprintln!(
        "docker {action} {id}: token vanished after {:.0} ms, out of the roster after {:.0} ms",
        loss.vanished_ms, loss.left_ms
    );
    for (d, term, seq) in epochs(&loss.after) {
        let old = epochs(&loss.before).into_iter().find(|(x, _, _)| *x == d).map(|(_, t, s)| (t, s));
        assert!(old.is_none_or(|o| (term, seq) >= o), "{d}'s epoch went back: {old:?} -> {:?}", (term, seq));
    }
    loss
}

/// `id`'s lease epoch in `status`.
fn epoch_of(status: &Value, id: &str) -> Option<(u64, u64)> {
    epochs(status).into_iter().find(|(d, _, _)| d == id).map(|(_, t, s)| (t, s))
}

#[test]
fn a_killed_agent_container_is_lost_alarmed_and_replanned() {
    let _turn = kit::take_turn(&ONE_FLEET);
    let fleet = Fleet::up(Spec::default());
    let mut sim = fleet.start_sim(&paced("5"));
    sim.wait_started(secs(150));
    // Over QUIC (UDP) a killed process sends nothing: the router notices the silence only after
    // the agent's lease.
    let lease = agent_lease();
    let loss = lose(&fleet, "d5", "kill", lease * 3 + secs(10));
    let bound = lease.as_secs_f64() * 1e3 * 1.25 + 500.0;
    assert!(
        loss.vanished_ms <= bound,
        "a {lease:?} lease, but the kill was noticed after {:.0} ms",
        loss.vanished_ms
    );
    // d4 and d6 stretch over d5's 2 m as far as 0.99 l* allows; the rest of it is alarmed.
    let alarm = alarms(&loss.after).into_iter().find(|a| a["side"] == 2);
    let alarm = alarm.unwrap_or_else(|| panic!("part of d5's stretch is alarmed: {}", loss.after));
    assert!(alarm["since"].is_f64(), "{alarm}");
    let (switched, _) = fleet.wait_status("d4 and d6 to hold new leases", Instant::now(), secs(20), |s| {
        s["pending"].as_array().is_some_and(|p| p.is_empty())
            && ["d4", "d6"].iter().all(|d| leased(s, d) && epoch_of(s, d) != epoch_of(&loss.before, d))
    });
    let left =
        fleet.wait_log("coordinator", &["left the roster", "defender=d5"], SystemTime::UNIX_EPOCH, secs(5));
    let acked = ["d4", "d6"].map(|d| {
        let (term, seq) = epoch_of(&switched, d).expect("a lease");
        let epoch = format!("epoch={term}.{seq}");
        fleet.wait_log(
            "coordinator",
            &["lease acknowledged", &format!("defender={d}"), &epoch],
            left,
            secs(5),
        )
    });
    let last = acked.into_iter().max().expect("two");
    eprintln!("re-plan -> the neighbours' new leases acknowledged: {:.0} ms", ms_between(left, last));
    assert!(sim.is_running(), "the run ended before the re-plan; make it longer");
    assert!(
        alarms(&switched).iter().any(|a| a["side"] == 2),
        "what nobody can take over stays alarmed: {switched}"
    );
    let report = sim.report(secs(240));
    assert_eq!(report["missed_unexpected"], 0, "a miss on a stretch that was not alarmed: {report}");
    assert!(bridge_changed(&report, "d5", "left"), "the bridge stops simulating d5: {}", report["bridge"]);
    eprintln!(
        "killed d5: missed {} (expected {}, unexpected 0)",
        report["missed"], report["missed_expected"]
    );
}

#[test]
fn a_paused_agent_container_is_detected_within_its_liveliness_lease() {
    let _turn = kit::take_turn(&ONE_FLEET);
    let fleet = Fleet::up(Spec::default());
    let lease = agent_lease();
    let mut sim = fleet.start_sim(&paced("6"));
    sim.wait_started(secs(150));
    let loss = lose(&fleet, "d5", "pause", lease * 3 + secs(10));
    // The router declares a silent link gone after the lease the agent announced; the margin is
    // one keep-alive interval (a quarter of the lease) and the log's own delay.
    let bound = lease.as_secs_f64() * 1e3 * 1.25 + 500.0;
    assert!(
        loss.vanished_ms <= bound,
        "a {lease:?} lease, but the hang was noticed after {:.0} ms",
        loss.vanished_ms
    );
    assert!(!alarms(&loss.after).is_empty(), "d5's stretch is alarmed while it hangs: {}", loss.after);
    // Thawed, the agent finds its session closed, reconnects, and is planned again.
    let thawed = Instant::now();
    fleet.engine("unpause", "d5");
    let (_, back) = fleet.wait_status("d5 back with a lease", thawed, secs(40), |s| leased(s, "d5"));
    eprintln!("d5 thawed: leased again after {:.0} ms", back.as_secs_f64() * 1e3);
    let report = sim.report(secs(240));
    assert_eq!(report["missed_unexpected"], 0, "a miss on a stretch that was not alarmed: {report}");
    eprintln!(
        "paused d5: missed {} (expected {}, unexpected 0)",
        report["missed"], report["missed_expected"]
    );
}

#[test]
fn a_disconnected_agent_container_is_lost_and_comes_back_with_a_lease_when_reconnected() {
    let _turn = kit::take_turn(&ONE_FLEET);
    let fleet = Fleet::up(Spec::default());
    let lease = agent_lease();
    let mut sim = fleet.start_sim(&paced("8"));
    sim.wait_started(secs(150));
    let (network, d1) = (fleet.network(), fleet.container("d1"));
    let (after, seen, gone) = {
        let before = fleet.status().expect("a status before the cut");
        let cut = SystemTime::now();
        docker::docker_ok(&["network", "disconnect", &network, &d1]);
        let (after, _) = fleet
            .wait_status("d1 lost", Instant::now(), lease * 3 + secs(10), |s| defender(s, "d1").is_none());
        let vanished = fleet.wait_log("coordinator", &["token vanished", "defender=d1"], cut, secs(10));
        let left = fleet.wait_log("coordinator", &["left the roster", "defender=d1"], cut, secs(10));
        assert!(
            epochs(&after) != epochs(&before) || !alarms(&after).is_empty(),
            "re-planned or alarmed: {after}"
        );
        (after, ms_between(cut, vanished), ms_between(cut, left))
    };
    eprintln!("d1's network cut: token vanished after {seen:.0} ms, out of the roster after {gone:.0} ms (lease {lease:?})");
    let bound = lease.as_secs_f64() * 1e3 * 1.25 + 500.0;
    assert!(seen <= bound, "a {lease:?} lease, but the cut was noticed after {seen:.0} ms");
    let side_0 = ["alarms", "uncovered"]
        .iter()
        .any(|k| after[*k].as_array().is_some_and(|l| l.iter().any(|a| a["side"] == 0)));
    assert!(side_0, "d1's side 0 is reported uncovered once d1 is lost: {after}");
    for id in paper_ids().iter().filter(|id| *id != "d1") {
        assert!(leased(&after, id), "{id} keeps its lease: {after}");
    }
    let restored = Instant::now();
    docker::docker_ok(&["network", "connect", &network, &d1]);
    let (back, took) = fleet.wait_status("d1 back with a lease", restored, secs(60), |s| leased(s, "d1"));
    eprintln!("d1 reconnected: leased again after {:.0} ms", took.as_secs_f64() * 1e3);
    let covered = |s: &Value| s["uncovered"].as_array().is_some_and(|u| u.iter().all(|a| a["side"] != 0));
    assert!(covered(&back), "d1 covers side 0 again: {back}");
    assert!(sim.is_running(), "the run ended before d1 was back; make it longer");
    let report = sim.report(secs(240));
    assert_eq!(report["missed_unexpected"], 0, "a miss on a stretch that was not alarmed: {report}");
    eprintln!("cut d1: missed {} (expected {}, unexpected 0)", report["missed"], report["missed_expected"]);
}

#[test]
fn a_spare_container_started_during_a_run_joins_without_lease_churn_and_fills_a_loss() {
    let _turn = kit::take_turn(&ONE_FLEET);
    let fleet = Fleet::up(Spec { spares: vec!["d10:5.5:0.5".into()], ..Spec::default() });
    let mut sim = fleet.start_sim(&paced("6"));
    sim.wait_started(secs(150));
    let before = fleet.status().expect("a status before the spare");
    let started = Instant::now();
    let out = fleet.compose(&["--profile", "spares", "up", "-d", "--no-build", "d10"], secs(120));
    assert_eq!(out.code, Some(0), "compose up -d d10: {}", tail(&out.stderr, 20));
    // The coordinator re-plans for the new roster (a higher seq) and changes nobody's lease.
    let (joined, took) = fleet.wait_status("d10 in the roster and planned", started, secs(40), |s| {
        defender(s, "d10").is_some_and(|d| d["alive"] == true) && s["seq"].as_u64() > before["seq"].as_u64()
    });
    eprintln!("spare d10 in the roster {:.0} ms after `compose up -d d10`", took.as_secs_f64() * 1e3);
    let nine = |s: &Value| -> Vec<(String, u64, u64)> {
        epochs(s).into_iter().filter(|(d, _, _)| d != "d10").collect()
    };
    assert_eq!(nine(&joined), nine(&before), "a spare joining changes no lease");
    // (The agents' own alarms say whether their data flow, which is not this test's matter: a
    // bridge that just connected may take a moment before its first world reaches them.)
    assert!(coordinator_alarms(&joined).is_empty(), "{joined}");
    // Then it is there when needed: d5 is killed, and the spare takes what d4 and d6 cannot.
    let loss = lose(&fleet, "d5", "kill", agent_lease() * 3 + secs(10));
    assert!(nine(&loss.after).iter().all(|(d, _, _)| d != "d5"));
    let raised = Instant::now();
    // Covered again: no stretch is unguarded. (A neighbour's new stretch may be so near its
    // capacity that the paper law's hold 1/γ is below the run's 1 ms step: then it is `late`,
    // announced, for the rest of the run.)
    let (cleared, took) = fleet.wait_status("the spare to cover d5's stretch", raised, secs(30), |s| {
        unguarded_alarms(s).is_empty() && leased(s, "d10")
    });
    eprintln!("d5 killed: the spare covers its stretch after {:.0} ms", took.as_secs_f64() * 1e3);
    assert!(defender(&cleared, "d5").is_none());
    let report = sim.report(secs(240));
    assert_eq!(report["missed_unexpected"], 0, "a miss on a stretch that was not alarmed: {report}");
    assert!(bridge_changed(&report, "d10", "joined"), "the bridge simulates the spare: {}", report["bridge"]);
}

/// Restarts the router container during a paced run of `run` seconds and waits until every
/// defender holds its lease again with nothing alarmed; checks that every stretch was alarmed
/// while the tokens were gone. Returns the running bridge.
fn restart_the_router(fleet: &Fleet, run: &str) -> Sim {
    let mut sim = fleet.start_sim(&paced(run));
    sim.wait_started(secs(150));
    let ids = paper_ids();
    let restarted = SystemTime::now();
    let started = Instant::now();
    fleet.engine("restart", "router");
    // The coordinator loses every token with its router: every stretch is alarmed at once.
    for id in &ids {
        fleet.wait_log("coordinator", &["token vanished", &format!("defender={id}")], restarted, secs(30));
    }
    let first_alarm = fleet.wait_log("coordinator", &["alarm raised side="], restarted, secs(30));
    let (_, took) = fleet.wait_status("everyone back", started, secs(60), |s| {
        ids.iter().all(|id| leased(s, id)) && alarms(s).is_empty()
    });
    // The alarms stood from the first vanished token until the last stretch was held again.
    let logs = fleet.logs("coordinator");
    let last_alarm = log_times(&logs, &["alarm raised side="]).into_iter().max().expect("alarms were logged");
    let cleared = fleet.wait_log("coordinator", &["every stretch is covered"], last_alarm, secs(10));
    eprintln!(
        "router restarted: every stretch alarmed {:.0} ms after the restart began, until {:.0} ms; \
         every lease held and acknowledged again (status) after {:.0} ms",
        ms_between(restarted, first_alarm),
        ms_between(restarted, cleared),
        took.as_secs_f64() * 1e3
    );
    assert!(sim.is_running(), "the run ended before the fleet was back; make it longer");
    sim
}

#[test]
fn after_the_router_container_restarts_everyone_reconnects_and_the_gap_was_alarmed() {
    let _turn = kit::take_turn(&ONE_FLEET);
    let fleet = Fleet::up(Spec::default());
    let run = "6";
    let sim = restart_the_router(&fleet, run);
    let report = sim.report(secs(240));
    let steps = (run.parse::<f64>().expect("seconds") / PACED_DT).round() as u64;
    assert_eq!(report["steps"].as_u64(), Some(steps), "the run went on to its end: {}", report["bridge"]);
    eprintln!(
        "router restart: {} crossings, missed {} (expected {}, unexpected {}), {} tick timeouts",
        report["crossings"],
        report["missed"],
        report["missed_expected"],
        report["missed_unexpected"],
        report["bridge"]["tick_timeouts"]
    );
}

/// The bridge's own account of the same fault: every defender it stopped when the tokens went
/// must be back in its world once they return, and no crossing may be missed off an alarm.
#[test]
fn after_a_router_restart_the_bridge_simulates_every_defender_again() {
    let _turn = kit::take_turn(&ONE_FLEET);
    let fleet = Fleet::up(Spec::default());
    let report = restart_the_router(&fleet, "6").report(secs(240));
    for id in paper_ids() {
        if bridge_changed(&report, &id, "left") {
            assert!(bridge_changed(&report, &id, "returned"), "{id} never came back: {}", report["bridge"]);
        }
    }
    assert_eq!(report["missed_unexpected"], 0, "a miss on a stretch that was not alarmed: {report}");
}

#[test]
fn a_restarted_coordinator_container_changes_no_lease() {
    let _turn = kit::take_turn(&ONE_FLEET);
    let fleet = Fleet::up(Spec::default());
    let mut sim = fleet.start_sim(&paced("4"));
    sim.wait_started(secs(150));
    let before = fleet.status().expect("a status");
    let id = fleet.container("coordinator");
    let started_at = |c: &Value| c["State"]["StartedAt"].as_str().unwrap_or_default().to_string();
    let first_start = started_at(&inspect(&id));
    let started = Instant::now();
    let restarted_at = SystemTime::now();
    fleet.engine("restart", "coordinator");
    // The engine's own account, so that a failure below tells a container that did not restart
    // from a coordinator that did not take charge.
    let restarted = inspect(&id);
    assert_ne!(
        started_at(&restarted),
        first_start,
        "docker restart left the container as it was: {}",
        restarted["State"]
    );
    // What the restarted coordinator took charge with, for the message of a failure below: a
    // term no higher than before's means it learnt no agent's lease in its learning window.
    let charged = fleet.wait_log("coordinator", &["in charge term="], restarted_at, secs(60));
    let logs = fleet.logs("coordinator");
    let charge_line = logs
        .lines()
        .find(|l| l.contains("in charge term=") && logged_at(l) == Some(charged))
        .unwrap_or_default();
    let term = before["term"].as_u64().expect("a term");
    // The new term's first status may come before every agent's lease is learnt (a late one is
    // learnt when its token shows): compare once every defender holds its lease again.
    let ids = paper_ids();
    let what =
        format!("the restarted coordinator in charge with every lease learnt (it logged: {charge_line})");
    let (after, took) = fleet.wait_status(&what, started, secs(60), |s| {
        s["term"].as_u64() > Some(term) && ids.iter().all(|id| leased(s, id))
    });
    eprintln!(
        "coordinator restarted: in charge again (term {}) after {:.0} ms",
        after["term"],
        took.as_secs_f64() * 1e3
    );
    assert_eq!(epochs(&after), epochs(&before), "nothing changed, so no lease changed");
    assert!(alarms(&after).is_empty(), "{after}");
    let report = sim.report(secs(240));
    assert_eq!(report["missed_unexpected"], 0, "a miss on a stretch that was not alarmed: {report}");
    eprintln!("coordinator restart: {}", outcome(&report));
}

/// The lockstep comparison run: short, deterministic, and the bridge reaches its router with
/// `extra` flags.
fn lockstep_report(fleet: &Fleet, extra: &[&str]) -> Value {
    let mut args = vec!["--lockstep", "--dt", "0.001", "--duration", "2", "--json"];
    args.extend_from_slice(extra);
    let report = run_sim(fleet, &args);
    assert_eq!(report["bridge"]["tick_timeouts"], 0, "no lockstep tick may time out: {}", report["bridge"]);
    report
}

fn outcome(r: &Value) -> String {
    format!(
        "steps {} crossings {} intercepted {} missed {}; {:.1} s wall",
        r["steps"],
        r["crossings"],
        r["intercepted"],
        r["missed"],
        r["bridge"]["wall_time"].as_f64().unwrap_or(0.0)
    )
}

#[test]
fn a_mesh_of_three_routers_gives_the_single_router_report_and_survives_one_router_stopped() {
    let _turn = kit::take_turn(&ONE_FLEET);
    let single = {
        let fleet = Fleet::up(Spec::default());
        lockstep_report(&fleet, &[])
    };
    // d1, d4, d7 on the first router (with the coordinator), d2, d5, d8 on the second (with the
    // bridge), d3, d6, d9 on the third; d9 is also given the others' endpoints.
    let mesh = Fleet::up(Spec { routers: 3, failover: vec!["d9".into()], ..Spec::default() });
    let bridge_router = ["-e", "quic/perimeter-router-2:7447"];
    let meshed = lockstep_report(&mesh, &bridge_router);
    let offline = offline_report(&paper(), &["--dt", "0.001", "--duration", "2"]);
    eprintln!(
        "single router: {}\nthree routers: {}\noffline:       {}",
        outcome(&single),
        outcome(&meshed),
        outcome(&offline)
    );
    lockstep::assert_same_outcome("three routers vs one", &meshed, &single);
    lockstep::assert_same_outcome("one router vs offline", &single, &offline);

    // The third router stops: d3 and d6 are lost and alarmed, d9 fails over, the rest keep
    // defending under their leases.
    let mut args = paced("3");
    args.extend_from_slice(&bridge_router);
    let mut sim = mesh.start_sim(&args);
    sim.wait_started(secs(150));
    let before = mesh.status().expect("a status");
    let stopped = SystemTime::now();
    let started = Instant::now();
    mesh.engine("stop", "router-3");
    let (after, took) = mesh.wait_status("d3 and d6 lost, d9 failed over", started, secs(30), |s| {
        defender(s, "d3").is_none() && defender(s, "d6").is_none() && leased(s, "d9")
    });
    let keeping = ["d1", "d2", "d4", "d5", "d7", "d8"];
    eprintln!(
        "router 3 stopped: its single-homed agents out of the roster, d9 leased, after {:.0} ms",
        took.as_secs_f64() * 1e3
    );
    for id in ["d3", "d6", "d9"] {
        mesh.wait_log("coordinator", &["token vanished", &format!("defender={id}")], stopped, secs(10));
    }
    let lost_sides = [1, 2]; // d3's half of side 1, d6's third of side 2
    for side in lost_sides {
        assert!(alarms(&after).iter().any(|a| a["side"] == side), "side {side} is alarmed: {after}");
    }
    // d2 and d5 are offered stretches over part of d3's and d6's, so `after` may show their
    // offers not yet acknowledged: every one of the others holds an acknowledged lease once they
    // have answered.
    let what = format!("{keeping:?} defending under acknowledged leases");
    mesh.wait_status(&what, started, secs(30), |s| keeping.iter().all(|id| leased(s, id)));
    let same = |s: &Value| epochs(s).into_iter().find(|(d, _, _)| d == "d9");
    eprintln!(
        "d9's lease across the failover: {:?} -> {:?} ({})",
        same(&before),
        same(&after),
        if same(&before) == same(&after) { "unchanged" } else { "re-planned" }
    );
    let report = sim.report(secs(240));
    assert_eq!(report["missed_unexpected"], 0, "a miss on a stretch that was not alarmed: {report}");
    for id in ["d3", "d6"] {
        assert!(
            bridge_changed(&report, id, "left"),
            "the bridge stops simulating {id}: {}",
            report["bridge"]
        );
    }
    eprintln!(
        "router 3 stopped: missed {} (expected {}, unexpected 0)",
        report["missed"], report["missed_expected"]
    );
}
