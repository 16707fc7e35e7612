//! The distributed loop on loopback, through one router: how long from publishing an intruder
//! sample (with every defender's pose) to holding every one of the nine agent processes'
//! commands for it, next to a plain Zenoh ping-pong through the same router in the same run.
//!
//! Criterion reports the medians; the 50th and 99th percentiles of 2,000 further rounds of
//! each are printed after them. Run with `cargo bench --bench distributed`.

use std::net::TcpListener;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use protocol::messages::{AgentState, Command as AgentCommand, IntruderSample, Pose};
use protocol::{decode, encode, keys, DefenderId, Site};
use zenoh::Session;

/// Kills its children when dropped.
struct Fleet(Vec<Child>);

impl Drop for Fleet {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

fn spawn(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_perimeter"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("the perimeter binary starts")
}

fn start_fleet() -> (Fleet, String) {
    let port = TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let mut fleet = Fleet(vec![spawn(&["router", "--listen", &endpoint, "--no-multicast-scouting"])]);
    let deadline = Instant::now() + Duration::from_secs(20);
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(Instant::now() < deadline, "the router did not come up");
        std::thread::sleep(Duration::from_millis(20));
    }
    let paper = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/paper.toml");
    let client = ["--connect", endpoint.as_str(), "--no-multicast-scouting"];
    fleet.0.push(spawn(&[&["coordinator", paper][..], &client].concat()));
    for (id, v, s) in PAPER_FLEET {
        fleet.0.push(spawn(&[&["agent", "--id", id, "--max-speed", v, "--guard", s][..], &client].concat()));
    }
    (fleet, endpoint)
}

const PAPER_FLEET: [(&str, &str, &str); 9] = [
    ("d1", "8.5", "0.5"),
    ("d2", "7", "0.5"),
    ("d3", "7", "0.5"),
    ("d4", "5.5", "0.5"),
    ("d5", "5.5", "0.5"),
    ("d6", "5.5", "0.5"),
    ("d7", "5.5", "1.5"),
    ("d8", "5.5", "1.0"),
    ("d9", "5.5", "0.5"),
];

async fn client(endpoint: &str) -> Session {
    let mut config = zenoh::Config::default();
    config.insert_json5("mode", "\"client\"").unwrap();
    config.insert_json5("connect/endpoints", &format!("[\"{endpoint}\"]")).unwrap();
    config.insert_json5("scouting/multicast/enabled", "false").unwrap();
    zenoh::open(config).await.expect("a client session")
}

/// Waits until all nine agents hold a lease (their state says so).
async fn wait_leased(session: &Session, site: &Site) -> Vec<(DefenderId, [f64; 2])> {
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let replies =
            session.get(keys::agent_states(site)).timeout(Duration::from_millis(500)).await.unwrap();
        let mut held = Vec::new();
        while let Ok(reply) = replies.recv_async().await {
            let Ok(sample) = reply.result() else { continue };
            let Ok(state) = decode::<AgentState>(&sample.payload().to_bytes()) else { continue };
            if let Some(g) = state.lease.and_then(|l| l.grant) {
                held.push((state.defender, g.position.unwrap_or(g.from)));
            }
        }
        if held.len() == 9 {
            return held;
        }
        assert!(Instant::now() < deadline, "the agents were not leased in time");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

/// One lockstep round: every pose and the intruder sample for `tick`, then nine commands.
async fn round(
    session: &Session,
    site: &Site,
    fleet: &[(DefenderId, [f64; 2])],
    commands: &flume::Receiver<u64>,
    tick: u64,
) {
    for (id, position) in fleet {
        let pose = Pose { defender: id.clone(), tick, time: 0.0, position: *position };
        session.put(keys::pose(site, id), encode(&pose)).express(true).await.unwrap();
    }
    let sample = IntruderSample {
        tick,
        time: 0.0,
        position: [2.0, 7.7],
        velocity: None,
        stamp_ns: 0,
        lockstep: false,
    };
    session.put(keys::intruder(site), encode(&sample)).express(true).await.unwrap();
    let mut got = 0;
    while got < fleet.len() {
        let t = tokio::time::timeout(Duration::from_secs(5), commands.recv_async())
            .await
            .expect("commands arrive")
            .unwrap();
        got += usize::from(t == tick);
    }
}

fn percentiles(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    (v[v.len() / 2], v[(v.len() * 99) / 100])
}

fn distributed(c: &mut Criterion) {
    let runtime = tokio::runtime::Builder::new_multi_thread().enable_all().build().unwrap();
    let (_fleet, endpoint) = start_fleet();
    let site = Site::new("default").unwrap();
    let (bridge, echo) = runtime.block_on(async { (client(&endpoint).await, client(&endpoint).await) });
    let fleet = runtime.block_on(wait_leased(&bridge, &site));
    let (tx, commands) = flume::unbounded();
    let _sub = runtime.block_on(async {
        bridge
            .declare_subscriber(keys::agent_commands(&site))
            .callback(move |s| {
                if let Ok(c) = decode::<AgentCommand>(&s.payload().to_bytes()) {
                    let _ = tx.send(c.tick);
                }
            })
            .await
            .unwrap()
    });
    // The baseline: a 64-byte ping-pong between two clients of the same router (the echo
    // answers from a task: callbacks must not call zenoh).
    let pings_in = runtime.block_on(async { echo.declare_subscriber("bench/ping").await.unwrap() });
    runtime.spawn(async move {
        while let Ok(s) = pings_in.recv_async().await {
            let _ = echo.put("bench/pong", s.payload().clone()).express(true).await;
        }
    });
    let (ptx, pongs) = flume::unbounded();
    let _pong = runtime.block_on(async {
        bridge
            .declare_subscriber("bench/pong")
            .callback(move |_| {
                let _ = ptx.send(());
            })
            .await
            .unwrap()
    });
    let ping = || async {
        bridge.put("bench/ping", vec![0u8; 64]).express(true).await.unwrap();
        tokio::time::timeout(Duration::from_secs(5), pongs.recv_async()).await.expect("pong").unwrap();
    };
    let mut tick = 0u64;
    let mut group = c.benchmark_group("loopback through one router");
    group.bench_function("zenoh ping-pong, 64 B", |b| b.to_async(&runtime).iter(ping));
    group.bench_function("sample -> 9 agents' commands (a lockstep tick)", |b| {
        b.to_async(&runtime).iter(|| {
            tick += 1;
            round(&bridge, &site, &fleet, &commands, tick)
        })
    });
    group.finish();
    let (mut pings, mut rounds) = (Vec::new(), Vec::new());
    runtime.block_on(async {
        for _ in 0..2000 {
            let t = Instant::now();
            ping().await;
            pings.push(t.elapsed().as_secs_f64() * 1e6);
            tick += 1;
            let t = Instant::now();
            round(&bridge, &site, &fleet, &commands, tick).await;
            rounds.push(t.elapsed().as_secs_f64() * 1e6);
        }
    });
    let (p50, p99) = percentiles(pings);
    let (r50, r99) = percentiles(rounds);
    println!("ping-pong 64 B:               p50 {p50:.0} us, p99 {p99:.0} us");
    println!(
        "sample -> 9 commands:         p50 {r50:.0} us, p99 {r99:.0} us  ({:.1}x the ping-pong median)",
        r50 / p50
    );
    println!("lockstep ticks per second:    {:.0} (from the median round)", 1e6 / r50);
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(Duration::from_secs(5));
    targets = distributed
}
criterion_main!(benches);
