//! The view's state: every message the view hears, folded into what it shows. Pure (no
//! network, no clock): the Zenoh shell hands it decoded [`ViewEvent`]s with the time they
//! arrived, the HTTP layer asks it for a [`Snapshot`]. The site itself is the one fold of
//! `protocol::site` (so a lease shows once its defender holds it, as everywhere else); the
//! view adds only what it draws over time, the traces of h and the intruders' trails, on the
//! run's clock taken from the messages themselves.
//!
//! Each source says something of its own: the world (sim bridge, or tracker and drivers)
//! where everyone is; the coordinator the plan, the leases and the alarms (and, in its status,
//! all of it at once, for a view started mid-run); the agents their barrier values and whether
//! they are degraded; the drivers whether a loop runs late; liveliness tokens who is alive.

use std::collections::{BTreeMap, VecDeque};

use protocol::messages::IntruderSample;
use protocol::site::{DefenderSite, SiteState};
use protocol::{DefenderId, IntruderId, Msg};

use super::snapshot::{
    sides_from_points, sides_of_polygon, DefenderSnapshot, IntruderSnapshot, LeaseView, Snapshot,
};

/// The run time between two points of a defender's trace of h, s.
const TRACE_STEP: f64 = 0.1;
/// How much run time a trace of h covers, s.
const TRACE_SPAN: f64 = 5.0;
/// The run time between two points of the intruder's trail, s.
const TRAIL_STEP: f64 = 0.02;
/// How much run time the intruder's trail covers, s.
const TRAIL_SPAN: f64 = 0.5;
/// The id the view gives the first intruder (`i1`), as it did when the protocol had one,
/// unnamed; every other track is shown under its own id.
pub const INTRUDER_ID: &str = "intruder";

/// What the view hears, decoded.
#[derive(Debug, Clone)]
pub enum ViewEvent {
    /// A message of the site (boxed: a message is much larger than a liveliness change).
    Heard(Box<Msg>),
    /// A defender's liveliness token appeared (`true`) or vanished.
    Alive(DefenderId, bool),
}

/// Recent points of a time series, one every `step` of run time, over `span`.
#[derive(Debug, Clone, Default)]
struct Series<T> {
    points: VecDeque<(f64, T)>,
}

impl<T: Copy> Series<T> {
    /// Adds `value` at `time` if `step` has passed since the newest point; forgets what is older
    /// than `span`. A time before the newest point starts the series again (a new run).
    fn push(&mut self, time: f64, value: T, step: f64, span: f64) {
        match self.points.back() {
            Some(&(last, _)) if time < last => self.points.clear(),
            Some(&(last, _)) if time < last + step => return,
            _ => {}
        }
        self.points.push_back((time, value));
        while self.points.front().is_some_and(|&(t, _)| t < time - span) {
            self.points.pop_front();
        }
    }
}

/// What the view shows of one defender: the site's word, and its trace of h.
fn defender_snapshot(
    id: &DefenderId,
    d: &DefenderSite,
    trace: Option<&Series<[f64; 2]>>,
) -> DefenderSnapshot {
    DefenderSnapshot {
        id: id.to_string(),
        position: d.pose.as_ref().map(|p| p.position),
        lease: d.held.as_ref().and_then(|held| held.stretch()).map(LeaseView::from),
        h: d.h(),
        alive: d.alive(),
        degraded: d.degraded(),
        late: d.late(),
        budget_exceeded: d.budget_exceeded(),
        alarms: d.command.as_ref().map(|c| c.alarms.clone()).unwrap_or_default(),
        trace: trace.map_or_else(Vec::new, |t| t.points.iter().map(|&(t, [l, r])| [t, l, r]).collect()),
    }
}

/// Everything the view knows: the site, folded once ([`SiteState`]), and the recent traces
/// and trails it draws.
#[derive(Debug, Clone, Default)]
pub struct ViewState {
    polygon: Option<Vec<[f64; 2]>>,
    site: SiteState,
    /// Each defender's recent barrier values, on the run's clock.
    traces: BTreeMap<DefenderId, Series<[f64; 2]>>,
    /// Each track's recent positions, on the run's clock.
    trails: BTreeMap<IntruderId, Series<[f64; 2]>>,
    changed: bool,
}

