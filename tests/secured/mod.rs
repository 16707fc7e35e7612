//! Fixtures for the secured deployment of `deploy/`: a development PKI and the router's
//! configuration made by the deployment's own scripts, the role client configurations of
//! `deploy/zenoh/` with each role's credentials, the paper fleet started against a secured
//! router, and in-process Zenoh sessions for the tests' own observers and forgers.
//!
//! Nothing here writes a configuration of its own: every process gets exactly the files a
//! user deploys, with only the endpoint, the CA's path and the credentials given on the
//! command line (`--connect`, `--cfg`), as `docs/deploy.md` says.

#![allow(dead_code)] // each test binary uses a different part of this module

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use serde_json::Value;
use zenoh::Wait;

use crate::common::{
    perimeter_bin, repo_root, scenario, temp_dir, wait_port, wait_udp_port, zenohd_path, Proc, RouterKind,
};

/// The secured transport of `deploy/`: QUIC, which carries the same certificates and login as
/// `tls/`. Zenoh 1.10's `tls/` link reads and writes one `rustls` stream from two tasks at once
/// (eclipse-zenoh/zenoh#2557): under these tests' two-way load it corrupted memory, and a
/// process aborted with an allocation of 140 TB. Its QUIC link keeps the two directions on
/// separate streams.
pub const TRANSPORT: &str = "quic";

/// The secured endpoint `quic/{host}:{port}` (a UDP port).
pub fn secured_endpoint(host: &str, port: u16) -> String {
    format!("{TRANSPORT}/{host}:{port}")
}

/// The router's TLS endpoint on the same port number (TCP), for probes and TCP-only clients.
pub fn tls_endpoint(host: &str, port: u16) -> String {
    format!("tls/{host}:{port}")
}

/// The lockstep run every test compares: short, so that a test stays within seconds.
pub const DT: &str = "0.001";
pub const DURATION: &str = "2";

/// A development CA, router certificate and credentials (`make-dev-certs.sh`), and the
/// router's configuration (`make-router-config.sh`), in a fresh directory.
pub struct Pki {
    pub dir: PathBuf,
}

impl Pki {
    /// Runs both scripts (the router configuration with the scripts' default endpoint);
    /// `cert_args` go to `make-dev-certs.sh` (e.g. `--ip 10.1.0.1`).
    pub fn new(tag: &str, cert_args: &[&str]) -> Pki {
        let dir = temp_dir(tag).join("certs");
        let certs = dir.to_string_lossy().into_owned();
        let mut a = vec!["-o", certs.as_str()];
        a.extend_from_slice(cert_args);
        run_script("deploy/certs/make-dev-certs.sh", &a);
        let config = dir.join("router.json5").to_string_lossy().into_owned();
        run_script("deploy/zenoh/make-router-config.sh", &["--certs", &certs, "-o", &config]);
        Pki { dir }
    }

    pub fn router_config(&self) -> PathBuf {
        self.dir.join("router.json5")
    }

    pub fn ca(&self) -> PathBuf {
        self.dir.join("ca.pem")
    }

    /// The password `make-dev-certs.sh` gave `user`.
    pub fn password(&self, user: &str) -> String {
        let text = std::fs::read_to_string(self.dir.join("credentials.txt")).expect("credentials.txt exists");
        text.lines()
            .find_map(|l| l.strip_prefix(&format!("{user}:")))
            .unwrap_or_else(|| panic!("credentials.txt has no user {user}"))
            .to_string()
    }

    /// The flags that make a `perimeter` command a client of role `role` (the template
    /// `deploy/zenoh/client-{role}.json5`) logged in as `user`.
    pub fn client_args(&self, role: &str, user: &str, endpoint: &str) -> Vec<String> {
        self.client_args_with_password(role, user, &self.password(user), endpoint)
    }

    pub fn client_args_with_password(
        &self,
        role: &str,
        user: &str,
        password: &str,
        endpoint: &str,
    ) -> Vec<String> {
        let mut a = self.anonymous_args(role, endpoint);
        a.extend(["--cfg".into(), usrpwd_override(user, password)]);
        a
    }

