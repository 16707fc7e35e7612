//! What the view shows, as one serializable value: the snapshot `/state.json` returns and
//! `/events` pushes, and the page draws. Plain data, built by [`super::state::ViewState`].
//!
//! The sides are drawn from the scenario's polygon when the view was given one; otherwise
//! from the stretches the plan, the leases and the alarms name on each side (the plan covers
//! every side, with its `uncovered` stretches, so each side's farthest two points are its ends).

use std::collections::BTreeMap;

use protocol::messages::{Alarm, AlarmReason, Epoch};
use protocol::site::HeldStretch;
use serde::Serialize;

/// The whole view at one instant.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Snapshot {
    /// The run's clock, s: that of the newest world sample or clock heard (`null` before any).
    pub run_time: Option<f64>,
    /// The epoch of the newest plan heard.
    pub epoch: Option<Epoch>,
    /// The polygon's vertices, when the view was given the scenario.
    pub polygon: Option<Vec<[f64; 2]>>,
    /// Each side to draw, by index.
    pub sides: Vec<SideView>,
    /// Every defender heard of, by id.
    pub defenders: Vec<DefenderSnapshot>,
    /// The intruders seen (the sim bridge and a tracker publish one).
    pub intruders: Vec<IntruderSnapshot>,
    /// The alarms in force, as the coordinator publishes them.
    pub alarms: Vec<Alarm>,
    /// Undecodable messages received (and dropped) so far.
    pub dropped: u64,
}

/// One side of the polygon: from vertex `side` towards vertex `side + 1`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SideView {
    pub side: u32,
    pub from: [f64; 2],
    pub to: [f64; 2],
}

/// A defender's lease, as far as the view knows it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LeaseView {
    pub epoch: Epoch,
    pub side: u32,
    pub from: [f64; 2],
    pub to: [f64; 2],
    /// The guard half-length `s` the lease was planned for (`null`: learnt from the status only).
    pub guard: Option<f64>,
}

impl From<HeldStretch> for LeaseView {
    fn from(s: HeldStretch) -> Self {
        Self { epoch: s.epoch, side: s.side, from: s.from, to: s.to, guard: s.guard }
    }
}

/// One defender.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DefenderSnapshot {
    pub id: String,
    /// The newest pose, m.
    pub position: Option<[f64; 2]>,
    /// The lease in force (`null`: none, or revoked).
    pub lease: Option<LeaseView>,
    /// The newest barrier values `[h_L, h_R]`.
    pub h: Option<[f64; 2]>,
    /// Its liveliness token is present.
    pub alive: bool,
    /// Its newest command (or status) says it runs without the guarantee.
    pub degraded: bool,
    /// Its driver's newest lateness report (`null`: none heard).
    pub late: Option<bool>,
    /// The robust law's budget alarm, from the coordinator's status (`null`: not known).
    pub budget_exceeded: Option<bool>,
    /// Its agent's own alarms with its newest command (`outside`, `stale_sample`,
    /// `stale_pose`, `not_following`), `[]` when none.
    pub alarms: Vec<AlarmReason>,
    /// Recent `[run time, h_L, h_R]`, oldest first.
    pub trace: Vec<[f64; 3]>,
}

/// One intruder.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IntruderSnapshot {
    pub id: String,
    pub position: [f64; 2],
    /// The run time of the sample, s.
    pub time: f64,
    /// Recent positions, oldest first (the newest is `position`).
    pub trail: Vec<[f64; 2]>,
}

/// The sides of a closed polygon.
pub fn sides_of_polygon(vertices: &[[f64; 2]]) -> Vec<SideView> {
    let n = vertices.len();
    (0..n).map(|k| SideView { side: k as u32, from: vertices[k], to: vertices[(k + 1) % n] }).collect()
}

/// Each side's extent from points known to lie on it, `(side, point)`: the two farthest apart.
pub fn sides_from_points(points: impl IntoIterator<Item = (u32, [f64; 2])>) -> Vec<SideView> {
    let mut by_side: BTreeMap<u32, Vec<[f64; 2]>> = BTreeMap::new();
    for (side, p) in points {
        by_side.entry(side).or_default().push(p);
    }
    by_side.into_iter().map(|(side, pts)| farthest_pair(side, &pts)).collect()
}

fn farthest_pair(side: u32, pts: &[[f64; 2]]) -> SideView {
    let d2 = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2);
    let mut best = (pts[0], pts[0]);
    for (i, &a) in pts.iter().enumerate() {
        for &b in &pts[i + 1..] {
            if d2(a, b) > d2(best.0, best.1) {
                best = (a, b);
            }
        }
    }
    SideView { side, from: best.0, to: best.1 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_polygon_closes_on_its_first_vertex() {
        let sides = sides_of_polygon(&[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]);
        assert_eq!(sides.len(), 3);
        assert_eq!(sides[2], SideView { side: 2, from: [0.0, 1.0], to: [0.0, 0.0] });
    }

    #[test]
    fn a_side_spans_its_farthest_known_points() {
        let points = [(0, [1.0, 0.0]), (0, [3.0, 0.0]), (0, [0.0, 0.0]), (0, [2.0, 0.0]), (1, [5.0, 5.0])];
        let sides = sides_from_points(points);
        assert_eq!(sides[0].side, 0);
        let mut ends = [sides[0].from[0], sides[0].to[0]];
        ends.sort_by(f64::total_cmp);
        assert_eq!(ends, [0.0, 3.0]);
        assert_eq!(sides[1], SideView { side: 1, from: [5.0, 5.0], to: [5.0, 5.0] });
    }
}
