//! The scenario file of the interface contract (`docs/design.md`, Part B), parsed and
//! validated.
//!
//! Parsing is in two steps so that each error can say exactly what is wrong: [`raw`] reads
//! the TOML into structs that mirror the file (unknown keys, missing fields, wrong types and
//! syntax errors come out with their line and column), then [`validate`] turns those into a
//! [`Scenario`] (non-finite numbers, the paper's assumptions, geometry), naming the field and
//! the defender at fault.
//!
//! Placements are checked with the contract's absolute tolerance of 1e-3
//! ([`COORDINATE_TOLERANCE`]): both points of a `segment` must be that close to one side;
//! they are then projected onto it, snapped to a vertex that is that close, and ordered like
//! the side. A `position` must be that close to its segment and is projected onto it.

mod raw;
mod track;
mod validate;

use std::path::{Path, PathBuf};

use barrier::robust::Budget;
use barrier::{DefenderParams, IntruderLimits, Polygon, Segment, Vec2};

/// The id of the first intruder, the one `[intruder.motion]` describes.
pub const FIRST_INTRUDER: &str = "i1";

/// The absolute tolerance of the contract for coordinates that must lie on a side or on a
/// segment.
pub const COORDINATE_TOLERANCE: f64 = 1e-3;

impl Scenario {
    /// Parses and validates a scenario file's text. `origin` (a path, or any name) starts
    /// every error message, and the files the scenario names (a `replay` motion's track) are
    /// read relative to `origin`'s directory.
    pub fn parse(text: &str, origin: &str) -> Result<Scenario, ScenarioError> {
        let in_origin = |message: String| ScenarioError::Invalid(format!("{origin}: {message}"));
        let raw = raw::from_toml(text).map_err(in_origin)?;
        let base = Path::new(origin).parent().unwrap_or(Path::new(""));
        validate::scenario(raw, base).map_err(in_origin)
    }

    /// Reads and parses the scenario file at `path`.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| ScenarioError::Invalid(format!("cannot read {}: {e}", path.display())))?;
        Self::parse(&text, &path.display().to_string())
    }
}

impl MotionSpec {
    /// How far (m) an adversarial intruder runs on past the perimeter after a crossing, when
    /// the file does not say.
    pub const DEFAULT_ADVERSARY_DEPTH: f64 = 1.0;

    /// An adversarial intruder from `start` at `speed`, with the file's defaults for the
    /// rest (re-aimed every step, [`MotionSpec::DEFAULT_ADVERSARY_DEPTH`]).
    pub fn adversary_from(start: Vec2, speed: f64, seed: u64) -> MotionSpec {
        MotionSpec::Adversarial { start, speed, seed, reaim_every: 1, depth: Self::DEFAULT_ADVERSARY_DEPTH }
    }

    /// Where the intruder is at `t = 0`: for a Lissajous curve
    /// `center + (a_x cos(f_x θ0), a_y sin(f_y θ0))`, else the first waypoint, the position,
    /// the adversary's start or the track's first sample.
    ///
    /// # Panics
    /// On a `Waypoints` motion without points or a `Replay` without samples, which
    /// [`Scenario::parse`] never produces.
    pub fn initial_position(&self) -> Vec2 {
        match self {
            MotionSpec::Lissajous { amplitude, frequency, center, theta0, .. } => {
                center
                    + Vec2::new(
                        amplitude[0] * (frequency[0] * theta0).cos(),
                        amplitude[1] * (frequency[1] * theta0).sin(),
                    )
            }
            MotionSpec::Waypoints { points, .. } => {
                *points.first().expect("a waypoints motion has at least one point (validated)")
            }
            MotionSpec::Still { position } => *position,
            MotionSpec::Adversarial { start, .. } | MotionSpec::Pincer { start, .. } => *start,
            MotionSpec::Replay { track, .. } => {
                track.first().expect("a replay track has at least one sample (validated)").position
            }
        }
    }
}