    /// The role's flags without any credentials.
    pub fn anonymous_args(&self, role: &str, endpoint: &str) -> Vec<String> {
        vec![
            "-c".into(),
            role_template(role).to_string_lossy().into_owned(),
            "--connect".into(),
            endpoint.into(),
            "--cfg".into(),
            format!("transport/link/tls/root_ca_certificate:{:?}", self.ca().to_string_lossy()),
        ]
    }

    /// An in-process Zenoh session of role `role` logged in as `user`, from the same template.
    pub fn session(&self, role: &str, user: &str, endpoint: &str) -> zenoh::Session {
        let mut config = zenoh::Config::from_file(role_template(role)).expect("the role template loads");
        let ca = format!("{:?}", self.ca().to_string_lossy());
        let (key, value) = usrpwd_override(user, &self.password(user))
            .split_once(':')
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .expect("KEY:VALUE");
        for (k, v) in [
            ("connect/endpoints", format!("[{endpoint:?}]")),
            ("transport/link/tls/root_ca_certificate", ca),
            (key.as_str(), value),
        ] {
            config.insert_json5(k, &v).unwrap_or_else(|e| panic!("{k} = {v}: {e}"));
        }
        zenoh::open(config).wait().unwrap_or_else(|e| panic!("{user} cannot open a session: {e}"))
    }
}

/// `--cfg` value giving both credentials at once (Zenoh refuses a user without a password).
fn usrpwd_override(user: &str, password: &str) -> String {
    format!("transport/auth/usrpwd:{{user:{user:?},password:{password:?}}}")
}

/// `deploy/zenoh/client-{role}.json5`.
pub fn role_template(role: &str) -> PathBuf {
    repo_root().join("deploy/zenoh").join(format!("client-{role}.json5"))
}

