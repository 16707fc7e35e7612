//! The simulation report of the interface contract (`simulate --json`, `sim --json`), and its
//! readable rendering for a terminal.
//!
//! The contract's fields come first and keep their names; the additions are the split of
//! the misses (`missed_expected` on stretches no defender is assigned to, `missed_unexpected`
//! elsewhere), the list of crossings with time, point, side and interceptor, and, for a run
//! with its own control period and impaired links, the `control` section.

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::control::report::ControlReport;
use crate::oracle::{Crossing, Direction};
use crate::world::Simulation;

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
    /// The control loop of a run with its own period and impaired links
    /// ([`crate::control`]); absent for a run of the law at every step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub control: Option<ControlReport>,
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
}

impl Report {
    /// The report of a simulation that was asked to run for `duration` seconds, including
    /// its current (final) state.
    pub fn from_simulation(sim: &Simulation, duration: f64) -> Self {
        let stats = sim.final_statistics();
        let ids: Vec<&str> = sim.defenders().iter().map(|d| d.id.as_str()).collect();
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
            dt: sim.dt(),
            steps: stats.steps,
            initially_safe: stats.initially_safe,
            crossings: stats.crossings,
            intercepted: stats.intercepted,
            missed: stats.missed(),
            max_intruder_speed: stats.max_intruder_speed,
            defenders,
            missed_expected: stats.missed_expected,
            missed_unexpected: stats.missed_unexpected,
            crossing_events: sim.crossings().iter().map(|c| CrossingRecord::new(c, &ids)).collect(),
            control: None,
        }
    }
}

impl CrossingRecord {
    fn new(crossing: &Crossing, ids: &[&str]) -> Self {
        Self {
            time: crossing.time,
            point: [crossing.point.x, crossing.point.y],
            side: crossing.side,
            direction: crossing.direction,
            defender: crossing.defender.and_then(|i| ids.get(i)).map(|id| id.to_string()),
            covered: crossing.covered,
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
            "crossings:          {} ({} intercepted, {} missed: {} on uncovered stretches, {} on covered ones)",
            self.crossings, self.intercepted, self.missed, self.missed_expected, self.missed_unexpected
        )?;
        writeln!(f, "max intruder speed: {:.6}", self.max_intruder_speed)?;
        if let Some(control) = &self.control {
            write!(f, "{control}")?;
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
            let by = match (&c.defender, c.covered) {
                (Some(id), _) => id.as_str(),
                (None, true) => "MISSED",
                (None, false) => "missed (uncovered)",
            };
            let point = format!("({:.4}, {:.4})", no_negative_zero(c.point[0]), no_negative_zero(c.point[1]));
            let way = if c.direction == Direction::In { "in" } else { "out" };
            writeln!(f, "{:>10.4}  {:>21}  {:>4}  {:>3}  {by}", c.time, point, c.side, way)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::IntruderMotion;
    use crate::testing::{bottom_plan, square, v};
    use coordinator::MotionSpec;

    /// The intruder crosses the square's guarded bottom side at (3.5, 0) at t = 0.3.
    fn one_crossing_run() -> Simulation {
        let points = vec![v(3.5, -3.0), v(3.5, 2.0)];
        let intruder =
            IntruderMotion::new(&MotionSpec::Waypoints { points, speed: 10.0, repeat: false }).unwrap();
        let mut sim = Simulation::new(&square(), &bottom_plan(2.0), intruder, 1e-3).unwrap();
        for _ in 0..500 {
            let u = sim.law_controls();
            sim.advance(&u).unwrap();
        }
        sim
    }

    #[test]
    fn json_has_the_contracts_fields() {
        let report = Report::from_simulation(&one_crossing_run(), 0.5);
        let json = serde_json::to_value(&report).unwrap();
        for field in [
            "duration",
            "dt",
            "steps",
            "initially_safe",
            "crossings",
            "intercepted",
            "missed",
            "max_intruder_speed",
            "defenders",
        ] {
            assert!(json.get(field).is_some(), "missing {field}");
        }
        let d = &json["defenders"][0];
        for field in ["defender", "min_h", "max_u_ratio", "interceptions"] {
            assert!(d.get(field).is_some(), "missing defenders[].{field}");
        }
        assert_eq!(json["steps"], 500);
        assert_eq!(json["crossings"], 1);
        assert_eq!(json["crossing_events"][0]["defender"], "d1");
        assert_eq!(json["crossing_events"][0]["direction"], "in");
        let back: Report = serde_json::from_value(json).unwrap();
        assert_eq!(back, report);
    }

    #[test]
    fn text_names_each_defender_and_crossing() {
        let text = Report::from_simulation(&one_crossing_run(), 0.5).to_string();
        assert!(text.contains("crossings:          1 (1 intercepted, 0 missed"), "{text}");
        assert!(text.lines().any(|l| l.starts_with("d1 ")), "{text}");
        assert!(text.lines().any(|l| l.contains("(3.5000, 0.0000)") && l.ends_with("d1")), "{text}");
    }
}
