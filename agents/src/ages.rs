//! The ages of the intruder samples an agent acts on: how stale its picture of the intruder
//! is. Kept as a bounded window so the median reflects the recent past.

use std::collections::VecDeque;

/// How many recent ages the median is taken over.
const WINDOW: usize = 1024;

/// Recent sample ages (seconds): median over a window, maximum over the whole run.
#[derive(Debug, Clone, Default)]
pub struct SampleAges {
    recent: VecDeque<f64>,
    max: f64,
}

impl SampleAges {
    pub fn record(&mut self, age: f64) {
        if self.recent.len() == WINDOW {
            self.recent.pop_front();
        }
        self.recent.push_back(age);
        self.max = self.max.max(age);
    }

    /// The median of the recent ages (0 before any sample).
    pub fn median(&self) -> f64 {
        let mut sorted: Vec<f64> = self.recent.iter().copied().collect();
        if sorted.is_empty() {
            return 0.0;
        }
        sorted.sort_by(f64::total_cmp);
        sorted[sorted.len() / 2]
    }

    /// The largest age seen.
    pub fn max(&self) -> f64 {
        self.max
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_and_max() {
        let mut ages = SampleAges::default();
        assert_eq!(ages.median(), 0.0);
        for a in [0.003, 0.001, 0.002, 0.050] {
            ages.record(a);
        }
        assert_eq!(ages.median(), 0.003);
        assert_eq!(ages.max(), 0.050);
    }

    #[test]
    fn window_forgets_old_ages_but_not_the_max() {
        let mut ages = SampleAges::default();
        ages.record(9.0);
        for _ in 0..WINDOW {
            ages.record(0.001);
        }
        assert_eq!(ages.median(), 0.001);
        assert_eq!(ages.max(), 9.0);
    }
}
