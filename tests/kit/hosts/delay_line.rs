//! A userspace delay line, for kernels built without netem: a host's traffic to and from the
//! router's host is routed through a pair of TUN devices (one in each namespace), and the test
//! process carries every packet from one to the other after the given delay. The kernels'
//! TCP stacks see what netem would give them: every packet, each way, `delay` late.
//!
//! The veth link stays; the delay line only adds two host routes (`/32`) that are more specific
//! than the bridge's subnet, so connections already open move onto it and back off it as the
//! routes come and go. Dropping the [`DelayLine`] removes the routes and stops its threads.

use std::fs::File;
use std::io::{Read, Write};
use std::os::fd::AsRawFd;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::{args, in_netns, ip, Hosts};

/// How often a blocked reader looks at the stop flag, ms.
const READ_POLL_MS: i32 = 50;

/// The delay line of one host; removed on drop.
pub struct DelayLine {
    routes: Vec<Vec<String>>,
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
}

impl Hosts {
    /// Routes `host`'s traffic with the router's host through a delay line of `delay` each way.
    pub fn delay_line(&self, host: &str, delay: Duration) -> DelayLine {
        let (router_ns, host_ns) = (self.router_ns().to_string(), self.ns(host));
        let (router_ip, host_ip) = (self.router_address(), self.address(host));
        let near = in_netns(&router_ns, || open_tun("dl-near"));
        let far = in_netns(&host_ns, || open_tun("dl-far"));
        ip(&["-n", &router_ns, "link", "set", "dl-near", "up"]);
        ip(&["-n", &host_ns, "link", "set", "dl-far", "up"]);
        let routes = vec![
            args(&[
                "-n",
                &host_ns,
                "route",
                "add",
                &format!("{router_ip}/32"),
                "dev",
                "dl-far",
                "src",
                &host_ip,
            ]),
            args(&[
                "-n",
                &router_ns,
                "route",
                "add",
                &format!("{host_ip}/32"),
                "dev",
                "dl-near",
                "src",
                &router_ip,
            ]),
        ];
        for route in &routes {
            ip(&route.iter().map(String::as_str).collect::<Vec<_>>());
        }
        let stop = Arc::new(AtomicBool::new(false));
        let mut threads = Vec::new();
        let clone = |f: &File| f.try_clone().expect("a TUN descriptor can be duplicated");
        threads.extend(carry(clone(&far), clone(&near), delay, stop.clone()));
        threads.extend(carry(near, far, delay, stop.clone()));
        DelayLine { routes, stop, threads }
    }
}

impl Drop for DelayLine {
    fn drop(&mut self) {
        for route in &self.routes {
            let mut del = route.clone();
            del[3] = "del".into(); // `-n NS route add ...` -> `-n NS route del ...`
            let _ = std::process::Command::new("ip").args(&del).status();
        }
        self.stop.store(true, Ordering::SeqCst);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

/// A TUN device `name` (IP packets, no extra header) in the calling thread's namespace, as
/// the descriptor that reads and writes its packets. The device lives as long as the file.
fn open_tun(name: &str) -> File {
    let file = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .open("/dev/net/tun")
        .unwrap_or_else(|e| panic!("cannot open /dev/net/tun for the delay line: {e}"));
    // SAFETY: an all-zero `ifreq` is a valid value (a C struct of integers and arrays).
    let mut req: libc::ifreq = unsafe { std::mem::zeroed() };
    assert!(name.len() < req.ifr_name.len(), "interface name {name} too long");
    for (dst, src) in req.ifr_name.iter_mut().zip(name.bytes()) {
        *dst = src as libc::c_char;
    }
    req.ifr_ifru.ifru_flags = (libc::IFF_TUN | libc::IFF_NO_PI) as libc::c_short;
    // SAFETY: TUNSETIFF reads and writes one `ifreq`, which `req` is, on a descriptor of
    // /dev/net/tun that `file` keeps open.
    let rc = unsafe { libc::ioctl(file.as_raw_fd(), libc::TUNSETIFF, &mut req) };
    assert_eq!(rc, 0, "TUNSETIFF {name}: {}", std::io::Error::last_os_error());
    file
}

/// Two threads that carry packets from `from` to `to`, each `delay` after it was read.
fn carry(mut from: File, mut to: File, delay: Duration, stop: Arc<AtomicBool>) -> [JoinHandle<()>; 2] {
    let (tx, rx) = mpsc::channel::<(Instant, Vec<u8>)>();
    let flag = stop.clone();
    let reader = std::thread::spawn(move || {
        let mut buf = vec![0u8; 65536];
        while !flag.load(Ordering::SeqCst) {
            if !readable(&from) {
                continue;
            }
            match from.read(&mut buf) {
                Ok(n) if tx.send((Instant::now() + delay, buf[..n].to_vec())).is_ok() => {}
                _ => break,
            }
        }
    });
    let writer = std::thread::spawn(move || {
        stay_on_one_cpu();
        for (due, packet) in rx {
            std::thread::sleep(due.saturating_duration_since(Instant::now()));
            if stop.load(Ordering::SeqCst) || to.write(&packet).is_err() {
                break;
            }
        }
    });
    [reader, writer]
}

/// Keeps the calling thread on one CPU. A packet written to a TUN device enters the network
/// stack on the writer's CPU, so a writer that moves between CPUs can have a packet overtake
/// the one before it, and TCP then spends a round trip recovering: the stall netem does not
/// cause.
fn stay_on_one_cpu() {
    let size = std::mem::size_of::<libc::cpu_set_t>();
    // SAFETY: an all-zero `cpu_set_t` is the empty set; both calls read or write one set of
    // `size` bytes, for the calling thread (pid 0).
    unsafe {
        let mut allowed: libc::cpu_set_t = std::mem::zeroed();
        assert_eq!(libc::sched_getaffinity(0, size, &mut allowed), 0, "sched_getaffinity");
        let first = (0..libc::CPU_SETSIZE as usize).find(|&cpu| libc::CPU_ISSET(cpu, &allowed));
        let mut one: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(first.expect("the thread may run on some CPU"), &mut one);
        assert_eq!(libc::sched_setaffinity(0, size, &one), 0, "sched_setaffinity");
    }
}

/// Whether `file` has a packet to read within [`READ_POLL_MS`].
fn readable(file: &File) -> bool {
    let mut fd = libc::pollfd { fd: file.as_raw_fd(), events: libc::POLLIN, revents: 0 };
    // SAFETY: one valid `pollfd` for a descriptor `file` keeps open.
    let n = unsafe { libc::poll(&mut fd, 1, READ_POLL_MS) };
    n > 0 && fd.revents & libc::POLLIN != 0
}
