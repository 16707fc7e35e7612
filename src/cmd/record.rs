//! `perimeter record FILE.mcap`: every message of the site into an MCAP file (the layout is
//! [`crate::cmd::recording`]'s), with a scene and the alarms for Foxglove, until SIGINT,
//! SIGTERM or `--duration`; then the file is finished (summary and indexes). A recorder that
//! is killed (SIGKILL, a crash) cannot finish it, so the file is kept readable all along: its
//! header is written before the recorder says it records, and every chunk reaches the file
//! whole within a second of its first message ([`writer`]); such a file lacks its last second
//! and its summary, and `report` and `replay` read it to its cut.
//!
//! The recorder is a watcher and must never slow the defense: it subscribes with callbacks
//! that only copy the payload and hand it to the writing thread ([`writer`]) through a bounded
//! channel, dropping (and counting) what does not fit; its queries are sent with the protocol's
//! QoS (`Drop`), like every query of the project. Because the plan and the leases in force
//! may have been published before it started, it asks for them (the plan, the leases and the
//! agents' states) when it starts, and asks the coordinator's status every second, so that
//! `report` knows the fleet and `replay` can answer `status`. Those answers are recorded with
//! `origin: reply`.

mod scene;
mod writer;

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use anyhow::{anyhow, bail};
use protocol::messages::{AgentState, Lease, PlanAnnouncement, StatusReport};
use protocol::{encode, keys, Message, Site};
use zenoh::config::WhatAmI;
use zenoh::sample::SampleKind;
use zenoh::Session;

use crate::cmd::recording::Origin;
use crate::net::query::query_all;
use crate::net::session::one_line;
use crate::net::wire::unix_now_ns;
use crate::net::{shutdown, NetArgs};
use crate::Exit;
use writer::{Counters, Feed, Input};

#[derive(clap::Args)]
pub struct Args {
    /// The MCAP file to write (replaced if it exists).
    pub file: PathBuf,
    /// Stop after this many seconds (default: at SIGINT or SIGTERM).
    #[arg(long)]
    pub duration: Option<f64>,
    #[command(flatten)]
    pub net: NetArgs,
}

/// How many messages the writing thread may have in hand before the recorder drops.
const BACKLOG: usize = 65_536;
/// How often the coordinator's status is asked and the terminal display refreshed.
const STATUS_EVERY: Duration = Duration::from_secs(1);
/// How long one query waits for its replies.
const QUERY_TIMEOUT: Duration = Duration::from_millis(500);

pub async fn run(args: Args) -> anyhow::Result<Exit> {
    if let Some(d) = args.duration.filter(|d| !(d.is_finite() && *d > 0.0)) {
        bail!("--duration must be a positive number of seconds, got {d}");
    }
    let site = args.net.site()?;
    let file = std::fs::File::create(&args.file)
        .map_err(|err| anyhow!("cannot create {}: {err}", args.file.display()))?;
    let recording = writer::create(std::io::BufWriter::new(file), &args.file)?;
    let session = args.net.open(WhatAmI::Peer).await?;
    let counters = Arc::new(Counters::default());
    let (tx, rx) = std::sync::mpsc::sync_channel(BACKLOG);
    let feed = Feed::new(tx, counters.clone());
    let path = args.file.clone();
    let writer = std::thread::Builder::new()
        .name("record-writer".into())
        .spawn(move || writer::run(recording, &path, rx))
        .map_err(|err| anyhow!("cannot start the writing thread: {err}"))?;
    let subscriptions = subscribe(&session, &site, &feed).await?;
    ask_fleet(&session, &site, &feed).await;
    let stop = shutdown::install();
    println!("recording {} into {}", keys::everything(&site), args.file.display());
    let watch = tokio::spawn(watch(session.clone(), site.clone(), feed.clone(), counters.clone()));
    match args.duration {
        Some(seconds) => tokio::select! {
            _ = stop => {}
            _ = tokio::time::sleep(Duration::from_secs_f64(seconds)) => {}
        },
        None => stop.await,
    }
    watch.abort();
    drop(subscriptions);
    feed.stop();
    let written = writer.join().map_err(|_| anyhow!("the writing thread failed"))??;
    session.close().await.map_err(|err| anyhow!("closing the session: {err}"))?;
    let bytes = std::fs::metadata(&args.file).map(|m| m.len()).unwrap_or(0);
    let dropped = counters.dropped.load(std::sync::atomic::Ordering::Relaxed);
    println!(
        "recorded {} messages on {} channels into {} ({bytes} bytes): {} scene updates, {} alarm logs, {} undecodable, {dropped} dropped (writer behind)",
        written.messages,
        written.channels,
        args.file.display(),
        written.scene_updates,
        written.logs,
        written.undecodable,
    );
    Ok(Exit::Success)
}

