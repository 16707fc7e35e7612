//! What a run is judged by, accumulated tick by tick: per defender the least barrier value
//! and the largest control effort; the initial safety of the fleet; the intruder's fastest
//! step; and the oracle's verdicts.

use barrier::Barriers;

use crate::oracle::Crossing;

/// Per-defender accumulators.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DefenderStats {
    /// The least of `h_L`, `h_R` over the states recorded.
    pub min_h: f64,
    /// The largest `|u| / v_D` over the controls applied.
    pub max_u_ratio: f64,
    pub interceptions: usize,
}

/// The accumulators of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct Statistics {
    /// Whether every defender started in its safe set `C_i` (61).
    pub initially_safe: bool,
    pub defenders: Vec<DefenderStats>,
    /// The largest `|Δx_A| / dt` over the steps: the speed the defenders actually faced.
    pub max_intruder_speed: f64,
    pub steps: u64,
    pub crossings: usize,
    pub intercepted: usize,
    /// Missed crossings where no defender is assigned (an uncovered stretch of the plan).
    pub missed_expected: usize,
    /// Missed crossings on a covered stretch: the guarantee failed there.
    pub missed_unexpected: usize,
}

impl Statistics {
    /// The statistics before the first step, from the barriers of the initial state.
    pub fn new(initial: &[Barriers]) -> Self {
        Self {
            initially_safe: initial.iter().all(Barriers::in_safe_set),
            defenders: initial
                .iter()
                .map(|b| DefenderStats { min_h: b.min(), max_u_ratio: 0.0, interceptions: 0 })
                .collect(),
            max_intruder_speed: 0.0,
            steps: 0,
            crossings: 0,
            intercepted: 0,
            missed_expected: 0,
            missed_unexpected: 0,
        }
    }

    /// The barriers of a state, without a control (the final state of a run).
    pub fn record_state(&mut self, barriers: &[Barriers]) {
        for (stats, b) in self.defenders.iter_mut().zip(barriers) {
            stats.min_h = stats.min_h.min(b.min());
        }
    }

    /// One tick: its state's barriers and the controls applied from it, as `|u| / v_D`.
    pub fn record_tick(&mut self, barriers: &[Barriers], u_ratios: &[f64]) {
        self.record_state(barriers);
        for (stats, ratio) in self.defenders.iter_mut().zip(u_ratios) {
            stats.max_u_ratio = stats.max_u_ratio.max(*ratio);
        }
        self.steps += 1;
    }

    pub fn record_intruder_speed(&mut self, speed: f64) {
        self.max_intruder_speed = self.max_intruder_speed.max(speed);
    }

    pub fn record_crossings(&mut self, crossings: &[Crossing]) {
        for c in crossings {
            self.crossings += 1;
            match c.defender {
                Some(i) => {
                    self.intercepted += 1;
                    if let Some(stats) = self.defenders.get_mut(i) {
                        stats.interceptions += 1;
                    }
                }
                None if c.covered => self.missed_unexpected += 1,
                None => self.missed_expected += 1,
            }
        }
    }

    pub fn missed(&self) -> usize {
        self.missed_expected + self.missed_unexpected
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::oracle::Direction;
    use barrier::Vec2;

    fn b(h_l: f64, h_r: f64) -> Barriers {
        Barriers { h_l, h_r }
    }

    #[test]
    fn initial_safety_needs_every_defender_in_its_set() {
        assert!(Statistics::new(&[b(0.1, 0.0), b(1.0, 2.0)]).initially_safe);
        assert!(!Statistics::new(&[b(0.1, 0.2), b(-1e-9, 2.0)]).initially_safe);
    }

    #[test]
    fn keeps_the_least_barrier_and_the_largest_effort() {
        let mut stats = Statistics::new(&[b(0.5, 0.7)]);
        stats.record_tick(&[b(0.5, 0.7)], &[0.2]);
        stats.record_tick(&[b(0.3, 0.1)], &[0.9]);
        stats.record_tick(&[b(0.6, 0.4)], &[0.4]);
        stats.record_state(&[b(0.05, 0.2)]);
        assert_eq!(stats.defenders[0].min_h, 0.05);
        assert_eq!(stats.defenders[0].max_u_ratio, 0.9);
        assert_eq!(stats.steps, 3);
    }

    #[test]
    fn sorts_crossings_into_intercepted_expected_and_unexpected_misses() {
        let crossing = |covered, defender| Crossing {
            time: 0.0,
            point: Vec2::zeros(),
            side: 0,
            direction: Direction::In,
            covered,
            defender,
        };
        let mut stats = Statistics::new(&[b(1.0, 1.0), b(1.0, 1.0)]);
        stats.record_crossings(&[crossing(true, Some(1)), crossing(true, None), crossing(false, None)]);
        stats.record_crossings(&[crossing(true, Some(1))]);
        assert_eq!((stats.crossings, stats.intercepted, stats.missed()), (4, 2, 2));
        assert_eq!((stats.missed_expected, stats.missed_unexpected), (1, 1));
        assert_eq!(stats.defenders[1].interceptions, 2);
        assert_eq!(stats.defenders[0].interceptions, 0);
    }
}
