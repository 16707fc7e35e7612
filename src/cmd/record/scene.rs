//! What a recording draws, for Foxglove's 3D and log panels: the site folded from its messages
//! (the plan's stretches and the perimeter they tile, each defender's lease, its pose and guard,
//! the intruder, the alarms), as a `foxglove.SceneUpdate` at most every [`SCENE_EVERY_NS`] of
//! the recording's time, and a `foxglove.Log` at each change of the alarms. Plain state, no I/O:
//! the writer feeds it every decoded message and writes what it returns.

use barrier::Vec2;
use judge::rejudge::perimeter_of;
use protocol::messages::{Alarm, PlanAnnouncement};
use protocol::site::{DefenderSite, SiteState};
use protocol::Msg;
use serde_json::{json, Value};

use crate::cmd::report::fold::stretches;

/// The least time between two scene updates, ns of log time (20 Hz).
pub const SCENE_EVERY_NS: u64 = 50_000_000;

/// The frame every entity is drawn in.
const FRAME: &str = "perimeter";

/// The site as the scene shows it: the one fold of the messages ([`SiteState`]), and the
/// perimeter its plan tiles.
#[derive(Debug, Default)]
pub struct Scene {
    site: SiteState,
    perimeter: Vec<[f64; 2]>,
    changed: bool,
    last_update: Option<u64>,
}

impl Scene {
    /// Folds one message in; returns the `foxglove.Log` to write when it changes the alarms.
    pub fn feed(&mut self, msg: &Msg, log_time: u64) -> Option<Value> {
        let applied = self.site.apply(msg, log_time as f64 * 1e-9);
        // What is drawn: positions, guards, the plan, the held stretches and the alarms (a
        // command, a lateness report or an offered lease changes none of it).
        let moved = matches!(
            msg,
            Msg::World(_) | Msg::Pose(_) | Msg::IntruderSample(_) | Msg::Announce(_) | Msg::AgentState(_)
        );
        self.changed |= moved || applied.plan || applied.alarms || !applied.held.is_empty();
        if applied.plan {
            if let Some(plan) = self.site.plan() {
                self.perimeter = perimeter(plan);
            }
        }
        applied.alarms.then(|| log(self.alarms(), log_time))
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

    fn alarms(&self) -> &[Alarm] {
        self.site.alarms().map_or(&[], |(_, alarms)| alarms)
    }

    /// The stretch a defender is drawn on: the one it holds, else the plan's (none once a
    /// lease took its stretch away).
    fn stretch_of(&self, id: &protocol::DefenderId, d: &DefenderSite) -> Option<([f64; 2], [f64; 2])> {
        if let Some(held) = &d.held {
            return held.stretch().map(|s| (s.from, s.to));
        }
        let planned = self.site.plan()?.assignments.iter().find(|a| &a.defender == id)?;
        Some((planned.from, planned.to))
    }

    /// The whole scene as one entity that replaces the previous one.
    fn update(&self, log_time: u64) -> Value {
        let mut lines = Vec::new();
        if !self.perimeter.is_empty() {
            lines.push(line(1, &self.perimeter, 0.04, GREY));
        }
        for u in self.site.plan().map_or(&[][..], |p| p.uncovered.as_slice()) {
            lines.push(line(0, &[u.from, u.to], 0.12, RED));
        }
        for a in self.alarms() {
            lines.push(line(0, &[a.from, a.to], 0.2, ORANGE));
        }
        let mut spheres = Vec::new();
        let mut texts = Vec::new();
        for (i, (id, d)) in self.site.defenders().enumerate() {
            let color = palette(i);
            let stretch = self.stretch_of(id, d);
            if let Some((from, to)) = stretch {
                lines.push(line(0, &[from, to], 0.08, color));
            }
            let Some(p) = d.pose.as_ref().map(|p| p.position) else { continue };
            spheres.push(sphere(p, 0.2, color));
            texts.push(json!({ "pose": pose([p[0], p[1] + 0.4]), "billboard": true, "font_size": 14.0,
                               "scale_invariant": true, "color": color, "text": id }));
            if let Some(bar) = stretch.zip(d.guard).and_then(|(stretch, s)| guard_bar(p, stretch, s)) {
                lines.push(line(0, &bar, 0.1, color));
            }
        }
        for (_, sample) in self.site.tracks() {
            spheres.push(sphere(sample.position, 0.35, RED));
        }
        json!({ "deletions": [], "entities": [ {
            "timestamp": time(log_time), "frame_id": FRAME, "id": "site", "lifetime": { "sec": 0, "nsec": 0 },
            "frame_locked": false, "metadata": [], "arrows": [], "cubes": [], "spheres": spheres,
            "cylinders": [], "lines": lines, "triangles": [], "texts": texts, "models": [] } ] })
    }
}

/// The perimeter that the stretches of `plan`, assigned or not, tile.
fn perimeter(plan: &PlanAnnouncement) -> Vec<[f64; 2]> {
    perimeter_of(&stretches(plan))
        .map_or_else(|_| Vec::new(), |polygon| polygon.vertices().iter().map(|v| [v.x, v.y]).collect())
}

/// The guard span `x_D ± s l̂` of a defender at `p` on its stretch.
fn guard_bar(p: [f64; 2], (from, to): ([f64; 2], [f64; 2]), s: f64) -> Option<[[f64; 2]; 2]> {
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
