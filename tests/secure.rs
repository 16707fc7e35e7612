//! The secured deployment of `deploy/`, with real processes: a router (the stock `zenohd`
//! and `perimeter router`) running the configuration `make-router-config.sh` writes (QUIC and
//! TLS, username/password login, access control with default deny and one role per kind of
//! process), and every client started with its role's template of `deploy/zenoh/`.
//!
//! Shown here: the paper scenario runs to the same report as without security; nobody gets
//! in without the right credentials; and an authenticated agent that forges a lease, an
//! intruder sample or another defender's command changes nothing. Zenoh answers `Ok` to a put
//! the router then drops, so every forgery is judged at the receivers: the target agent's
//! state, an observer that hears every key of the site, and the sim bridge's report.

mod kit;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use kit::lockstep::{self, assert_same_outcome};
use kit::secured::*;
use kit::{args, free_udp_and_tcp_port, ms, poll, run, scenario, Crew, Proc, RouterKind};
use protocol::messages::{AgentState, Announce, Command, IntruderSample, Lease, StatusReport};
use protocol::{encode, keys, DefenderId, IntruderId, Site};
use zenoh::Wait;

fn secured_report(kind: RouterKind) -> serde_json::Value {
    let port = free_udp_and_tcp_port();
    let pki = Pki::new("secure-run", &[]);
    let _router = start_secured_router(kind, &pki, "127.0.0.1", port, &[]);
    let endpoint = secured_endpoint("127.0.0.1", port);
    let _fleet = start_paper_fleet(&pki, &endpoint);
    let report = run_secured_sim(&pki, &endpoint);
    assert_observer_reaches_forget(&pki, &endpoint);
    report
}

/// The observer may ask the coordinator's forget queryable (the router's rules let the query
/// through and the answer back): asked to forget d1, which is in the roster, the coordinator
/// answers that it is not departed (without the rules, no coordinator would answer).
fn assert_observer_reaches_forget(pki: &Pki, endpoint: &str) {
    let mut a = args(&["forget", "d1", "--timeout", "2"]);
    a.extend(pki.client_args("observer", "observer", endpoint));
    let out = run(&a, Duration::from_secs(60));
    assert_eq!(out.code, Some(1), "{}", out.stderr_tail());
    let last = out.stderr.lines().last().unwrap_or_default();
    assert!(
        last.starts_with("error: d1 is not departed"),
        "the coordinator answers the observer: {}",
        out.stderr_tail()
    );
}

/// The same run over a plain `zenohd` without any security, for comparison.
fn unsecured_report() -> serde_json::Value {
    lockstep::distributed_report(RouterKind::Zenohd, &scenario("paper.toml"), &COMPARISON_FLAGS)
}

#[test]
fn secured_zenohd_runs_the_paper_scenario_to_the_unsecured_report() {
    let secured = secured_report(RouterKind::Zenohd);
    assert!(secured["crossings"].as_u64().unwrap_or(0) > 0, "the paper run crosses the perimeter: {secured}");
    assert_eq!(secured["bridge"]["tick_timeouts"], 0, "no lockstep tick may time out: {secured}");
    let offline = offline_reference();
    assert_same_outcome("unsecured vs offline", &unsecured_report(), &offline);
    assert_same_outcome("secured vs offline", &secured, &offline);
}

#[test]
fn secured_perimeter_router_runs_the_paper_scenario_to_the_same_report() {
    let secured = secured_report(RouterKind::Perimeter);
    assert_eq!(secured["bridge"]["tick_timeouts"], 0, "no lockstep tick may time out: {secured}");
    assert_same_outcome("secured vs offline", &secured, &offline_reference());
}

/// `perimeter status` with the given flags: (exit code, stderr).
fn status_with(flags: Vec<String>) -> (Option<i32>, String) {
    let mut a = args(&["status", "--timeout", "1"]);
    a.extend(flags);
    let out = run(&a, Duration::from_secs(60));
    (out.code, out.stderr_tail())
}

