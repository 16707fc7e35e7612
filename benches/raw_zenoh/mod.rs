//! The raw Zenoh round, the baseline of the benches that measure the project's loop: one
//! publisher sends one message the size of a `World` (an intruder sample and one pose per
//! defender, what the bridge sends each tick), `n` echo processes (raw Zenoh, no project code:
//! the bench binary started again with [`ECHO_ENV`]) each answer with a command-sized message,
//! and one collector waits for the `n` answers. The same payload sizes, QoS and client
//! configuration as the project's loop.
//!
//! A round counts when it completes, as a lockstep tick does: a round some of whose answers
//! were dropped (none within [`RE_ASK_AFTER`]) is asked again under a new number, its time is
//! not measured, and an answer to an earlier number never counts for a later one.
//!
//! A bench that uses it includes it with `#[path = "raw_zenoh/mod.rs"] mod raw_zenoh;`, beside
//! `mod kit` and `mod threads` (the thread layout of the project's processes, which the
//! baseline's processes share), and calls [`serve_echo_if_asked`] first thing in `main`.

use std::time::{Duration, Instant};

use protocol::messages::{Command as AgentCommand, Epoch, IntruderSample, Pose, Tolerance, World};
use protocol::{encode, DefenderId, IntruderId};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::Session;

use crate::kit::{client_config, Proc};
use crate::threads;

/// The environment variable that makes the bench binary an echo: `TOPOLOGY,ENDPOINT,INDEX`.
pub const ECHO_ENV: &str = "PERIMETER_BENCH_ECHO";

/// How long the collector waits for the next answer before it asks the round again.
pub const RE_ASK_AFTER: Duration = Duration::from_secs(1);

/// Rounds run first and not measured: the links and the processes warm up.
const WARM_UP_ROUNDS: usize = 200;

/// The bytes of a payload that carry its round's number (the world's, copied into each answer).
const ROUND_TAG: usize = 8;

/// Runs this process as an echo and returns true when it was started as one ([`ECHO_ENV`]).
pub fn serve_echo_if_asked() -> bool {
    match std::env::var(ECHO_ENV) {
        Ok(spec) => {
            echo(&spec);
            true
        }
        Err(_) => false,
    }
}

/// A runtime with a `perimeter` process's workers.
pub fn runtime() -> tokio::runtime::Runtime {
    let mut builder = tokio::runtime::Builder::new_multi_thread();
    builder.worker_threads(threads::TOKIO_WORKERS).enable_all().build().expect("a runtime")
}

/// How the baseline's processes reach each other.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Topology {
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

/// What a run of the baseline measured.
pub struct Rounds {
    /// The time of each completed round, s, warm-up excluded.
    pub times: Vec<f64>,
    /// How many times a round was asked again because answers were dropped.
    pub re_asked: usize,
}

