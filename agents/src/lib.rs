//! The defender agent, as plain Rust: it takes events (a lease, an intruder sample, its own
//! pose, a clock tick, a shutdown), each at the time its shell gives ([`protocol::Now`]), and
//! returns the messages to send. No I/O, no clock of its own: the Zenoh shell in the
//! `perimeter` binary feeds it and publishes what it returns.
//!
//! # Layout
//! - [`lease`]: which leases an agent accepts (addressed to it, newer than the one it holds,
//!   compatible with its own speed and guard) and the [`lease::HeldLease`] it then acts under,
//!   with its [`barrier::Law`]: the paper's law, or the robust law when the grant carries a
//!   timing budget.
//! - [`agent`]: the state machine [`Agent`] with its [`AgentEvent`]s and [`AgentAction`]s.
//! - [`ages`]: sample-age statistics (median and maximum) for the status report.
//! - [`alarms`]: the agents' own alarms (the monitors of `barrier`) as the protocol's reasons.

pub mod agent;
pub mod ages;
pub mod alarms;
pub mod lease;

pub use agent::{AgeClock, Agent, AgentAction, AgentConfig, AgentEvent};
pub use lease::{HeldLease, LeaseDecision, Robot};
