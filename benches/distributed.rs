//! The distributed loop against raw Zenoh with the same shape, in the same run, through the
//! same `perimeter router`:
//!
//! - **baseline**: one publisher sends one message the size of a `World` (the intruder sample
//!   and nine poses, what the bridge sends each tick), nine echo processes (raw Zenoh, no
//!   project code: this bench binary started again with `PERIMETER_BENCH_ECHO`) each answer
//!   with a command-sized message, one collector waits for the nine; the same payload sizes,
//!   QoS and client configuration as the project's loop; then the same round peer to peer,
//!   every echo connected straight to the collector, without the router; then the routed
//!   round again, paced at each real-time period (one round a period, on the bridge's kind of
//!   timer), since processes that idle between rounds wake more slowly than busy ones;
//! - **lockstep**: the real fleet (coordinator, nine `perimeter agent` processes) and
//!   `perimeter sim --lockstep`, ticks per second from the bridge's own wall time;
//! - **real time**: the same fleet and `perimeter sim` at a 4 ms and a 2 ms period, the
//!   sample-to-all-commands latency the bridge reports, and at 4 ms again with one passive
//!   watcher on `perimeter/default/**` (the stock Python client, when installed);
//! - **over a Unix socket**: the routed round, the lockstep and the real-time loop again with
//!   every process connected to a router on `unixsock-stream/PATH` instead of loopback TCP.
//!
//! It prints medians and ratios to the baseline, the real-time loop's also to the paced
//! baseline of its period. Run with `cargo bench --bench distributed` (`BENCH_ROUNDS`,
//! `BENCH_PACED_ROUNDS`, `BENCH_LOCKSTEP_S`, `BENCH_REALTIME_S` shorten or lengthen it).

#[path = "../tests/kit/mod.rs"]
mod kit;
/// The thread layout of the project's processes, which the baseline's processes share (the
/// bench uses the clients' part of it).
#[path = "../src/net/threads.rs"]
#[allow(dead_code)]
mod threads;

use std::time::{Duration, Instant};

use kit::{args, client_config, client_flags, has_python_zenoh, here, run, scenario, watcher, Crew, Proc};
use kit::{Router, RouterKind};
use protocol::messages::{Command as AgentCommand, Epoch, IntruderSample, Pose, Tolerance, World};
use protocol::{encode, DefenderId, IntruderId};
use serde_json::Value;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::Session;

const ECHO_ENV: &str = "PERIMETER_BENCH_ECHO";
const AGENTS: usize = 9;
/// The real-time periods measured, s, as `perimeter sim --period` takes them.
const PERIODS: [&str; 2] = ["0.004", "0.002"];

fn main() {
    // The processes log at the binary's own level, as a deployment does: the bench measures the
    // loop, not the logging the tests turn on.
    if std::env::var_os("RUST_LOG").is_none() {
        std::env::set_var("RUST_LOG", "warn");
    }
    // The same threads as a `perimeter` process (`ZENOH_RUNTIME='()'` measures Zenoh's default
    // layout, for the baseline and the fleet alike).
    threads::zenoh_runtime(None);
    match std::env::var(ECHO_ENV) {
        Ok(spec) => echo(&spec),
        Err(_) => bench(),
    }
}

/// A runtime with a `perimeter` process's workers.
fn runtime() -> tokio::runtime::Runtime {
    let mut builder = tokio::runtime::Builder::new_multi_thread();
    builder.worker_threads(threads::TOKIO_WORKERS).enable_all().build().expect("a runtime")
}

