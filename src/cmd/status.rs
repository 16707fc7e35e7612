//! `perimeter status`: the roster, each defender's lease and last barrier values, the alarms,
//! the uncovered stretches and the departed defenders, as the coordinator sees them.

use std::time::Duration;

use anyhow::{anyhow, bail, Context};
use protocol::keys;
use protocol::messages::{Departed, StatusReport};
use zenoh::config::WhatAmI;

use crate::net::query::query_all;
use crate::net::NetArgs;
use crate::Exit;

#[derive(clap::Args)]
pub struct Args {
    /// Print the contract's JSON instead of a table.
    #[arg(long)]
    pub json: bool,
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
    let site = args.net.site()?;
    let session = args.net.open(WhatAmI::Peer).await?;
    let replies =
        query_all::<StatusReport>(&session, &keys::status(&site), Duration::from_secs_f64(args.timeout))
            .await;
    session.close().await.map_err(|err| anyhow!("closing the session: {err}"))?;
    let Some(report) = replies?.into_iter().max_by_key(|r| (r.term, r.seq)) else {
        bail!("no coordinator answered on {} within {} s", keys::status(&site), args.timeout);
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report).context("serializing the status")?);
    } else {
        print!("{}", table(&report));
    }
    Ok(Exit::Success)
}

fn pair(p: [f64; 2]) -> String {
    format!("({:.3}, {:.3})", p[0], p[1])
}

/// The status as a readable table.
pub fn table(r: &StatusReport) -> String {
    let mut out = format!("epoch {}.{}  ({} undecodable messages dropped)\n", r.term, r.seq, r.dropped);
    out += &format!(
        "{:<10} {:>5} {:>8} {:>5} {:>6} {:>4} {:>20} {:>20} {:>4} {:>9} {:>9} {:>8} {:>8} {:>8}  {}\n",
        "defender",
        "alive",
        "degraded",
        "late",
        "epoch",
        "side",
        "from",
        "to",
        "ack",
        "h_L",
        "h_R",
        "age",
        "age max",
        "over τ",
        "own alarms"
    );
    for d in &r.defenders {
        let (epoch, side, from, to) = match &d.lease {
            Some(l) => (l.epoch.to_string(), l.side.to_string(), pair(l.from), pair(l.to)),
            None => ("-".into(), "-".into(), "-".into(), "-".into()),
        };
        let (h_l, h_r) =
            d.h.map_or(("-".into(), "-".into()), |h| (format!("{:.4}", h[0]), format!("{:.4}", h[1])));
        let age = d.sample_age.map_or("-".into(), |a| format!("{:.4}", a));
        let age_max = d.sample_age_max.map_or("-".into(), |a| format!("{:.4}", a));
        // Samples over the latency budget so far; `!` while the budget alarm is up.
        let over = d
            .over_budget_samples
            .map_or("-".into(), |n| format!("{n}{}", if d.budget_exceeded == Some(true) { "!" } else { "" }));
        let late = d.late.map_or("-".to_string(), |l| l.to_string());
        let own: Vec<String> = d.raised.iter().map(|r| r.reason.to_string()).collect();
        let own = if own.is_empty() { "-".to_string() } else { own.join(",") };
        out += &format!(
            "{:<10} {:>5} {:>8} {:>5} {:>6} {:>4} {:>20} {:>20} {:>4} {:>9} {:>9} {:>8} {:>8} {:>8}  {own}\n",
            d.defender.as_str(),
            d.alive,
            d.degraded,
            late,
            epoch,
            side,
            from,
            to,
            d.acknowledged,
            h_l,
            h_r,
            age,
            age_max,
            over
        );
    }
    for a in &r.alarms {
        let since = a.since.map_or(String::new(), |t| format!(" since {t:.3} s"));
        let whose = a.defender.as_ref().map_or(String::new(), |d| format!(" ({d})"));
        out += &format!(
            "alarm ({}{whose}): side {} from {} to {}{since}\n",
            a.reason,
            a.side,
            pair(a.from),
            pair(a.to)
        );
    }
    for s in &r.uncovered {
        out += &format!("uncovered: side {} from {} to {}\n", s.side, pair(s.from), pair(s.to));
    }
    for p in &r.pending {
        out += &format!(
            "pending: {} -> side {} from {} to {}\n",
            p.defender.as_str(),
            p.side,
            pair(p.from),
            pair(p.to)
        );
    }
    for d in &r.departed {
        out += &format!("departed: {}\n", departure(d));
    }
    if r.alarms.is_empty() && r.uncovered.is_empty() {
        out += "every stretch is covered with the guarantee\n";
    }
    out
}

/// One departed defender in a line: who, why, when (the run time and the wall clock, UTC) and
/// what it held.
pub fn departure(d: &Departed) -> String {
    let why = match d.grace {
        Some(grace) => format!("{} (its token stayed away {grace:.3} s)", d.reason),
        None => d.reason.to_string(),
    };
    let wall = std::time::Duration::try_from_secs_f64(d.since_unix)
        .ok()
        .and_then(|since| std::time::UNIX_EPOCH.checked_add(since))
        .map_or_else(
            || format!("{} s after the UNIX epoch", d.since_unix),
            |t| humantime::format_rfc3339_millis(t).to_string(),
        );
    let held = match &d.held {
        Some(l) => {
            format!("held side {} from {} to {} under epoch {}", l.side, pair(l.from), pair(l.to), l.epoch)
        }
        None => "held no stretch".to_string(),
    };
    format!("{} {why} at run time {:.3} s ({wall}); {held}", d.defender.as_str(), d.since)
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::messages::{DepartureReason, Epoch, LeaseSummary};
    use protocol::DefenderId;

    fn lost() -> Departed {
        Departed {
            defender: DefenderId::new("d5").expect("a valid id"),
            reason: DepartureReason::Lost,
            grace: Some(0.25),
            since: 3.5,
            since_unix: 1_767_225_600.25,
            held: Some(LeaseSummary {
                epoch: Epoch { term: 1, seq: 9 },
                side: 2,
                from: [3.0, 0.0],
                to: [1.0, 0.0],
            }),
        }
    }

    #[test]
    fn a_departure_reads_as_who_why_when_and_what_it_held() {
        assert_eq!(
            departure(&lost()),
            "d5 lost (its token stayed away 0.250 s) at run time 3.500 s (2026-01-01T00:00:00.250Z); \
             held side 2 from (3.000, 0.000) to (1.000, 0.000) under epoch 1.9"
        );
        let left = Departed { reason: DepartureReason::Left, grace: None, held: None, ..lost() };
        assert_eq!(
            departure(&left),
            "d5 left at run time 3.500 s (2026-01-01T00:00:00.250Z); held no stretch"
        );
    }
}
