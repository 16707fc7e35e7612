//! A fleet in containers, brought up exactly as a user does it: `deploy/compose-up.sh` makes the
//! PKI and the configurations, writes one agent service per defender of the scenario and starts
//! the router(s), the coordinator and the agents; the tests then use the same compose files
//! (`run --rm sim`, `run --rm status`) and inject faults with the engine's own verbs (`kill`,
//! `pause`, `network disconnect`, `restart`, `stop`).
//!
//! The test's own observer is `perimeter status` on the host, logged in as `observer`, through
//! the router's port, which the fleet publishes on 127.0.0.1 only (a free port). Every wait has
//! a deadline; a [`Fleet`] removes its containers, its network and its files on drop, also when
//! the test fails.

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant, SystemTime};

use serde_json::Value;

use crate::docker::{compose_tool, docker, docker_ok, project_name, remove_project, test_image};
use crate::kit::logs::{log_times, tail};
use crate::kit::status::{query_status, try_wait_status};
use crate::kit::{
    args, free_udp_and_tcp_port, ms, poll, repo_root, run_program, secs, Output, Proc, TempDir, Text,
};

/// What to bring up besides the scenario's defenders.
#[derive(Default)]
pub struct Spec {
    /// Routers of the mesh (1 when 0).
    pub routers: usize,
    /// Defenders given every router's endpoint, their own first.
    pub failover: Vec<String>,
    /// Spare agents `ID:MAX_SPEED:GUARD`, provisioned but not started.
    pub spares: Vec<String>,
    /// The scenario (default: [`paper`]).
    pub scenario: Option<PathBuf>,
}

/// A running fleet: one compose project of its own.
pub struct Fleet {
    pub project: String,
    _dir: TempDir,
    pub secrets: PathBuf,
    env_file: PathBuf,
    /// The router's QUIC port on the host's 127.0.0.1.
    pub port: u16,
    /// What compose-up.sh printed.
    pub up_output: String,
}

impl Fleet {
    /// Brings up the fleet of `spec`'s scenario (the paper's by default) through
    /// `deploy/compose-up.sh`, which returns once every defender holds an acknowledged lease.
    pub fn up(spec: Spec) -> Fleet {
        static FLEETS: AtomicUsize = AtomicUsize::new(0);
        let image = test_image();
        let began = Instant::now();
        let project = project_name(FLEETS.fetch_add(1, Ordering::SeqCst));
        let dir = TempDir::new(&project);
        let mut fleet = Fleet {
            secrets: dir.join("secrets"),
            env_file: dir.join("env"),
            port: free_udp_and_tcp_port(),
            project,
            _dir: dir,
            up_output: String::new(),
        };
        let mut args: Vec<String> = vec![
            repo_root().join("deploy/compose-up.sh").to_string_lossy().into_owned(),
            "--scenario".into(),
            spec.scenario.clone().unwrap_or_else(crate::kit::paper).to_string_lossy().into_owned(),
            "--secrets".into(),
            fleet.secrets.to_string_lossy().into_owned(),
            "--project".into(),
            fleet.project.clone(),
            "--image".into(),
            image.to_string(),
            "--bind".into(),
            "127.0.0.1".into(),
            "--port".into(),
            fleet.port.to_string(),
            "--env-file".into(),
            fleet.env_file.to_string_lossy().into_owned(),
            "--timeout".into(),
            "150".into(),
            "--routers".into(),
            spec.routers.max(1).to_string(),
            "--failover".into(),
            spec.failover.join(" "),
        ];
        for spare in &spec.spares {
            args.extend(["--spare".to_string(), spare.clone()]);
        }
        let out = run_program("bash", &args, &[], Duration::from_secs(300));
        assert!(
            out.success(),
            "deploy/compose-up.sh failed:\n{}\n{}\ncoordinator's log:\n{}",
            out.stdout,
            out.stderr,
            tail(&fleet.logs("coordinator"), 40)
        );
        fleet.up_output = out.stdout;
        eprintln!("{}: compose-up.sh took {:.1} s", fleet.project, began.elapsed().as_secs_f64());
        fleet
    }