fn env_or(name: &str, default: f64) -> f64 {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

fn bench() {
    let router = Router::start(RouterKind::Perimeter);
    let endpoint = router.endpoint.clone();
    let runtime = runtime();
    let rounds = env_or("BENCH_ROUNDS", 3000.0) as usize;
    let base = runtime.block_on(baseline(Topology::Router, &endpoint, rounds, None));
    let (b50, b99) = percentiles(base.clone());
    println!(
        "baseline (raw zenoh, 1 out, 9 echo processes, 9 back): p50 {:.0} us, p99 {:.0} us, {:.0} rounds/s",
        b50 * 1e6,
        b99 * 1e6,
        1.0 / b50
    );
    // The same round without the router: the floor that peer links could bring the loop to.
    let peer_endpoint = format!("tcp/127.0.0.1:{}", kit::free_port());
    let (p50, p99) = percentiles(runtime.block_on(baseline(Topology::Peer, &peer_endpoint, rounds, None)));
    println!(
        "baseline peer to peer (no router): p50 {:.0} us, p99 {:.0} us, {:.0} rounds/s ({:.2}x the routed round's median)",
        p50 * 1e6,
        p99 * 1e6,
        1.0 / p50,
        p50 / b50
    );

    // The same round on the real-time loop's schedule: one round a period, the processes idle
    // between rounds (waking from idle costs more than a round back to back).
    let paced_rounds = env_or("BENCH_PACED_ROUNDS", 1000.0) as usize;
    let paced: Vec<(&str, (f64, f64))> = PERIODS
        .iter()
        .map(|&period| {
            let seconds: f64 = period.parse().expect("a period");
            let every = Some(Duration::from_secs_f64(seconds));
            let round =
                percentiles(runtime.block_on(baseline(Topology::Router, &endpoint, paced_rounds, every)));
            println!(
                "baseline, one round every {:.0} ms: p50 {:.0} us, p99 {:.0} us",
                seconds * 1e3,
                round.0 * 1e6,
                round.1 * 1e6
            );
            (period, round)
        })
        .collect();

    let fleet = Crew::start(&scenario("paper.toml"), |_| client_flags(&endpoint), here, &[]);
    let lockstep_s = env_or("BENCH_LOCKSTEP_S", 1.0);
    let ticks = median((0..3).map(|_| lockstep_rate(&endpoint, lockstep_s)).collect());
    println!(
        "lockstep, 9 agent processes: {ticks:.0} ticks/s, {:.0} us a tick ({:.2}x the baseline round's median)",
        1e6 / ticks,
        (1.0 / ticks) / b50
    );
    let realtime_s = env_or("BENCH_REALTIME_S", 5.0);
    for &(period, round) in &paced {
        let r = realtime(&endpoint, period, realtime_s);
        print_realtime(&format!("real time at {:.0} ms", r.period * 1e3), &r, (b50, b99), round);
    }
    match has_python_zenoh().then(|| watcher(&endpoint, "passive")) {
        Some(_watcher) => {
            let r = realtime(&endpoint, PERIODS[0], realtime_s);
            print_realtime("real time at 4 ms, one passive watcher on **", &r, (b50, b99), paced[0].1);
        }
        None => {
            println!("real time with a watcher: not measured (python3 with eclipse-zenoh is not installed)")
        }
    }
    over_unix_socket(&runtime, rounds, &endpoint);
    drop(fleet);
}

/// The routed round and the fleet's lockstep and real-time loop again, every process connected
/// to a router on a Unix socket instead of loopback TCP. The lockstep runs alternate between
/// the socket's fleet and the TCP one at `tcp_endpoint` (both up, one idle while the other
/// runs), and so do the rounds, so that the machine's drift falls on both.
fn over_unix_socket(runtime: &tokio::runtime::Runtime, rounds: usize, tcp_endpoint: &str) {
    let dir = kit::TempDir::new("bench-unix");
    let socket = dir.join("router.sock");
    let endpoint = format!("unixsock-stream/{}", socket.display());
    let _router =
        RouterKind::Perimeter.spawn(&args(&["--listen", &endpoint, "--no-multicast-scouting"]), &[]);
    kit::wait_unix_socket(&socket, Duration::from_secs(20));
    let (mut unix, mut tcp) = (Vec::new(), Vec::new());
    for _ in 0..2 {
        unix.extend(runtime.block_on(baseline(Topology::Router, &endpoint, rounds / 2, None)));
        tcp.extend(runtime.block_on(baseline(Topology::Router, tcp_endpoint, rounds / 2, None)));
    }
    let ((b50, b99), (tcp_round, _)) = (percentiles(unix), percentiles(tcp));
    println!(
        "unix socket: baseline p50 {:.0} us, p99 {:.0} us, {:.0} rounds/s against {:.0} over TCP, alternating ({:.2}x the TCP round's median)",
        b50 * 1e6,
        b99 * 1e6,
        1.0 / b50,
        1.0 / tcp_round,
        b50 / tcp_round
    );
    let _fleet = Crew::start(&scenario("paper.toml"), |_| client_flags(&endpoint), here, &[]);
    let seconds = env_or("BENCH_LOCKSTEP_S", 1.0);
    let (unix, tcp): (Vec<f64>, Vec<f64>) =
        (0..5).map(|_| (lockstep_rate(&endpoint, seconds), lockstep_rate(tcp_endpoint, seconds))).unzip();
    let (ticks, tcp_ticks) = (median(unix), median(tcp));
    println!(
        "unix socket: lockstep {ticks:.0} ticks/s against {tcp_ticks:.0} over TCP, alternating ({:.2}x the TCP rate; {:.2}x the socket's round)",
        ticks / tcp_ticks,
        (1.0 / ticks) / b50
    );
    for period in PERIODS {
        let r = realtime(&endpoint, period, env_or("BENCH_REALTIME_S", 5.0));
        println!(
            "unix socket: real time at {:.0} ms: p50 {:.0} us, p99 {:.0} us, {} of {} crossings missed",
            r.period * 1e3,
            r.p50 * 1e6,
            r.p99 * 1e6,
            r.missed,
            r.crossings
        );
    }
}

/// One real-time line: the run's percentiles and their ratios to the back-to-back baseline's
/// `(p50, p99)` and to those of the baseline paced at the run's period.
fn print_realtime(label: &str, r: &RealTime, (b50, b99): (f64, f64), (q50, q99): (f64, f64)) {
    println!(
        "{label}: p50 {:.0} us, p99 {:.0} us ({:.2}x, {:.2}x the baseline's; {:.2}x, {:.2}x the paced baseline's), {} of {} crossings missed",
        r.p50 * 1e6,
        r.p99 * 1e6,
        r.p50 / b50,
        r.p99 / b99,
        r.p50 / q50,
        r.p99 / q99,
        r.missed,
        r.crossings
    );
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn percentiles(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    (v[v.len() / 2], v[(v.len() * 99) / 100])
}

/// A client session with the project's client configuration (as `NetArgs` builds it).
async fn client(endpoint: &str) -> Session {
    zenoh::open(client_config(endpoint)).await.expect("a client session")
}

/// How the baseline's processes reach each other.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Topology {
    /// Every process a client of the router, as the project's processes are.
    Router,
    /// The collector a peer listening on the endpoint, every echo a peer connected to it: one
    /// hop each way, no router (what peer links beside the router would give the loop at best).
    Peer,
}

impl Topology {
    /// How an echo's spec names it.
    fn name(self) -> &'static str {
        match self {
            Topology::Router => "router",
            Topology::Peer => "peer",
        }
    }
}

