//! Experiments on the simulator, and the figures of runs and experiments. What the world is
//! and how a run is judged is `sim`'s; this crate asks questions of it and draws the answers.
//!
//! # Layout
//! - [`sweep`]: the offline run over a range of latencies and control periods, with the
//!   paper's law and the robust law on the same links (`perimeter sweep`, docs/sweep.md).
//! - [`layer_sweep`]: the offline run over the number of intruders at once and the fleet's
//!   size (`perimeter sweep --intruders`, docs/multi-intruder.md).
//! - [`accel_sweep`]: the offline run over the robots' acceleration limit, the scenario's plan
//!   not knowing it against a plan made for it (`perimeter sweep --accels`,
//!   docs/robust-control.md section 17).
//! - [`plots`]: SVG figures: the paper's Figs. 2-4 from a run's trace (`--plots`), and a
//!   sweep's missed crossings and true `min h` against latency.

pub mod accel_sweep;
pub mod layer_sweep;
pub mod plots;
pub mod sweep;
