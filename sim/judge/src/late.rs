//! An episode in which a defender was late: what it executed was outside its lease's
//! tolerance, or marked degraded, or nothing at all (`links::lateness` measures it). The
//! report lists them, and a miss on the stretch of one in progress is expected, so the judge
//! owns the record; whoever measures lateness fills it in.

use barrier::{Segment, Tolerance, Vec2};
use serde::{Deserialize, Serialize};

use crate::oracle::ON_STRETCH;

/// One episode of lateness of one defender, on the run's clock.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LateEpisode {
    pub defender: String,
    /// The side of the stretch it held (0-based).
    pub side: usize,
    /// The stretch it held, its two ends.
    pub stretch: [[f64; 2]; 2],
    /// When it became late, s.
    pub from: f64,
    /// When it was within its tolerance again, s; `null` when the run ended (or it stopped
    /// guarding) late.
    pub to: Option<f64>,
    /// The largest age of a command when it took effect (its sample's age plus its
    /// own-position error over `v_D`), during the episode, s; `null` when it executed no
    /// command at all.
    pub worst_age: Option<f64>,
    /// The longest a command acted during the episode, s (`null` as `worst_age`).
    pub worst_held: Option<f64>,
    /// Whether it executed no command at all for some of the episode.
    pub uncommanded: bool,
    /// Whether it executed a command its agent marked degraded for some of the episode.
    #[serde(default)]
    pub degraded: bool,
    /// The tolerance it was held to.
    pub tolerance: Tolerance,
}

impl LateEpisode {
    /// Whether a crossing at `time` of `point` on `side` fell on this episode's stretch while
    /// it lasted.
    pub fn covers(&self, time: f64, side: usize, point: Vec2) -> bool {
        let [from, to] = self.stretch;
        time >= self.from
            && self.to.is_none_or(|end| time < end)
            && side == self.side
            && Segment::new(Vec2::from(from), Vec2::from(to)).distance_to(&point) <= ON_STRETCH
    }
}