/// A validated scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    pub name: Option<String>,
    pub limits: IntruderLimits,
    /// The first intruder's motion (id [`FIRST_INTRUDER`]), for the simulators; `None` when
    /// the file has none.
    pub motion: Option<MotionSpec>,
    /// `[[intruder.extra]]`: the further intruders of the simulators, in file order (never
    /// without `motion`).
    pub extra: Vec<ExtraIntruder>,
    /// `intruder.simultaneous`: how many intruders the plan must guarantee at once, the number
    /// of layers (`docs/multi-intruder.md`); at least 1.
    pub simultaneous: usize,
    /// `intruder.partial_layer`: the defenders the `simultaneous` covers do not need form one
    /// further, partial layer (layer `simultaneous`), on whose stretches one intruder more is
    /// still guaranteed, instead of raising the covers' margins (`docs/multi-intruder.md`).
    pub partial_layer: bool,
    /// `intruder.cover_margin`, only with `partial_layer`: a defender leaves a cover for the
    /// partial layer only while its stretch keeps this smallest margin `1 - ℓ/ℓ*`, and the
    /// partial layer is planned at it. `None`: the best smallest margin the covers' search
    /// reaches, so that the covers give up nothing of it.
    pub cover_margin: Option<f64>,
    pub polygon: Polygon,
    pub defenders: Vec<DefenderSpec>,
    pub sim: SimSettings,
    /// `[control]`: the agents' control period `Δt` and the largest intruder-sample age `τ`
    /// they are planned for, with the tracker's accuracy `intruder.position_error`
    /// (`docs/robust-control.md`; the pose is taken as exact). `None`: the paper's
    /// continuous-time law, planned with the nominal capacity (25).
    pub control: Option<Budget>,
    /// `intruder.position_error`: how far (m) a tracker's sample may be from the intruder's
    /// true position (0 when the file does not say). It is in `control`'s tightening, which it
    /// needs (docs/robust-control.md section 13).
    pub position_error: f64,
}

/// A further intruder: its id (never [`FIRST_INTRUDER`]) and its motion.
#[derive(Debug, Clone, PartialEq)]
pub struct ExtraIntruder {
    pub id: String,
    pub motion: MotionSpec,
}

/// The layers a plan is asked for: `covers` complete covers (`intruder.simultaneous`) and,
/// with `partial` (`intruder.partial_layer`), the partial layer after them, layer `covers`,
/// for which the covers keep `cover_margin` (`intruder.cover_margin`; docs/multi-intruder.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Layering {
    pub covers: usize,
    pub partial: bool,
    pub cover_margin: Option<f64>,
}

impl Layering {
    /// `covers` complete covers and no partial layer.
    pub fn covers(covers: usize) -> Self {
        Self { covers, partial: false, cover_margin: None }
    }

    /// How many layers, the partial one included.
    pub fn count(self) -> usize {
        self.covers + usize::from(self.partial)
    }
}

/// The first intruder ([`FIRST_INTRUDER`], when there is a motion), then the further ones, each
/// with its id: [`Scenario::intruders`], and the validation's view before the scenario is built.
fn intruders_of<'a>(
    first: Option<&'a MotionSpec>,
    extra: &'a [ExtraIntruder],
) -> Vec<(&'a str, &'a MotionSpec)> {
    let first = first.map(|m| (FIRST_INTRUDER, m));
    first.into_iter().chain(extra.iter().map(|e| (e.id.as_str(), &e.motion))).collect()
}

impl Scenario {
    /// Every intruder of the file with its id, the first ([`FIRST_INTRUDER`]) first; empty
    /// when the file has no motion.
    pub fn intruders(&self) -> Vec<(&str, &MotionSpec)> {
        intruders_of(self.motion.as_ref(), &self.extra)
    }

    /// The layers the file asks for.
    pub fn layering(&self) -> Layering {
        Layering { covers: self.simultaneous, partial: self.partial_layer, cover_margin: self.cover_margin }
    }

    /// Where every intruder starts, in the order of [`Scenario::intruders`]: what the
    /// detection condition is checked against.
    pub fn intruder_starts(&self) -> Vec<Vec2> {
        self.intruders().iter().map(|(_, m)| m.initial_position()).collect()
    }
}

