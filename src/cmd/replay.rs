//! `perimeter replay FILE.mcap [--speed X]`: a recording published again on its keys, with its
//! timing (the recorded arrival times, scaled by `1 / speed`), so that watchers (`view`,
//! `status`, a second recorder) see the run again.
//!
//! - Every recorded message published on its key (`origin: put`) is decoded with protocol's
//!   one `decode` and published through `net::wire::put`, with its kind's QoS; a frame that
//!   does not decode is skipped and counted.
//! - Every liveliness token is declared while the recording has it alive.
//! - What the recorder asked for (`origin: reply`) is served instead: `status` from the newest
//!   recorded `StatusReport` (the recorder asks it every second), `plan`, `lease/*` and
//!   `agent/*/state` from the newest of each recorded so far. So `perimeter status` against a
//!   replay shows the run as its coordinator saw it, second by second.
//!
//! A truncated recording (its recorder killed before it finished the file) is replayed as far
//! as it can be read, after a one-line warning on stderr that says where it stops.
//!
//! Replay onto a site where the recorded fleet is running would mix two runs: replay onto a
//! router of its own (or one without that site).

use std::collections::{BTreeMap, HashMap};
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail};
use protocol::{keys, MessageKind, Site};
use zenoh::config::WhatAmI;
use zenoh::liveliness::LivelinessToken;
use zenoh::query::Query;
use zenoh::Session;

use crate::cmd::recording::{self, Entry, Origin};
use crate::net::wire::put;
use crate::net::NetArgs;
use crate::Exit;
use protocol::{decode_any, Msg};

#[derive(clap::Args)]
pub struct Args {
    /// The recording (`perimeter record`).
    pub file: PathBuf,
    /// How much faster than recorded (2: twice as fast, 0.5: half as fast).
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    #[command(flatten)]
    pub net: NetArgs,
}

/// Below this much time ahead, a message is published at once rather than slept for.
const SLEEP_AT_LEAST: Duration = Duration::from_millis(1);

/// How long the session stays open after the last message.
const LINGER: Duration = Duration::from_millis(500);

/// The newest recorded frame of each key, by kind, that the queryables serve.
type Served = Arc<Mutex<HashMap<MessageKind, BTreeMap<String, Vec<u8>>>>>;

pub async fn run(args: Args) -> anyhow::Result<Exit> {
    if !(args.speed.is_finite() && args.speed > 0.0) {
        bail!("--speed must be a positive number, got {}", args.speed);
    }
    let recording = recording::read(&args.file)?;
    if let Some(notice) = recording.notice(&args.file) {
        eprintln!("warning: {notice}; replaying the recorded part");
    }
    let entries = recording.entries;
    let site = args.net.site()?;
    let session = args.net.open(WhatAmI::Peer).await?;
    let served = Served::default();
    let queryables = serve(&session, &site, &served).await?;
    let counts = replay(&session, &entries, args.speed, &served).await;
    // Puts are batched: give the last ones time to leave before the session closes.
    tokio::time::sleep(LINGER).await;
    for task in queryables {
        task.abort();
    }
    session.close().await.map_err(|err| anyhow!("closing the session: {err}"))?;
    println!(
        "replayed {} messages and {} liveliness changes from {} ({} undecodable or unpublishable skipped)",
        counts.published,
        counts.liveliness,
        args.file.display(),
        counts.skipped
    );
    Ok(Exit::Success)
}

#[derive(Debug, Default)]
struct Counts {
    published: u64,
    liveliness: u64,
    skipped: u64,
}

