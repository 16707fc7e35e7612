//! A run judged again from what was observed of it: the intruder's and the defenders'
//! positions at each observed step, the control each defender was sent and the law each one
//! held. `perimeter report` rebuilds a recorded run's report with it, judging each step where
//! the simulator judges its own ([`crate::referee`]), so that a lockstep recording, which
//! observes every step, gives the simulator's numbers.
//!
//! What an observation cannot give is said, not guessed: a lockstep bridge publishes the state
//! after its last step too, but when the observations stop short of the run's end (a recorder
//! stopped early) the last observed step is not judged, so that step's intruder motion, its
//! crossings and the final state's barriers are left out; [`Judged::unjudged_steps`] counts
//! such steps. A
//! recording that observes fewer steps than the world took (real time) is judged at the
//! resolution it has: each observed interval is one step of the oracle. (That a lockstep
//! recording gives the simulator's numbers is tested in the `world` crate, which has both.)
//!
//! The perimeter itself is not on the wire: [`perimeter_of`] rebuilds it from a plan's
//! stretches, which tile every side.

use barrier::{Barriers, GuardLaw, Polygon, Raised, Segment, Vec2};
use planner::scenario::FIRST_INTRUDER;

use crate::oracle::{Guard, Standing, ON_STRETCH};
use crate::referee::{Referee, Step};
use crate::report::{CrossingRecord, Names, Report};
use crate::stats::{DefenderStats, Statistics};

/// One defender at an observed step.
#[derive(Debug, Clone, PartialEq)]
pub struct DefenderAt {
    pub id: String,
    pub position: Vec2,
    /// The control it was sent for this step (`None`: none seen; the last one is held, as an
    /// actuator does).
    pub u: Option<f64>,
    /// Whether its executor measured it late over this step.
    pub late: bool,
    /// The monitors its agent had raised with that control (the command's alarms).
    pub raised: Raised,
}

/// The world at one observed step.
#[derive(Debug, Clone, PartialEq)]
pub struct Observed {
    pub tick: u64,
    /// Run time, s.
    pub time: f64,
    pub intruder: Vec2,
    /// The defenders that guard at this step.
    pub defenders: Vec<DefenderAt>,
}

/// A defender known to the judge, by index (indices never change, as in the simulator).
#[derive(Debug, Clone)]
struct Tracked {
    id: String,
    law: GuardLaw,
    side: usize,
    /// Where it was last observed.
    position: Vec2,
    /// The control it holds.
    u: f64,
}

/// The judge of one observed run.
pub struct Judge {
    polygon: Polygon,
    dt: f64,
    /// Judges every step; its statistics start at the first observed step.
    referee: Referee,
    tracked: Vec<Tracked>,
    crossings: Vec<CrossingRecord>,
    /// The step observed last, judged when the next one arrives.
    pending: Option<Observed>,
    /// Unguarded alarms by run time: `(since, [(side, stretch)])`.
    alarms: Vec<(f64, Vec<(usize, Segment)>)>,
    observed: u64,
}

/// What the judge gives back.
#[derive(Debug, Clone, PartialEq)]
pub struct Judged {
    pub report: Report,
    /// Steps of the run the observations did not let the oracle judge (the last one's
    /// motion is never observed).
    pub unjudged_steps: u64,
    /// Observed steps.
    pub observed_steps: u64,
}

/// Why a plan's stretches do not give a perimeter.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PerimeterError {
    #[error("the plan names no stretch on side {0}, so the perimeter cannot be rebuilt")]
    MissingSide(usize),
    #[error("sides {0} and {1} of the plan share no vertex")]
    Disjoint(usize, usize),
    #[error("the rebuilt perimeter is not a valid polygon: {0}")]
    Invalid(String),
}

/// The polygon whose sides the `stretches` (`(side, from, to)`) tile: vertex `k` is the end
/// that side `k` shares with side `k - 1`.
pub fn perimeter_of(stretches: &[(usize, Vec2, Vec2)]) -> Result<Polygon, PerimeterError> {
    let sides = stretches.iter().map(|s| s.0 + 1).max().unwrap_or(0);
    let ends = (0..sides).map(|k| side_ends(stretches, k).ok_or(PerimeterError::MissingSide(k)));
    let ends: Vec<(Vec2, Vec2)> = ends.collect::<Result<_, _>>()?;
    let near = |a: &Vec2, b: &Vec2| (a - b).norm() <= ON_STRETCH;
    let vertices = (0..sides)
        .map(|k| {
            let (a, b) = ends[k];
            let (p, q) = ends[(k + sides - 1) % sides];
            match (near(&a, &p) || near(&a, &q), near(&b, &p) || near(&b, &q)) {
                (true, false) => Ok(a),
                (false, true) => Ok(b),
                _ => Err(PerimeterError::Disjoint((k + sides - 1) % sides, k)),
            }
        })
        .collect::<Result<Vec<_>, _>>()?;
    Polygon::new(vertices).map_err(|err| PerimeterError::Invalid(err.to_string()))
}