/// A session of the baseline: a client of the router, or a peer (`listen`ing on the endpoint,
/// the collector, or connected to it, an echo).
async fn session(topology: Topology, endpoint: &str, listen: bool) -> Session {
    if topology == Topology::Router {
        return client(endpoint).await;
    }
    let mut config = zenoh::Config::default();
    let side = if listen { "listen/endpoints" } else { "connect/endpoints" };
    for (key, value) in [
        ("mode", "\"peer\"".to_string()),
        (side, format!("[{endpoint:?}]")),
        ("scouting/multicast/enabled", "false".into()),
    ] {
        config.insert_json5(key, &value).unwrap_or_else(|e| panic!("{key} = {value}: {e}"));
    }
    zenoh::open(config).await.expect("a peer session")
}

/// The loop's QoS (`protocol::qos`): the loop's lane, batched, dropped under congestion.
async fn put(session: &Session, key: String, payload: Vec<u8>) {
    session
        .put(key, payload)
        .priority(Priority::RealTime)
        .express(false)
        .congestion_control(CongestionControl::Drop)
        .await
        .expect("a put");
}

/// The payload sizes of the project's loop messages: the bridge's world (a sample and nine
/// poses) and an agent's command.
fn sizes() -> (usize, usize) {
    let id = DefenderId::new("d1").expect("an id");
    let sample = IntruderSample {
        tick: 123_456,
        time: 12.3456,
        position: [1.0, 2.0],
        velocity: Some([3.0, 4.0]),
        stamp_ns: 1 << 60,
        lockstep: true,
        intruder: IntruderId::first(),
    };
    let pose = Pose { defender: id.clone(), tick: 123_456, time: 12.3456, position: [1.0, 2.0] };
    let world = World { sample, poses: vec![pose; AGENTS], others: Vec::new() };
    let command = AgentCommand {
        defender: id,
        tick: 123_456,
        pose_tick: 123_456,
        u: 1.0,
        h_l: 0.1,
        h_r: 0.2,
        epoch: Some(Epoch { term: 1, seq: 1 }),
        degraded: false,
        sample_age: 0.001,
        sample_time: 12.3456,
        sample_stamp_ns: 1 << 60,
        tolerance: Some(Tolerance { age: 0.0, hold: 0.005 }),
        alarms: Vec::new(),
    };
    (encode(&world).len(), encode(&command).len())
}

