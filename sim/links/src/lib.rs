//! The control loop over emulated links: what changes when the defenders' commands are
//! computed at their own period from intruder samples that cross a network, and act a while
//! later.
//!
//! The offline controlled run ([`control::run_controlled`]) and the networked sim bridge
//! emulate the same network with the same two ends ([`ends`]), and measure lateness with the
//! same watch ([`lateness`]), so that a lockstep run over agent processes and an offline run
//! with the same impairments give the same report. The world they step is the `world`
//! crate's; what a run is judged by is the `judge` crate's.
//!
//! # Layout
//! - [`impair`]: a link's delay, jitter, loss and reordering, as a pure seeded model.
//! - [`ends`]: the links of a run ([`Links`]) and the two ends of a defender's loop over
//!   them: where its intruder samples arrive ([`SampleFeed`]) and where its commands take
//!   effect ([`Actuator`]). The sim bridge's interface to the emulated network.
//! - [`control`]: the offline run with the control at its own period (zero-order hold) over
//!   impaired links, with the paper's law or the robust one.
//! - [`lateness`]: whether what a defender executes is fresh enough for its guarantee.

mod agent;
pub mod control;
pub mod ends;
pub mod impair;
pub mod lateness;

pub use ends::{Actuator, Links, SampleFeed, Setpoint, Stamped};