/// `perimeter status` was refused its session: exit 1, its last line the error that says so
/// (the lines before it are the process's log, at the `info` level every test process runs at).
fn assert_cannot_connect(what: &str, (code, stderr): (Option<i32>, String)) {
    assert_eq!(code, Some(1), "{what}: expected exit 1; stderr:\n{stderr}");
    let last = stderr.lines().last().unwrap_or_default();
    assert!(last.starts_with("error: cannot open a Zenoh session"), "{what}: not a clear refusal: {stderr}");
}

#[test]
fn no_or_wrong_credentials_cannot_connect() {
    let port = free_udp_and_tcp_port();
    let pki = Pki::new("secure-login", &[]);
    let _router = start_secured_router(RouterKind::Zenohd, &pki, "127.0.0.1", port, &[]);
    let endpoint = secured_endpoint("127.0.0.1", port);

    assert_cannot_connect("no credentials", status_with(pki.anonymous_args("observer", &endpoint)));
    let wrong = pki.client_args_with_password("observer", "observer", "not-the-password", &endpoint);
    assert_cannot_connect("a wrong password", status_with(wrong));
    let other = pki.client_args_with_password("observer", "observer", &pki.password("d1"), &endpoint);
    assert_cannot_connect("another user's password", status_with(other));
    let unknown = pki.client_args_with_password("observer", "intruder", "whatever", &endpoint);
    assert_cannot_connect("an unknown user", status_with(unknown));
    let mut plain = pki.client_args("observer", "observer", &endpoint);
    plain[3] = format!("tcp/127.0.0.1:{port}");
    assert_cannot_connect("plain TCP to the secured port", status_with(plain));
    let elsewhere = Pki::new("secure-other-ca", &[]);
    let mut foreign = pki.client_args("observer", "observer", &endpoint);
    foreign[5] = format!("transport/link/tls/root_ca_certificate:{:?}", elsewhere.ca().to_string_lossy());
    assert_cannot_connect("a client that trusts another CA", status_with(foreign));

    // The right credentials get in: the only complaint is that no coordinator runs, both with
    // the template plus flags (over QUIC, and over the router's TLS endpoint) and with the
    // per-user file make-client-configs.sh writes.
    for through in [endpoint.clone(), tls_endpoint("127.0.0.1", port)] {
        let (code, stderr) = status_with(pki.client_args("observer", "observer", &through));
        assert_eq!(code, Some(1), "{through}: {stderr}");
        assert!(
            stderr.contains("no coordinator answered"),
            "the observer should get in over {through}: {stderr}"
        );
    }
    let files = pki.dir.join("clients");
    let (certs, out, connect) = (pki.dir.to_string_lossy(), files.to_string_lossy(), endpoint.as_str());
    run_script(
        "deploy/zenoh/make-client-configs.sh",
        &["--certs", &certs, "--out", &out, "--connect", connect, "--path-prefix", &certs],
    );
    let (code, stderr) = status_with(args(&["-c", &files.join("client-observer.json5").to_string_lossy()]));
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("no coordinator answered"),
        "the generated observer file should get in: {stderr}"
    );
}

/// Every payload an observer of the whole site hears, with its key.
type Heard = Arc<Mutex<Vec<(String, Vec<u8>)>>>;

fn hear_everything(session: &zenoh::Session, site: &Site) -> (Heard, zenoh::pubsub::Subscriber<()>) {
    let heard: Heard = Arc::default();
    let sink = heard.clone();
    let subscriber = session
        .declare_subscriber(keys::everything(site))
        .callback(move |s| {
            if let Ok(mut h) = sink.lock() {
                h.push((s.key_expr().to_string(), s.payload().to_bytes().into_owned()));
            }
        })
        .wait()
        .expect("the observer may subscribe to the whole site");
    (heard, subscriber)
}

fn heard_contains(heard: &Heard, key: &str, payload: &[u8]) -> bool {
    heard.lock().map(|h| h.iter().any(|(k, p)| k == key && p == payload)).unwrap_or(false)
}

fn lease_of(observer: &zenoh::Session, site: &Site, id: &DefenderId) -> Option<Lease> {
    let states = query::<AgentState>(observer, &keys::agent_state(site, id));
    states.into_iter().find(|s| &s.defender == id).and_then(|s| s.lease)
}

