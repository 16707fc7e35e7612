//! `perimeter router`: a Zenoh router inside this process, for deployments and tests that do
//! not have the stock `zenohd` (which works the same).

use zenoh::config::WhatAmI;

use crate::net::{shutdown, NetArgs};
use crate::Exit;

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub net: NetArgs,
}

pub async fn run(args: Args) -> anyhow::Result<Exit> {
    let session = args.net.open(WhatAmI::Router).await?;
    let stop = shutdown::install();
    let listen = args.net.listen.join(", ");
    tracing::info!(zid = %session.zid(), listen, "router up");
    println!(
        "router {} up, listening on {}",
        session.zid(),
        if listen.is_empty() { "the configured endpoints" } else { &listen }
    );
    stop.await;
    session.close().await.map_err(|err| anyhow::anyhow!("closing the router: {err}"))?;
    Ok(Exit::Success)
}
