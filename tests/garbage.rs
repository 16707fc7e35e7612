//! Garbage on the wire: random, truncated, wrong-version and trailing-byte payloads published
//! by a test client on every key of a running system crash nothing and change no state; the
//! receivers drop and count them.

mod kit;

use std::time::Duration;

use kit::*;
use protocol::messages::{AgentState, Epoch, Lease};
use protocol::{encode, keys, DefenderId, Site};

/// Payloads that must all be refused: empty, random, a truncated valid frame, a valid frame of
/// another protocol version, a valid frame with a trailing byte.
fn bad_payloads() -> Vec<Vec<u8>> {
    let d1 = DefenderId::new("d1").unwrap();
    let valid = encode(&Lease { defender: d1, epoch: Epoch { term: 99, seq: 99 }, grant: None });
    let mut wrong_version = valid.clone();
    wrong_version[0] ^= 0x7f;
    let mut trailing = valid.clone();
    trailing.push(0);
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let random: Vec<u8> = (0..64)
        .map(|_| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed as u8
        })
        .collect();
    vec![Vec::new(), random, valid[..valid.len() / 2].to_vec(), wrong_version, trailing]
}

fn every_key(site: &Site) -> Vec<String> {
    let d1 = DefenderId::new("d1").unwrap();
    vec![
        keys::intruder(site),
        keys::pose(site, &d1),
        keys::agent_announce(site, &d1),
        keys::agent_command(site, &d1),
        keys::agent_ack(site, &d1),
        keys::lease(site, &d1),
        keys::plan(site),
        keys::alarms(site),
        keys::sim_clock(site),
        keys::sim_report(site),
    ]
}

/// A test client of the router at `endpoint`.
async fn client(endpoint: &str) -> zenoh::Session {
    zenoh::open(client_config(endpoint)).await.expect("the test client connects")
}

async fn publish_garbage(endpoint: &str) -> usize {
    let session = client(endpoint).await;
    let site = Site::new("default").unwrap();
    let mut sent = 0;
    for key in every_key(&site) {
        for payload in bad_payloads() {
            session.put(&key, payload).await.expect("put");
            sent += 1;
        }
    }
    // A round trip through the router after the puts: every put before it has been routed.
    let d1 = DefenderId::new("d1").unwrap();
    let replies = session.get(keys::agent_state(&site, &d1)).timeout(Duration::from_secs(5)).await.unwrap();
    while replies.recv_async().await.is_ok() {}
    session.close().await.unwrap();
    sent
}

async fn agent_state(endpoint: &str) -> AgentState {
    let session = client(endpoint).await;
    let site = Site::new("default").unwrap();
    let key = keys::agent_state(&site, &DefenderId::new("d1").unwrap());
    let replies = session.get(&key).timeout(Duration::from_secs(5)).await.unwrap();
    let reply = replies.recv_async().await.expect("agent d1 answers");
    let bytes = reply.into_result().expect("a sample").payload().to_bytes().into_owned();
    session.close().await.unwrap();
    protocol::decode(&bytes).expect("the agent's state decodes")
}

#[test]
fn garbage_on_every_key_is_dropped_counted_and_changes_nothing() {
    let paper = scenario("paper.toml");
    let mut fleet = Fleet::start(RouterKind::Perimeter, &paper, &[]);
    let endpoint = fleet.endpoint().to_string();
    wait_all_leased(&endpoint, 9, Duration::from_secs(60));
    // With no intruder yet, every agent that holds a law reports itself degraded on its first
    // tick after the lease: wait for all nine reports, so that what follows compares a settled
    // state and not one agent's report racing the garbage.
    let all_degraded = |s: &serde_json::Value| {
        let defenders = s["defenders"].as_array().cloned().unwrap_or_default();
        defenders.len() == 9
            && defenders
                .iter()
                .all(|d| leased(s, d["defender"].as_str().unwrap_or("")) && d["degraded"] == true)
    };
    let before = wait_status(
        "all 9 leased and reported",
        Duration::from_secs(30),
        Duration::from_millis(100),
        || status(&endpoint),
        all_degraded,
    );
    let runtime = tokio::runtime::Builder::new_multi_thread().enable_all().build().unwrap();
    let held_before = runtime.block_on(agent_state(&endpoint));
    assert_eq!(held_before.dropped, 0);
    let sent = runtime.block_on(publish_garbage(&endpoint));
    assert_eq!(sent, 50);

    // The coordinator fills `degraded` (and the ages) in from the agents' own answers, which it
    // waits 300 ms for: a status in which one agent answered late would differ from `before`
    // without any state having changed. Take one in which all nine answered, as `before` was.
    let after = wait_status(
        "the coordinator to answer with all 9 agents' reports",
        Duration::from_secs(30),
        Duration::from_millis(100),
        || status(&endpoint),
        all_degraded,
    );
    for field in ["term", "seq", "defenders", "uncovered", "alarms", "pending"] {
        let strip = |v: &serde_json::Value| {
            let mut v = v.clone();
            if let Some(ds) = v.as_array_mut() {
                for d in ds {
                    d.as_object_mut().map(|o| (o.remove("h"), o.remove("sample_age")));
                }
            }
            v
        };
        assert_eq!(strip(&after[field]), strip(&before[field]), "the coordinator's {field} changed");
    }
    // announce + ack of d1 (5 each) reach the coordinator; its intruder subscription too.
    assert!(after["dropped"].as_u64().unwrap() >= 10, "the coordinator counted its drops: {after}");
    let held_after = runtime.block_on(agent_state(&endpoint));
    assert_eq!(held_after.lease, held_before.lease, "agent d1's lease changed");
    // lease, pose and intruder: 5 bad payloads each.
    assert!(held_after.dropped >= 15, "agent d1 counted its drops: {}", held_after.dropped);
    for agent in &mut fleet.agents {
        assert!(agent.is_running(), "{} died", agent.name);
    }
    assert!(fleet.coordinator.is_running(), "the coordinator died");
    assert!(fleet.router.proc.is_running(), "the router died");

    // And the system still defends: a short lockstep run matches the offline simulator.
    let sim = |cmd: &str, extra: &[String]| {
        let mut a = args(&[cmd, &paper.to_string_lossy(), "--dt", "0.001", "--duration", "1", "--json"]);
        a.extend_from_slice(extra);
        run(&a, Duration::from_secs(120)).json(cmd)
    };
    let mut flags = client_flags(&endpoint);
    flags.push("--lockstep".into());
    let (online, offline) = (sim("sim", &flags), sim("simulate", &[]));
    assert_eq!(online["crossing_events"], offline["crossing_events"]);
    assert_eq!(online["defenders"], offline["defenders"]);
}