/// `id`'s lease once the coordinator has planned the whole fleet: all nine defenders alive with
/// acknowledged leases, nothing pending, and `id` holding the lease the status names. (A lease
/// held while the others were still joining is replaced by the whole fleet's plan, which would
/// read as a forgery's effect.)
fn settled_lease(d: &Deployment, id: &DefenderId) -> Lease {
    poll(&format!("the whole fleet leased, and {id}'s lease"), Duration::from_secs(60), ms(100), || {
        let status = query::<StatusReport>(&d.observer, &keys::status(&d.site))
            .into_iter()
            .max_by_key(|s| (s.term, s.seq));
        let planned = status.as_ref().and_then(|s| {
            let settled = s.defenders.len() == 9
                && s.pending.is_empty()
                && s.defenders.iter().all(|x| x.alive && x.acknowledged && x.lease.is_some());
            let epoch = s.defenders.iter().find(|x| &x.defender == id)?.lease.as_ref()?.epoch;
            settled.then_some(epoch)
        });
        match (planned, lease_of(&d.observer, &d.site, id)) {
            (Some(epoch), Some(lease)) if lease.epoch == epoch => Ok(lease),
            (_, lease) => Err(Box::new((status, lease))),
        }
    })
}

/// A mark no real command carries (its sample age, in seconds), to recognise the forgeries.
const FORGED_AGE: f64 = 1234.5;

/// What agent d9 forges against d1: a revocation of d1's lease with a later epoch, an
/// intruder sample far from the real one, a command of d1, and d1's departure.
struct Forgeries {
    lease: Lease,
    intruder: IntruderSample,
    command: Command,
    leave: Announce,
}

fn forgeries(held: &Lease, d1: &DefenderId) -> Forgeries {
    let mut lease = held.clone();
    lease.epoch.term += 1000;
    lease.grant = None;
    Forgeries {
        lease,
        intruder: IntruderSample {
            tick: 0,
            time: 0.0,
            position: [40.0, -40.0],
            velocity: None,
            stamp_ns: 1,
            lockstep: false,
            intruder: IntruderId::first(),
        },
        command: Command {
            defender: d1.clone(),
            tick: 0,
            pose_tick: 0,
            u: 8.5,
            h_l: 0.0,
            h_r: 0.0,
            epoch: Some(held.epoch),
            degraded: false,
            sample_age: FORGED_AGE,
            sample_time: 0.0,
            sample_stamp_ns: 1,
            tolerance: None,
            alarms: Vec::new(),
        },
        leave: Announce {
            defender: d1.clone(),
            max_speed: 8.5,
            guard: 0.5,
            leaving: true,
            max_accel: None,
            position_error: 0.0,
        },
    }
}

fn is_forged_command(payload: &[u8]) -> bool {
    protocol::decode::<Command>(payload).is_ok_and(|c| c.sample_age == FORGED_AGE)
}

/// Puts the forgeries again and again, with d1's command for every tick ahead of the bridge
/// on `command_key`, until `stop`; gives the session back.
fn keep_forging(
    forger: zenoh::Session,
    site: Site,
    f: Forgeries,
    command_key: String,
    stop: Arc<AtomicBool>,
) -> JoinHandle<zenoh::Session> {
    std::thread::spawn(move || {
        let (lease, intruder) = (encode(&f.lease), encode(&f.intruder));
        let mut n = 0u64;
        while !stop.load(Ordering::Relaxed) {
            let command =
                Command { tick: n % 2000, u: if n % 2 == 0 { 8.5 } else { -8.5 }, ..f.command.clone() };
            let _ = forger.put(&command_key, encode(&command)).wait();
            let _ = forger.put(keys::intruder(&site), intruder.clone()).wait();
            let _ = forger.put(keys::lease(&site, &f.lease.defender), lease.clone()).wait();
            n += 1;
            // About 200 rounds a second: forgeries arrive throughout the run (about one per
            // tick of the paced lockstep) without starving the fleet of the two cores.
            std::thread::sleep(Duration::from_micros(5000));
        }
        forger
    })
}

struct Deployment {
    pki: Pki,
    endpoint: String,
    site: Site,
    observer: zenoh::Session,
    heard: Heard,
    _everything: zenoh::pubsub::Subscriber<()>,
    _fleet: Crew,
    _router: Proc,
}

