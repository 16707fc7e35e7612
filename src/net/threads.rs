//! How many threads a networked process runs, and why so few.
//!
//! Each message of the loop is a few hundred bytes and microseconds of work, so what a tick
//! costs is wake-ups: a message that crosses Zenoh's receive thread, then its application
//! thread, then the process's own runtime wakes three threads where one would do. By default
//! Zenoh gives a client six threads in five runtimes (`rx` two, `tx`, `acc`, `net` and `app`
//! one each) beside the process's own tokio workers, and nine agent processes on two cores
//! spend more time switching between those threads than computing. Handing every Zenoh
//! runtime over to one `app` worker is what `ZENOH_RUNTIME` (Zenoh's own RON setting) is for;
//! docs/performance.md ("Threads") measures the difference, for the raw baseline and the
//! project's loop alike.
//!
//! A user who sets `ZENOH_RUNTIME` keeps their setting: `ZENOH_RUNTIME='()'` is Zenoh's
//! default layout.
//!
//! # Not with Zenoh's batching off
//! A message that finds no free batch in its priority's queue waits for one on the thread that
//! sends it, and that wait blocks the thread (it is not an `await`). With batching on, a batch
//! holds many messages and a queue of two is seldom full. With batching off
//! (`transport/link/tx/queue/batching/enabled: false`) each message takes a batch of its own,
//! so a burst of three fills the queue; and when the sender is Zenoh's one worker (a router
//! forwarding, a queryable replying from its callback), the thread that waits is the one that
//! would send the batches and free them. The wait then lasts until its deadline: 1 ms and the
//! message is dropped, or 5 s and Zenoh closes the link. So a process whose configuration
//! turns batching off runs Zenoh's default threads instead ([`zenoh_runtime`]).
//!
//! # Not for a router
//! A router forwards on the thread that reads a link, towards subscribers that may stop
//! reading (a hung dashboard), and the same synchronous waits apply there, on the thread that
//! serves every other link when there is one worker. With a watcher stopped by SIGSTOP, a
//! router on one worker stalled every link of the paper fleet for seconds during a minute's
//! run; on Zenoh's default threads it did not (docs/performance.md, "A watcher hung for a
//! minute", has the figures). So `perimeter router` keeps Zenoh's default threads.

use std::sync::atomic::{AtomicBool, Ordering};

/// Zenoh's environment variable for the layout of its runtimes.
pub const ZENOH_RUNTIME_ENV: &str = "ZENOH_RUNTIME";

/// Every Zenoh runtime handed over to one `app` worker.
pub const LEAN_ZENOH_RUNTIME: &str =
    "(rx: (handover: app), acc: (handover: app), tx: (handover: app), net: (handover: app), app: (worker_threads: 1))";

/// Worker threads of the process's own tokio runtime (Zenoh refuses a current-thread one).
pub const TOKIO_WORKERS: usize = 1;

/// Sets the lean layout unless the environment already chose one. Call it before the first
/// thread starts: Zenoh reads the variable once, when it first needs a runtime.
fn lean_zenoh_runtime() {
    if std::env::var_os(ZENOH_RUNTIME_ENV).is_none() {
        std::env::set_var(ZENOH_RUNTIME_ENV, LEAN_ZENOH_RUNTIME);
        CHOSEN_HERE.store(true, Ordering::Relaxed);
    }
}

/// Whether this process set `ZENOH_RUNTIME` itself (the user did not): its children
/// (`perimeter demo`'s) should then not inherit it, but choose their own layout, since a
/// router keeps Zenoh's default threads.
pub fn chosen_here() -> bool {
    CHOSEN_HERE.load(Ordering::Relaxed)
}

static CHOSEN_HERE: AtomicBool = AtomicBool::new(false);

/// Sets the lean layout ([`LEAN_ZENOH_RUNTIME`]) unless the environment already chose one or
/// `keep_zenohs_threads` says why this process should run Zenoh's default threads (see the
/// module's docs; the log says so once). Call it before the first thread starts.
pub fn zenoh_runtime(keep_zenohs_threads: Option<&str>) {
    let Some(why) = keep_zenohs_threads else {
        return lean_zenoh_runtime();
    };
    match std::env::var(ZENOH_RUNTIME_ENV) {
        Ok(layout) if layout == LEAN_ZENOH_RUNTIME => tracing::warn!(
            "{why}, while {ZENOH_RUNTIME_ENV} hands every Zenoh runtime to one worker: a full queue \
             can stall this process's links; set {ZENOH_RUNTIME_ENV}='()'"
        ),
        Ok(_) => {}
        Err(_) => tracing::debug!("{why}: running Zenoh's default threads, not one worker"),
    }
}

/// Why a router keeps Zenoh's default threads.
pub const A_ROUTER_FORWARDS: &str = "a router forwards to subscribers that may stop reading";

/// Why a process whose configuration turns batching off keeps them.
pub const BATCHING_IS_OFF: &str = "Zenoh's batching is off";
