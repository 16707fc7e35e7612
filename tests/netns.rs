//! Several hosts, each with its own address: network namespaces joined by veth links to a
//! bridge, made by the test itself with iproute2 (it needs root, which CI has). The secured
//! router runs in one namespace, the coordinator in another, defender d1 alone in a third and
//! the other eight agents in a fourth; every process is the real binary with the deployment's
//! configuration files, connecting over QUIC to the router's 10.x address.
//!
//! Cutting d1's link must be noticed within its liveliness lease and handled as a lost
//! defender (the coordinator re-plans without it, so its stretch is reported uncovered);
//! bringing the link back must bring d1 back with a lease. Where namespaces cannot be made,
//! the test fails and says why: it never passes without having run.

mod kit;

use std::time::{Duration, Instant, SystemTime};

use kit::hosts::{wait_status_since, Hosts};
use kit::logs::{logged_at, ms_between};
use kit::secured::*;
use kit::{args, defender, defenders_of, leased, scenario, Crew, Member, RouterKind};
use serde_json::Value;

/// The agents' liveliness lease, ms: how long the router waits before it declares a silent
/// agent gone.
const AGENT_LEASE_MS: u64 = 1000;

/// `perimeter status --json` as the observer, from the router's host; `None` while it fails.
fn status(hosts: &Hosts, pki: &Pki, endpoint: &str) -> Option<Value> {
    hosts.status_in(hosts.router_ns(), &pki.client_args("observer", "observer", endpoint))
}

#[test]
fn a_cut_link_is_a_lost_defender_and_a_restored_link_brings_it_back() {
    let hosts = Hosts::new(&["coord", "h1", "h2"]);
    let router_ip = hosts.router_address();
    let pki = Pki::new("netns", &["--ip", &router_ip]);
    let endpoint = secured_endpoint(&router_ip, 7447);
    let lease = format!("transport/link/tx/lease:{AGENT_LEASE_MS}");

    let mut router = start_secured_router(
        RouterKind::Perimeter,
        &pki,
        &router_ip,
        7447,
        &hosts.exec_in(hosts.router_ns()),
    );
    router.wait_line(Duration::from_secs(30), |l| l.contains("up, listening"));
    let paper = scenario("paper.toml");
    let host = |m: Member| {
        let name = match m {
            Member::Coordinator => "coord",
            Member::Agent("d1") => "h1",
            Member::Agent(_) => "h2",
        };
        hosts.exec_in(&hosts.ns(name))
    };
    let net = |m: Member| pki.client_args(m.role(), m.user(), &endpoint);
    let crew = Crew::start(&paper, net, host, &args(&["--cfg", &lease]));
    let fleet = defenders_of(&paper);
    let fetch = || status(&hosts, &pki, &endpoint);
    let start = Instant::now();
    let (before, ready) =
        wait_status_since("every defender leased", start, Duration::from_secs(90), fetch, |s| {
            fleet.iter().all(|(id, _, _)| leased(s, id))
        });
    eprintln!(
        "all {} defenders leased across the hosts {:.2} s after start",
        fleet.len(),
        ready.as_secs_f64()
    );
    assert!(
        before["uncovered"].as_array().is_some_and(|u| u.is_empty()),
        "the full fleet covers everything: {before}"
    );

    // Cut d1's host off: the router stops hearing it and, after d1's lease, drops its token.
    let (cut, cut_at) = (Instant::now(), SystemTime::now());
    hosts.link("h1", false);
    let (after, lost) =
        wait_status_since("d1 lost", cut, Duration::from_secs(30), fetch, |s| defender(s, "d1").is_none());
    eprintln!(
        "d1's cut link: out of the roster {:.2} s after the cut (lease {AGENT_LEASE_MS} ms)",
        lost.as_secs_f64()
    );
    // Timed by the coordinator's log: the status probes above take about a second each, and the
    // one that first sees d1 gone may have started just before it went.
    let line = crew.coordinator.wait_log(&["left the roster", "defender=d1"], Duration::from_secs(5));
    let left = logged_at(&line).unwrap_or_else(|| panic!("a timestamped line: {line}"));
    let left_ms = ms_between(cut_at, left);
    // The lease, one keep-alive period of slack, and 1.5 s (the bound this test had on the status's
    // time, less the one status round trip it allowed for).
    assert!(
        left_ms < AGENT_LEASE_MS as f64 * 1.25 + 1500.0,
        "d1 left the roster {left_ms:.0} ms after the cut, with a {AGENT_LEASE_MS} ms lease"
    );
    let epoch = |s: &Value| (s["term"].as_u64().unwrap_or(0), s["seq"].as_u64().unwrap_or(0));
    assert!(epoch(&after) > epoch(&before), "the coordinator re-planned: {after}");
    let side_0_uncovered = ["uncovered", "alarms"]
        .iter()
        .any(|k| after[*k].as_array().is_some_and(|l| l.iter().any(|s| s["side"] == 0)));
    assert!(side_0_uncovered, "d1's side 0 is reported uncovered once d1 is lost: {after}");
    assert!(fleet.iter().filter(|(id, _, _)| id != "d1").all(|(id, _, _)| leased(&after, id)), "{after}");

    // Bring the link back: d1's client reconnects by itself and the coordinator leases it again.
    let restore = Instant::now();
    hosts.link("h1", true);
    let (back, rejoined) =
        wait_status_since("d1 back with a lease", restore, Duration::from_secs(60), fetch, |s| {
            leased(s, "d1")
        });
    eprintln!("d1's restored link: leased again {:.2} s after the link came back", rejoined.as_secs_f64());
    assert!(back["uncovered"].as_array().is_some_and(|u| u.is_empty()), "d1 covers side 0 again: {back}");
}
