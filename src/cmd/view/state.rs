//! The view's state: every message the view hears, folded into what it shows. Pure (no
//! network, no clock): the Zenoh layer hands it decoded [`ViewEvent`]s, the HTTP layer asks it
//! for a [`Snapshot`]. Times are the run's clock, taken from the messages themselves.
//!
//! Each source says something of its own: the world (sim bridge, or tracker and drivers)
//! where everyone is; the coordinator the plan, the leases and the alarms (and, in its status,
//! all of it at once, for a view started mid-run); the agents their barrier values and whether
//! they are degraded; the drivers whether a loop runs late; liveliness tokens who is alive.

use std::collections::{BTreeMap, VecDeque};

use protocol::messages::{
    Alarm, AlarmReason, Alarms, Command, Epoch, IntruderSample, Lateness, Lease, PlanAnnouncement, Pose,
    SimClock, StatusReport, World,
};
use protocol::{DefenderId, IntruderId};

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
    World(World),
    Intruder(IntruderSample),
    Pose(Pose),
    Lease(Lease),
    Alarms(Alarms),
    Command(Command),
    Lateness(Lateness),
    /// A defender's liveliness token appeared (`true`) or vanished.
    Alive(DefenderId, bool),
    Plan(PlanAnnouncement),
    Status(StatusReport),
    Clock(SimClock),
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

/// One defender, as far as the view knows.
#[derive(Debug, Clone, Default)]
struct Defender {
    position: Option<[f64; 2]>,
    /// The newest lease epoch heard, and its stretch (`None`: revoked).
    lease: Option<(Epoch, Option<LeaseView>)>,
    h: Option<[f64; 2]>,
    /// From its liveliness token, once heard; it overrides the coordinator's word.
    token: Option<bool>,
    /// What the coordinator's status said.
    reported_alive: bool,
    degraded: bool,
    late: Option<bool>,
    budget_exceeded: Option<bool>,
    /// Its agent's own alarms with its newest command.
    alarms: Vec<AlarmReason>,
    trace: Series<[f64; 2]>,
}

impl Defender {
    /// Takes a lease at least as new as the one held; at the same epoch a stretch with its
    /// guard (from a lease message) is kept over one without (from the status).
    fn offer_lease(&mut self, epoch: Epoch, stretch: Option<LeaseView>) {
        let take = match &self.lease {
            None => true,
            Some((held, _)) if epoch > *held => true,
            Some((held, view)) => {
                epoch == *held && view.as_ref().is_none_or(|v| v.guard.is_none()) && stretch.is_some()
            }
        };
        if take {
            self.lease = Some((epoch, stretch));
        }
    }

    fn snapshot(&self, id: &DefenderId) -> DefenderSnapshot {
        DefenderSnapshot {
            id: id.to_string(),
            position: self.position,
            lease: self.lease.as_ref().and_then(|(_, view)| view.clone()),
            h: self.h,
            alive: self.token.unwrap_or(self.reported_alive),
            degraded: self.degraded,
            late: self.late,
            budget_exceeded: self.budget_exceeded,
            alarms: self.alarms.clone(),
            trace: self.trace.points.iter().map(|&(t, [l, r])| [t, l, r]).collect(),
        }
    }
}

/// The newest intruder sample and its trail.
#[derive(Debug, Clone, Default)]
struct Intruder {
    latest: Option<(f64, [f64; 2])>,
    trail: Series<[f64; 2]>,
}

/// Everything the view knows.
#[derive(Debug, Clone, Default)]
pub struct ViewState {
    polygon: Option<Vec<[f64; 2]>>,
    plan: Option<PlanAnnouncement>,
    defenders: BTreeMap<DefenderId, Defender>,
    /// Every track seen, by its id.
    intruders: BTreeMap<IntruderId, Intruder>,
    alarms: Option<(Epoch, Vec<Alarm>)>,
    run_time: Option<f64>,
    changed: bool,
}

impl ViewState {
    /// A view of the polygon with these vertices (`None`: sides from the plan).
    pub fn new(polygon: Option<Vec<[f64; 2]>>) -> Self {
        Self { polygon, changed: true, ..Self::default() }
    }

    /// Folds one event in.
    pub fn apply(&mut self, event: ViewEvent) {
        self.changed = true;
        match event {
            ViewEvent::World(world) => {
                world.samples().for_each(|sample| self.intruder_at(sample));
                world.poses.iter().for_each(|pose| self.pose(pose));
            }
            ViewEvent::Intruder(sample) => self.intruder_at(&sample),
            ViewEvent::Pose(pose) => self.pose(&pose),
            ViewEvent::Lease(lease) => self.lease(lease),
            ViewEvent::Alarms(alarms) => self.alarms_in_force(alarms.epoch, alarms.alarms),
            ViewEvent::Command(command) => self.command(&command),
            ViewEvent::Lateness(report) => self.defender(&report.defender).late = Some(report.late),
            ViewEvent::Alive(id, alive) => self.defender(&id).token = Some(alive),
            ViewEvent::Plan(plan) => self.plan(plan),
            ViewEvent::Status(status) => self.status(status),
            ViewEvent::Clock(clock) => self.run_time = Some(clock.time),
        }
    }

    /// Whether anything was folded in since the last call.
    pub fn take_changed(&mut self) -> bool {
        std::mem::take(&mut self.changed)
    }