/// A secured zenohd, an observer that hears the whole site, and the paper fleet.
fn deployment(tag: &str) -> Deployment {
    let port = free_udp_and_tcp_port();
    let pki = Pki::new(tag, &[]);
    let router = start_secured_router(RouterKind::Zenohd, &pki, "127.0.0.1", port, &[]);
    let endpoint = secured_endpoint("127.0.0.1", port);
    let site = Site::new("default").expect("valid site");
    let observer = pki.session("observer", "observer", &endpoint);
    let (heard, everything) = hear_everything(&observer, &site);
    let fleet = start_paper_fleet(&pki, &endpoint);
    Deployment {
        pki,
        endpoint,
        site,
        observer,
        heard,
        _everything: everything,
        _fleet: fleet,
        _router: router,
    }
}

/// d9 puts its own, legitimate announcement (unchanged parameters: no effect on the plan) and
/// waits until the observer hears it: whatever d9 put before it on the same link has been
/// delivered by then, or dropped.
fn flush(d: &Deployment, forger: &zenoh::Session) {
    let d9 = DefenderId::new("d9").expect("valid id");
    let sentinel = encode(&Announce {
        defender: d9.clone(),
        max_speed: 5.5,
        guard: 0.5,
        leaving: false,
        max_accel: None,
        position_error: 0.0,
    });
    forger.put(keys::agent_announce(&d.site, &d9), sentinel.clone()).wait().expect("put");
    poll("the observer to hear d9's own announcement", Duration::from_secs(20), ms(100), || {
        heard_contains(&d.heard, &keys::agent_announce(&d.site, &d9), &sentinel)
            .then_some(())
            .ok_or("not yet")
    });
}

#[test]
fn an_authenticated_agent_cannot_forge_a_lease_an_intruder_sample_or_another_defenders_command() {
    let d = deployment("secure-forge");
    let d1 = DefenderId::new("d1").expect("valid id");
    let held = settled_lease(&d, &d1);

    // Agent d9, logged in with its own valid credentials, forges against d1.
    let forger = d.pki.session("agent", "d9", &d.endpoint);
    let f = forgeries(&held, &d1);
    let attempts = [
        (keys::lease(&d.site, &d1), encode(&f.lease)),
        (keys::intruder(&d.site), encode(&f.intruder)),
        (keys::agent_command(&d.site, &d1), encode(&f.command)),
        (keys::agent_announce(&d.site, &d1), encode(&f.leave)),
    ];
    for (key, payload) in &attempts {
        forger.put(key, payload.clone()).wait().expect("zenoh accepts the put (the router drops it)");
    }
    flush(&d, &forger);
    for (key, payload) in &attempts {
        assert!(!heard_contains(&d.heard, key, payload), "the router delivered a forgery on {key}");
    }
    assert_eq!(lease_of(&d.observer, &d.site, &d1), Some(held.clone()), "d1's lease changed");

    // During the whole run d9 keeps forging; the report must still be the offline one.
    let stop = Arc::new(AtomicBool::new(false));
    let command_key = keys::agent_command(&d.site, &d1);
    let spammer = keep_forging(forger, d.site.clone(), forgeries(&held, &d1), command_key, stop.clone());
    let report = run_secured_sim(&d.pki, &d.endpoint);
    stop.store(true, Ordering::Relaxed);
    let forger = spammer.join().expect("the forging thread ends");
    flush(&d, &forger);
    assert_same_outcome("the run with forgeries vs offline", &report, &offline_reference());
    assert_eq!(lease_of(&d.observer, &d.site, &d1), Some(held.clone()), "d1's lease changed during the run");
    let delivered =
        d.heard.lock().expect("no panic holds the lock").iter().filter(|(_, p)| is_forged_command(p)).count();
    assert_eq!(delivered, 0, "the router delivered forged commands");

    // Control: the same revocation put with the coordinator's identity does reach d1, so the
    // observations above would have seen a forgery that got through.
    let coordinator = d.pki.session("coordinator", "coordinator", &d.endpoint);
    coordinator.put(keys::lease(&d.site, &d1), encode(&f.lease)).wait().expect("put");
    poll("d1 to take the coordinator's revocation", Duration::from_secs(20), ms(100), || {
        let epoch = lease_of(&d.observer, &d.site, &d1).map(|l| l.epoch);
        if epoch == Some(f.lease.epoch) {
            Ok(())
        } else {
            Err(epoch)
        }
    });
}

