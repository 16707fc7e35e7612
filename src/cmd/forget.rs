//! `perimeter forget ID`: an operator tells the coordinator to stop listing a departed
//! defender in the status (it was lost or left, and nobody needs reminding of it any more).
//!
//! It asks the coordinator's forget queryable (`keys::forget`), as `perimeter status` asks the
//! status one: the coordinator's machine forgets it and answers with what it listed. Only
//! the status's departed list changes; no plan, lease or alarm does.

use std::time::Duration;

use anyhow::{anyhow, bail};
use protocol::messages::Forgotten;
use protocol::{keys, DefenderId};
use zenoh::config::WhatAmI;

use crate::cmd::status::departure;
use crate::net::query::query_all;
use crate::net::NetArgs;
use crate::Exit;

#[derive(clap::Args)]
pub struct Args {
    /// The departed defender to forget (as `perimeter status` names it).
    pub id: String,
    /// How long to wait for the coordinator's answer, s.
    #[arg(long, default_value_t = 3.0)]
    pub timeout: f64,
    #[command(flatten)]
    pub net: NetArgs,
}

pub async fn run(args: Args) -> anyhow::Result<Exit> {
    if !(args.timeout.is_finite() && args.timeout > 0.0) {
        bail!("--timeout must be a positive number of seconds, got {}", args.timeout);
    }
    let id = DefenderId::new(args.id.as_str())?;
    let site = args.net.site()?;
    let key = keys::forget(&site, &id);
    let session = args.net.open(WhatAmI::Peer).await?;
    let replies = query_all::<Forgotten>(&session, &key, Duration::from_secs_f64(args.timeout)).await;
    session.close().await.map_err(|err| anyhow!("closing the session: {err}"))?;
    let replies = replies?;
    if replies.is_empty() {
        bail!("no coordinator answered on {key} within {} s", args.timeout);
    }
    // One coordinator is in charge and answers; should two answer (a hand-over), what either
    // forgot is forgotten.
    match replies.into_iter().find_map(|r| r.departed) {
        Some(departed) => {
            println!("forgot {}", departure(&departed));
            Ok(Exit::Success)
        }
        None => bail!("{id} is not departed: the coordinator lists no lost or left defender of that id"),
    }
}
