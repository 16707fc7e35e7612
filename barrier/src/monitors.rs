//! The premises of the guarantee, watched by the defender itself.
//!
//! The theorems of docs/robust-control.md (sections 5 and 14) promise interception while their
//! premises hold; nothing in a real fleet makes them hold. These are the four a defender can
//! check from what it has (its samples, its poses, its own commands), whatever drives the
//! robot; each one raised is an alarm on its stretch, at once:
//!
//! | monitor | raised when | premise |
//! |---|---|---|
//! | [`Monitor::Outside`] | the barriers on its data are below `-ρ`: the true state has left the safe set | the conclusion itself, `H >= 0` |
//! | [`Monitor::StaleSample`] | the sample it acts on is older than its lease's tolerance, on its own clock | (A3): samples at most `τ` old |
//! | [`Monitor::StalePose`] | its newest pose is older than the tolerance allows, or poses stopped | (A4): its position known |
//! | [`Monitor::NotFollowing`] | the velocity its poses show is not one its commands and declared dynamics allow | (A2)/(A9): the actuator follows |
//!
//! A monitor clears once its cause is gone **and** the agent's data certify the state inside
//! the tightened safe set: the guarantee is forward invariance, so it resumes only from inside.
//! A robot that cannot follow fails the check whenever it is asked for more than it can do and
//! passes it in between, so for `not_following` the cause counts as gone only once the robot
//! has followed for [`FOLLOWED_FOR`] without a failure.

use serde::{Deserialize, Serialize};

/// How long (run clock, s) a robot found not following must follow its commands, every check
/// passed, before that alarm clears: a tenth of a second of good behaviour, a hundred pose
/// intervals in lockstep at 1 ms, ten at a driver's 100 Hz.
pub const FOLLOWED_FOR: f64 = 0.1;

/// One premise of the guarantee that a defender watches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Monitor {
    /// Its state is outside the safe set its lease's law guarantees.
    Outside,
    /// The intruder sample it acts on is older than its lease's tolerance.
    StaleSample,
    /// Its own pose is older than its lease's tolerance allows, or poses stopped coming.
    StalePose,
    /// Its robot does not follow its commands within the declared dynamics.
    NotFollowing,
}

impl Monitor {
    /// Every monitor, in the order of [`Raised`]'s bits.
    pub const ALL: [Monitor; 4] =
        [Monitor::Outside, Monitor::StaleSample, Monitor::StalePose, Monitor::NotFollowing];

    /// The name of the alarm reason it raises (`outside`, `stale_sample`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Monitor::Outside => "outside",
            Monitor::StaleSample => "stale_sample",
            Monitor::StalePose => "stale_pose",
            Monitor::NotFollowing => "not_following",
        }
    }

    fn bit(self) -> u8 {
        1 << (self as u8)
    }

    /// How long its cause must have been gone before it may clear.
    fn settle(self) -> f64 {
        match self {
            Monitor::NotFollowing => FOLLOWED_FOR,
            Monitor::Outside | Monitor::StaleSample | Monitor::StalePose => 0.0,
        }
    }
}

impl std::fmt::Display for Monitor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A set of monitors: those raised.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct Raised(u8);

impl Raised {
    /// The set of the given monitors.
    pub fn of(monitors: &[Monitor]) -> Self {
        Self(monitors.iter().fold(0, |bits, m| bits | m.bit()))
    }

    /// The monitors in either set.
    pub fn union(self, other: Raised) -> Raised {
        Raised(self.0 | other.0)
    }

    /// The monitors in this set and not in `other`.
    pub fn without(self, other: Raised) -> Raised {
        Raised(self.0 & !other.0)
    }

    pub fn contains(self, monitor: Monitor) -> bool {
        self.0 & monitor.bit() != 0
    }

    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// The monitors in the set, in [`Monitor::ALL`]'s order.
    pub fn iter(self) -> impl Iterator<Item = Monitor> {
        Monitor::ALL.into_iter().filter(move |m| self.contains(*m))
    }
}

/// What one look at the loop found, monitor by monitor: `Some(true)` the premise is broken now,
/// `Some(false)` it holds now, `None` not looked at this time. `certified`: whether the data
/// certify the state inside the tightened safe set now (`None`: not computed).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Findings {
    pub outside: Option<bool>,
    pub stale_sample: Option<bool>,
    pub stale_pose: Option<bool>,
    pub not_following: Option<bool>,
    pub certified: Option<bool>,
}

impl Findings {
    fn of(&self, monitor: Monitor) -> Option<bool> {
        match monitor {
            Monitor::Outside => self.outside,
            Monitor::StaleSample => self.stale_sample,
            Monitor::StalePose => self.stale_pose,
            Monitor::NotFollowing => self.not_following,
        }
    }
}

/// One monitor's state.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
enum State {
    #[default]
    Clear,
    /// Raised at `since`; `gone_since`, since when its premise has held again (it clears at a
    /// certification once that is [`Monitor::settle`] old).
    Raised { since: f64, gone_since: Option<f64> },
}

/// A monitor raised or cleared, at a time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    pub monitor: Monitor,
    pub raised: bool,
    pub at: f64,
}

/// The four monitors of one defender.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Monitors {
    states: [State; 4],
}