/// The two ends of side `k`: the farthest apart of its stretches' ends.
fn side_ends(stretches: &[(usize, Vec2, Vec2)], k: usize) -> Option<(Vec2, Vec2)> {
    let points: Vec<Vec2> = stretches.iter().filter(|s| s.0 == k).flat_map(|s| [s.1, s.2]).collect();
    let mut best: Option<(f64, Vec2, Vec2)> = None;
    for (i, a) in points.iter().enumerate() {
        for b in &points[i + 1..] {
            let d = (a - b).norm();
            if best.is_none_or(|(e, _, _)| d > e) {
                best = Some((d, *a, *b));
            }
        }
    }
    best.map(|(_, a, b)| (a, b))
}

impl Judge {
    /// A judge for a run on `polygon` integrated with step `dt`.
    pub fn new(polygon: Polygon, dt: f64) -> Self {
        let referee = Referee::new(&polygon, Vec::new(), 1, &[]);
        Self {
            polygon,
            dt,
            referee,
            tracked: Vec::new(),
            crossings: Vec::new(),
            pending: None,
            alarms: Vec::new(),
            observed: 0,
        }
    }

    /// Defender `id` holds `law` on `side` from the next observed step on (a new defender
    /// gets the next index).
    pub fn hold(&mut self, id: &str, side: usize, law: GuardLaw) {
        match self.tracked.iter_mut().find(|t| t.id == id) {
            Some(t) => (t.law, t.side) = (law, side),
            None => {
                let position = law.neutral_position();
                self.tracked.push(Tracked { id: id.to_string(), law, side, position, u: 0.0 });
            }
        }
    }

    /// The unguarded alarms in force from run time `since`, each `(side, stretch)`.
    pub fn alarms(&mut self, since: f64, alarms: Vec<(usize, Segment)>) {
        self.alarms.push((since, alarms));
    }

    /// The next observed step (steps must come in tick order; an older or repeated one is
    /// ignored).
    pub fn observe(&mut self, step: Observed) {
        if self.pending.as_ref().is_some_and(|p| step.tick <= p.tick) {
            return;
        }
        self.observed += 1;
        match self.pending.take() {
            Some(previous) => self.judge_step(&previous, Some(&step)),
            None => self.begin(&step),
        }
        self.pending = Some(step);
    }

    /// The report of a run asked to last `duration` s that ended at tick `end` (when known:
    /// else at the last observed step).
    pub fn finish(mut self, duration: f64, end: Option<u64>) -> Judged {
        let last = self.pending.take();
        match &last {
            // The state after the run's last step (a lockstep bridge publishes it): only its
            // barriers count, as in the run's own final statistics.
            Some(last) if end.is_some_and(|end| last.tick >= end) => self.final_state(last),
            Some(last) => self.judge_step(last, None),
            None => {}
        }
        let stats = self.referee.statistics().clone();
        let end = end.unwrap_or_else(|| last.as_ref().map_or(0, |l| l.tick + 1));
        let unjudged_steps = end.saturating_sub(last.map_or(0, |l| l.tick));
        let mut report = self.report(&stats, duration);
        self.classify(&mut report);
        Judged { report, unjudged_steps, observed_steps: self.observed }
    }

    /// The state the run ended in: its barriers, no step.
    fn final_state(&mut self, last: &Observed) {
        self.place(last);
        let barriers = self.barriers(last);
        self.referee.statistics_mut().record_state(&barriers);
    }

    /// The first step: the initial state's statistics.
    fn begin(&mut self, step: &Observed) {
        self.place(step);
        let initial: Vec<Barriers> = self.barriers(step);
        let mut stats = Statistics::new(&initial);
        for (d, t) in stats.defenders.iter_mut().zip(&self.tracked) {
            if !step.defenders.iter().any(|o| o.id == t.id) {
                d.min_h = f64::INFINITY;
            }
        }
        *self.referee.statistics_mut() = stats;
    }

