//! `perimeter view --http ADDR:PORT`: the run, live, in a browser. A page at `/` draws the
//! polygon, each defender's stretch and guard bar, the intruder with its trail, the alarms in
//! force, the roster with its flags and short traces of h; `/state.json` is the same snapshot
//! as JSON and `/events` pushes it as server-sent events.
//!
//! Three parts: [`state`] folds what is heard into a snapshot (pure, tested without a network);
//! [`feed`] only listens to the site (it never publishes, so watching cannot slow the defense);
//! [`http`] serves the newest snapshot. This shell folds events as they come and publishes a
//! snapshot at most [`PUBLISH_HZ`] times a second, when something changed.

mod feed;
mod http;
mod snapshot;
mod state;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use anyhow::{anyhow, Context};
use planner::Scenario;
use tokio::net::TcpListener;
use tokio::sync::watch;
use zenoh::config::WhatAmI;

use crate::net::{shutdown, Inbox, NetArgs};
use crate::Exit;
use state::{ViewEvent, ViewState};

/// How many snapshots a second the page gets, at most.
const PUBLISH_HZ: u64 = 10;
/// Events waiting to be folded; beyond, they are dropped and counted (never blocking Zenoh).
const INBOX_CAPACITY: usize = 16_384;
/// How long the server may take to close its connections once the view stops.
const CLOSE_TIMEOUT: Duration = Duration::from_secs(2);

#[derive(clap::Args)]
pub struct Args {
    /// The scenario file, for the polygon. Without it the sides are drawn as far as the plan's
    /// stretches (and its uncovered ones) reach.
    pub scenario: Option<PathBuf>,
    /// Where to serve the page, `ADDR:PORT` (port 0: a free one). The URL is printed on stdout.
    #[arg(long, value_name = "ADDR:PORT")]
    pub http: SocketAddr,
    #[command(flatten)]
    pub net: NetArgs,
}

pub async fn run(args: Args) -> anyhow::Result<Exit> {
    let polygon = args.scenario.as_deref().map(polygon_of).transpose()?;
    let site = args.net.site()?;
    let listener = TcpListener::bind(args.http)
        .await
        .map_err(|err| anyhow!("--http {}: cannot listen: {err}", args.http))?;
    let address = listener.local_addr().context("the HTTP listener's address")?;
    let session = args.net.open(WhatAmI::Peer).await?;
    let result = serve(&session, &site, listener, address, ViewState::new(polygon)).await;
    session.close().await.map_err(|err| anyhow!("closing the session: {err}"))?;
    result.map(|_| Exit::Success)
}

/// The vertices of the scenario's polygon.
fn polygon_of(path: &std::path::Path) -> anyhow::Result<Vec<[f64; 2]>> {
    let scenario = Scenario::load(path)?;
    Ok(scenario.polygon.vertices().iter().map(|v| [v.x, v.y]).collect())
}

async fn serve(
    session: &zenoh::Session,
    site: &protocol::Site,
    listener: TcpListener,
    address: SocketAddr,
    mut state: ViewState,
) -> anyhow::Result<()> {
    let (inbox, mut events) = Inbox::<ViewEvent>::new(INBOX_CAPACITY);
    let _subscriptions = feed::listen(session, site, &inbox).await?;
    let asking = tokio::spawn(feed::keep_asking(session.clone(), site.clone(), inbox.clone()));
    let (latest, watched) = watch::channel(to_json(&state, &inbox)?);
    let mut server = tokio::spawn(http::serve(listener, watched));
    let stop = shutdown::install();
    let started = std::time::Instant::now();
    println!("view: http://{address}/");
    tracing::info!(%address, %site, "view up");
    let mut publish = tokio::time::interval(Duration::from_millis(1000 / PUBLISH_HZ));
    publish.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    tokio::pin!(stop);
    let outcome = loop {
        tokio::select! {
            Some(event) = events.recv() => state.apply(event, started.elapsed().as_secs_f64()),
            _ = publish.tick() => {
                if state.take_changed() {
                    latest.send_replace(to_json(&state, &inbox)?);
                }
            }
            ended = &mut server => break ended.map_err(|err| anyhow!("the HTTP server: {err}")).and_then(|r| r),
            _ = &mut stop => break Ok(()),
        }
    };
    asking.abort();
    drop(latest);
    if !server.is_finished() && tokio::time::timeout(CLOSE_TIMEOUT, &mut server).await.is_err() {
        server.abort();
    }
    tracing::info!("view stopping");
    outcome
}

fn to_json(state: &ViewState, inbox: &Inbox<ViewEvent>) -> anyhow::Result<Arc<str>> {
    let text = serde_json::to_string(&state.snapshot(inbox.dropped())).context("serializing the snapshot")?;
    Ok(text.into())
}