/// Serves `state` on `key` from `session` until the session closes.
fn serve_state(session: &zenoh::Session, key: String, state: AgentState) -> JoinHandle<()> {
    let queryable = session.declare_queryable(key.clone()).wait().expect("an agent may serve its own state");
    std::thread::spawn(move || {
        while let Ok(query) = queryable.recv() {
            let _ = query.reply(key.clone(), encode(&state)).wait();
        }
    })
}

#[test]
fn an_agent_cannot_speak_for_another_defender_on_its_own_keys() {
    let d = deployment("secure-spoof");
    let (d1, d9) = (DefenderId::new("d1").expect("valid id"), DefenderId::new("d9").expect("valid id"));
    let held = settled_lease(&d, &d1);
    let f = forgeries(&held, &d1);
    // d9 may publish on its own keys, but what it puts there speaks for d1: d1 leaves, and
    // d1's state (served on d9's queryable) says that d1 holds the revoked lease.
    let forger = d.pki.session("agent", "d9", &d.endpoint);
    forger.put(keys::agent_announce(&d.site, &d9), encode(&f.leave)).wait().expect("put");
    let real = query::<AgentState>(&d.observer, &keys::agent_state(&d.site, &d1)).pop().expect("d1 answers");
    let fake = AgentState { lease: Some(f.lease.clone()), ..real };
    let _fake_state = serve_state(&forger, keys::agent_state(&d.site, &d9), fake);
    // Then d9 announces a new guard of its own: once the coordinator's lease for d9 carries
    // it, the coordinator has handled the spoofed departure before it.
    let own = Announce {
        defender: d9.clone(),
        max_speed: 5.5,
        guard: 0.6,
        leaving: false,
        max_accel: None,
        position_error: 0.0,
    };
    forger.put(keys::agent_announce(&d.site, &d9), encode(&own)).wait().expect("put");
    poll("the coordinator to handle d9's new guard", Duration::from_secs(20), ms(100), || {
        let leases = query::<Lease>(&d.observer, &keys::leases(&d.site));
        let granted =
            leases.iter().any(|l| l.defender == d9 && l.grant.as_ref().is_some_and(|g| g.guard == 0.6));
        if granted {
            Ok(())
        } else {
            Err(leases)
        }
    });
    let status = query::<protocol::messages::StatusReport>(&d.observer, &keys::status(&d.site));
    let roster: Vec<String> =
        status.iter().flat_map(|s| s.defenders.iter().map(|x| x.defender.to_string())).collect();
    assert!(roster.contains(&"d1".to_string()), "d9 made d1 leave the roster: {roster:?}");
    assert_eq!(lease_of(&d.observer, &d.site, &d1), Some(held.clone()), "d1's lease changed");

    // d9 back to its real guard, then a run during which d9 sends d1's commands on its own key.
    let back = Announce { guard: 0.5, ..own };
    forger.put(keys::agent_announce(&d.site, &d9), encode(&back)).wait().expect("put");
    // The bridge starts from the leases the agents hold: wait until d9 holds one with its real
    // guard again, or the run could start from the 0.6 one and differ from the offline run.
    poll("d9 to hold a lease with its real guard", Duration::from_secs(20), ms(100), || {
        let lease = lease_of(&d.observer, &d.site, &d9);
        let real = lease.as_ref().and_then(|l| l.grant.as_ref()).is_some_and(|g| g.guard == back.guard);
        if real {
            Ok(())
        } else {
            Err(Box::new(lease))
        }
    });
    let stop = Arc::new(AtomicBool::new(false));
    let spammer = keep_forging(forger, d.site.clone(), f, keys::agent_command(&d.site, &d9), stop.clone());
    let report = run_secured_sim(&d.pki, &d.endpoint);
    stop.store(true, Ordering::Relaxed);
    drop(spammer.join().expect("the forging thread ends"));
    assert_same_outcome("the run with forgeries vs offline", &report, &offline_reference());
}
