//! The one wait of the kit: a probe called until it succeeds, with a deadline.

use std::fmt;
use std::time::{Duration, Instant};

/// A wait that ran out: what was awaited, for how long, and the last thing the probe saw.
pub struct Timeout<S> {
    pub what: String,
    pub timeout: Duration,
    pub last: S,
}

impl<S: fmt::Debug> fmt::Display for Timeout<S> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "timed out after {:?} waiting for {}; last seen: {:?}", self.timeout, self.what, self.last)
    }
}

/// Text that a timeout's message shows as it is (a log's tail, a JSON document), unquoted.
pub struct Text(pub String);

impl fmt::Debug for Text {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// Calls `probe` until it returns `Ok`, waiting `every` between calls, and returns that value.
/// `Err(seen)` is what the probe saw instead. Past `timeout` it panics, naming `what` and the
/// last thing seen. A probe that began before the deadline counts, however long it took.
pub fn poll<T, S: fmt::Debug>(
    what: &str,
    timeout: Duration,
    every: Duration,
    probe: impl FnMut() -> Result<T, S>,
) -> T {
    try_poll(what, timeout, every, probe).unwrap_or_else(|timeout| panic!("{timeout}"))
}

/// [`poll`], giving the [`Timeout`] back instead of panicking, for a caller that adds to the
/// message (a log's tail, say).
pub fn try_poll<T, S>(
    what: &str,
    timeout: Duration,
    every: Duration,
    mut probe: impl FnMut() -> Result<T, S>,
) -> Result<T, Timeout<S>> {
    let deadline = Instant::now() + timeout;
    loop {
        match probe() {
            Ok(value) => return Ok(value),
            Err(last) if Instant::now() >= deadline => {
                return Err(Timeout { what: what.to_string(), timeout, last })
            }
            Err(_) => std::thread::sleep(every),
        }
    }
}
