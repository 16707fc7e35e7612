//! One step of a run judged: the statistics of the state it starts from and of the controls
//! held over it, and every intruder's crossings over it, each marked with what was expected.
//!
//! The offline simulator (`world::simulation::Simulation`) and the re-judge of a recording
//! ([`crate::rejudge`]) both judge their steps here, so that a lockstep recording, which
//! observes every step, is judged by the very arithmetic that judged the run.
//!
//! Each intruder has an oracle of its own (an oracle remembers which side of each line its
//! intruder was last on); all share the guards. With several intruders (docs/multi-intruder.md)
//! the crossings of an intruder beyond the plan's layers are *outnumbered*, a miss of theirs
//! expected, but on the stretches of the plan's partial layer, which the next intruder's
//! crossings are guaranteed on.

use barrier::{Barriers, Polygon, Segment, Vec2};

use crate::oracle::{Crossing, Guard, Oracle, Standing, ON_STRETCH};
use crate::stats::Statistics;

/// What one step showed the judge.
#[derive(Debug, Clone, Copy)]
pub struct Step<'a> {
    /// When the step starts, s.
    pub time: f64,
    /// Its length, s.
    pub dt: f64,
    /// Each defender's barriers in the state the step starts from.
    pub barriers: &'a [Barriers],
    /// Each intruder's position at the start and at the end of the step, in the run's order;
    /// `None` when the step's motion was not seen (the last step of a recording cut short):
    /// only its state and controls are judged.
    pub intruders: Option<(&'a [Vec2], &'a [Vec2])>,
    /// Each defender's position at the start and at the end of the step.
    pub defenders: (&'a [Vec2], &'a [Vec2]),
    /// Where each defender stands over the step (late, alarmed); a missing entry: neither.
    pub standing: &'a [Standing],
}

/// The judge of a run's steps: the oracles, the statistics and the crossings so far.
#[derive(Debug, Clone)]
pub struct Referee {
    /// One per intruder, the first first.
    oracles: Vec<Oracle>,
    /// How many intruders have a layer of their own (the first ones).
    guarded: usize,
    /// The stretches of the plan's partial layer, which intruder `guarded` follows.
    partial: Vec<Segment>,
    stats: Statistics,
    crossings: Vec<Crossing>,
}

impl Referee {
    /// The judge of a run on `polygon` against `intruders` intruders, every one with a layer of
    /// its own, by the `guards`, from a state of barriers `initial`.
    pub fn new(polygon: &Polygon, guards: Vec<Guard>, intruders: usize, initial: &[Barriers]) -> Self {
        let oracle = Oracle::new(polygon, guards);
        Self {
            oracles: vec![oracle; intruders],
            guarded: intruders,
            partial: Vec::new(),
            stats: Statistics::with_intruders(initial, intruders),
            crossings: Vec::new(),
        }
    }

    /// The same judge where only the first `guarded` intruders have a layer of their own and
    /// the next one is guaranteed on the `partial` layer's stretches.
    pub fn with_layers(self, guarded: usize, partial: Vec<Segment>) -> Self {
        Self { guarded, partial, ..self }
    }

    /// The guards (every intruder's oracle has the same).
    pub fn guards(&self) -> &[Guard] {
        self.oracles.first().map_or(&[], Oracle::guards)
    }

    /// Replaces the guards when the assignments change during a run.
    pub fn set_guards(&mut self, guards: Vec<Guard>) {
        for oracle in &mut self.oracles {
            oracle.set_guards(guards.clone());
        }
    }

    pub fn statistics(&self) -> &Statistics {
        &self.stats
    }

    /// The statistics, for a caller whose fleet changes (a defender joins, or its record is
    /// put back as it was when it stopped guarding).
    pub fn statistics_mut(&mut self) -> &mut Statistics {
        &mut self.stats
    }

    /// Every crossing so far, in time order.
    pub fn crossings(&self) -> &[Crossing] {
        &self.crossings
    }

    /// Judges `step`, under `controls` held over it (each `(u, v_D)`, in the defenders'
    /// order); returns its crossings, in time order.
    pub fn judge(&mut self, step: Step<'_>, controls: impl IntoIterator<Item = (f64, f64)>) -> Vec<Crossing> {
        self.stats.record_tick(step.barriers, controls);
        let Some((from, to)) = step.intruders else { return Vec::new() };
        let mut crossings = Vec::new();
        for (j, oracle) in self.oracles.iter_mut().enumerate() {
            let (x_a0, x_a1) = (from[j], to[j]);
            self.stats.record_intruder_step(&(x_a1 - x_a0), step.dt);
            let seen = oracle.observe_with(step.time, step.dt, (&x_a0, &x_a1), step.defenders, step.standing);
            let guarded = |c: &Crossing| {
                j < self.guarded
                    || j == self.guarded && self.partial.iter().any(|s| s.distance_to(&c.point) <= ON_STRETCH)
            };
            crossings.extend(seen.into_iter().map(|c| Crossing {
                intruder: j,
                outnumbered: !guarded(&c),
                ..c
            }));
        }
        if self.oracles.len() > 1 {
            crossings.sort_by(|a, b| a.time.total_cmp(&b.time));
        }
        self.stats.record_crossings(&crossings);
        self.crossings.extend_from_slice(&crossings);
        crossings
    }

    /// The statistics including a last state of barriers `barriers`, without a step (the
    /// state a run ends in).
    pub fn final_statistics(&self, barriers: &[Barriers]) -> Statistics {
        let mut stats = self.stats.clone();
        stats.record_state(barriers);
        stats
    }
}