impl ViewState {
    /// A view of the polygon with these vertices (`None`: sides from the plan).
    pub fn new(polygon: Option<Vec<[f64; 2]>>) -> Self {
        Self { polygon, changed: true, ..Self::default() }
    }

    /// Folds one event in, heard at `at` (the view's clock, s).
    pub fn apply(&mut self, event: ViewEvent, at: f64) {
        self.changed = true;
        match event {
            ViewEvent::Heard(msg) => {
                self.draw(&msg);
                self.site.apply(&msg, at);
            }
            ViewEvent::Alive(id, alive) => self.site.liveliness(&id, alive, at),
        }
    }

    /// Whether anything was folded in since the last call.
    pub fn take_changed(&mut self) -> bool {
        std::mem::take(&mut self.changed)
    }

    /// Extends the traces and trails a message adds to.
    fn draw(&mut self, msg: &Msg) {
        match msg {
            Msg::World(world) => world.samples().for_each(|sample| self.trail(sample)),
            Msg::IntruderSample(sample) => self.trail(sample),
            Msg::Command(c) => self.traces.entry(c.defender.clone()).or_default().push(
                c.sample_time,
                [c.h_l, c.h_r],
                TRACE_STEP,
                TRACE_SPAN,
            ),
            _ => {}
        }
    }

    fn trail(&mut self, sample: &IntruderSample) {
        let trail = self.trails.entry(sample.intruder.clone()).or_default();
        trail.push(sample.time, sample.position, TRAIL_STEP, TRAIL_SPAN);
    }

    /// What the view shows now; `dropped` counts the undecodable messages.
    pub fn snapshot(&self, dropped: u64) -> Snapshot {
        Snapshot {
            run_time: self.site.run_time(),
            epoch: self.site.plan().map(|p| p.epoch),
            polygon: self.polygon.clone(),
            sides: match &self.polygon {
                Some(vertices) => sides_of_polygon(vertices),
                None => sides_from_points(self.points_on_sides()),
            },
            defenders: self
                .site
                .defenders()
                .map(|(id, d)| defender_snapshot(id, d, self.traces.get(id)))
                .collect(),
            intruders: self.intruder_snapshots(),
            alarms: self.site.alarms().map(|(_, a)| a.to_vec()).unwrap_or_default(),
            dropped,
        }
    }

    /// Every track, the first intruder first, then by id.
    fn intruder_snapshots(&self) -> Vec<IntruderSnapshot> {
        let first = self.site.tracks().filter(|(id, _)| id.is_first());
        let others = self.site.tracks().filter(|(id, _)| !id.is_first());
        first.chain(others).map(|(id, sample)| self.intruder_snapshot(id, sample)).collect()
    }

    /// Every point the plan, the leases and the alarms place on a side.
    fn points_on_sides(&self) -> Vec<(u32, [f64; 2])> {
        let mut points = Vec::new();
        if let Some(plan) = self.site.plan() {
            points.extend(plan.assignments.iter().flat_map(|a| [(a.side, a.from), (a.side, a.to)]));
            points.extend(plan.uncovered.iter().flat_map(|u| [(u.side, u.from), (u.side, u.to)]));
        }
        let leases = self.site.defenders().filter_map(|(_, d)| d.held.as_ref()?.stretch());
        points.extend(leases.flat_map(|l| [(l.side, l.from), (l.side, l.to)]));
        if let Some((_, alarms)) = self.site.alarms() {
            points.extend(alarms.iter().flat_map(|a| [(a.side, a.from), (a.side, a.to)]));
        }
        points
    }

    /// What the view shows of one track: the first intruder as [`INTRUDER_ID`], the others by id.
    fn intruder_snapshot(&self, id: &IntruderId, sample: &IntruderSample) -> IntruderSnapshot {
        IntruderSnapshot {
            id: if id.is_first() { INTRUDER_ID.to_string() } else { id.to_string() },
            position: sample.position,
            time: sample.time,
            trail: self.trails.get(id).map_or_else(Vec::new, |t| t.points.iter().map(|&(_, p)| p).collect()),
        }
    }
}

#[cfg(test)]
#[path = "state_tests.rs"]
mod tests;
