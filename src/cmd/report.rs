//! `perimeter report FILE.mcap [--json]`: a recorded run's report, recomputed from the
//! recording alone with the simulator's own oracle and statistics ([`sim::rejudge`]): the
//! perimeter from the recorded plan, each defender's law from the lease it held, the world at
//! every recorded `World`, each defender's command for it. (The bridge's own report, which the
//! recording also holds on `sim/report`, is not read.)
//!
//! What the recording cannot give is named in the report's `recording` section rather than
//! filled in: the last step's motion (no world is published after it), and in real time the
//! steps between published worlds (see docs/design.md, *Added (recording)*).

pub mod fold;

use std::path::PathBuf;

use anyhow::{anyhow, Context};
use serde_json::{json, Value};

use crate::cmd::recording;
use crate::Exit;
use fold::Folded;

#[derive(clap::Args)]
pub struct Args {
    /// The recording (`perimeter record`).
    pub file: PathBuf,
    /// Print the report as the JSON of `sim --json`.
    #[arg(long)]
    pub json: bool,
    /// Print the recording's channels (from its summary) instead of the report.
    #[arg(long, conflicts_with = "json")]
    pub channels: bool,
}

pub fn run(args: Args) -> anyhow::Result<Exit> {
    if args.channels {
        print!("{}", recording::channels(&args.file)?);
        return Ok(Exit::Success);
    }
    let entries = recording::read(&args.file)?;
    let folded = fold::fold(&entries).map_err(|err| anyhow!("{}: {err}", args.file.display()))?;
    if args.json {
        let mut value = serde_json::to_value(&folded.judged.report).context("serializing the report")?;
        if let Some(map) = value.as_object_mut() {
            map.insert("recording".into(), recording_section(&folded, entries.len()));
        }
        println!("{}", serde_json::to_string_pretty(&value).context("serializing the report")?);
    } else {
        print!("{}", folded.judged.report);
        println!("{}", summary(&folded, entries.len()));
    }
    Ok(Exit::Success)
}

/// What the recording says of itself and of what could not be recomputed.
fn recording_section(f: &Folded, messages: usize) -> Value {
    let mut not_recomputed = vec![
        "the last step (no world is published after it): its crossings, its intruder speed and the final state's barriers",
        "late[].worst_age and worst_held: the worst the executor reported (at each change and every 0.5 s), not the worst of every step",
        "late[].degraded: the executor's reports do not say it (always false)",
        "bridge: the sim bridge's own clock and network statistics",
    ];
    if !f.lockstep {
        not_recomputed
            .push("the steps between published worlds: each published interval is judged as one step");
    }
    json!({
        "messages": messages,
        "undecodable": f.undecodable,
        "mode": if f.lockstep { "lockstep" } else { "realtime" },
        "resolution": if f.lockstep { "every step" } else { "published worlds" },
        "observed_steps": f.judged.observed_steps,
        "first_tick": f.first_tick,
        "unjudged_steps": f.judged.unjudged_steps,
        "missing_commands": f.missing_commands,
        "not_recomputed": not_recomputed,
    })
}

fn summary(f: &Folded, messages: usize) -> String {
    format!(
        "recording: {messages} messages ({} undecodable), {} mode, {} steps observed from tick {}, {} step(s) not judged (the last one's motion is not recorded), {} commands missing",
        f.undecodable,
        if f.lockstep { "lockstep" } else { "real-time" },
        f.judged.observed_steps,
        f.first_tick,
        f.judged.unjudged_steps,
        f.missing_commands
    )
}
