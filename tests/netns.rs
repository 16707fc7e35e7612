//! Several hosts, each with its own address: network namespaces joined by veth links to a
//! bridge, made by the test itself with iproute2 (it needs root, which CI has). The secured
//! router runs in one namespace, the coordinator in another, defender d1 alone in a third and
//! the other eight agents in a fourth; every process is the real binary with the deployment's
//! configuration files, connecting over TLS to the router's 10.x address.
//!
//! Cutting d1's link must be noticed within its liveliness lease and handled as a lost
//! defender (the coordinator re-plans without it, so its stretch is reported uncovered);
//! bringing the link back must bring d1 back with a lease. Where namespaces cannot be made,
//! the test fails and says why: it never passes without having run.

mod common;
mod secured;

use std::process::Command;
use std::time::{Duration, Instant};

use common::{perimeter_bin, scenario, Proc, RouterKind};
use secured::*;
use serde_json::Value;

/// The agents' liveliness lease, ms: how long the router waits before it declares a silent
/// agent gone.
const AGENT_LEASE_MS: u64 = 1000;

/// Runs `ip ARGS`; panics with iproute2's own message.
fn ip(args: &[&str]) {
    let out =
        Command::new("ip").args(args).output().unwrap_or_else(|e| panic!("cannot run ip (iproute2): {e}"));
    assert!(out.status.success(), "ip {}: {}", args.join(" "), String::from_utf8_lossy(&out.stderr).trim());
}

/// The namespaces of one test run, deleted (with their links) on drop.
struct Hosts {
    names: Vec<String>,
    subnet: String,
}

impl Hosts {
    /// The router's namespace with a bridge at `{subnet}.1`, and one namespace per other host,
    /// each linked to the bridge by a veth pair and addressed `{subnet}.{10 + k}`.
    fn new(hosts: &[&str]) -> Hosts {
        let tag = std::process::id() % 100_000;
        let subnet = format!("10.{}.{}", 200 + tag % 50, tag % 250);
        let router = format!("pt{tag}router");
        let probe = Command::new("ip").args(["netns", "add", &router]).output();
        match probe {
            Ok(out) if out.status.success() => {}
            Ok(out) => panic!(
                "cannot create a network namespace (this test needs root and iproute2): ip netns add: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            ),
            Err(e) => panic!("cannot run ip (iproute2), which this test needs: {e}"),
        }
        let mut me = Hosts { names: vec![router.clone()], subnet: subnet.clone() };
        ip(&["-n", &router, "link", "set", "lo", "up"]);
        ip(&["-n", &router, "link", "add", "br0", "type", "bridge"]);
        ip(&["-n", &router, "addr", "add", &format!("{subnet}.1/24"), "dev", "br0"]);
        ip(&["-n", &router, "link", "set", "br0", "up"]);
        for (k, host) in hosts.iter().enumerate() {
            let ns = format!("pt{tag}{host}");
            ip(&["netns", "add", &ns]);
            me.names.push(ns.clone());
            let (eth, port) = ("eth0".to_string(), format!("to-{host}"));
            ip(&["link", "add", &eth, "netns", &ns, "type", "veth", "peer", "name", &port, "netns", &router]);
            ip(&["-n", &router, "link", "set", &port, "master", "br0"]);
            ip(&["-n", &router, "link", "set", &port, "up"]);
            ip(&["-n", &ns, "addr", "add", &format!("{subnet}.{}/24", 10 + k), "dev", &eth]);
            ip(&["-n", &ns, "link", "set", "lo", "up"]);
            ip(&["-n", &ns, "link", "set", &eth, "up"]);
        }
        me
    }

    fn router_ns(&self) -> &str {
        &self.names[0]
    }

    /// The namespace of `host`.
    fn ns(&self, host: &str) -> String {
        let ns = self.names.iter().find(|n| n.ends_with(host)).unwrap_or_else(|| panic!("no host {host}"));
        ns.clone()
    }

    fn router_address(&self) -> String {
        format!("{}.1", self.subnet)
    }

    /// `ip netns exec NS`, to start a process inside a host.
    fn exec_in(&self, ns: &str) -> Vec<String> {
        ["ip", "netns", "exec", ns].iter().map(|s| s.to_string()).collect()
    }

    /// Takes `host`'s link down or up.
    fn link(&self, host: &str, up: bool) {
        ip(&["-n", &self.ns(host), "link", "set", "eth0", if up { "up" } else { "down" }]);
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        for ns in self.names.iter().rev() {
            let _ = Command::new("ip").args(["netns", "del", ns]).status();
        }
    }
}

/// `perimeter status --json` as the observer, from the router's host; `None` while it fails.
fn status(hosts: &Hosts, pki: &Pki, endpoint: &str) -> Option<Value> {
    let mut a = vec!["status".to_string(), "--json".into(), "--timeout".into(), "1".into()];
    a.extend(pki.client_args("observer", "observer", endpoint));
    let mut p = spawn_wrapped("status", perimeter_bin(), &a, &hosts.exec_in(hosts.router_ns()));
    let (code, out) = p.wait_exit(Duration::from_secs(30));
    if code != Some(0) {
        return None;
    }
    serde_json::from_str(&out).ok()
}

fn defender<'a>(status: &'a Value, id: &str) -> Option<&'a Value> {
    status["defenders"].as_array()?.iter().find(|d| d["defender"] == id)
}

