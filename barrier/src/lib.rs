//! The mathematics of Guerrero-Bonilla & Dimarogonas, *Perimeter surveillance based on
//! set-invariance*, and nothing else: no I/O, no time, no networking.
//!
//! Every equation of the paper that the project uses lives here exactly once, as a function
//! whose doc comment cites its number. The rest of the workspace (planner, agents,
//! simulator) calls these functions and never re-derives them.
//!
//! # Layout
//! - [`equations`]: one function per numbered equation, on plain numbers and points.
//! - [`params`]: validated parameters ([`IntruderLimits`], [`DefenderParams`]) and the typed
//!   [`ParamError`] that explains why a set of parameters cannot be used.
//! - [`law`]: [`GuardLaw`], one defender bound to one stretch with its gain: barrier
//!   values, the clamped control law, detection distances, the best initial position.
//! - [`robust`]: the latency-robust law ([`RobustGuardLaw`]) and its bounds.
//! - [`dynamics`]: the acceleration-limited law ([`AccelGuardLaw`]), its bounds, and what a
//!   defender knows of its own velocity ([`VelocityEstimate`]).
//! - [`either`]: [`Law`], whichever of the three a defender runs.
//! - [`monitors`]: the premises of the guarantee, watched ([`Monitors`]).
//! - [`onboard`]: what a defender computes on board ([`Onboard`]): the law on its velocity
//!   estimate, and the monitors' findings; the agents and the offline simulator share it.
//! - [`geometry`]: points, segments, polygon validation and segment intersection.
//!
//! Reading notes: the extraction of the paper has typos; this crate follows
//! `docs/paper-notes.md` (notably the corrected form of (60), and the clamp of the law
//! to `[-v_D, v_D]` outside `C`).

pub mod dynamics;
pub mod either;
pub mod equations;
pub mod geometry;
pub mod law;
pub mod monitors;
pub mod onboard;
pub mod params;
pub mod robust;

pub use dynamics::{AccelError, AccelGuardLaw, VelocityBounds, VelocityEstimate};
pub use either::{Law, Tolerance};
pub use geometry::{Polygon, PolygonError, Segment, Vec2};
pub use law::{Barriers, GuardLaw};
pub use monitors::{Findings, Monitor, Monitors, Raised};
pub use onboard::{Decision, Onboard};
pub use params::{DefenderParams, IntruderLimits, ParamError};
pub use robust::{Budget, RobustError, RobustGuardLaw};
