//! Which coordinator is in charge: the one with the smallest name among the live
//! coordinator tokens. Names start with the start time, so the oldest leads; the others wait
//! and the next oldest takes over the moment the leader's token disappears.
//!
//! There is no consensus here: a coordinator that starts decides after [`SETTLE`], the time a
//! fresh session needs to learn the tokens its router knows. Two coordinators started within
//! that time of each other on hosts whose clocks disagree could both lead for a moment; the
//! agents still act under one lease each, and the higher term wins.

use std::collections::BTreeSet;
use std::time::Duration;

use anyhow::anyhow;
use protocol::{keys, CoordinatorName, Site};
use zenoh::sample::SampleKind;
use zenoh::Session;

/// How long a starting coordinator gathers the live coordinators before deciding.
pub const SETTLE: Duration = Duration::from_millis(500);

/// Resolves once `me` is the oldest live coordinator of `site`.
pub async fn wait_until_leader(session: &Session, site: &Site, me: &CoordinatorName) -> anyhow::Result<()> {
    let key = keys::alive_coordinators(site);
    let tokens = session
        .liveliness()
        .declare_subscriber(key.clone())
        .history(true)
        .await
        .map_err(|err| anyhow!("cannot watch {key}: {err}"))?;
    let prefix = key.trim_end_matches('*');
    let name_of =
        |sample: &zenoh::sample::Sample| sample.key_expr().as_str().trim_start_matches(prefix).to_string();
    let mut alive: BTreeSet<String> = BTreeSet::from([me.to_string()]);
    // The tokens alive now: the watch's history, gathered for a settling time (a fresh
    // session learns the router's tokens asynchronously), and a liveliness query.
    let settle = tokio::time::Instant::now() + SETTLE;
    while let Ok(Ok(sample)) = tokio::time::timeout_at(settle, tokens.recv_async()).await {
        if sample.kind() == SampleKind::Put {
            alive.insert(name_of(&sample));
        }
    }
    let replies = session
        .liveliness()
        .get(key.clone())
        .timeout(SETTLE)
        .await
        .map_err(|err| anyhow!("cannot query {key}: {err}"))?;
    while let Ok(reply) = replies.recv_async().await {
        if let Ok(sample) = reply.result() {
            alive.insert(name_of(sample));
        }
    }
    loop {
        let leader = alive.iter().next().cloned().unwrap_or_default();
        if leader == me.as_str() {
            return Ok(());
        }
        tracing::info!(leader, "another coordinator is in charge; standing by");
        let sample = tokens.recv_async().await.map_err(|err| anyhow!("liveliness watch ended: {err}"))?;
        let name = name_of(&sample);
        match sample.kind() {
            SampleKind::Put => alive.insert(name),
            SampleKind::Delete => alive.remove(&name),
        };
    }
}