impl Monitors {
    /// Takes what one look found at `time`; returns what was raised or cleared.
    #[inline]
    pub fn observe(&mut self, time: f64, findings: &Findings) -> Vec<Transition> {
        let broken = [findings.outside, findings.stale_sample, findings.stale_pose, findings.not_following];
        if self.states.iter().all(|s| *s == State::Clear) && !broken.contains(&Some(true)) {
            // Nothing raised and nothing to raise: the common look, every tick of every
            // defender, changes nothing.
            return Vec::new();
        }
        let mut changes = Vec::new();
        for (monitor, state) in Monitor::ALL.into_iter().zip(&mut self.states) {
            let finding = findings.of(monitor);
            *state = match (*state, finding) {
                (State::Clear, Some(true)) => {
                    changes.push(Transition { monitor, raised: true, at: time });
                    State::Raised { since: time, gone_since: None }
                }
                (State::Raised { since, .. }, Some(true)) => State::Raised { since, gone_since: None },
                (State::Raised { since, gone_since: None }, Some(false)) => {
                    State::Raised { since, gone_since: Some(time) }
                }
                (other, _) => other,
            };
            let settled = |gone: f64| time - gone >= monitor.settle();
            if let (State::Raised { gone_since: Some(gone), .. }, Some(true)) = (*state, findings.certified) {
                if settled(gone) {
                    changes.push(Transition { monitor, raised: false, at: time });
                    *state = State::Clear;
                }
            }
        }
        changes
    }

    /// Clears every monitor at once: the defender holds another lease, or none, and what was
    /// watched no longer applies.
    pub fn reset(&mut self, time: f64) -> Vec<Transition> {
        let changes =
            self.raised().iter().map(|monitor| Transition { monitor, raised: false, at: time }).collect();
        self.states = Default::default();
        changes
    }

    /// The monitors raised now.
    #[inline]
    pub fn raised(&self) -> Raised {
        let bits = Monitor::ALL
            .into_iter()
            .zip(&self.states)
            .filter(|(_, s)| matches!(s, State::Raised { .. }))
            .fold(0, |bits, (m, _)| bits | m.bit());
        Raised(bits)
    }

    /// Since when `monitor` is raised, if it is.
    pub fn since(&self, monitor: Monitor) -> Option<f64> {
        match self.states[monitor as usize] {
            State::Raised { since, .. } => Some(since),
            State::Clear => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_monitor_is_raised_at_once_and_clears_only_once_certified() {
        let mut m = Monitors::default();
        let stale = Findings { stale_sample: Some(true), certified: Some(true), ..Findings::default() };
        let changes = m.observe(1.0, &stale);
        assert_eq!(changes, vec![Transition { monitor: Monitor::StaleSample, raised: true, at: 1.0 }]);
        // Fresh again but not certified: still raised.
        let fresh = Findings { stale_sample: Some(false), certified: Some(false), ..Findings::default() };
        assert!(m.observe(2.0, &fresh).is_empty());
        assert_eq!(m.since(Monitor::StaleSample), Some(1.0));
        // Certified later, without a new look at the samples: now it clears.
        let certified = Findings { certified: Some(true), ..Findings::default() };
        assert_eq!(
            m.observe(3.0, &certified),
            vec![Transition { monitor: Monitor::StaleSample, raised: false, at: 3.0 }]
        );
        assert!(m.raised().is_empty());
    }

    #[test]
    fn a_robot_found_not_following_must_follow_for_a_while_before_it_clears() {
        let mut m = Monitors::default();
        let look = |failed: bool| Findings {
            not_following: Some(failed),
            certified: Some(true),
            ..Findings::default()
        };
        m.observe(1.0, &look(true));
        assert!(m.observe(1.05, &look(false)).is_empty(), "followed for 0 s yet");
        assert!(m.observe(1.1, &look(false)).is_empty(), "followed for 0.05 s");
        m.observe(1.12, &look(true));
        assert!(m.observe(1.2, &look(false)).is_empty(), "a new failure starts the count again");
        let cleared = m.observe(1.3, &look(false));
        assert_eq!(cleared, vec![Transition { monitor: Monitor::NotFollowing, raised: false, at: 1.3 }]);
    }

    #[test]
    fn a_cause_that_returns_keeps_the_alarm_since_its_start() {
        let mut m = Monitors::default();
        m.observe(1.0, &Findings { not_following: Some(true), ..Findings::default() });
        m.observe(2.0, &Findings { not_following: Some(false), ..Findings::default() });
        m.observe(3.0, &Findings { not_following: Some(true), certified: Some(true), ..Findings::default() });
        assert_eq!(m.since(Monitor::NotFollowing), Some(1.0));
        assert!(m.raised().contains(Monitor::NotFollowing));
    }

    #[test]
    fn raised_sets_list_their_monitors_in_order() {
        let set = Raised::of(&[Monitor::NotFollowing, Monitor::Outside]);
        assert_eq!(set.iter().collect::<Vec<_>>(), vec![Monitor::Outside, Monitor::NotFollowing]);
        let stale = Raised::of(&[Monitor::StalePose, Monitor::Outside]);
        assert_eq!(set.without(stale), Raised::of(&[Monitor::NotFollowing]));
        assert_eq!(stale.without(set), Raised::of(&[Monitor::StalePose]));
        assert_eq!(Monitor::StalePose.to_string(), "stale_pose");
    }
}
