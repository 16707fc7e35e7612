//! How many threads a networked process runs, and why so few.
//!
//! Each message of the loop is a few hundred bytes and microseconds of work, so what a tick
//! costs is wake-ups: a message that crosses Zenoh's receive thread, then its application
//! thread, then the process's own runtime wakes three threads where one would do. By default
//! Zenoh gives a client six threads in five runtimes (`rx` two, `tx`, `acc`, `net` and `app`
//! one each) beside the process's own tokio workers, and nine agent processes on two cores
//! spend more time switching between those threads than computing. Handing every Zenoh
//! runtime over to one `app` worker is what `ZENOH_RUNTIME` (Zenoh's own RON setting) is for;
//! docs/performance.md measures the difference (the raw baseline and the project's loop both
//! get faster by about half).
//!
//! A user who sets `ZENOH_RUNTIME` keeps their setting: `ZENOH_RUNTIME='()'` is Zenoh's
//! default layout.

/// Zenoh's environment variable for the layout of its runtimes.
pub const ZENOH_RUNTIME_ENV: &str = "ZENOH_RUNTIME";

/// Every Zenoh runtime handed over to one `app` worker.
pub const LEAN_ZENOH_RUNTIME: &str =
    "(rx: (handover: app), acc: (handover: app), tx: (handover: app), net: (handover: app), app: (worker_threads: 1))";

/// Worker threads of the process's own tokio runtime (Zenoh refuses a current-thread one).
pub const TOKIO_WORKERS: usize = 1;

/// Sets the lean layout unless the environment already chose one. Call it before the first
/// thread starts: Zenoh reads the variable once, when it first needs a runtime, and child
/// processes (`perimeter demo`'s) inherit it.
pub fn lean_zenoh_runtime() {
    if std::env::var_os(ZENOH_RUNTIME_ENV).is_none() {
        std::env::set_var(ZENOH_RUNTIME_ENV, LEAN_ZENOH_RUNTIME);
    }
}
