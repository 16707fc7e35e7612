//! Shared fixtures for the multi-process tests: free ports, routers (`zenohd` or
//! `perimeter router`), child processes that are always killed, and waits that always time out.
//!
//! Every child is killed when its [`Proc`] is dropped, also when a test fails (drop runs on
//! unwind). Every wait has a deadline. Multicast scouting is off everywhere, so tests running
//! in parallel never see each other.

#![allow(dead_code)] // each test binary uses a different part of this module

use std::io::{BufRead, BufReader, Read};
use std::net::{TcpListener, TcpStream, UdpSocket};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

/// The workspace binary under test.
pub fn perimeter_bin() -> &'static str {
    env!("CARGO_BIN_EXE_perimeter")
}

/// The repository root (for `scenarios/`).
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A scenario of the repository's `scenarios/` directory.
pub fn scenario(name: &str) -> PathBuf {
    repo_root().join("scenarios").join(name)
}

/// A fresh, empty directory for one test.
pub fn temp_dir(tag: &str) -> PathBuf {
    let unique = format!(
        "perimeter-{tag}-{}-{}",
        std::process::id(),
        Instant::now().elapsed().as_nanos() ^ rand_seed()
    );
    let dir = std::env::temp_dir().join(unique);
    std::fs::create_dir_all(&dir).expect("temp dir is creatable");
    dir
}

fn rand_seed() -> u128 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos()).unwrap_or(0)
}

/// A TCP port on 127.0.0.1 that was free a moment ago.
pub fn free_port() -> u16 {
    let listener = TcpListener::bind("127.0.0.1:0").expect("can bind an ephemeral port");
    listener.local_addr().expect("bound socket has an address").port()
}

/// A port number that was free a moment ago on 127.0.0.1 for both UDP and TCP (a QUIC and a
/// TLS endpoint on the same number, as the secured router listens).
pub fn free_udp_and_tcp_port() -> u16 {
    loop {
        let udp = UdpSocket::bind("127.0.0.1:0").expect("can bind an ephemeral UDP port");
        let port = udp.local_addr().expect("bound socket has an address").port();
        if TcpListener::bind(("127.0.0.1", port)).is_ok() {
            return port;
        }
    }
}

/// A child process, killed (SIGKILL) and reaped on drop. Its stdout lines arrive on a channel;
/// its stderr is kept in a file for failure messages.
pub struct Proc {
    pub name: String,
    child: Child,
    lines: Receiver<String>,
    stderr_path: PathBuf,
    pub seen: Vec<String>,
}

impl Proc {
    /// Starts `program args`, with `RUST_LOG` as given (or `info`).
    pub fn spawn(name: &str, program: &str, args: &[String]) -> Proc {
        Self::spawn_env(name, program, args, &[])
    }

    pub fn spawn_env(name: &str, program: &str, args: &[String], env: &[(&str, &str)]) -> Proc {
        let stderr_path = temp_dir("stderr").join(format!("{name}.log"));
        let stderr = std::fs::File::create(&stderr_path).expect("stderr file is creatable");
        let mut cmd = Command::new(program);
        cmd.args(args).stdin(Stdio::null()).stdout(Stdio::piped()).stderr(stderr);
        if std::env::var_os("RUST_LOG").is_none() {
            cmd.env("RUST_LOG", "info");
        }
        for (k, v) in env {
            cmd.env(k, v);
        }
        // The kernel kills the child if the test process dies without dropping it (an abort,
        // a SIGKILL): a fleet left running would load the machine for every later test.
        // SAFETY: prctl(PR_SET_PDEATHSIG) is async-signal-safe and touches no memory of the
        // parent. Every Proc is spawned by the test's own thread, which outlives it.
        unsafe {
            cmd.pre_exec(|| {
                if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                Ok(())
            });
        }
        let mut child = cmd.spawn().unwrap_or_else(|e| panic!("cannot start {program}: {e}"));
        let stdout = child.stdout.take().expect("stdout is piped");
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Proc { name: name.to_string(), child, lines, stderr_path, seen: Vec::new() }
    }

