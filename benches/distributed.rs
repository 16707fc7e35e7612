//! The distributed loop against raw Zenoh with the same shape, in the same run, through the
//! same `perimeter router`:
//!
//! - **baseline** (`raw_zenoh`): one publisher sends one message the size of a `World` (the
//!   intruder sample and nine poses, what the bridge sends each tick), nine echo processes (raw
//!   Zenoh, no project code: this bench binary started again) each answer with a command-sized
//!   message, one collector waits for the nine; the same payload sizes, QoS and client
//!   configuration as the project's loop. A round counts when it completes: one whose answers
//!   were dropped is asked again and not timed (the count is printed); then the same round peer to peer,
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
#[path = "raw_zenoh/mod.rs"]
mod raw_zenoh;
/// The thread layout of the project's processes, which the baseline's processes share (the
/// bench uses the clients' part of it).
#[path = "../src/net/threads.rs"]
#[allow(dead_code)]
mod threads;

use std::time::Duration;

use kit::{args, client_flags, has_python_zenoh, here, run, scenario, watcher, Crew};
use kit::{Router, RouterKind};
use raw_zenoh::{baseline, runtime, Rounds, Topology};
use serde_json::Value;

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
    if !raw_zenoh::serve_echo_if_asked() {
        bench();
    }
}

fn env_or(name: &str, default: f64) -> f64 {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

fn bench() {
    let router = Router::start(RouterKind::Perimeter);
    let endpoint = router.endpoint.clone();
    let runtime = runtime();
    let rounds = env_or("BENCH_ROUNDS", 3000.0) as usize;
    let base = runtime.block_on(baseline(Topology::Router, &[&endpoint], AGENTS, rounds, None));
    let (b50, b99) = percentiles(base.times.clone());
    println!(
        "baseline (raw zenoh, 1 out, 9 echo processes, 9 back): p50 {:.0} us, p99 {:.0} us, {:.0} rounds/s{}",
        b50 * 1e6,
        b99 * 1e6,
        1.0 / b50,
        re_asked(&base)
    );
    // The same round without the router: the floor that peer links could bring the loop to.
    let peer_endpoint = format!("tcp/127.0.0.1:{}", kit::free_port());
    let peer = runtime.block_on(baseline(Topology::Peer, &[&peer_endpoint], AGENTS, rounds, None));
    let (p50, p99) = percentiles(peer.times.clone());
    println!(
        "baseline peer to peer (no router): p50 {:.0} us, p99 {:.0} us, {:.0} rounds/s ({:.2}x the routed round's median){}",
        p50 * 1e6,
        p99 * 1e6,
        1.0 / p50,
        p50 / b50,
        re_asked(&peer)
    );

    // The same round on the real-time loop's schedule: one round a period, the processes idle
    // between rounds (waking from idle costs more than a round back to back).
    let paced_rounds = env_or("BENCH_PACED_ROUNDS", 1000.0) as usize;
    let paced: Vec<(&str, (f64, f64))> = PERIODS
        .iter()
        .map(|&period| {
            let seconds: f64 = period.parse().expect("a period");
            let every = Some(Duration::from_secs_f64(seconds));
            let measured =
                runtime.block_on(baseline(Topology::Router, &[&endpoint], AGENTS, paced_rounds, every));
            let round = percentiles(measured.times.clone());
            println!(
                "baseline, one round every {:.0} ms: p50 {:.0} us, p99 {:.0} us{}",
                seconds * 1e3,
                round.0 * 1e6,
                round.1 * 1e6,
                re_asked(&measured)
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
        unix.extend(
            runtime.block_on(baseline(Topology::Router, &[&endpoint], AGENTS, rounds / 2, None)).times,
        );
        tcp.extend(
            runtime.block_on(baseline(Topology::Router, &[tcp_endpoint], AGENTS, rounds / 2, None)).times,
        );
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

/// What a baseline line says of its re-asked rounds (nothing when there were none).
fn re_asked(rounds: &Rounds) -> String {
    match rounds.re_asked {
        0 => String::new(),
        k => format!(" ({k} rounds asked again after a dropped answer, not timed)"),
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn percentiles(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    (v[v.len() / 2], v[(v.len() * 99) / 100])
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