/// An echo process: answers every `bench/world` with a command-sized `bench/command/{i}`.
/// `spec` is `peer|router,ENDPOINT,INDEX`.
fn echo(spec: &str) {
    let (topology, rest) = spec.split_once(',').expect("TOPOLOGY,ENDPOINT,INDEX");
    let topology = if topology == Topology::Peer.name() { Topology::Peer } else { Topology::Router };
    let (endpoint, index) = rest.rsplit_once(',').expect("ENDPOINT,INDEX");
    let index: usize = index.parse().expect("an index");
    let runtime = runtime();
    runtime.block_on(async {
        let session = session(topology, endpoint, false).await;
        let (_, command_len) = sizes();
        let worlds = session.declare_subscriber("bench/world").await.expect("a subscriber");
        let _token =
            session.liveliness().declare_token(format!("bench/echo/{index}")).await.expect("a token");
        while worlds.recv_async().await.is_ok() {
            put(&session, format!("bench/command/{index}"), vec![7u8; command_len]).await;
        }
    });
}

/// The baseline's round times, s: back to back, or one round every `period` (`Some`), each
/// started by the timer the real-time bridge waits on (`tokio::time::sleep_until` on a fixed
/// schedule), so that the processes idle between rounds as the real-time loop's do.
async fn baseline(topology: Topology, endpoint: &str, rounds: usize, period: Option<Duration>) -> Vec<f64> {
    let me = std::env::current_exe().expect("the bench binary");
    let me = me.to_string_lossy();
    let collector = session(topology, endpoint, true).await;
    let _echoes: Vec<Proc> = (0..AGENTS)
        .map(|i| {
            let spec = format!("{},{endpoint},{i}", topology.name());
            Proc::spawn_env(&format!("echo-{i}"), &me, &[], &[(ECHO_ENV, Some(spec.as_str()))])
        })
        .collect();
    let commands = collector.declare_subscriber("bench/command/*").await.expect("a subscriber");
    let tokens =
        collector.liveliness().declare_subscriber("bench/echo/*").history(true).await.expect("tokens");
    let deadline = Instant::now() + Duration::from_secs(30);
    for _ in 0..AGENTS {
        let left = deadline.saturating_duration_since(Instant::now());
        tokio::time::timeout(left, tokens.recv_async()).await.expect("every echo is up").expect("a token");
    }
    let (world_len, _) = sizes();
    let mut times = Vec::with_capacity(rounds);
    let schedule = tokio::time::Instant::now();
    for round in 0..rounds + 200 {
        if let Some(period) = period {
            tokio::time::sleep_until(schedule + period * (round as u32 + 1)).await;
        }
        let started = Instant::now();
        put(&collector, "bench/world".into(), vec![2u8; world_len]).await;
        for _ in 0..AGENTS {
            // A round whose answers were dropped is not measured: ask again.
            if tokio::time::timeout(Duration::from_secs(1), commands.recv_async()).await.is_err() {
                break;
            }
        }
        if round >= 200 {
            times.push(started.elapsed().as_secs_f64());
        }
        while let Ok(Some(_)) = commands.try_recv() {}
    }
    times
}

/// `perimeter sim SCENARIO ARGS --json` against the fleet, its report. A run of `seconds` must
/// end within a generous multiple of them.
fn sim(endpoint: &str, sim_args: &[&str], seconds: f64) -> Value {
    let mut a = args(&["sim", &scenario("paper.toml").to_string_lossy(), "--json"]);
    a.extend(args(sim_args));
    a.extend(client_flags(endpoint));
    run(&a, Duration::from_secs_f64(300.0 + 30.0 * seconds)).json("perimeter sim")
}

/// Lockstep ticks per second over `seconds` of simulated time at dt 0.1 ms.
fn lockstep_rate(endpoint: &str, seconds: f64) -> f64 {
    let report =
        sim(endpoint, &["--lockstep", "--dt", "0.0001", "--duration", &seconds.to_string()], seconds);
    let steps = report["steps"].as_f64().expect("steps");
    steps / report["bridge"]["wall_time"].as_f64().expect("wall time")
}

struct RealTime {
    period: f64,
    p50: f64,
    p99: f64,
    missed: u64,
    crossings: u64,
}

fn realtime(endpoint: &str, period: &str, seconds: f64) -> RealTime {
    let report = sim(endpoint, &["--period", period, "--duration", &seconds.to_string()], seconds);
    let latency = &report["bridge"]["command_latency"];
    RealTime {
        period: period.parse().expect("a period"),
        p50: latency["p50"].as_f64().unwrap_or(f64::NAN),
        p99: latency["p99"].as_f64().unwrap_or(f64::NAN),
        missed: report["missed"].as_u64().unwrap_or(0),
        crossings: report["crossings"].as_u64().unwrap_or(0),
    }
}