/// One defender of the fleet.
#[derive(Debug, Clone, PartialEq)]
pub struct DefenderSpec {
    pub id: String,
    pub params: DefenderParams,
    /// The explicit stretch, when the file gives one; otherwise the planner places it.
    pub placement: Option<Placement>,
    /// `max_accel`: how fast (m/s^2) the robot changes its speed along its side; `None`: at
    /// once, the paper's (2). With it the defender runs the acceleration-limited law
    /// (docs/robust-control.md sections 13-17).
    pub max_accel: Option<f64>,
}

impl DefenderSpec {
    /// A defender the planner places, with the paper's instant velocity.
    pub fn new(id: impl Into<String>, params: DefenderParams) -> Self {
        Self { id: id.into(), params, placement: None, max_accel: None }
    }
}

/// An explicit stretch, projected onto its side and oriented like the side (from vertex
/// `side` towards vertex `side + 1`), so that `l̂` is the side's direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    pub side: usize,
    pub segment: Segment,
    /// The initial position, projected onto the segment; `None` lets the planner choose it.
    pub position: Option<Vec2>,
    /// The layer (`0..simultaneous`) the stretch belongs to; 0 when the file does not say.
    pub layer: usize,
}

/// The intruder motions of the contract.
#[derive(Debug, Clone, PartialEq)]
pub enum MotionSpec {
    /// `x = center + (a_x cos(f_x θ), a_y sin(f_y θ))`, with `θ̇` such that the speed is
    /// constant (paper-notes 3).
    Lissajous { amplitude: [f64; 2], frequency: [f64; 2], center: Vec2, theta0: f64, speed: f64 },
    /// Straight lines through the points at constant speed; optionally back to the first.
    /// `points` is never empty (validated).
    Waypoints { points: Vec<Vec2>, speed: f64, repeat: bool },
    /// The intruder stands still.
    Still { position: Vec2 },
    /// An intruder that tries: from `start`, at `speed` (at most `v_A`), always heading for the
    /// point of the perimeter where the defenders are weakest (the largest deficit between
    /// the time a defender needs to get its guard over it and the time the intruder needs to
    /// reach it), re-aimed every `reaim_every` integration steps; after each crossing it runs
    /// `depth` on past the perimeter before it attacks again. Ties are broken by a random
    /// generator seeded with `seed`, so runs are reproducible (the simulator's
    /// `sim::adversary`).
    Adversarial { start: Vec2, speed: f64, seed: u64, reaim_every: u32, depth: f64 },
    /// One intruder of a coordinated pair (docs/multi-intruder.md): from `start`, with its
    /// partner starting at `partner`, it goes for the `end` of the stretch the defenders cover
    /// least (largest `ℓ - 2s`), timed to arrive with its partner at the other end, runs `depth`
    /// on past the perimeter and stops (the simulator's `sim::pincer`). Every pincer has one
    /// partner in the file: the pincer that starts at its `partner`, has it as its `partner`
    /// and takes the other end (validated).
    Pincer { start: Vec2, partner: Vec2, end: PincerEnd, speed: f64, depth: f64 },
    /// Timestamped positions, as a tracker logs them, linearly interpolated; `t = 0` of the
    /// run is the first sample's time, and the intruder stays at the last sample after it.
    /// `track` is never empty, its times increase strictly and no two consecutive samples
    /// are further apart than `v_A` allows (validated). `file` is the track's path, as
    /// resolved against the scenario file's directory.
    Replay { file: PathBuf, track: Vec<TrackPoint> },
}

/// Which end of the attacked stretch a pincer goes for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PincerEnd {
    /// The stretch's `x_L`.
    Left,
    /// The stretch's `x_R`.
    Right,
}

/// One sample of a replayed track: where the intruder was `time` seconds after the track's
/// first sample (the tracker's own clock offset is dropped; see `scenario/track.rs`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackPoint {
    pub time: f64,
    pub position: Vec2,
}

/// `[sim]`: duration and integration step (also the control period), in seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimSettings {
    pub duration: f64,
    pub dt: f64,
}

/// Why a scenario file cannot be used. Each message is one sentence naming what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    #[error("{0}")]
    Invalid(String),
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod control_tests;

#[cfg(test)]
mod motion_tests;

#[cfg(test)]
mod intruder_tests;