    /// The seconds compose-up.sh took from `compose up` to every lease acknowledged.
    pub fn startup_seconds(&self) -> f64 {
        let line = self.up_output.lines().find(|l| l.starts_with("every lease acknowledged"));
        let line =
            line.unwrap_or_else(|| panic!("compose-up.sh printed no start-up time:\n{}", self.up_output));
        line.split_whitespace().nth(3).and_then(|s| s.parse().ok()).expect("a number of seconds")
    }

    /// The compose command line of this fleet's project, files and settings, then `args`.
    pub fn compose_args(&self, args: &[&str]) -> (String, Vec<String>) {
        let tool = compose_tool();
        let mut a: Vec<String> = tool[1..].to_vec();
        a.extend([
            "--env-file".into(),
            self.env_file.to_string_lossy().into_owned(),
            "--project-name".into(),
            self.project.clone(),
            "-f".into(),
            repo_root().join("deploy/compose.yaml").to_string_lossy().into_owned(),
            "-f".into(),
            self.secrets.join("compose.fleet.yaml").to_string_lossy().into_owned(),
        ]);
        a.extend(args.iter().map(|s| s.to_string()));
        (tool[0].clone(), a)
    }

    /// Runs `compose ARGS` to completion within `timeout`.
    pub fn compose(&self, args: &[&str], timeout: Duration) -> Output {
        let (program, a) = self.compose_args(args);
        run_program(&program, &a, &[], timeout)
    }

    /// The id of `service`'s container (not a one-off `run` container), running or not.
    pub fn container(&self, service: &str) -> String {
        let id = docker_ok(&[
            "ps",
            "-aq",
            "--filter",
            &format!("label=com.docker.compose.project={}", self.project),
            "--filter",
            &format!("label=com.docker.compose.service={service}"),
            "--filter",
            "label=com.docker.compose.oneoff=False",
        ]);
        assert!(!id.is_empty() && !id.contains('\n'), "one container of service {service}, got {id:?}");
        id
    }

    /// The project's network (compose's default one).
    pub fn network(&self) -> String {
        docker_ok(&[
            "network",
            "ls",
            "-q",
            "--filter",
            &format!("label=com.docker.compose.project={}", self.project),
        ])
    }

    /// `docker ACTION` on `service`'s container (kill, pause, unpause, restart, stop, start).
    pub fn engine(&self, action: &str, service: &str) {
        let id = self.container(service);
        docker_ok(&[action, &id]);
    }

    /// What the engine says of `service`'s container: its state and how often it restarted (a
    /// failure's context).
    pub fn engine_state(&self, service: &str) -> String {
        let id = self.container(service);
        let out =
            docker(&["inspect", "--format", "{{json .State}} restarts={{.RestartCount}}", &id], secs(30));
        out.stdout.trim().to_string()
    }

    /// Everything `service`'s container wrote (its logs go to stderr), "" when there is none.
    pub fn logs(&self, service: &str) -> String {
        let filter = format!("label=com.docker.compose.service={service}");
        let project = format!("label=com.docker.compose.project={}", self.project);
        let out = docker(&["ps", "-aq", "--filter", &project, "--filter", &filter], secs(30));
        let Some(id) = out.stdout.split_whitespace().next().map(str::to_string) else {
            return String::new();
        };
        // The container's stdout, then its stderr, each line by line.
        let out = docker(&["logs", &id], secs(60));
        out.stdout + "\n" + &out.stderr
    }

    /// Waits until `service`'s log has a line stamped at or after `after` that has every one of
    /// `needles` (a `key=value` needle as a whole field, others anywhere); returns that line's
    /// time.
    pub fn wait_log(
        &self,
        service: &str,
        needles: &[&str],
        after: SystemTime,
        timeout: Duration,
    ) -> SystemTime {
        poll(&format!("a line of {service}'s log with {needles:?}"), timeout, ms(100), || {
            let logs = self.logs(service);
            let found = log_times(&logs, needles).into_iter().find(|t| *t >= after);
            found.ok_or_else(|| Text(tail(&logs, 30)))
        })
    }

    /// `perimeter status --json` as the observer, from the host through the published port;
    /// `None` while no coordinator answers.
    pub fn status(&self) -> Option<Value> {
        let ca = format!("transport/link/tls/root_ca_certificate:{:?}", self.secrets.join("ca.pem"));
        let client = self.secrets.join("zenoh/client-observer.json5");
        let endpoint = format!("quic/127.0.0.1:{}", self.port);
        let flags = args(&["-c", &client.to_string_lossy(), "-e", &endpoint, "--cfg", &ca]);
        query_status(&flags, &[], "1", secs(30))
    }