    /// Judges the step from `from` to `to` (`None`: not observed; only the state and
    /// controls of `from` are recorded).
    fn judge_step(&mut self, from: &Observed, to: Option<&Observed>) {
        self.place(from);
        for d in &from.defenders {
            if let (Some(u), Some(t)) = (d.u, self.tracked.iter_mut().find(|t| t.id == d.id)) {
                t.u = u;
            }
        }
        let barriers = self.barriers(from);
        let guarding: Vec<bool> =
            self.tracked.iter().map(|t| from.defenders.iter().any(|d| d.id == t.id)).collect();
        let controls: Vec<(f64, f64)> = self
            .tracked
            .iter()
            .zip(&guarding)
            .map(|(t, &g)| (if g { t.u } else { 0.0 }, t.law.defender().v_d()))
            .collect();
        let n = self.tracked.len();
        let stats = self.referee.statistics_mut();
        while stats.defenders.len() < n {
            stats.defenders.push(DefenderStats { min_h: f64::INFINITY, max_u_ratio: 0.0, interceptions: 0 });
        }
        let before: Vec<Vec2> = self.tracked.iter().map(|t| t.position).collect();
        let Some(to) = to else {
            let step = Step {
                time: from.time,
                dt: self.dt,
                barriers: &barriers,
                intruders: None,
                defenders: (&before, &before),
                standing: &[],
            };
            self.referee.judge(step, controls);
            return;
        };
        let dt = self.dt * (to.tick - from.tick) as f64;
        self.referee.set_guards(self.guards(&guarding));
        let after: Vec<Vec2> = self
            .tracked
            .iter()
            .map(|t| to.defenders.iter().find(|d| d.id == t.id).map_or(t.position, |d| d.position))
            .collect();
        let standing: Vec<Standing> = self
            .tracked
            .iter()
            .map(|t| {
                from.defenders
                    .iter()
                    .find(|d| d.id == t.id)
                    .map_or_else(Standing::default, |d| Standing { late: d.late, raised: d.raised })
            })
            .collect();
        let step = Step {
            time: from.time,
            dt,
            barriers: &barriers,
            intruders: Some((&[from.intruder], &[to.intruder])),
            defenders: (&before, &after),
            standing: &standing,
        };
        let crossings = self.referee.judge(step, controls);
        if !crossings.is_empty() {
            let ids: Vec<&str> = self.tracked.iter().map(|t| t.id.as_str()).collect();
            let names = Names { defenders: &ids, intruders: &[FIRST_INTRUDER] };
            self.crossings.extend(crossings.iter().map(|c| CrossingRecord::new(c, &names)));
        }
    }

    /// Moves every observed defender to its observed position.
    fn place(&mut self, step: &Observed) {
        for d in &step.defenders {
            if let Some(t) = self.tracked.iter_mut().find(|t| t.id == d.id) {
                t.position = d.position;
            }
        }
    }

    /// Each tracked defender's barriers at `step` (infinite for one that does not guard then,
    /// so that it moves no statistic).
    fn barriers(&self, step: &Observed) -> Vec<Barriers> {
        self.tracked
            .iter()
            .map(|t| match step.defenders.iter().any(|d| d.id == t.id) {
                true => t.law.barriers(&t.position, &step.intruder),
                false => Barriers { h_l: f64::INFINITY, h_r: f64::INFINITY },
            })
            .collect()
    }

    fn guards(&self, guarding: &[bool]) -> Vec<Guard> {
        self.tracked
            .iter()
            .zip(guarding)
            .map(|(t, &g)| {
                let s = t.law.defender().s();
                match g {
                    true => Guard { side: t.side, stretch: *t.law.segment(), s },
                    false => Guard::unassigned(s, t.position),
                }
            })
            .collect()
    }

    fn report(&self, stats: &Statistics, duration: f64) -> Report {
        let ids: Vec<&str> = self.tracked.iter().map(|t| t.id.as_str()).collect();
        let names = Names { defenders: &ids, intruders: &[FIRST_INTRUDER] };
        Report::from_statistics(stats, &names, self.crossings.clone(), self.dt, duration)
    }

    /// A miss is expected on a stretch alarmed as unguarded at that instant, or on a late
    /// one (as the sim bridge classifies them).
    fn classify(&self, report: &mut Report) {
        let mut expected = 0;
        for c in report.crossing_events.iter_mut().filter(|c| c.defender.is_none()) {
            let alarmed = self.alarmed_at(c.time, c.side, Vec2::from(c.point));
            c.covered = !alarmed;
            expected += usize::from(alarmed || c.late);
        }
        report.missed_expected = expected;
        report.missed_unexpected = report.missed - expected;
    }

    fn alarmed_at(&self, time: f64, side: usize, point: Vec2) -> bool {
        let in_force = self.alarms.iter().rev().find(|(at, _)| *at <= time).map(|(_, a)| a.as_slice());
        in_force
            .unwrap_or(&[])
            .iter()
            .any(|(s, stretch)| *s == side && stretch.distance_to(&point) <= ON_STRETCH)
    }

    /// The perimeter judged on.
    pub fn polygon(&self) -> &Polygon {
        &self.polygon
    }
}
