//! The world the defenders guard, simulated: the intruder's motion, the defenders'
//! kinematics and the assignments that change during a run, stepped one control period at a
//! time; and the offline simulator, which steps it under the law computed on board. (The
//! judging is the `judge` crate's, the control loop over emulated links the `links` crate's,
//! experiments on it and the figures the `lab` crate's.)
//!
//! The stepping ([`simulation::Simulation`]) takes the controls from its caller, so that one
//! piece of code serves the offline simulator ([`run::run_offline`], which computes them with
//! the law in-process), the control loop over emulated links, and the networked sim bridge
//! (whose controls come from agent processes). Each step is judged by the judge's oracle,
//! which knows nothing of the law.
//!
//! # Layout
//! - [`motion`]: the intruder's motion models (lissajous at constant speed by RK4, waypoints,
//!   still, and the three below); [`adversary`]: an intruder that goes for the defenders'
//!   weakest point; [`pincer`]: two intruders at the two ends of one stretch; [`replay`]: a
//!   logged track.
//! - [`simulation`]: the state, one control period at a time, with runtime membership.
//! - [`aboard`]: each defender's law on board, with its monitors, as its agent runs it.
//! - [`run`]: the offline simulator; [`trace`]: a decimated record of a run (what the figures
//!   are drawn from).
//! - `testing` (with the `fixtures` feature): hand-built polygons and plans for unit tests.

pub mod aboard;
pub mod adversary;
mod ahead;
pub mod motion;
pub mod pincer;
pub mod replay;
pub mod run;
pub mod simulation;
pub mod trace;

#[cfg(any(test, feature = "fixtures"))]
pub mod testing;

#[cfg(test)]
mod rejudge_tests;
