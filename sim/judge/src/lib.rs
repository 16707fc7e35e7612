//! The judge of a perimeter run: whether each crossing of the perimeter was intercepted, and
//! what the run is judged by, whoever ran it (the offline simulator, the sim bridge, or a
//! recording judged again).
//!
//! The judge knows nothing of the law nor of how the world moves: it decides from positions
//! alone ([`oracle`]) whether a guard was under the intruder when it crossed, and keeps the
//! statistics of the contract ([`stats`]). The world (`world`) and the control loop over
//! emulated links (`links`) hand it what they saw; it never reaches back into them.
//!
//! # Layout
//! - [`oracle`]: crossings of the perimeter and whether each was intercepted.
//! - [`stats`]: what a run is judged by, accumulated step by step; [`referee`]: one step
//!   judged, the one place both the simulator and the re-judge judge their steps.
//! - [`alarms`]: the episodes of the alarms defenders raise over their own guarantee;
//!   [`late`]: the episodes a defender was late (measured by `links::lateness`).
//! - [`report`]: the report of the interface contract (JSON and text), with its `control`
//!   section ([`report::control`]).
//! - [`rejudge`]: a run judged again from its observed steps (a recording's report).

pub mod alarms;
pub mod late;
pub mod oracle;
pub mod referee;
pub mod rejudge;
pub mod report;
pub mod stats;

pub use late::LateEpisode;
