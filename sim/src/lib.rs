//! The world the defenders guard, simulated: the intruder's motion, the defenders'
//! kinematics, the interception oracle that judges every perimeter crossing, the control loop
//! over emulated links, and the report of the interface contract. (Experiments on it and the
//! figures are the `lab` crate's.)
//!
//! The stepping ([`world::Simulation`]) takes the controls from its caller, so that one piece
//! of code serves both the offline simulator ([`run::run_offline`], which computes them with
//! the law in-process) and the networked sim bridge (whose controls come from agent
//! processes). The oracle ([`oracle`]) knows nothing of the law: it decides from positions
//! alone whether a guard was under the intruder when it crossed.
//!
//! # Layout
//! - [`motion`]: the intruder's motion models (lissajous at constant speed by RK4, waypoints,
//!   still, and the two below); [`adversary`]: an intruder that goes for the defenders'
//!   weakest point; [`replay`]: a logged track.
//! - [`oracle`]: crossings of the perimeter and whether each was intercepted.
//! - [`world`]: the state, one control period at a time; [`stats`]: what a run is judged by.
//! - [`run`]: the offline simulator; [`report`]: its report (JSON and text).
//! - [`trace`]: a decimated record of a run (what the figures are drawn from); [`rejudge`]: a
//!   run judged again from its observed steps (a recording's report).
//! - [`impair`]: a link's delay, jitter, loss and reordering, as a pure seeded model;
//!   [`control`]: the offline run with the control at its own period (zero-order hold) over
//!   impaired links, with the paper's law or the robust one; [`lateness`]: whether what a
//!   defender executes is fresh enough for its guarantee; [`alarms`]: the alarms defenders
//!   raise over their own guarantee, which an offline run raises on board (`aboard`).
//! - `testing` (with the `fixtures` feature): hand-built polygons and plans for unit tests.

mod aboard;
pub mod adversary;
mod ahead;
pub mod alarms;
pub mod control;
pub mod impair;
pub mod lateness;
pub mod motion;
pub mod oracle;
pub mod pincer;
pub mod rejudge;
pub mod replay;
pub mod report;
pub mod run;
pub mod stats;
pub mod trace;
pub mod world;

#[cfg(any(test, feature = "fixtures"))]
pub mod testing;
