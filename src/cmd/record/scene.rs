//! What a recording draws, for Foxglove's 3D and log panels: the site folded from its messages
//! (the plan's stretches and the perimeter they tile, each defender's lease, its pose and guard,
//! the intruder, the alarms), as a `foxglove.SceneUpdate` at most every [`SCENE_EVERY_NS`] of
//! the recording's time, and a `foxglove.Log` at each change of the alarms. Plain state, no I/O:
//! the writer feeds it every decoded message and writes what it returns.

use std::collections::BTreeMap;

use barrier::Vec2;
use judge::rejudge::perimeter_of;
use serde_json::{json, Value};

use crate::cmd::recording::Msg;
use protocol::messages::{Alarm, Grant, PlanAnnouncement};

/// The least time between two scene updates, ns of log time (20 Hz).
pub const SCENE_EVERY_NS: u64 = 50_000_000;

/// The frame every entity is drawn in.
const FRAME: &str = "perimeter";

/// One defender as drawn.
#[derive(Debug, Clone, Default, PartialEq)]
struct Drawn {
    stretch: Option<([f64; 2], [f64; 2])>,
    guard: Option<f64>,
    position: Option<[f64; 2]>,
}

/// The site as the scene shows it.
#[derive(Debug, Default)]
pub struct Scene {
    perimeter: Vec<[f64; 2]>,
    uncovered: Vec<([f64; 2], [f64; 2])>,
    defenders: BTreeMap<String, Drawn>,
    /// Where each track was last seen, by intruder id.
    intruders: BTreeMap<String, [f64; 2]>,
    alarms: Vec<Alarm>,
    changed: bool,
    last_update: Option<u64>,
}

impl Scene {
    /// Folds one message in; returns the `foxglove.Log` to write when it changes the alarms.
    pub fn feed(&mut self, msg: &Msg, log_time: u64) -> Option<Value> {
        match msg {
            Msg::Plan(plan) => self.plan(plan),
            Msg::Lease(lease) => {
                self.lease(lease.defender.as_str(), lease.grant.as_ref());
            }
            Msg::AgentState(state) => {
                let grant = state.lease.as_ref().and_then(|l| l.grant.as_ref());
                self.lease(state.defender.as_str(), grant);
                self.defender(state.defender.as_str()).guard = Some(state.guard);
            }
            Msg::Announce(a) => self.defender(a.defender.as_str()).guard = Some(a.guard),
            Msg::World(world) => {
                for sample in world.samples() {
                    self.intruders.insert(sample.intruder.to_string(), sample.position);
                }
                for pose in &world.poses {
                    self.defender(pose.defender.as_str()).position = Some(pose.position);
                }
            }
            Msg::Pose(pose) => self.defender(pose.defender.as_str()).position = Some(pose.position),
            Msg::IntruderSample(sample) => {
                self.intruders.insert(sample.intruder.to_string(), sample.position);
            }
            Msg::Alarms(alarms) if alarms.alarms != self.alarms => {
                self.alarms.clone_from(&alarms.alarms);
                self.changed = true;
                return Some(log(&self.alarms, log_time));
            }
            _ => return None,
        }
        self.changed = true;
        None
    }

    /// The scene update due at `log_time`, if anything changed since the last one and that
    /// was at least [`SCENE_EVERY_NS`] ago.
    pub fn update_due(&mut self, log_time: u64) -> Option<Value> {
        let due = self.last_update.is_none_or(|last| log_time.saturating_sub(last) >= SCENE_EVERY_NS);
        if !(self.changed && due) {
            return None;
        }
        self.changed = false;
        self.last_update = Some(log_time);
        Some(self.update(log_time))
    }

    fn defender(&mut self, id: &str) -> &mut Drawn {
        self.defenders.entry(id.to_string()).or_default()
    }

    fn plan(&mut self, plan: &PlanAnnouncement) {
        let stretch = |from: [f64; 2], to: [f64; 2]| (from, to);
        for a in &plan.assignments {
            self.defender(a.defender.as_str()).stretch = Some(stretch(a.from, a.to));
        }
        self.uncovered = plan.uncovered.iter().map(|u| stretch(u.from, u.to)).collect();
        let all: Vec<(usize, Vec2, Vec2)> = plan
            .assignments
            .iter()
            .map(|a| (a.side as usize, Vec2::from(a.from), Vec2::from(a.to)))
            .chain(plan.uncovered.iter().map(|u| (u.side as usize, Vec2::from(u.from), Vec2::from(u.to))))
            .collect();
        if let Ok(polygon) = perimeter_of(&all) {
            self.perimeter = polygon.vertices().iter().map(|v| [v.x, v.y]).collect();
        }
    }

    fn lease(&mut self, id: &str, grant: Option<&Grant>) {
        let drawn = self.defender(id);
        drawn.stretch = grant.map(|g| (g.from, g.to));
        if let Some(g) = grant {
            drawn.guard = Some(g.guard);
        }
    }

