//! Garbage on the wire: random, truncated, wrong-version and trailing-byte payloads published
//! by a test client on every key of a running system crash nothing and change no state; the
//! receivers drop and count them.

mod kit;

use std::time::Duration;

use kit::client::{self, close};
use kit::*;
use protocol::messages::{AgentState, Epoch, Lease};
use protocol::{encode, keys, Site};

/// Payloads that must all be refused: empty, random, a truncated valid frame, a valid frame of
/// another protocol version, a valid frame with a trailing byte.
fn bad_payloads() -> Vec<Vec<u8>> {
    let valid =
        encode(&Lease { defender: defender_id("d1"), epoch: Epoch { term: 99, seq: 99 }, grant: None });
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
    let d1 = defender_id("d1");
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

/// Publishes every bad payload on every key from a client of the router at `endpoint`; how
/// many it sent, once the router has routed them all.
async fn publish_garbage(endpoint: &str) -> usize {
    let session = open_client(endpoint).await;
    let site = default_site();
    let mut sent = 0;
    for key in every_key(&site) {
        for payload in bad_payloads() {
            step(&format!("a bad payload's put on {key}"), session.put(&key, payload)).await;
            sent += 1;
        }
    }
    // A round trip through the router after the puts: every put before it has been routed.
    let key = keys::agent_state(&site, &defender_id("d1"));
    let replies = step("the round trip's query", session.get(&key).timeout(client::QUERY)).await;
    within("the round trip's replies to end", client::STEP, async {
        while replies.recv_async().await.is_ok() {}
    })
    .await;
    close(session).await;
    sent
}

/// Agent d1's own state, asked by a client of the router at `endpoint`.
async fn d1_state(endpoint: &str) -> AgentState {
    let session = open_client(endpoint).await;
    let state = agent_state(&session, &default_site(), &defender_id("d1")).await;
    close(session).await;
    state
}

#[test]
fn garbage_on_every_key_is_dropped_counted_and_changes_nothing() {
    let paper = paper();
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
    let runtime = runtime();
    let held_before = runtime.block_on(d1_state(&endpoint));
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
    let held_after = runtime.block_on(d1_state(&endpoint));
    assert_eq!(held_after.lease, held_before.lease, "agent d1's lease changed");
    // lease, pose and intruder: 5 bad payloads each.
    assert!(held_after.dropped >= 15, "agent d1 counted its drops: {}", held_after.dropped);
    for agent in &mut fleet.agents {
        assert!(agent.is_running(), "{} died", agent.name);
    }
    assert!(fleet.coordinator.is_running(), "the coordinator died");
    assert!(fleet.router.proc.is_running(), "the router died");

    // And the system still defends: a short lockstep run matches the offline simulator.
    assert_short_lockstep_run_matches_offline(&endpoint, &paper);
}