/// Publishes every entry at its time.
async fn replay(session: &Session, entries: &[Entry], speed: f64, served: &Served) -> Counts {
    let mut counts = Counts::default();
    let mut tokens: HashMap<String, LivelinessToken> = HashMap::new();
    let origin = entries.first().map_or(0, |e| e.log_time);
    let started = Instant::now();
    for entry in entries {
        let at = Duration::from_secs_f64((entry.log_time - origin) as f64 * 1e-9 / speed);
        if let Some(ahead) = at.checked_sub(started.elapsed()).filter(|d| *d >= SLEEP_AT_LEAST) {
            tokio::time::sleep(ahead).await;
        }
        if let Some((key, alive)) = entry.liveliness() {
            counts.liveliness += 1;
            toggle(session, &mut tokens, key, alive).await;
        } else if entry.is_frame() {
            match decode_any(&entry.data) {
                Ok(msg) => {
                    keep(served, entry, &msg);
                    if entry.origin == Origin::Put {
                        match publish(session, &entry.topic, &msg).await {
                            Ok(()) => counts.published += 1,
                            Err(err) => {
                                tracing::debug!(key = entry.topic, error = %err, "cannot publish");
                                counts.skipped += 1;
                            }
                        }
                    }
                }
                Err(_) => counts.skipped += 1,
            }
        }
    }
    counts
}

/// Declares or drops the token `key`.
async fn toggle(session: &Session, tokens: &mut HashMap<String, LivelinessToken>, key: &str, alive: bool) {
    if !alive {
        tokens.remove(key);
        return;
    }
    if tokens.contains_key(key) {
        return;
    }
    match session.liveliness().declare_token(key.to_string()).await {
        Ok(token) => {
            tokens.insert(key.to_string(), token);
        }
        Err(err) => tracing::warn!(key, error = %err, "cannot declare a recorded liveliness token"),
    }
}

/// What the queryables answer from now on: recorded replies, and the published plans and
/// leases (which the coordinator serves as well).
fn keep(served: &Served, entry: &Entry, msg: &Msg) {
    let kind = msg.kind();
    let serves =
        entry.origin == Origin::Reply || matches!(kind, MessageKind::PlanAnnouncement | MessageKind::Lease);
    if let (true, Ok(mut served)) = (serves, served.lock()) {
        served.entry(kind).or_default().insert(entry.topic.clone(), entry.data.clone());
    }
}

/// Publishes `msg` on `key` with its kind's QoS.
async fn publish(session: &Session, key: &str, msg: &Msg) -> anyhow::Result<()> {
    match msg {
        Msg::IntruderSample(m) => put(session, key, m).await,
        Msg::Pose(m) => put(session, key, m).await,
        Msg::Announce(m) => put(session, key, m).await,
        Msg::Lease(m) => put(session, key, m).await,
        Msg::LeaseAck(m) => put(session, key, m).await,
        Msg::Command(m) => put(session, key, m).await,
        Msg::AgentState(m) => put(session, key, m).await,
        Msg::Plan(m) => put(session, key, m).await,
        Msg::Alarms(m) => put(session, key, m).await,
        Msg::Status(m) => put(session, key, m).await,
        Msg::Clock(m) => put(session, key, m).await,
        Msg::Report(m) => put(session, key, m).await,
        Msg::Lateness(m) => put(session, key, m).await,
        Msg::World(m) => put(session, key, m).await,
        Msg::AgentAlarms(m) => put(session, key, m).await,
        Msg::Forgotten(m) => put(session, key, m).await,
    }
}

/// The queryables of what the recorder asked for, each answered from `served` by a task.
async fn serve(
    session: &Session,
    site: &Site,
    served: &Served,
) -> anyhow::Result<Vec<tokio::task::JoinHandle<()>>> {
    let queries = [
        (keys::status(site), MessageKind::StatusReport),
        (keys::plan(site), MessageKind::PlanAnnouncement),
        (keys::leases(site), MessageKind::Lease),
        (keys::agent_states(site), MessageKind::AgentState),
    ];
    let mut tasks = Vec::new();
    for (key, kind) in queries {
        let queryable = session
            .declare_queryable(key.clone())
            .await
            .map_err(|err| anyhow!("cannot serve {key}: {err}"))?;
        let served = served.clone();
        tasks.push(tokio::spawn(async move {
            while let Ok(query) = queryable.recv_async().await {
                let replies = served.lock().ok().and_then(|s| s.get(&kind).cloned()).unwrap_or_default();
                answer(query, replies).await;
            }
        }));
    }
    Ok(tasks)
}

async fn answer(query: Query, replies: BTreeMap<String, Vec<u8>>) {
    for (key, frame) in replies {
        if let Err(err) = query.reply(key, frame).await {
            tracing::debug!(error = %err, "cannot answer a query");
        }
    }
}