/// A session of the baseline: a client of the router, or a peer (`listen`ing on the endpoint,
/// the collector, or connected to it, an echo).
async fn session(topology: Topology, endpoint: &str, listen: bool) -> Session {
    if topology == Topology::Router {
        return zenoh::open(client_config(endpoint)).await.expect("a client session");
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

/// The payload sizes of the project's loop messages for `n` defenders: the bridge's world (a
/// sample and `n` poses) and an agent's command.
pub fn sizes(n: usize) -> (usize, usize) {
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
    let world = World { sample, poses: vec![pose; n], others: Vec::new() };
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
    (encode(&world).len().max(ROUND_TAG), encode(&command).len().max(ROUND_TAG))
}

/// An echo process: answers every `bench/world` with a command-sized `bench/command/{i}` that
/// carries the world's round number. `spec` is `peer|router,ENDPOINT,INDEX`.
fn echo(spec: &str) {
    let (topology, rest) = spec.split_once(',').expect("TOPOLOGY,ENDPOINT,INDEX");
    let topology = if topology == Topology::Peer.name() { Topology::Peer } else { Topology::Router };
    let (endpoint, index) = rest.rsplit_once(',').expect("ENDPOINT,INDEX");
    let index: usize = index.parse().expect("an index");
    runtime().block_on(async {
        let session = session(topology, endpoint, false).await;
        let (_, command_len) = sizes(1);
        let worlds = session.declare_subscriber("bench/world").await.expect("a subscriber");
        let _token =
            session.liveliness().declare_token(format!("bench/echo/{index}")).await.expect("a token");
        while let Ok(world) = worlds.recv_async().await {
            let mut answer = vec![7u8; command_len];
            let tag = world.payload().to_bytes();
            answer[..ROUND_TAG].copy_from_slice(&tag[..ROUND_TAG]);
            put(&session, format!("bench/command/{index}"), answer).await;
        }
    });
}

/// The round number a payload carries.
fn round_of(payload: &[u8]) -> Option<u64> {
    Some(u64::from_le_bytes(payload.get(..ROUND_TAG)?.try_into().ok()?))
}

/// `rounds` completed rounds of `n` echoes (after the warm-up): back to back, or one round
/// every `period` (`Some`), each started by the timer the real-time bridge waits on
/// (`tokio::time::sleep_until` on a fixed schedule), so that the processes idle between rounds
/// as the real-time loop's do. The collector is on `endpoints[0]`, echo `i` on
/// `endpoints[i % len]` (one endpoint for a peer topology).
pub async fn baseline(
    topology: Topology,
    endpoints: &[&str],
    n: usize,
    rounds: usize,
    period: Option<Duration>,
) -> Rounds {
    let me = std::env::current_exe().expect("the bench binary");
    let me = me.to_string_lossy();
    let collector = session(topology, endpoints[0], true).await;
    let _echoes: Vec<Proc> = (0..n)
        .map(|i| {
            let spec = format!("{},{},{i}", topology.name(), endpoints[i % endpoints.len()]);
            Proc::spawn_env(&format!("echo-{i}"), &me, &[], &[(ECHO_ENV, Some(spec.as_str()))])
        })
        .collect();
    let commands = collector.declare_subscriber("bench/command/*").await.expect("a subscriber");
    let tokens =
        collector.liveliness().declare_subscriber("bench/echo/*").history(true).await.expect("tokens");
    let deadline = Instant::now() + Duration::from_secs(30 + n as u64);
    for _ in 0..n {
        let left = deadline.saturating_duration_since(Instant::now());
        tokio::time::timeout(left, tokens.recv_async()).await.expect("every echo is up").expect("a token");
    }
    let (world_len, _) = sizes(n);
    let mut measured = Rounds { times: Vec::with_capacity(rounds), re_asked: 0 };
    let schedule = tokio::time::Instant::now();
    let (mut asked, mut completed) = (0u64, 0usize);
    while completed < rounds + WARM_UP_ROUNDS {
        asked += 1;
        if let Some(period) = period {
            tokio::time::sleep_until(schedule + period * asked as u32).await;
        }
        let mut world = vec![2u8; world_len];
        world[..ROUND_TAG].copy_from_slice(&asked.to_le_bytes());
        let started = Instant::now();
        put(&collector, "bench/world".into(), world).await;
        let mut answered = vec![false; n];
        let mut answers = 0;
        while answers < n {
            let Ok(Ok(sample)) = tokio::time::timeout(RE_ASK_AFTER, commands.recv_async()).await else {
                break;
            };
            let index = sample.key_expr().as_str().rsplit('/').next().and_then(|i| i.parse::<usize>().ok());
            let this_round = round_of(&sample.payload().to_bytes()) == Some(asked);
            if let Some(i) = index.filter(|&i| this_round && i < n && !answered[i]) {
                answered[i] = true;
                answers += 1;
            }
        }
        if answers < n {
            measured.re_asked += 1;
            continue;
        }
        let took = started.elapsed().as_secs_f64();
        completed += 1;
        if completed > WARM_UP_ROUNDS {
            measured.times.push(took);
        }
    }
    measured
}
