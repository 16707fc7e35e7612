//! What a run is judged by, accumulated tick by tick: per defender the least barrier value
//! and the largest control effort; the initial safety of the fleet; the intruder's fastest
//! step; and the oracle's verdicts.

use barrier::{Barriers, Vec2};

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

/// Per-intruder counts of the oracle's verdicts.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct IntruderStats {
    pub crossings: usize,
    pub intercepted: usize,
    pub missed: usize,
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
    /// The counts of each intruder, by index (one for a single-intruder run).
    pub intruders: Vec<IntruderStats>,
    /// The largest `|Δx_A|^2` over the steps, the one `max_intruder_speed` was computed from.
    largest_step_squared: f64,
}

impl Statistics {
    /// The statistics before the first step, from the barriers of the initial state, for a
    /// run of one intruder.
    pub fn new(initial: &[Barriers]) -> Self {
        Self::with_intruders(initial, 1)
    }

    /// [`Statistics::new`] for a run of `intruders` intruders.
    pub fn with_intruders(initial: &[Barriers], intruders: usize) -> Self {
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
            intruders: vec![IntruderStats::default(); intruders],
            largest_step_squared: 0.0,
        }
    }

    /// The barriers of a state, without a control (the final state of a run).
    pub fn record_state(&mut self, barriers: &[Barriers]) {
        for (stats, b) in self.defenders.iter_mut().zip(barriers) {
            // `b.min()` spelled out: a call into the barrier crate otherwise, at every step.
            stats.min_h = stats.min_h.min(b.h_l).min(b.h_r);
        }
    }

    /// One tick: its state's barriers and the controls applied from it, each with its
    /// defender's top speed, `(u, v_D)`.
    pub fn record_tick(&mut self, barriers: &[Barriers], controls: impl IntoIterator<Item = (f64, f64)>) {
        self.record_state(barriers);
        for (stats, (u, v_d)) in self.defenders.iter_mut().zip(controls) {
            stats.max_u_ratio = stats.max_u_ratio.max(u.abs() / v_d);
        }
        self.steps += 1;
    }

    /// One step of the intruder, `Δx_A` over `dt`: its speed `|Δx_A| / dt` is kept if it is
    /// the largest. Only the squared length is compared, the speed computed when it is a new
    /// largest: rounded square root and division never decrease as their argument grows, so
    /// this gives the very number that taking the largest of every step's speed would.
    pub fn record_intruder_step(&mut self, step: &Vec2, dt: f64) {
        let squared = step.norm_squared();
        if squared > self.largest_step_squared {
            self.largest_step_squared = squared;
            self.max_intruder_speed = self.max_intruder_speed.max(squared.sqrt() / dt);
        }
    }

    /// The oracle's verdicts on some crossings. A miss is expected where no defender is
    /// assigned, where the defenders assigned were without their guarantee (late, or with a
    /// monitor of their own raised), or by an intruder that had no layer of its own
    /// (outnumbered); unexpected otherwise.
    pub fn record_crossings(&mut self, crossings: &[Crossing]) {
        for c in crossings {
            self.crossings += 1;
            let intruder = self.intruders.get_mut(c.intruder);
            match c.defender {
                Some(i) => {
                    self.intercepted += 1;
                    if let Some(stats) = self.defenders.get_mut(i) {
                        stats.interceptions += 1;
                    }
                }
                None if c.covered && !c.unguaranteed && !c.outnumbered => self.missed_unexpected += 1,
                None => self.missed_expected += 1,
            }
            if let Some(counts) = intruder {
                counts.crossings += 1;
                if c.defender.is_some() {
                    counts.intercepted += 1;
                } else {
                    counts.missed += 1;
                }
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
    use barrier::{Monitor, Raised};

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
        stats.record_tick(&[b(0.5, 0.7)], [(0.4, 2.0)]);
        stats.record_tick(&[b(0.3, 0.1)], [(-1.8, 2.0)]);
        stats.record_tick(&[b(0.6, 0.4)], [(0.8, 2.0)]);
        stats.record_state(&[b(0.05, 0.2)]);
        assert_eq!(stats.defenders[0].min_h, 0.05);
        assert_eq!(stats.defenders[0].max_u_ratio, 0.9);
        assert_eq!(stats.steps, 3);
    }

    /// The largest speed from the largest squared step is the largest of the steps' speeds,
    /// to the bit.
    #[test]
    fn keeps_the_intruders_largest_speed() {
        let mut stats = Statistics::new(&[]);
        let dt = 1e-4;
        let steps: Vec<Vec2> = (0..1000)
            .map(|k| {
                let angle = k as f64 * 0.37;
                Vec2::new(angle.cos(), angle.sin()) * (1e-3 * (1.0 + 1e-12 * (k % 17) as f64))
            })
            .collect();
        for step in &steps {
            stats.record_intruder_step(step, dt);
        }
        let largest = steps.iter().map(|s| s.norm() / dt).fold(0.0, f64::max);
        assert_eq!(stats.max_intruder_speed, largest);
    }

    #[test]
    fn sorts_crossings_into_intercepted_expected_and_unexpected_misses() {
        let crossing = |covered, defender| Crossing {
            time: 0.0,
            point: Vec2::zeros(),
            side: 0,
            direction: Direction::In,
            covered,
            late: false,
            raised: Raised::default(),
            unguaranteed: false,
            defender,
            intruder: 0,
            outnumbered: false,
        };
        let mut stats = Statistics::new(&[b(1.0, 1.0), b(1.0, 1.0)]);
        stats.record_crossings(&[crossing(true, Some(1)), crossing(true, None), crossing(false, None)]);
        stats.record_crossings(&[crossing(true, Some(1))]);
        assert_eq!((stats.crossings, stats.intercepted, stats.missed()), (4, 2, 2));
        assert_eq!((stats.missed_expected, stats.missed_unexpected), (1, 1));
        stats.record_crossings(&[Crossing { late: true, unguaranteed: true, ..crossing(true, None) }]);
        assert_eq!(stats.missed_expected, 2, "a miss on a late defender's stretch is expected");
        let alarmed = Raised::of(&[Monitor::NotFollowing]);
        stats.record_crossings(&[Crossing { raised: alarmed, unguaranteed: true, ..crossing(true, None) }]);
        assert_eq!(stats.missed_expected, 3, "a miss under a defender's own alarm is expected");
        assert_eq!(stats.defenders[1].interceptions, 2);
        assert_eq!(stats.defenders[0].interceptions, 0);
        assert_eq!(stats.intruders, [IntruderStats { crossings: 6, intercepted: 2, missed: 4 }]);
    }

    #[test]
    fn counts_each_intruder_and_expects_the_misses_of_an_outnumbered_one() {
        let crossing = |intruder, defender, outnumbered| Crossing {
            time: 0.0,
            point: Vec2::zeros(),
            side: 0,
            direction: Direction::In,
            covered: true,
            late: false,
            raised: Raised::default(),
            unguaranteed: false,
            defender,
            intruder,
            outnumbered,
        };
        let mut stats = Statistics::with_intruders(&[b(1.0, 1.0)], 3);
        stats.record_crossings(&[
            crossing(0, Some(0), false),
            crossing(1, None, false),
            crossing(2, None, true),
        ]);
        assert_eq!((stats.missed_expected, stats.missed_unexpected), (1, 1));
        let counts = |c, i, m| IntruderStats { crossings: c, intercepted: i, missed: m };
        assert_eq!(stats.intruders, [counts(1, 1, 0), counts(1, 0, 1), counts(1, 0, 1)]);
    }
}