    /// Whether the process is still running.
    pub fn is_running(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Waits for a stdout line matching `pred`, up to `timeout`.
    pub fn wait_line(&mut self, timeout: Duration, pred: impl Fn(&str) -> bool) -> String {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(line) => {
                    self.seen.push(line.clone());
                    if pred(&line) {
                        return line;
                    }
                }
                Err(RecvTimeoutError::Timeout) => {
                    panic!(
                        "{}: no matching line within {timeout:?}; stderr tail:\n{}",
                        self.name,
                        self.stderr_tail()
                    )
                }
                Err(RecvTimeoutError::Disconnected) => {
                    panic!(
                        "{}: exited before a matching line; stderr tail:\n{}",
                        self.name,
                        self.stderr_tail()
                    )
                }
            }
        }
    }

    /// Waits for the process to exit, up to `timeout`, and returns (status code, all stdout).
    pub fn wait_exit(&mut self, timeout: Duration) -> (Option<i32>, String) {
        let deadline = Instant::now() + timeout;
        loop {
            match self.child.try_wait().expect("try_wait works") {
                Some(status) => {
                    let rest: Vec<String> = self.lines.iter().collect();
                    self.seen.extend(rest);
                    return (status.code(), self.seen.join("\n"));
                }
                None if Instant::now() >= deadline => {
                    panic!(
                        "{}: still running after {timeout:?}; stderr tail:\n{}",
                        self.name,
                        self.stderr_tail()
                    )
                }
                None => std::thread::sleep(Duration::from_millis(10)),
            }
        }
    }

    /// Sends a signal (by number) to the process.
    pub fn signal(&self, signal: &str) {
        let status = Command::new("kill")
            .args([format!("-{signal}"), self.child.id().to_string()])
            .status()
            .expect("kill runs");
        assert!(status.success(), "kill -{signal} {} failed", self.child.id());
    }

    /// Everything the process wrote on stderr so far.
    pub fn stderr_text(&self) -> String {
        std::fs::read_to_string(&self.stderr_path).unwrap_or_default()
    }

    pub fn stderr_tail(&self) -> String {
        let mut text = String::new();
        if let Ok(mut f) = std::fs::File::open(&self.stderr_path) {
            let _ = f.read_to_string(&mut text);
        }
        let lines: Vec<&str> = text.lines().collect();
        lines[lines.len().saturating_sub(30)..].join("\n")
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Which router a test runs against.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RouterKind {
    /// The stock `zenohd` 1.10.2 (installed by `.ci/run`).
    Zenohd,
    /// `perimeter router`.
    Perimeter,
}

/// A running router and the endpoint clients connect to.
pub struct Router {
    pub proc: Proc,
    pub endpoint: String,
    pub port: u16,
}

/// Where `zenohd` is: `$ZENOHD`, then `PATH`, then `~/.cargo/bin`. A test that needs it fails
/// with this message when it is missing; it never passes silently.
pub fn zenohd_path() -> String {
    if let Ok(p) = std::env::var("ZENOHD") {
        return p;
    }
    let candidates = std::env::var("PATH")
        .unwrap_or_default()
        .split(':')
        .map(|d| Path::new(d).join("zenohd"))
        .chain(std::env::var("HOME").ok().map(|h| Path::new(&h).join(".cargo/bin/zenohd")))
        .collect::<Vec<_>>();
    candidates.into_iter().find(|p| p.is_file()).map(|p| p.to_string_lossy().into_owned()).expect(
        "zenohd 1.10.2 is not installed: run `cargo install zenohd --version 1.10.2 --locked` (.ci/run does)",
    )
}

/// Starts a router on a free port with multicast scouting off and waits until it accepts
/// connections.
pub fn start_router(kind: RouterKind, extra: &[String]) -> Router {
    start_router_on(kind, free_port(), extra)
}

pub fn start_router_on(kind: RouterKind, port: u16, extra: &[String]) -> Router {
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let mut args = vec!["--listen".to_string(), endpoint.clone(), "--no-multicast-scouting".to_string()];
    args.extend_from_slice(extra);
    let proc = match kind {
        RouterKind::Zenohd => Proc::spawn("zenohd", &zenohd_path(), &args),
        RouterKind::Perimeter => {
            let mut full = vec!["router".to_string()];
            full.extend(args);
            Proc::spawn("router", perimeter_bin(), &full)
        }
    };
    wait_port(port, Duration::from_secs(20));
    Router { proc, endpoint, port }
}

/// Waits until something accepts TCP connections on `127.0.0.1:port`.
pub fn wait_port(port: u16, timeout: Duration) {
    let deadline = Instant::now() + timeout;
    while TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(Instant::now() < deadline, "nothing listens on port {port} after {timeout:?}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Waits until a UDP socket of this network namespace is bound to `port` (a QUIC listener:
/// there is no connection to probe it with), from the kernel's socket tables.
pub fn wait_udp_port(port: u16, timeout: Duration) {
    let deadline = Instant::now() + timeout;
    while !udp_port_bound(port) {
        assert!(Instant::now() < deadline, "nothing is bound to UDP port {port} after {timeout:?}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Whether `/proc/net/udp` or `/proc/net/udp6` lists a socket with local port `port`.
fn udp_port_bound(port: u16) -> bool {
    let suffix = format!(":{port:04X}");
    ["/proc/net/udp", "/proc/net/udp6"].iter().any(|table| {
        std::fs::read_to_string(table).is_ok_and(|text| {
            text.lines()
                .skip(1)
                .any(|l| l.split_whitespace().nth(1).is_some_and(|local| local.ends_with(&suffix)))
        })
    })
}

/// `--connect ENDPOINT --no-multicast-scouting`, the flags every client in a test gets.
pub fn client_flags(endpoint: &str) -> Vec<String> {
    vec!["--connect".into(), endpoint.into(), "--no-multicast-scouting".into()]
}

/// Converts string slices to owned arguments.
pub fn args(items: &[&str]) -> Vec<String> {
    items.iter().map(|s| s.to_string()).collect()
}

/// A router, a coordinator and one agent process per defender of a scenario.
pub struct Fleet {
    pub router: Router,
    pub coordinator: Proc,
    pub agents: Vec<Proc>,
}

/// The defenders of a scenario file: `(id, v_D, s)`.
pub fn defenders_of(scenario: &Path) -> Vec<(String, f64, f64)> {
    let s = coordinator::Scenario::load(scenario).expect("the test scenario is valid");
    s.defenders.iter().map(|d| (d.id.clone(), d.params.v_d(), d.params.s())).collect()
}

/// The arguments of `perimeter agent` for one defender.
pub fn agent_args(endpoint: &str, id: &str, v_d: f64, s: f64, extra: &[String]) -> Vec<String> {
    let mut a = args(&["agent", "--id", id, "--max-speed", &v_d.to_string(), "--guard", &s.to_string()]);
    a.extend(client_flags(endpoint));
    a.extend_from_slice(extra);
    a
}

/// Starts a router of `kind`, the coordinator for `scenario` and every defender's agent.
pub fn start_fleet(kind: RouterKind, scenario: &Path, agent_extra: &[String]) -> Fleet {
    let router = start_router(kind, &[]);
    let mut c = args(&["coordinator", &scenario.to_string_lossy()]);
    c.extend(client_flags(&router.endpoint));
    let coordinator = Proc::spawn("coordinator", perimeter_bin(), &c);
    let agents = defenders_of(scenario)
        .iter()
        .map(|(id, v, s)| {
            Proc::spawn(
                &format!("agent-{id}"),
                perimeter_bin(),
                &agent_args(&router.endpoint, id, *v, *s, agent_extra),
            )
        })
        .collect();
    Fleet { router, coordinator, agents }
}

/// Runs `perimeter` with `args` to completion (up to `timeout`): (exit code, stdout, stderr).
pub fn run(args_: &[String], timeout: Duration) -> (Option<i32>, String, String) {
    let mut p = Proc::spawn("run", perimeter_bin(), args_);
    let (code, out) = p.wait_exit(timeout);
    (code, out, p.stderr_tail())
}

/// `perimeter status --json` against `endpoint`, parsed; `None` while no coordinator answers.
pub fn status(endpoint: &str) -> Option<serde_json::Value> {
    let mut a = args(&["status", "--json", "--timeout", "2"]);
    a.extend(client_flags(endpoint));
    let (code, out, _) = run(&a, Duration::from_secs(20));
    if code != Some(0) {
        return None;
    }
    serde_json::from_str(&out).ok()
}

/// Waits until the coordinator reports `n` defenders alive, each holding an acknowledged lease.
pub fn wait_all_leased(endpoint: &str, n: usize, timeout: Duration) -> serde_json::Value {
    let deadline = Instant::now() + timeout;
    let mut last = None;
    while Instant::now() < deadline {
        if let Some(s) = status(endpoint) {
            let defenders = s["defenders"].as_array().cloned().unwrap_or_default();
            let ready =
                defenders.iter().filter(|d| d["acknowledged"] == true && !d["lease"].is_null()).count();
            if defenders.len() == n && ready == n {
                return s;
            }
            last = Some(s);
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    panic!("not all {n} defenders leased after {timeout:?}; last status: {last:?}");
}

/// `perimeter simulate SCENARIO FLAGS --json`, parsed.
pub fn offline_report(scenario: &Path, flags: &[&str]) -> serde_json::Value {
    let mut a = args(&["simulate", &scenario.to_string_lossy(), "--json"]);
    a.extend(args(flags));
    let (code, out, err) = run(&a, Duration::from_secs(120));
    assert_eq!(code, Some(0), "offline simulate failed: {err}");
    serde_json::from_str(&out).expect("simulate prints JSON")
}
