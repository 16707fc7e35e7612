//! A replayed intruder track (scenario kind `replay`): timestamped positions, as a real
//! tracker logs them, between which the intruder moves in straight lines at constant speed.
//!
//! The run's `t = 0` is the first sample's time (trackers log on their own clock, often
//! Unix time); after the last sample the intruder stays where it was last seen. Straight
//! legs keep the intruder within the speed the scenario validated between consecutive
//! samples (no leg is faster than its chord), so the assumption (A1) of robust-control.md
//! holds for the replay exactly when it holds for the samples.

use barrier::Vec2;
use planner::TrackPoint;

/// Why a track cannot be replayed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReplayError {
    #[error("the replay track has no samples")]
    Empty,
    #[error("replay sample {index} is not finite")]
    NonFinite { index: usize },
    #[error("replay sample {index} is not later than the one before it")]
    NotIncreasing { index: usize },
}

/// The intruder along a track.
#[derive(Debug, Clone, PartialEq)]
pub struct Replay {
    /// Sample times relative to the first.
    times: Vec<f64>,
    points: Vec<Vec2>,
    /// Time since the first sample.
    clock: f64,
}

impl Replay {
    pub fn new(track: &[TrackPoint]) -> Result<Self, ReplayError> {
        let first = track.first().ok_or(ReplayError::Empty)?.time;
        for (index, sample) in track.iter().enumerate() {
            let finite = sample.time.is_finite() && sample.position.iter().all(|c| c.is_finite());
            if !finite {
                return Err(ReplayError::NonFinite { index });
            }
            if index > 0 && sample.time <= track[index - 1].time {
                return Err(ReplayError::NotIncreasing { index });
            }
        }
        Ok(Self {
            times: track.iter().map(|s| s.time - first).collect(),
            points: track.iter().map(|s| s.position).collect(),
            clock: 0.0,
        })
    }

    /// The leg `k` (from sample `k` to `k + 1`) the clock is on, `None` after the last sample.
    fn leg(&self) -> Option<usize> {
        let after = self.times.partition_point(|&t| t <= self.clock);
        (after < self.times.len()).then(|| after.saturating_sub(1))
    }

    pub fn position(&self) -> Vec2 {
        match self.leg() {
            None => *self.points.last().expect("a replay has at least one sample (checked in new)"),
            Some(k) => {
                let (t0, t1) = (self.times[k], self.times[k + 1]);
                let fraction = ((self.clock - t0) / (t1 - t0)).clamp(0.0, 1.0);
                self.points[k] + (self.points[k + 1] - self.points[k]) * fraction
            }
        }
    }

    pub fn velocity(&self) -> Vec2 {
        match self.leg() {
            None => Vec2::zeros(),
            Some(k) => (self.points[k + 1] - self.points[k]) / (self.times[k + 1] - self.times[k]),
        }
    }

    pub fn advance(&mut self, dt: f64) {
        self.clock += dt;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track(samples: &[(f64, f64, f64)]) -> Vec<TrackPoint> {
        samples.iter().map(|&(time, x, y)| TrackPoint { time, position: Vec2::new(x, y) }).collect()
    }

    fn close(a: Vec2, x: f64, y: f64) -> bool {
        (a - Vec2::new(x, y)).norm() < 1e-12
    }

    #[test]
    fn interpolates_between_samples_from_the_first_ones_time() {
        // A tracker on Unix time: 2 m east in 0.5 s, then 3 m north in 1 s.
        let mut r =
            Replay::new(&track(&[(1e9, 0.0, 0.0), (1e9 + 0.5, 2.0, 0.0), (1e9 + 1.5, 2.0, 3.0)])).unwrap();
        assert!(close(r.position(), 0.0, 0.0) && close(r.velocity(), 4.0, 0.0));
        r.advance(0.25);
        assert!(close(r.position(), 1.0, 0.0), "{:?}", r.position());
        r.advance(0.75);
        assert!(close(r.position(), 2.0, 1.5) && close(r.velocity(), 0.0, 3.0), "{:?}", r.position());
        r.advance(10.0);
        assert!(close(r.position(), 2.0, 3.0) && r.velocity() == Vec2::zeros(), "stays at the last sample");
    }

    #[test]
    fn a_single_sample_stands_still() {
        let mut r = Replay::new(&track(&[(3.0, 1.0, 2.0)])).unwrap();
        r.advance(1.0);
        assert!(close(r.position(), 1.0, 2.0) && r.velocity() == Vec2::zeros());
    }

    #[test]
    fn refuses_what_the_scenario_parser_would_have_refused() {
        assert_eq!(Replay::new(&[]), Err(ReplayError::Empty));
        assert_eq!(
            Replay::new(&track(&[(0.0, 0.0, 0.0), (0.0, 1.0, 0.0)])),
            Err(ReplayError::NotIncreasing { index: 1 })
        );
        assert_eq!(Replay::new(&track(&[(0.0, f64::NAN, 0.0)])), Err(ReplayError::NonFinite { index: 0 }));
    }
}