    fn defender(&mut self, id: &DefenderId) -> &mut Defender {
        self.defenders.entry(id.clone()).or_default()
    }

    fn intruder_at(&mut self, sample: &IntruderSample) {
        self.run_time = Some(sample.time);
        let track = self.intruders.entry(sample.intruder.clone()).or_default();
        track.latest = Some((sample.time, sample.position));
        track.trail.push(sample.time, sample.position, TRAIL_STEP, TRAIL_SPAN);
    }

    fn pose(&mut self, pose: &Pose) {
        self.defender(&pose.defender).position = Some(pose.position);
    }

    fn lease(&mut self, lease: Lease) {
        let view = lease.grant.map(|g| LeaseView {
            epoch: lease.epoch,
            side: g.side,
            from: g.from,
            to: g.to,
            guard: Some(g.guard),
        });
        self.defender(&lease.defender).offer_lease(lease.epoch, view);
    }

    fn command(&mut self, command: &Command) {
        let d = self.defender(&command.defender);
        d.h = Some([command.h_l, command.h_r]);
        d.degraded = command.degraded;
        d.alarms.clone_from(&command.alarms);
        d.trace.push(command.sample_time, [command.h_l, command.h_r], TRACE_STEP, TRACE_SPAN);
    }

    /// Takes a set of alarms measured against a plan at least as new as the held one's.
    fn alarms_in_force(&mut self, epoch: Epoch, alarms: Vec<Alarm>) {
        if self.alarms.as_ref().is_none_or(|(held, _)| epoch >= *held) {
            self.alarms = Some((epoch, alarms));
        }
    }

    fn plan(&mut self, plan: PlanAnnouncement) {
        if self.plan.as_ref().is_some_and(|held| held.epoch > plan.epoch) {
            return;
        }
        for stretch in &plan.assignments {
            self.defender(&stretch.defender);
        }
        self.plan = Some(plan);
    }

    /// The coordinator's whole view: the roster with what it knows of each, and the alarms.
    fn status(&mut self, status: StatusReport) {
        let epoch = Epoch { term: status.term, seq: status.seq };
        for s in status.defenders {
            let d = self.defender(&s.defender);
            d.reported_alive = s.alive;
            d.budget_exceeded = s.budget_exceeded;
            if d.h.is_none() {
                (d.h, d.degraded) = (s.h, s.degraded);
            }
            if d.late.is_none() {
                d.late = s.late;
            }
            if let Some(l) = s.lease {
                let view = LeaseView { epoch: l.epoch, side: l.side, from: l.from, to: l.to, guard: None };
                d.offer_lease(l.epoch, Some(view));
            }
        }
        self.alarms_in_force(epoch, status.alarms);
    }

    /// What the view shows now; `dropped` counts the undecodable messages.
    pub fn snapshot(&self, dropped: u64) -> Snapshot {
        Snapshot {
            run_time: self.run_time,
            epoch: self.plan.as_ref().map(|p| p.epoch),
            polygon: self.polygon.clone(),
            sides: match &self.polygon {
                Some(vertices) => sides_of_polygon(vertices),
                None => sides_from_points(self.points_on_sides()),
            },
            defenders: self.defenders.iter().map(|(id, d)| d.snapshot(id)).collect(),
            intruders: self.intruder_snapshots(),
            alarms: self.alarms.as_ref().map(|(_, a)| a.clone()).unwrap_or_default(),
            dropped,
        }
    }

    /// Every track, the first intruder first, then by id.
    fn intruder_snapshots(&self) -> Vec<IntruderSnapshot> {
        let first = self.intruders.iter().filter(|(id, _)| id.is_first());
        let others = self.intruders.iter().filter(|(id, _)| !id.is_first());
        first.chain(others).filter_map(|(id, track)| intruder_snapshot(id, track)).collect()
    }

    /// Every point the plan, the leases and the alarms place on a side.
    fn points_on_sides(&self) -> Vec<(u32, [f64; 2])> {
        let mut points = Vec::new();
        if let Some(plan) = &self.plan {
            points.extend(plan.assignments.iter().flat_map(|a| [(a.side, a.from), (a.side, a.to)]));
            points.extend(plan.uncovered.iter().flat_map(|u| [(u.side, u.from), (u.side, u.to)]));
        }
        let leases = self.defenders.values().filter_map(|d| d.lease.as_ref().and_then(|(_, v)| v.as_ref()));
        points.extend(leases.flat_map(|l| [(l.side, l.from), (l.side, l.to)]));
        if let Some((_, alarms)) = &self.alarms {
            points.extend(alarms.iter().flat_map(|a| [(a.side, a.from), (a.side, a.to)]));
        }
        points
    }
}

/// What the view shows of one track: the first intruder as [`INTRUDER_ID`], the others by id.
fn intruder_snapshot(id: &IntruderId, track: &Intruder) -> Option<IntruderSnapshot> {
    let (time, position) = track.latest?;
    Some(IntruderSnapshot {
        id: if id.is_first() { INTRUDER_ID.to_string() } else { id.to_string() },
        position,
        time,
        trail: track.trail.points.iter().map(|&(_, p)| p).collect(),
    })
}

#[cfg(test)]
#[path = "state_tests.rs"]
mod tests;
