//! The simulation report of the interface contract (`simulate --json`, `sim --json`), and its
//! readable rendering for a terminal. The world builds it from its final state
//! (`world::simulation::Simulation::report`), the re-judge from what it observed.
//!
//! The contract's fields come first and keep their names; the additions are the split of
//! the misses (`missed_expected` on stretches no defender is assigned to, `missed_unexpected`
//! elsewhere), the list of crossings with time, point, side and interceptor, and, for a run
//! with its own control period and impaired links, the `control` section.

use std::fmt;

use barrier::Monitor;
use serde::{Deserialize, Serialize};

pub mod control;

use control::ControlReport;

use crate::alarms::AlarmEpisode;
use crate::late::LateEpisode;
use crate::oracle::{Crossing, Direction};
use crate::stats::Statistics;

/// The report of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// The simulated time asked for, s.
    pub duration: f64,
    /// The integration step and control period, s.
    pub dt: f64,
    pub steps: u64,
    /// Whether every defender's initial state was in its safe set `C_i` (61).
    pub initially_safe: bool,
    pub crossings: usize,
    pub intercepted: usize,
    pub missed: usize,
    /// The largest `|Δx_A| / dt` of the run.
    pub max_intruder_speed: f64,
    pub defenders: Vec<DefenderReport>,
    /// Missed crossings of stretches that no defender is assigned to.
    pub missed_expected: usize,
    /// Missed crossings of stretches that a defender is assigned to.
    pub missed_unexpected: usize,
    /// Every crossing, in time order.
    pub crossing_events: Vec<CrossingRecord>,
    /// Every episode in which a defender executed commands from information older than its
    /// lease's tolerance, or none at all (`links::lateness`): its stretch was alarmed as `late`,
    /// and a miss on it then is expected. Empty for a run of the law at every step.
    #[serde(default)]
    pub late: Vec<LateEpisode>,
    /// The control loop of a run with its own period and impaired links
    /// (`links::control`); absent for a run of the law at every step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub control: Option<ControlReport>,
    /// Each intruder's crossings, the first (`i1`) first (docs/multi-intruder.md).
    #[serde(default)]
    pub intruders: Vec<IntruderReport>,
    /// Every episode a defender's own monitor was raised (`barrier::monitors`: `outside`,
    /// `stale_sample`, `stale_pose`, `not_following`): its stretch was alarmed, and a miss on it
    /// then is expected.
    #[serde(default)]
    pub alarms: Vec<AlarmEpisode>,
}

/// One intruder's line of the report.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct IntruderReport {
    pub id: String,
    pub crossings: usize,
    pub intercepted: usize,
    pub missed: usize,
}

/// One defender's line of the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DefenderReport {
    pub defender: String,
    /// The least of `h_L`, `h_R` over the run.
    pub min_h: f64,
    /// The largest `|u| / v_D` over the run.
    pub max_u_ratio: f64,
    pub interceptions: usize,
}

/// One crossing of the perimeter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CrossingRecord {
    pub time: f64,
    pub point: [f64; 2],
    /// 0-based side index, as in the scenario file.
    pub side: usize,
    pub direction: Direction,
    /// The defender that intercepted it, `null` when missed.
    pub defender: Option<String>,
    /// Whether a defender is assigned to the stretch that was crossed.
    pub covered: bool,
    /// Whether the defender(s) assigned there were late at that instant: the guarantee was
    /// not in force, and a miss is expected (`late` episodes of the report).
    #[serde(default)]
    pub late: bool,
    /// The intruder that crossed.
    #[serde(default = "first_intruder")]
    pub intruder: String,
    /// Whether that intruder had no layer of its own (more intruders than layers): a miss is
    /// expected.
    #[serde(default)]
    pub outnumbered: bool,
    /// The layer in charge of that intruder (layer `j` follows intruder `j`), `null` when it
    /// is outnumbered. `#[serde(default)]` lets a reader take reports without it.
    #[serde(default)]
    pub layer: Option<usize>,
    /// The monitors the defenders assigned there had raised at that instant (`alarms`).
    #[serde(default)]
    pub alarms: Vec<Monitor>,
    /// Whether every defender assigned there was without its guarantee at that instant, late
    /// or with an alarm of its own raised: a miss is expected.
    #[serde(default)]
    pub unguaranteed: bool,
}

fn first_intruder() -> String {
    planner::scenario::FIRST_INTRUDER.to_string()
}

impl Report {
    /// The report of a run of step `dt` asked to last `duration` s, from its statistics, the
    /// names of its defenders and intruders (in the statistics' order) and its crossings.
    pub fn from_statistics(
        stats: &Statistics,
        names: &Names,
        crossing_events: Vec<CrossingRecord>,
        dt: f64,
        duration: f64,
    ) -> Self {
        let ids = names.defenders;
        let intruders = names
            .intruders
            .iter()
            .zip(&stats.intruders)
            .map(|(id, s)| IntruderReport {
                id: id.to_string(),
                crossings: s.crossings,
                intercepted: s.intercepted,
                missed: s.missed,
            })
            .collect();
        let defenders = ids
            .iter()
            .zip(&stats.defenders)
            .map(|(id, d)| DefenderReport {
                defender: id.to_string(),
                min_h: d.min_h,
                max_u_ratio: d.max_u_ratio,
                interceptions: d.interceptions,
            })
            .collect();
        Self {
            duration,
            dt,
            steps: stats.steps,
            initially_safe: stats.initially_safe,
            crossings: stats.crossings,
            intercepted: stats.intercepted,
            missed: stats.missed(),
            max_intruder_speed: stats.max_intruder_speed,
            defenders,
            missed_expected: stats.missed_expected,
            missed_unexpected: stats.missed_unexpected,
            crossing_events,
            late: Vec::new(),
            control: None,
            intruders,
            alarms: Vec::new(),
        }
    }
}

