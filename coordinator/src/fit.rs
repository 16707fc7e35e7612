//! What a defender's loop measurably needs of a lease, from its driver's `Lateness` reports:
//! the largest age at effect and the longest hold of the commands it executed over the last
//! [`NEED_WINDOW`], with a [`NEED_MARGIN`]. A re-plan stretches a defender only as far as a lease that tolerates this
//! need (`planner::plan::longest_tolerating`): the paper's law tolerates a shorter hold the
//! longer its stretch, so a neighbour stretched near its capacity would be `late` from its
//! first command. What the re-plan cannot cover for that reason is alarmed `unfit`.
//!
//! Without reports nothing is measured and nothing is bounded here: a robot whose driver
//! reports only poses is watched by its own agent's monitors instead.

use std::collections::VecDeque;

use barrier::Tolerance;
use protocol::messages::Lateness;

/// Seconds of the coordinator's clock over which a loop's reports make its need: long enough
/// to hold ten of the reports a driver repeats every half second, short enough that a
/// transient (a router restart stalls every command) does not bound re-plans for long.
pub const NEED_WINDOW: f64 = 5.0;

/// How much more than measured a lease must tolerate: a quarter. The worst of a few seconds of
/// a loop is not its worst ever, and a lease cut to the measure itself is `late` at the first
/// command that takes a rounding error longer.
pub const NEED_MARGIN: f64 = 1.25;

/// One defender's recent measures: `(when, age at effect, hold)`, oldest first.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Measured {
    samples: VecDeque<(f64, f64, f64)>,
}

impl Measured {
    /// Takes `report` at `now` (the coordinator's clock): a report of a command executed is a
    /// measure; one of no command says nothing of the loop's pace.
    pub fn observe(&mut self, report: &Lateness, now: f64) {
        if let (Some(age), Some(held)) = (report.age, report.held) {
            self.samples.push_back((now, age, held));
        }
        while self.samples.front().is_some_and(|(at, _, _)| now - at > NEED_WINDOW) {
            self.samples.pop_front();
        }
    }

    /// What a lease must tolerate at `now`: [`NEED_MARGIN`] times the largest age and the
    /// longest hold measured within the window; `None` when nothing was.
    pub fn need(&self, now: f64) -> Option<Tolerance> {
        let recent = self.samples.iter().filter(|(at, _, _)| now - at <= NEED_WINDOW);
        let worst = recent.fold(None, |worst: Option<(f64, f64)>, &(_, age, hold)| {
            Some(worst.map_or((age, hold), |(a, h)| (a.max(age), h.max(hold))))
        });
        worst.map(|(age, hold)| Tolerance { age: NEED_MARGIN * age, hold: NEED_MARGIN * hold })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::messages::Tolerance as WireTolerance;
    use protocol::DefenderId;

    fn report(age: Option<f64>, held: Option<f64>) -> Lateness {
        Lateness {
            defender: DefenderId::new("d1").expect("a valid id"),
            time: 0.0,
            late: false,
            since: 0.0,
            age,
            held,
            tolerance: WireTolerance { age: 0.0, hold: 5e-3 },
        }
    }

    #[test]
    fn the_need_is_the_worst_measure_of_the_window() {
        let mut measured = Measured::default();
        assert_eq!(measured.need(0.0), None, "nothing measured");
        measured.observe(&report(Some(0.0), Some(1e-3)), 0.0);
        measured.observe(&report(Some(2e-4), Some(4e-3)), 1.0);
        measured.observe(&report(None, None), 1.5);
        let with_margin =
            |age: f64, hold: f64| Some(Tolerance { age: NEED_MARGIN * age, hold: NEED_MARGIN * hold });
        assert_eq!(measured.need(1.5), with_margin(2e-4, 4e-3));
        measured.observe(&report(Some(0.0), Some(1e-3)), 5.5);
        assert_eq!(measured.need(5.5), with_margin(2e-4, 4e-3), "1.0 is still in the window");
        assert_eq!(measured.need(6.2), with_margin(0.0, 1e-3), "the transient left it");
        assert_eq!(measured.need(11.0), None, "nothing measured for a window");
    }
}
