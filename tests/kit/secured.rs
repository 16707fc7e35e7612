//! The secured deployment of `deploy/`: a development PKI and the router's configuration made
//! by the deployment's own scripts, the role client configurations of `deploy/zenoh/` with each
//! role's credentials, the paper fleet started against a secured router, and in-process Zenoh
//! sessions for the tests' own observers and forgers.
//!
//! Nothing here writes a configuration of its own: every process gets exactly the files a
//! user deploys, with only the endpoint, the CA's path and the credentials given on the
//! command line (`--connect`, `--cfg`), as `docs/deploy.md` says.

use std::path::PathBuf;
use std::time::Duration;

use serde_json::Value;
use zenoh::Wait;

use super::{
    args, here, offline_report, repo_root, run, run_program, scenario, wait_port, wait_udp_port, Crew,
    Member, Proc, RouterKind, TempDir,
};

/// The secured transport of `deploy/`: QUIC, which carries the same certificates and login as
/// `tls/`. Zenoh 1.10's `tls/` link is unsound under two-way load (it reads and writes one
/// `rustls` stream from two tasks at once, eclipse-zenoh/zenoh#2557; docs/deploy.md); its QUIC
/// link keeps the two directions on separate streams.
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
    _tmp: TempDir,
}

impl Pki {
    /// Runs both scripts (the router configuration with the scripts' default endpoint);
    /// `cert_args` go to `make-dev-certs.sh` (e.g. `--ip 10.1.0.1`).
    pub fn new(tag: &str, cert_args: &[&str]) -> Pki {
        let tmp = TempDir::new(tag);
        let dir = tmp.join("certs");
        let certs = dir.to_string_lossy().into_owned();
        let mut a = vec!["-o", certs.as_str()];
        a.extend_from_slice(cert_args);
        run_script("deploy/certs/make-dev-certs.sh", &a);
        let config = dir.join("router.json5").to_string_lossy().into_owned();
        run_script("deploy/zenoh/make-router-config.sh", &["--certs", &certs, "-o", &config]);
        Pki { dir, _tmp: tmp }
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

/// Runs one of the deployment's scripts (a path from the repository root) within two minutes;
/// its stdout. Panics with its stderr when it fails.
pub fn run_script(script: &str, script_args: &[&str]) -> String {
    let mut a = vec![repo_root().join(script).to_string_lossy().into_owned()];
    a.extend(args(script_args));
    let out = run_program("bash", &a, &[], Duration::from_secs(120));
    assert!(out.success(), "{script} {script_args:?} failed: {}", out.stderr);
    out.stdout
}

/// A secured router of `kind` running `pki`'s configuration, listening as the deployed one
/// does on [`secured_endpoint`] and [`tls_endpoint`] at `(host, port)`.
pub fn start_secured_router(kind: RouterKind, pki: &Pki, host: &str, port: u16, wrap: &[String]) -> Proc {
    let config = pki.router_config().to_string_lossy().into_owned();
    let listen = [secured_endpoint(host, port), tls_endpoint(host, port)];
    let mut a = vec!["-c".to_string(), config];
    a.extend(listen.into_iter().flat_map(|l| ["--listen".to_string(), l]));
    let proc = kind.spawn(&a, wrap);
    if wrap.is_empty() {
        wait_udp_port(port, Duration::from_secs(20));
        wait_port(port, Duration::from_secs(20));
    }
    proc
}

/// The coordinator and one agent per defender of the paper scenario, each logged in with its
/// own credentials (the agents with the default age clock: the lockstep bridge's samples put
/// their ages and staleness on the run's clock; on the wall clock, a lockstep world stalled by
/// a link made the agents' data stale and their answers degraded).
pub fn start_paper_fleet(pki: &Pki, endpoint: &str) -> Crew {
    let net = |m: Member| pki.client_args(m.role(), m.user(), endpoint);
    Crew::start(&scenario("paper.toml"), net, here, &[])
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
    run(&args, Duration::from_secs(240)).json("the sim bridge")
}

/// `perimeter simulate` with the same settings: the reference every distributed run matches.
pub fn offline_reference() -> Value {
    offline_report(&scenario("paper.toml"), &["--dt", DT, "--duration", DURATION])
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
