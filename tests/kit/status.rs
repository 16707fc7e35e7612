//! `perimeter status --json`: asking it, waiting on it, and reading what it says; and the fleet
//! changes a sim bridge reports.

use std::time::Duration;

use serde_json::Value;

use super::net::client_flags;
use super::poll::{try_poll, Text, Timeout};
use super::{bin, Proc};

/// `perimeter status --json --timeout REPLY FLAGS` behind `wrap` (see [`Proc::spawn_wrapped`]),
/// which must end within `within`; parsed, or `None` while it fails (no coordinator answered).
pub fn query_status(flags: &[String], wrap: &[String], reply: &str, within: Duration) -> Option<Value> {
    let mut a = vec!["status".to_string(), "--json".into(), "--timeout".into(), reply.into()];
    a.extend_from_slice(flags);
    let mut p = Proc::spawn_wrapped("status", bin(), &a, wrap);
    let (code, out) = p.wait_exit(within);
    if code != Some(0) {
        return None;
    }
    serde_json::from_str(&out).ok()
}

/// The status from the router at `endpoint`; `None` while no coordinator answers.
pub fn status(endpoint: &str) -> Option<Value> {
    query_status(&client_flags(endpoint), &[], "2", Duration::from_secs(20))
}

/// Asks `fetch` for the status every `every` until `done` holds; that status. Past `timeout`
/// it panics, naming `what` and the last status seen.
pub fn wait_status(
    what: &str,
    timeout: Duration,
    every: Duration,
    fetch: impl FnMut() -> Option<Value>,
    done: impl Fn(&Value) -> bool,
) -> Value {
    try_wait_status(what, timeout, every, fetch, done).unwrap_or_else(|t| panic!("{t}"))
}

/// [`wait_status`], giving the [`Timeout`] back.
pub fn try_wait_status(
    what: &str,
    timeout: Duration,
    every: Duration,
    mut fetch: impl FnMut() -> Option<Value>,
    done: impl Fn(&Value) -> bool,
) -> Result<Value, Timeout<Text>> {
    let mut last: Option<String> = None;
    try_poll(what, timeout, every, || match fetch() {
        Some(s) if done(&s) => Ok(s),
        Some(s) => {
            let seen = s.to_string();
            last = Some(seen.clone());
            Err(Text(seen))
        }
        None => Err(Text(match &last {
            Some(s) => format!("no status now; before, {s}"),
            None => "no status".to_string(),
        })),
    })
}

/// Waits until the coordinator reports `n` defenders, each holding an acknowledged lease.
pub fn wait_all_leased(endpoint: &str, n: usize, timeout: Duration) -> Value {
    let all_leased = |s: &Value| {
        let defenders = s["defenders"].as_array().cloned().unwrap_or_default();
        let ready = defenders.iter().filter(|d| d["acknowledged"] == true && !d["lease"].is_null()).count();
        defenders.len() == n && ready == n
    };
    let what = format!("all {n} defenders leased");
    wait_status(&what, timeout, Duration::from_millis(100), || status(endpoint), all_leased)
}

/// One defender's entry in a status.
pub fn defender<'a>(status: &'a Value, id: &str) -> Option<&'a Value> {
    status["defenders"].as_array()?.iter().find(|d| d["defender"] == id)
}

/// Whether `id` is alive and holds an acknowledged lease for a stretch.
pub fn leased(status: &Value, id: &str) -> bool {
    defender(status, id).is_some_and(|d| {
        d["alive"] == true
            && d["acknowledged"] == true
            && d["lease"].is_object()
            && d["lease"]["side"].is_u64()
    })
}

pub fn alarms(status: &Value) -> Vec<Value> {
    status["alarms"].as_array().cloned().unwrap_or_default()
}

/// The reasons an agent raises about itself (docs/design.md, "The agents watch their own
/// guarantee").
pub const AGENTS_OWN: [&str; 4] = ["outside", "stale_sample", "stale_pose", "not_following"];

/// The status's alarms but the agents' own: what the coordinator decides from the roster, the
/// leases, the tracks and the drivers' lateness (`unguarded`, `late`, `switching`,
/// `outnumbered`).
pub fn coordinator_alarms(status: &Value) -> Vec<Value> {
    alarms(status)
        .into_iter()
        .filter(|a| !AGENTS_OWN.contains(&a["reason"].as_str().unwrap_or_default()))
        .collect()
}

/// The status's alarms with reason `unguarded`: stretches no live defender holds a lease for
/// (a `late` alarm is a guarded stretch whose loop is outside its law's tolerance).
pub fn unguarded_alarms(status: &Value) -> Vec<Value> {
    alarms(status).into_iter().filter(|a| a["reason"] == "unguarded").collect()
}

/// Every leased defender's lease epoch `(id, term, seq)`, by id. A lease without a whole epoch
/// fails the test.
pub fn epochs(status: &Value) -> Vec<(String, u64, u64)> {
    let mut out: Vec<(String, u64, u64)> = status["defenders"]
        .as_array()
        .expect("a defenders array")
        .iter()
        .filter(|d| !d["lease"].is_null())
        .map(|d| {
            let e = &d["lease"]["epoch"];
            let id = d["defender"].as_str().unwrap_or_else(|| panic!("a defender's id in {d}"));
            let part = |k: usize| e[k].as_u64().unwrap_or_else(|| panic!("{id}'s epoch is [term, seq]: {e}"));
            (id.to_string(), part(0), part(1))
        })
        .collect();
    out.sort();
    out
}

/// Whether the fleet changes of a sim bridge's report (`bridge.changes`) have change `what`
/// (`left`, `joined`, `returned`) of defender `id`.
pub fn bridge_changed(report: &Value, id: &str, what: &str) -> bool {
    report["bridge"]["changes"]
        .as_array()
        .is_some_and(|c| c.iter().any(|c| c["defender"] == id && c["what"] == what))
}
