//! The time a state machine handles an event at, as its shell reads its clocks.
//!
//! Every machine of the runtime (the agent, the coordinator, the sim bridge) takes its time
//! the same way, `handle(event, now)`, so that none reads a clock and each is tested at times
//! its test chooses. It lives here because `protocol` is the one crate all the machines
//! depend on; no clock is read in this crate.

/// The time an event is handled at: a monotonic reading and a wall-clock reading, as the
/// shell takes them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Now {
    /// Seconds on a monotonic clock (the shell's, from any origin): what timeouts, graces and
    /// ages between events are measured on.
    pub mono: f64,
    /// Nanoseconds since the UNIX epoch: what stamps that other hosts read are made of.
    pub unix_ns: u64,
}

impl Now {
    /// `mono` on the monotonic clock alone (the wall-clock reading is the UNIX epoch): the
    /// time a test gives a machine that uses only the monotonic reading (the agent, the
    /// coordinator).
    pub fn at(mono: f64) -> Now {
        Now { mono, unix_ns: 0 }
    }
}
