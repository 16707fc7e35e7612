//! The scenario file as written: serde structs that mirror the TOML of the contract key for
//! key, with `deny_unknown_fields` everywhere, and the conversion of a `toml` error into one
//! line that says where (line, column) and what.
//!
//! Nothing here checks meaning (finite numbers, geometry, the paper's assumptions); that is
//! [`super::validate`]'s job, on these structs.

use serde::Deserialize;

/// `[x, y]`: exactly two numbers (serde's `[f64; 2]` would silently drop a third).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(try_from = "Vec<f64>")]
pub(super) struct RawPoint(pub [f64; 2]);

impl TryFrom<Vec<f64>> for RawPoint {
    type Error = String;

    fn try_from(numbers: Vec<f64>) -> Result<Self, String> {
        match numbers[..] {
            [x, y] => Ok(RawPoint([x, y])),
            _ => Err(format!("a point is [x, y], got {} numbers", numbers.len())),
        }
    }
}

/// `[[x, y], [x, y]]`: exactly two points.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(try_from = "Vec<RawPoint>")]
pub(super) struct RawSegment(pub [RawPoint; 2]);

impl TryFrom<Vec<RawPoint>> for RawSegment {
    type Error = String;

    fn try_from(points: Vec<RawPoint>) -> Result<Self, String> {
        match points[..] {
            [p, q] => Ok(RawSegment([p, q])),
            _ => Err(format!("a segment is [[x, y], [x, y]], got {} points", points.len())),
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawScenario {
    pub name: Option<String>,
    pub intruder: RawIntruder,
    pub perimeter: RawPerimeter,
    #[serde(default, rename = "defender")]
    pub defenders: Vec<RawDefender>,
    pub sim: Option<RawSim>,
    pub control: Option<RawControl>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawIntruder {
    pub max_speed: f64,
    pub epsilon: f64,
    pub motion: Option<RawMotion>,
    /// Signed, so that 0 or a negative count is refused naming the key.
    pub simultaneous: Option<i64>,
    pub partial_layer: Option<bool>,
    pub cover_margin: Option<f64>,
    /// The tracker's accuracy, m.
    pub position_error: Option<f64>,
    #[serde(default)]
    pub extra: Vec<RawExtraIntruder>,
}

/// `[[intruder.extra]]`: a further intruder for the simulators.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawExtraIntruder {
    pub id: String,
    pub motion: RawMotion,
}

#[derive(Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub(super) enum RawMotion {
    Lissajous {
        amplitude: RawPoint,
        frequency: RawPoint,
        center: RawPoint,
        theta0: f64,
        speed: f64,
    },
    Waypoints {
        points: Vec<RawPoint>,
        speed: f64,
        #[serde(default)]
        repeat: bool,
    },
    Still {
        position: RawPoint,
    },
    Adversarial {
        start: RawPoint,
        speed: Option<f64>,
        /// Signed, so that a negative value is refused by [`super::validate`] naming the key
        /// (serde's message inside an internally tagged enum does not).
        seed: Option<i64>,
        reaim_every: Option<i64>,
        depth: Option<f64>,
    },
    Replay {
        file: String,
    },
    Pincer {
        start: RawPoint,
        partner: RawPoint,
        end: RawPincerEnd,
        speed: Option<f64>,
        depth: Option<f64>,
    },
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(super) enum RawPincerEnd {
    Left,
    Right,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawPerimeter {
    pub vertices: Vec<RawPoint>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawDefender {
    pub id: String,
    pub max_speed: f64,
    pub guard: f64,
    pub segment: Option<RawSegment>,
    pub position: Option<RawPoint>,
    /// Signed, so that a negative layer is refused naming the key.
    pub layer: Option<i64>,
    /// The robot's acceleration, m/s^2 (absent: it takes any speed at once).
    pub max_accel: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSim {
    pub duration: Option<f64>,
    pub dt: Option<f64>,
}

/// `[control]`: the agents' timing, in seconds (both keys required when the table is given).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawControl {
    pub period: f64,
    pub latency_budget: f64,
}

/// Deserializes `text`, or says in one line where and why it is not a scenario file.
pub(super) fn from_toml(text: &str) -> Result<RawScenario, String> {
    toml::from_str(text).map_err(|err| one_line(text, &err))
}

/// `line L, column C: message`, with the message's own line breaks folded, and, when the
/// error points at a table (as for a missing field), the table's header named.
fn one_line(text: &str, err: &toml::de::Error) -> String {
    let message = err.message().split('\n').map(str::trim).filter(|s| !s.is_empty()).collect::<Vec<_>>();
    let message = message.join("; ");
    let Some(span) = err.span() else {
        return message;
    };
    let (line, column) = line_column(text, span.start);
    let first_line = text.get(span).and_then(|s| s.lines().next()).unwrap_or("").trim();
    if first_line.starts_with('[') && first_line.ends_with(']') && first_line.len() <= 60 {
        format!("line {line}, column {column}: {message} in {first_line}")
    } else {
        format!("line {line}, column {column}: {message}")
    }
}

/// 1-based line and column (in characters) of the byte offset `at`.
fn line_column(text: &str, at: usize) -> (usize, usize) {
    let before = text.get(..at).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |s| s.chars().count()) + 1;
    (line, column)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_and_column_count_from_one() {
        assert_eq!(line_column("ab\ncd\nef", 0), (1, 1));
        assert_eq!(line_column("ab\ncd\nef", 4), (2, 2));
        assert_eq!(line_column("é\nx", 3), (2, 1));
    }
}
