//! The agents' own alarms on the wire: a monitor of `barrier::monitors` is an
//! [`AlarmReason`] of the protocol, one for one, and a command's `alarms` a [`Raised`] set.

use barrier::{Monitor, Raised};
use protocol::messages::AlarmReason;

/// The wire's reason for a monitor.
pub fn reason_of(monitor: Monitor) -> AlarmReason {
    match monitor {
        Monitor::Outside => AlarmReason::Outside,
        Monitor::StaleSample => AlarmReason::StaleSample,
        Monitor::StalePose => AlarmReason::StalePose,
        Monitor::NotFollowing => AlarmReason::NotFollowing,
    }
}

/// The monitor an agent raises for `reason`, if it is one of an agent's.
pub fn monitor_of(reason: AlarmReason) -> Option<Monitor> {
    Monitor::ALL.into_iter().find(|m| reason_of(*m) == reason)
}

/// The set of monitors a command's (or a report's) `alarms` name; the other reasons are not an
/// agent's and a decoded message never has them.
pub fn raised_of(reasons: &[AlarmReason]) -> Raised {
    Raised::of(&reasons.iter().filter_map(|r| monitor_of(*r)).collect::<Vec<_>>())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_monitor_is_a_reason_an_agent_raises_and_back() {
        for monitor in Monitor::ALL {
            let reason = reason_of(monitor);
            assert!(reason.raised_by_agents());
            assert_eq!(reason.to_string(), monitor.name());
            assert_eq!(monitor_of(reason), Some(monitor));
        }
        assert_eq!(AlarmReason::RAISED_BY_AGENTS.map(monitor_of).map(Option::unwrap), Monitor::ALL);
        assert_eq!(monitor_of(AlarmReason::Late), None);
        let set = raised_of(&[AlarmReason::Outside, AlarmReason::NotFollowing]);
        assert_eq!(set, Raised::of(&[Monitor::Outside, Monitor::NotFollowing]));
    }
}