/// The subscriptions: every key of the site, and every liveliness token (with those alive).
async fn subscribe(session: &Session, site: &Site, feed: &Feed) -> anyhow::Result<Subscriptions> {
    let key = keys::everything(site);
    let data = feed.clone();
    let messages = session
        .declare_subscriber(key.clone())
        .callback(move |sample| {
            data.push(Input::Frame {
                key: sample.key_expr().as_str().to_owned(),
                payload: sample.payload().to_bytes().into_owned(),
                log_time: unix_now_ns(),
                origin: Origin::Put,
            })
        })
        .await
        .map_err(|err| anyhow!("cannot subscribe to {key}: {}", one_line(&err.to_string())))?;
    let tokens = feed.clone();
    let liveliness = session
        .liveliness()
        .declare_subscriber(key.clone())
        .history(true)
        .callback(move |sample| {
            tokens.push(Input::Liveliness {
                key: sample.key_expr().as_str().to_owned(),
                alive: sample.kind() == SampleKind::Put,
                log_time: unix_now_ns(),
            })
        })
        .await
        .map_err(|err| anyhow!("cannot watch liveliness of {key}: {}", one_line(&err.to_string())))?;
    Ok(Subscriptions { _messages: messages, _liveliness: liveliness })
}

/// The subscriptions, kept alive together.
struct Subscriptions {
    _messages: zenoh::pubsub::Subscriber<()>,
    _liveliness: zenoh::pubsub::Subscriber<()>,
}

/// Asks what was published before the recorder started: the plan, the leases and the
/// agents' states (a failed query is logged: the recording goes on without it).
async fn ask_fleet(session: &Session, site: &Site, feed: &Feed) {
    let plan = query_all::<PlanAnnouncement>(session, &keys::plan(site), QUERY_TIMEOUT).await;
    record_replies(feed, plan, |_| keys::plan(site));
    let leases = query_all::<Lease>(session, &keys::leases(site), QUERY_TIMEOUT).await;
    record_replies(feed, leases, |l| keys::lease(site, &l.defender));
    let states = query_all::<AgentState>(session, &keys::agent_states(site), QUERY_TIMEOUT).await;
    record_replies(feed, states, |s| keys::agent_state(site, &s.defender));
}

/// Records each reply on the key `key_of` gives it, in the protocol's one encoding (the frame
/// a decoded message re-encodes to is the one that came: decoding refuses any other).
fn record_replies<M: Message>(feed: &Feed, replies: anyhow::Result<Vec<M>>, key_of: impl Fn(&M) -> String) {
    match replies {
        Ok(replies) => {
            for msg in replies {
                let input = Input::Frame {
                    key: key_of(&msg),
                    payload: encode(&msg),
                    log_time: unix_now_ns(),
                    origin: Origin::Reply,
                };
                feed.push(input);
            }
        }
        Err(err) => tracing::warn!(error = %err, "a query of the recorder failed"),
    }
}

/// Every second: the coordinator's status into the recording, and on a terminal the rate of
/// what arrives, by kind.
async fn watch(session: Session, site: Site, feed: Feed, counters: Arc<Counters>) {
    let terminal = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let mut before = counters.arrivals();
    let mut tick = tokio::time::interval(STATUS_EVERY);
    let mut last = std::time::Instant::now();
    loop {
        tick.tick().await;
        let status = query_all::<StatusReport>(&session, &keys::status(&site), QUERY_TIMEOUT).await;
        record_replies(&feed, status, |_| keys::status(&site));
        if terminal {
            let now = counters.arrivals();
            let dropped = counters.dropped.load(std::sync::atomic::Ordering::Relaxed);
            eprint!("\r\x1b[K{}", rates(&before, &now, last.elapsed().as_secs_f64(), dropped));
            before = now;
            last = std::time::Instant::now();
        }
    }
}

/// The display line: messages per second by kind since the last one, and what was dropped.
fn rates(before: &[u64; 16], now: &[u64; 16], seconds: f64, dropped: u64) -> String {
    let parts: Vec<String> = (0..16)
        .filter(|&i| now[i] > before[i])
        .map(|i| {
            format!("{} {:.0}/s", Counters::slot_name(i), (now[i] - before[i]) as f64 / seconds.max(1e-3))
        })
        .collect();
    let total: u64 = now.iter().sum();
    format!(
        "recording: {} ({total} in all, {dropped} dropped)",
        if parts.is_empty() { "idle".into() } else { parts.join(", ") }
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_display_shows_each_kinds_rate() {
        let before = [0; 16];
        let mut now = [0; 16];
        now[14] = 2000;
        now[6] = 18000;
        now[writer::LIVELINESS_SLOT] = 1;
        assert_eq!(
            rates(&before, &now, 2.0, 3),
            "recording: Command 9000/s, World 1000/s, liveliness 0/s (20001 in all, 3 dropped)"
        );
        assert_eq!(rates(&now, &now, 1.0, 0), "recording: idle (20001 in all, 0 dropped)");
    }
}
