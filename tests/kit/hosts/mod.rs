//! Several hosts on one machine, each with its own address: Linux network namespaces made by
//! the test itself with iproute2 (root needed, which CI has). The router's host holds a
//! bridge; every other host is linked to it by a veth pair, which a test can cut
//! ([`Hosts::link`]) or delay with `tc netem` ([`Hosts::netem_delay`]); where the kernel has no
//! netem, [`delay_line`] delays a host's traffic in userspace instead.
//!
//! Everything a test makes here is named after the test process's id and deleted on drop (also
//! when the test panics): namespaces, links, qdiscs, forwarded ports. A test that cannot make
//! what it needs fails and says why: it never passes without having run.

pub mod delay_line;

use std::fs::File;
use std::io;
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::os::fd::AsRawFd;
use std::process::Command;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use serde_json::Value;

use super::status::{query_status, wait_status};
use super::{args, bin, Proc};

/// Runs `ip ARGS`; panics with iproute2's own message.
pub fn ip(args: &[&str]) {
    let out =
        Command::new("ip").args(args).output().unwrap_or_else(|e| panic!("cannot run ip (iproute2): {e}"));
    assert!(out.status.success(), "ip {}: {}", args.join(" "), String::from_utf8_lossy(&out.stderr).trim());
}

/// Runs `tc ARGS`; its stderr when it fails.
fn tc(args: &[&str]) -> Result<(), String> {
    let out = Command::new("tc")
        .args(args)
        .output()
        .map_err(|e| format!("cannot run tc (package iproute2): {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!("tc {}: {}", args.join(" "), String::from_utf8_lossy(&out.stderr).trim()))
    }
}

/// The namespaces of one test run, deleted (with their links) on drop.
pub struct Hosts {
    /// `(host, namespace)`, the router's host first.
    names: Vec<(String, String)>,
    subnet: String,
}

impl Hosts {
    /// The router's namespace with a bridge at `{subnet}.1`, and one namespace per other host,
    /// each linked to the bridge by a veth pair (`eth0` in the host, `to-{host}` on the bridge)
    /// and addressed `{subnet}.{10 + k}`.
    pub fn new(hosts: &[&str]) -> Hosts {
        // Unique per process and per `Hosts` of the process. The subnet need not be: every
        // address lives inside this run's own namespaces.
        static RUNS: AtomicUsize = AtomicUsize::new(0);
        let pid = std::process::id() % 100_000;
        let tag = format!("{pid}n{}", RUNS.fetch_add(1, Ordering::SeqCst));
        let subnet = format!("10.{}.{}", 200 + pid % 50, pid % 250);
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
        let mut me = Hosts { names: vec![("router".into(), router.clone())], subnet: subnet.clone() };
        ip(&["-n", &router, "link", "set", "lo", "up"]);
        ip(&["-n", &router, "link", "add", "br0", "type", "bridge"]);
        ip(&["-n", &router, "addr", "add", &format!("{subnet}.1/24"), "dev", "br0"]);
        ip(&["-n", &router, "link", "set", "br0", "up"]);
        for (k, host) in hosts.iter().enumerate() {
            let ns = format!("pt{tag}{host}");
            ip(&["netns", "add", &ns]);
            me.names.push((host.to_string(), ns.clone()));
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

    pub fn router_ns(&self) -> &str {
        &self.names[0].1
    }

    /// The namespace of `host`.
    pub fn ns(&self, host: &str) -> String {
        let found = self.names.iter().find(|(h, _)| h == host);
        found.map(|(_, ns)| ns.clone()).unwrap_or_else(|| panic!("no host {host}"))
    }

    pub fn router_address(&self) -> String {
        format!("{}.1", self.subnet)
    }

    /// The address of `host` (not the router's).
    pub fn address(&self, host: &str) -> String {
        let k = self.names.iter().skip(1).position(|(h, _)| h == host);
        format!("{}.{}", self.subnet, 10 + k.unwrap_or_else(|| panic!("no host {host}")))
    }

    /// `ip netns exec NS`, to start a process inside a host.
    pub fn exec_in(&self, ns: &str) -> Vec<String> {
        args(&["ip", "netns", "exec", ns])
    }

    /// Starts `perimeter ARGS` inside namespace `ns` (`ip netns exec` execs it, so the
    /// [`Proc`] is the `perimeter` process itself).
    pub fn spawn(&self, ns: &str, name: &str, args: &[String]) -> Proc {
        Proc::spawn_wrapped(name, bin(), args, &self.exec_in(ns))
    }

    /// Takes `host`'s link down or up.
    pub fn link(&self, host: &str, up: bool) {
        ip(&["-n", &self.ns(host), "link", "set", "eth0", if up { "up" } else { "down" }]);
    }

    /// Both ends of `host`'s veth pair: `(namespace, device)`.
    fn link_ends(&self, host: &str) -> [(String, String); 2] {
        [(self.ns(host), "eth0".into()), (self.router_ns().to_string(), format!("to-{host}"))]
    }

    /// Delays every packet on `host`'s link by `delay` in each direction: a `netem` qdisc on
    /// both ends of its veth pair (replacing any qdisc there). Panics, saying why, where the
    /// kernel has no netem.
    pub fn netem_delay(&self, host: &str, delay: Duration) {
        let us = format!("{}us", delay.as_micros());
        for (ns, dev) in self.link_ends(host) {
            // The limit (packets queued in the delay) is far above what a few ms of the fleet's
            // traffic holds, so that netem delays and never drops.
            let args = [
                "-n", &ns, "qdisc", "replace", "dev", &dev, "root", "netem", "delay", &us, "limit", "100000",
            ];
            tc(&args).unwrap_or_else(|e| panic!("{}", netem_missing(&e)));
        }
    }

    /// Takes the delay off `host`'s link (back to the default qdisc).
    pub fn netem_clear(&self, host: &str) {
        for (ns, dev) in self.link_ends(host) {
            tc(&["-n", &ns, "qdisc", "del", "dev", &dev, "root"]).unwrap_or_else(|e| panic!("{e}"));
        }
    }

    /// Fails the test at once, saying why, when netem cannot be put on `host`'s link.
    pub fn require_netem(&self, host: &str) {
        self.netem_delay(host, Duration::ZERO);
        self.netem_clear(host);
    }

    /// `perimeter status --json` with the client flags `net`, run inside `ns`; `None` while it
    /// fails (no coordinator has answered yet).
    pub fn status_in(&self, ns: &str, net: &[String]) -> Option<Value> {
        query_status(net, &self.exec_in(ns), "1", Duration::from_secs(30))
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        for (_, ns) in self.names.iter().rev() {
            let _ = Command::new("ip").args(["netns", "del", ns]).status();
        }
    }
}

/// Why a `tc ... netem` failed, in words that say what the machine lacks.
fn netem_missing(tc_error: &str) -> String {
    format!(
        "tc netem is not available here, and this test needs it (the kernel must have the netem \
         qdisc: CONFIG_NET_SCH_NETEM, module sch_netem): {tc_error}"
    )
}

/// Asks `fetch` for the status (a query inside a namespace, which itself takes about a second)
/// until `done` holds, for at most `timeout` from `since`; the status with the time since `since`.
pub fn wait_status_since(
    what: &str,
    since: Instant,
    timeout: Duration,
    fetch: impl FnMut() -> Option<Value>,
    done: impl Fn(&Value) -> bool,
) -> (Value, Duration) {
    let status = wait_status(what, timeout.saturating_sub(since.elapsed()), Duration::ZERO, fetch, done);
    (status, since.elapsed())
}

/// Moves the calling thread into namespace `ns`: sockets and devices it creates from then on
/// are that namespace's (the rest of the process stays where it was).
fn enter_netns(ns: &str) {
    let file = File::open(format!("/run/netns/{ns}")).unwrap_or_else(|e| panic!("namespace {ns}: {e}"));
    // SAFETY: `file` is an open namespace file for the duration of the call; setns(2) with
    // CLONE_NEWNET changes only the calling thread's network namespace.
    let rc = unsafe { libc::setns(file.as_raw_fd(), libc::CLONE_NEWNET) };
    assert_eq!(rc, 0, "setns into {ns}: {}", io::Error::last_os_error());
}

/// Runs `f` on a thread of its own inside namespace `ns` and returns its result.
pub fn in_netns<T: Send + 'static>(ns: &str, f: impl FnOnce() -> T + Send + 'static) -> T {
    let ns = ns.to_string();
    std::thread::spawn(move || {
        enter_netns(&ns);
        f()
    })
    .join()
    .unwrap_or_else(|_| panic!("the thread inside the namespace panicked"))
}

/// A port on the test's own `127.0.0.1` forwarded to `target` inside a namespace: how the
/// test's in-process Zenoh session reaches a router that runs in a namespace, without
/// touching the machine's own network. Stops accepting on drop.
pub struct Forward {
    pub port: u16,
    stop: Arc<AtomicBool>,
}

impl Forward {
    pub fn new(ns: &str, target: SocketAddr) -> Forward {
        let listener = TcpListener::bind("127.0.0.1:0").expect("can bind an ephemeral port");
        let port = listener.local_addr().expect("bound socket has an address").port();
        let stop = Arc::new(AtomicBool::new(false));
        let (ns, flag) = (ns.to_string(), stop.clone());
        std::thread::spawn(move || {
            // The listener was bound before: it stays on the test's loopback; every connection
            // to the target is made from inside the namespace.
            enter_netns(&ns);
            for inbound in listener.incoming() {
                if flag.load(Ordering::SeqCst) {
                    break;
                }
                let (Ok(inbound), Ok(outbound)) = (inbound, TcpStream::connect(target)) else { continue };
                splice(inbound, outbound);
            }
        });
        Forward { port, stop }
    }

    pub fn endpoint(&self) -> String {
        format!("tcp/127.0.0.1:{}", self.port)
    }
}

impl Drop for Forward {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        let _ = TcpStream::connect(("127.0.0.1", self.port)); // wakes the accept loop
    }
}

/// Copies bytes both ways between `a` and `b` until either side closes.
fn splice(a: TcpStream, b: TcpStream) {
    for (from, to) in [(&a, &b), (&b, &a)] {
        let (Ok(mut from), Ok(mut to)) = (from.try_clone(), to.try_clone()) else { return };
        let _ = from.set_nodelay(true);
        std::thread::spawn(move || {
            let _ = io::copy(&mut from, &mut to);
            let _ = to.shutdown(Shutdown::Both);
            let _ = from.shutdown(Shutdown::Both);
        });
    }
}
