//! `perimeter report FILE.mcap [--json]`: a recorded run's report, recomputed from the
//! recording alone with the simulator's own oracle and statistics ([`sim::rejudge`]): the
//! perimeter from the recorded plan, each defender's law from the lease it held, the world at
//! every recorded `World`, each defender's command for it. (The bridge's own report, which the
//! recording also holds on `sim/report`, is not read.)
//!
//! What the recording cannot give is named in the report's `recording` section rather than
//! filled in: the last step's motion (no world is published after it), and in real time the
//! steps between published worlds (see docs/design.md, *Added (recording)*).
//!
//! A truncated recording (its recorder killed before it finished the file) is judged as far as
//! it goes: the report is the recorded part's, `recording.truncated` says so and where the
//! readable part ends, and a one-line warning goes to stderr.

pub mod fold;

use std::path::PathBuf;

use anyhow::{anyhow, Context};
use serde_json::{json, Value};

use crate::cmd::recording::{self, Recording};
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
    let recording = recording::read(&args.file)?;
    let notice = recording.notice(&args.file);
    let folded = fold::fold(&recording.entries).map_err(|err| match &notice {
        Some(notice) => anyhow!("{}: {err} ({notice})", args.file.display()),
        None => anyhow!("{}: {err}", args.file.display()),
    })?;
    if let Some(notice) = notice {
        eprintln!("warning: {notice}; the report is the recorded part's");
    }
    if args.json {
        let mut value = serde_json::to_value(&folded.judged.report).context("serializing the report")?;
        if let Some(map) = value.as_object_mut() {
            map.insert("recording".into(), recording_section(&folded, &recording));
        }
        println!("{}", serde_json::to_string_pretty(&value).context("serializing the report")?);
    } else {
        print!("{}", folded.judged.report);
        println!("{}", summary(&folded, &recording));
    }
    Ok(Exit::Success)
}

/// What the recording says of itself and of what could not be recomputed.
fn recording_section(f: &Folded, recording: &Recording) -> Value {
    let (entries, extent) = (&recording.entries, &recording.extent);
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
        "messages": entries.len(),
        "undecodable": f.undecodable,
        "mode": if f.lockstep { "lockstep" } else { "realtime" },
        "resolution": if f.lockstep { "every step" } else { "published worlds" },
        "observed_steps": f.judged.observed_steps,
        "first_tick": f.first_tick,
        "unjudged_steps": f.judged.unjudged_steps,
        "missing_commands": f.missing_commands,
        "not_recomputed": not_recomputed,
        "truncated": extent.truncated(),
        "file_bytes": extent.file_bytes,
        "bytes_read": extent.bytes_read,
        "truncation": extent.stopped,
        "first_log_time_ns": entries.first().map(|e| e.log_time),
        "last_log_time_ns": entries.last().map(|e| e.log_time),
        "last_world_time": f.last_world_time,
    })
}

fn summary(f: &Folded, recording: &Recording) -> String {
    let messages = recording.entries.len();
    let extent = &recording.extent;
    let read = match &extent.stopped {
        Some(stopped) => format!(
            "truncated: read {} of {} bytes, up to run time {:.3} s; {stopped}",
            extent.bytes_read, extent.file_bytes, f.last_world_time
        ),
        None => "finished".to_string(),
    };
    format!(
        "recording ({read}): {messages} messages ({} undecodable), {} mode, {} steps observed from tick {}, {} step(s) not judged (the last one's motion is not recorded), {} commands missing",
        f.undecodable,
        if f.lockstep { "lockstep" } else { "real-time" },
        f.judged.observed_steps,
        f.first_tick,
        f.judged.unjudged_steps,
        f.missing_commands
    )
}