/// The names of a run's defenders and intruders, by simulation index.
#[derive(Debug, Clone, Copy)]
pub struct Names<'a> {
    pub defenders: &'a [&'a str],
    pub intruders: &'a [&'a str],
}

impl CrossingRecord {
    /// The record of `crossing`, naming its defender and its intruder by `names`.
    pub fn new(crossing: &Crossing, names: &Names) -> Self {
        let ids = names.defenders;
        let intruder =
            names.intruders.get(crossing.intruder).map_or_else(first_intruder, |id| id.to_string());
        Self {
            time: crossing.time,
            point: [crossing.point.x, crossing.point.y],
            side: crossing.side,
            direction: crossing.direction,
            defender: crossing.defender.and_then(|i| ids.get(i)).map(|id| id.to_string()),
            covered: crossing.covered,
            late: crossing.late,
            intruder,
            outnumbered: crossing.outnumbered,
            layer: (!crossing.outnumbered).then_some(crossing.intruder),
            alarms: crossing.raised.iter().collect(),
            unguaranteed: crossing.unguaranteed,
        }
    }
}

fn yes_no(flag: bool) -> &'static str {
    if flag {
        "yes"
    } else {
        "no"
    }
}

/// `x` rounded to 4 decimals, so that `-1e-17` prints as `0.0000`, not `-0.0000`.
fn no_negative_zero(x: f64) -> f64 {
    let rounded = (x * 1e4).round() / 1e4;
    if rounded == 0.0 {
        0.0
    } else {
        rounded
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "simulated {} s in {} steps of {} s", self.duration, self.steps, self.dt)?;
        writeln!(f, "initially safe:     {}", yes_no(self.initially_safe))?;
        writeln!(
            f,
            "crossings:          {} ({} intercepted, {} missed: {} expected (uncovered, alarmed or late), {} unexpected)",
            self.crossings, self.intercepted, self.missed, self.missed_expected, self.missed_unexpected
        )?;
        writeln!(f, "max intruder speed: {:.6}", self.max_intruder_speed)?;
        let several = self.intruders.len() > 1;
        for i in self.intruders.iter().filter(|_| several) {
            writeln!(
                f,
                "intruder {:<11} {} crossings, {} intercepted, {} missed",
                format!("{}:", i.id),
                i.crossings,
                i.intercepted,
                i.missed
            )?;
        }
        if let Some(control) = &self.control {
            write!(f, "{control}")?;
        }
        for e in &self.late {
            let to = e.to.map_or_else(|| "the end".to_string(), |t| format!("{t:.4} s"));
            let worst = match e.worst_age.zip(e.worst_held) {
                Some((age, held)) => {
                    format!("samples up to {:.3} ms old, held up to {:.3} ms", age * 1e3, held * 1e3)
                }
                None => "no command".to_string(),
            };
            let worst = if e.uncommanded && e.worst_age.is_some() {
                format!("{worst}, and a while without any")
            } else {
                worst
            };
            writeln!(
                f,
                "late:               {} from {:.4} s to {to}: {worst} (tolerance {:.3} ms old, {:.3} ms held)",
                e.defender,
                e.from,
                e.tolerance.age * 1e3,
                e.tolerance.hold * 1e3
            )?;
        }
        writeln!(f)?;
        writeln!(f, "{:<12} {:>12} {:>12} {:>14}", "defender", "min h", "max |u|/v_D", "interceptions")?;
        for d in &self.defenders {
            writeln!(
                f,
                "{:<12} {:>12.6} {:>12.6} {:>14}",
                d.defender, d.min_h, d.max_u_ratio, d.interceptions
            )?;
        }
        if !self.crossing_events.is_empty() {
            writeln!(f)?;
            writeln!(f, "{:>10}  {:>21}  {:>4}  {:>3}  by", "time (s)", "point", "side", "way")?;
        }
        for c in &self.crossing_events {
            let by = match (&c.defender, c.covered, c.late) {
                (Some(id), _, _) => id.as_str(),
                (None, _, _) if c.outnumbered => "missed (outnumbered)",
                (None, true, false) => "MISSED",
                (None, true, true) => "missed (late)",
                (None, false, _) => "missed (uncovered)",
            };
            let by = if several { format!("{by} ({})", c.intruder) } else { by.to_string() };
            let point = format!("({:.4}, {:.4})", no_negative_zero(c.point[0]), no_negative_zero(c.point[1]));
            let way = if c.direction == Direction::In { "in" } else { "out" };
            writeln!(f, "{:>10.4}  {:>21}  {:>4}  {:>3}  {by}", c.time, point, c.side, way)?;
        }
        Ok(())
    }
}