    /// Polls the status until `done` holds, for at most `timeout` from `since`; the status and the
    /// time since `since`.
    pub fn wait_status(
        &self,
        what: &str,
        since: Instant,
        timeout: Duration,
        done: impl Fn(&Value) -> bool,
    ) -> (Value, Duration) {
        let left = timeout.saturating_sub(since.elapsed());
        let status = try_wait_status(what, left, ms(50), || self.status(), done).unwrap_or_else(|t| {
            panic!(
                "{t}\ncoordinator's container: {}\ncoordinator's log:\n{}",
                self.engine_state("coordinator"),
                tail(&self.logs("coordinator"), 40)
            )
        });
        (status, since.elapsed())
    }

    /// Starts `compose run --rm -T sim ARGS` (the sim bridge in a container of its own).
    pub fn start_sim(&self, args: &[&str]) -> Sim {
        let mut a = vec!["run", "--rm", "-T", "sim"];
        a.extend_from_slice(args);
        let (program, a) = self.compose_args(&a);
        Sim(Proc::spawn("sim", &program, &a))
    }
}

impl Drop for Fleet {
    fn drop(&mut self) {
        let began = Instant::now();
        remove_project(&self.project);
        eprintln!("{}: removed in {:.1} s", self.project, began.elapsed().as_secs_f64());
    }
}

/// The sim bridge of a `compose run`, in the background; killed on drop (its container goes
/// with the fleet).
pub struct Sim(Proc);

impl Sim {
    pub fn stderr(&self) -> String {
        self.0.stderr_text()
    }

    /// Waits until the bridge has learned the leases and starts integrating.
    pub fn wait_started(&mut self, timeout: Duration) {
        let began = Instant::now();
        let sim = &mut self.0;
        poll("the sim bridge to start its run", timeout, ms(50), || {
            let stderr = sim.stderr_text();
            if stderr.contains("starting the run") {
                return Ok(());
            }
            assert!(sim.is_running(), "the sim bridge ended before its run:\n{}", tail(&stderr, 30));
            Err(Text(tail(&stderr, 30)))
        });
        eprintln!("sim bridge: run started {:.1} s after `compose run`", began.elapsed().as_secs_f64());
    }

    pub fn is_running(&mut self) -> bool {
        self.0.is_running()
    }

    /// Waits for the run's end and returns its report.
    pub fn report(mut self, timeout: Duration) -> Value {
        let (code, out) = self.0.wait_exit(timeout);
        assert_eq!(code, Some(0), "the sim bridge failed (exit {code:?}):\n{}", tail(&self.stderr(), 40));
        let report: Value = serde_json::from_str(&out)
            .unwrap_or_else(|e| panic!("the sim bridge printed no JSON report ({e}): {out}"));
        let b = &report["bridge"];
        eprintln!(
            "sim bridge: {} steps in {:.1} s of wall time, {} tick timeouts",
            report["steps"],
            b["wall_time"].as_f64().unwrap_or(f64::NAN),
            b["tick_timeouts"]
        );
        report
    }
}

/// The agents' liveliness lease, from the deployed client template: how long the router waits
/// before it declares a silent agent gone.
pub fn agent_lease() -> Duration {
    let path = repo_root().join("deploy/zenoh/client-agent.json5");
    let text = std::fs::read_to_string(&path).expect("client-agent.json5");
    let config: Value = json5::from_str(&text).expect("client-agent.json5 is JSON5");
    Duration::from_millis(config["transport"]["link"]["tx"]["lease"].as_u64().expect("the agent's lease, ms"))
}

/// The arguments of a paced lockstep run of `duration` simulated seconds: every tick still
/// waits for every live defender's command (deterministic), and the run keeps to the wall clock
/// at most (one 1 ms tick per `pace`), so that faults land at chosen moments.
/// The pace (at most 500 ticks a second) makes a run of N s last at least 2N s of wall time.
pub fn paced(duration: &str) -> Vec<&str> {
    vec!["--lockstep", "--pace", "0.002", "--dt", "0.001", "--duration", duration, "--json"]
}

/// The integration step of [`paced`] runs, s.
pub const PACED_DT: f64 = 0.001;