/// Runs one of the deployment's scripts from the repository root; panics with its stderr.
pub fn run_script(script: &str, args: &[&str]) -> String {
    let out = Command::new("bash")
        .arg(repo_root().join(script))
        .args(args)
        .current_dir(repo_root())
        .output()
        .unwrap_or_else(|e| panic!("cannot run {script}: {e}"));
    assert!(out.status.success(), "{script} {args:?} failed: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A secured router of `kind` running `pki`'s configuration, listening as the deployed one
/// does on [`secured_endpoint`] and [`tls_endpoint`] at `(host, port)`.
pub fn start_secured_router(kind: RouterKind, pki: &Pki, host: &str, port: u16, wrap: &[String]) -> Proc {
    let config = pki.router_config().to_string_lossy().into_owned();
    let listen = [secured_endpoint(host, port), tls_endpoint(host, port)];
    let (program, mut a) = match kind {
        RouterKind::Zenohd => (zenohd_path(), vec![]),
        RouterKind::Perimeter => (perimeter_bin().to_string(), vec!["router".to_string()]),
    };
    a.extend(["-c".into(), config]);
    a.extend(listen.into_iter().flat_map(|l| ["--listen".to_string(), l]));
    let proc = spawn_wrapped("router", &program, &a, wrap);
    if wrap.is_empty() {
        wait_udp_port(port, Duration::from_secs(20));
        wait_port(port, Duration::from_secs(20));
    }
    proc
}

/// Starts `program args`, behind `wrap` (e.g. `ip netns exec NS`) when it is not empty.
pub fn spawn_wrapped(name: &str, program: &str, args: &[String], wrap: &[String]) -> Proc {
    match wrap.split_first() {
        None => Proc::spawn(name, program, args),
        Some((first, rest)) => {
            let mut a = rest.to_vec();
            a.push(program.to_string());
            a.extend_from_slice(args);
            Proc::spawn(name, first, &a)
        }
    }
}

/// The defenders of a scenario file: `(id, v_D, s)`.
pub fn fleet_of(path: &Path) -> Vec<(String, f64, f64)> {
    let s = coordinator::Scenario::load(path).expect("the test scenario is valid");
    s.defenders.iter().map(|d| (d.id.clone(), d.params.v_d(), d.params.s())).collect()
}

/// `perimeter agent` for one defender, as user `id` of the agent role, with the default age
/// clock: the lockstep bridge's samples put their ages and staleness on the run's clock (on
/// the wall clock, a lockstep world stalled by a link made the agents' data stale and their
/// answers degraded).
pub fn agent_args(pki: &Pki, endpoint: &str, id: &str, v_d: f64, s: f64) -> Vec<String> {
    let mut a: Vec<String> =
        ["agent", "--id", id, "--max-speed", &v_d.to_string(), "--guard", &s.to_string()]
            .iter()
            .map(|s| s.to_string())
            .collect();
    a.extend(pki.client_args("agent", id, endpoint));
    a
}

/// The coordinator and one agent per defender of the paper scenario, logged in with their
/// own credentials.
pub struct SecuredFleet {
    pub coordinator: Proc,
    pub agents: Vec<Proc>,
}

pub fn start_paper_fleet(pki: &Pki, endpoint: &str) -> SecuredFleet {
    let paper = scenario("paper.toml");
    let mut c = vec!["coordinator".to_string(), paper.to_string_lossy().into_owned()];
    c.extend(pki.client_args("coordinator", "coordinator", endpoint));
    let coordinator = Proc::spawn("coordinator", perimeter_bin(), &c);
    let agents = fleet_of(&paper)
        .iter()
        .map(|(id, v, s)| {
            Proc::spawn(&format!("agent-{id}"), perimeter_bin(), &agent_args(pki, endpoint, id, *v, *s))
        })
        .collect();
    SecuredFleet { coordinator, agents }
}

/// `perimeter sim` on the paper scenario in lockstep, as user `sim`; returns its report.
pub fn run_secured_sim(pki: &Pki, endpoint: &str) -> Value {
    let mut a = sim_args();
    a.extend(pki.client_args("sim", "sim", endpoint));
    run_sim(a)
}

/// The sim bridge's flags for the comparison run. The lockstep is paced at 5 ms a tick, so that
/// a forger's messages fall throughout the run's ticks; the comparison is exact at any pace.
pub const COMPARISON_FLAGS: [&str; 7] = ["--lockstep", "--pace", "0.005", "--dt", DT, "--duration", DURATION];

/// The sim bridge's arguments for the comparison run, without network flags.
pub fn sim_args() -> Vec<String> {
    let paper = scenario("paper.toml").to_string_lossy().into_owned();
    let mut a = vec!["sim".to_string(), paper, "--json".to_string()];
    a.extend(COMPARISON_FLAGS.iter().map(|s| s.to_string()));
    a
}

/// Runs the sim bridge to completion and parses its report.
pub fn run_sim(args: Vec<String>) -> Value {
    let mut sim = Proc::spawn("sim", perimeter_bin(), &args);
    let (code, out) = sim.wait_exit(Duration::from_secs(240));
    assert_eq!(code, Some(0), "the sim bridge failed; stderr tail:\n{}", sim.stderr_tail());
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("the sim bridge printed no JSON ({e}): {out}"))
}

/// `perimeter simulate` with the same settings: the reference every distributed run matches.
pub fn offline_report() -> Value {
    crate::common::offline_report(&scenario("paper.toml"), &["--dt", DT, "--duration", DURATION])
}

/// Queries `key` from `session` and decodes every reply as `M`.
pub fn query<M: protocol::Message>(session: &zenoh::Session, key: &str) -> Vec<M> {
    let replies = session.get(key).timeout(Duration::from_secs(2)).wait().expect("the query is sent");
    let mut out = Vec::new();
    while let Ok(reply) = replies.recv() {
        if let Ok(sample) = reply.into_result() {
            if let Ok(msg) = protocol::decode::<M>(&sample.payload().to_bytes()) {
                out.push(msg);
            }
        }
    }
    out
}

/// Polls `probe` every 100 ms until it returns `Some`, up to `timeout`; panics with `what`.
pub fn wait_for<T>(what: &str, timeout: Duration, mut probe: impl FnMut() -> Option<T>) -> T {
    let deadline = Instant::now() + timeout;
    loop {
        if let Some(v) = probe() {
            return v;
        }
        assert!(Instant::now() < deadline, "{what}: not within {timeout:?}");
        std::thread::sleep(Duration::from_millis(100));
    }
}