    /// The whole scene as one entity that replaces the previous one.
    fn update(&self, log_time: u64) -> Value {
        let mut lines = Vec::new();
        if !self.perimeter.is_empty() {
            lines.push(line(1, &self.perimeter, 0.04, GREY));
        }
        for (from, to) in &self.uncovered {
            lines.push(line(0, &[*from, *to], 0.12, RED));
        }
        for a in &self.alarms {
            lines.push(line(0, &[a.from, a.to], 0.2, ORANGE));
        }
        let mut spheres = Vec::new();
        let mut texts = Vec::new();
        for (i, (id, d)) in self.defenders.iter().enumerate() {
            let color = palette(i);
            if let Some((from, to)) = d.stretch {
                lines.push(line(0, &[from, to], 0.08, color));
            }
            let Some(p) = d.position else { continue };
            spheres.push(sphere(p, 0.2, color));
            texts.push(json!({ "pose": pose([p[0], p[1] + 0.4]), "billboard": true, "font_size": 14.0,
                               "scale_invariant": true, "color": color, "text": id }));
            if let Some(bar) = guard_bar(p, d) {
                lines.push(line(0, &bar, 0.1, color));
            }
        }
        for &p in self.intruders.values() {
            spheres.push(sphere(p, 0.35, RED));
        }
        json!({ "deletions": [], "entities": [ {
            "timestamp": time(log_time), "frame_id": FRAME, "id": "site", "lifetime": { "sec": 0, "nsec": 0 },
            "frame_locked": false, "metadata": [], "arrows": [], "cubes": [], "spheres": spheres,
            "cylinders": [], "lines": lines, "triangles": [], "texts": texts, "models": [] } ] })
    }
}

/// The guard span `x_D ± s l̂` of a defender on its stretch.
fn guard_bar(p: [f64; 2], d: &Drawn) -> Option<[[f64; 2]; 2]> {
    let ((from, to), s) = (d.stretch?, d.guard?);
    let dir = Vec2::from(to) - Vec2::from(from);
    let unit = dir.try_normalize(1e-12)?;
    Some([[p[0] - unit.x * s, p[1] - unit.y * s], [p[0] + unit.x * s, p[1] + unit.y * s]])
}

type Rgba = [f64; 4];
const GREY: Rgba = [0.6, 0.6, 0.6, 1.0];
const RED: Rgba = [0.9, 0.1, 0.1, 1.0];
const ORANGE: Rgba = [1.0, 0.55, 0.0, 0.8];

/// A colour per defender, by its place in the id order.
fn palette(i: usize) -> Rgba {
    const COLORS: [Rgba; 8] = [
        [0.12, 0.47, 0.71, 1.0],
        [0.17, 0.63, 0.17, 1.0],
        [0.58, 0.40, 0.74, 1.0],
        [0.55, 0.34, 0.29, 1.0],
        [0.89, 0.47, 0.76, 1.0],
        [0.50, 0.50, 0.0, 1.0],
        [0.09, 0.75, 0.81, 1.0],
        [0.2, 0.2, 0.2, 1.0],
    ];
    COLORS[i % COLORS.len()]
}

fn color(c: Rgba) -> Value {
    json!({ "r": c[0], "g": c[1], "b": c[2], "a": c[3] })
}

fn pose(p: [f64; 2]) -> Value {
    json!({ "position": { "x": p[0], "y": p[1], "z": 0.0 }, "orientation": { "x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0 } })
}

/// A `foxglove.LinePrimitive` of `kind` (0 strip, 1 loop, 2 list).
fn line(kind: u8, points: &[[f64; 2]], thickness: f64, c: Rgba) -> Value {
    let points: Vec<Value> = points.iter().map(|p| json!({ "x": p[0], "y": p[1], "z": 0.0 })).collect();
    json!({ "type": kind, "pose": pose([0.0, 0.0]), "thickness": thickness, "scale_invariant": false,
            "points": points, "color": color(c), "colors": [], "indices": [] })
}

fn sphere(p: [f64; 2], size: f64, c: Rgba) -> Value {
    json!({ "pose": pose(p), "size": { "x": size, "y": size, "z": size }, "color": color(c) })
}

fn time(ns: u64) -> Value {
    json!({ "sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000 })
}

/// The `foxglove.Log` of a new set of alarms.
fn log(alarms: &[Alarm], log_time: u64) -> Value {
    let (level, message) = if alarms.is_empty() {
        (2, "no alarm: every stretch is covered with the guarantee".to_string())
    } else {
        let each: Vec<String> = alarms.iter().map(describe).collect();
        (3, format!("{} alarm(s): {}", alarms.len(), each.join("; ")))
    };
    json!({ "timestamp": time(log_time), "level": level, "message": message, "name": "coordinator",
            "file": "", "line": 0 })
}

fn describe(a: &Alarm) -> String {
    let whose = a.defender.as_ref().map_or(String::new(), |d| format!(" ({d})"));
    let since = a.since.map_or(String::new(), |t| format!(" since {t:.3} s"));
    format!(
        "{}{whose} side {} from ({:.3}, {:.3}) to ({:.3}, {:.3}){since}",
        a.reason, a.side, a.from[0], a.from[1], a.to[0], a.to[1]
    )
}

#[cfg(test)]
#[path = "scene_tests.rs"]
mod tests;