fn leased(status: &Value, id: &str) -> bool {
    defender(status, id)
        .is_some_and(|d| d["alive"] == true && d["acknowledged"] == true && !d["lease"].is_null())
}

/// Polls the status until `done` holds; returns it with the time since `since`.
fn wait_status(
    what: &str,
    hosts: &Hosts,
    pki: &Pki,
    endpoint: &str,
    since: Instant,
    timeout: Duration,
    done: impl Fn(&Value) -> bool,
) -> (Value, Duration) {
    let mut last = None;
    while since.elapsed() < timeout {
        if let Some(s) = status(hosts, pki, endpoint) {
            if done(&s) {
                return (s, since.elapsed());
            }
            last = Some(s);
        }
    }
    panic!("{what}: not within {timeout:?}; last status: {last:?}");
}

#[test]
fn a_cut_link_is_a_lost_defender_and_a_restored_link_brings_it_back() {
    let hosts = Hosts::new(&["coord", "h1", "h2"]);
    let router_ip = hosts.router_address();
    let pki = Pki::new("netns", &["--ip", &router_ip], "tls/0.0.0.0:7447");
    let endpoint = format!("tls/{router_ip}:7447");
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
    let mut c = vec!["coordinator".to_string(), paper.to_string_lossy().into_owned()];
    c.extend(pki.client_args("coordinator", "coordinator", &endpoint));
    let _coordinator = spawn_wrapped("coordinator", perimeter_bin(), &c, &hosts.exec_in(&hosts.ns("coord")));
    let fleet = fleet_of(&paper);
    let _agents: Vec<Proc> = fleet
        .iter()
        .map(|(id, v, s)| {
            let host = if id == "d1" { "h1" } else { "h2" };
            let mut a = agent_args(&pki, &endpoint, id, *v, *s);
            a.extend(["--cfg".to_string(), lease.clone()]);
            spawn_wrapped(&format!("agent-{id}"), perimeter_bin(), &a, &hosts.exec_in(&hosts.ns(host)))
        })
        .collect();
    let start = Instant::now();
    let (before, ready) =
        wait_status("every defender leased", &hosts, &pki, &endpoint, start, Duration::from_secs(90), |s| {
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
    let cut = Instant::now();
    hosts.link("h1", false);
    let (after, lost) = wait_status("d1 lost", &hosts, &pki, &endpoint, cut, Duration::from_secs(30), |s| {
        defender(s, "d1").is_none()
    });
    eprintln!(
        "d1's cut link: out of the roster {:.2} s after the cut (lease {AGENT_LEASE_MS} ms)",
        lost.as_secs_f64()
    );
    let lease_s = AGENT_LEASE_MS as f64 / 1000.0;
    // The lease, one keep-alive period of slack, and one status round trip (about 1 s here).
    assert!(
        lost.as_secs_f64() < lease_s * 1.25 + 2.5,
        "d1's loss took {lost:?} with a {AGENT_LEASE_MS} ms lease"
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
        wait_status("d1 back with a lease", &hosts, &pki, &endpoint, restore, Duration::from_secs(60), |s| {
            leased(s, "d1")
        });
    eprintln!("d1's restored link: leased again {:.2} s after the link came back", rejoined.as_secs_f64());
    assert!(back["uncovered"].as_array().is_some_and(|u| u.is_empty()), "d1 covers side 0 again: {back}");
}
