//! The alarms defenders raise over their own guarantee (`barrier::monitors`), as a run
//! records them: every episode a monitor of a defender was raised, on the run's clock.
//!
//! The offline simulator raises them on board ([`crate::aboard`]), the sim bridge reads them
//! off the commands its actuators execute; both hand every step's set to the world
//! ([`world::simulation::Simulation::advance_with`]), which keeps an [`AlarmLog`] per defender, so
//! their reports list the same episodes.

use barrier::{Monitor, Raised};
use serde::{Deserialize, Serialize};

/// One episode of one monitor of one defender.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AlarmEpisode {
    pub defender: String,
    /// The monitor: `outside`, `stale_sample`, `stale_pose` or `not_following`.
    pub reason: Monitor,
    /// When it was raised, s.
    pub from: f64,
    /// When it cleared, s; `null` when raised at the end of the run.
    pub to: Option<f64>,
}

/// One defender's episodes.
#[derive(Debug, Clone, PartialEq)]
pub struct AlarmLog {
    defender: String,
    raised: Raised,
    /// The episodes, the open ones (`to: None`) at the end.
    episodes: Vec<AlarmEpisode>,
}

impl AlarmLog {
    pub fn new(defender: String) -> Self {
        Self { defender, raised: Raised::default(), episodes: Vec::new() }
    }

    /// The monitors raised at `time`: each one that was not opens an episode, each one that is
    /// no longer closes its own.
    pub fn observe(&mut self, time: f64, raised: Raised) {
        if raised == self.raised {
            return;
        }
        for monitor in Monitor::ALL {
            match (self.raised.contains(monitor), raised.contains(monitor)) {
                (false, true) => self.episodes.push(AlarmEpisode {
                    defender: self.defender.clone(),
                    reason: monitor,
                    from: time,
                    to: None,
                }),
                (true, false) => {
                    let open = self.episodes.iter_mut().rev().find(|e| e.reason == monitor && e.to.is_none());
                    if let Some(episode) = open {
                        episode.to = Some(time);
                    }
                }
                _ => {}
            }
        }
        self.raised = raised;
    }

    pub fn episodes(&self) -> &[AlarmEpisode] {
        &self.episodes
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_monitor_has_its_own_episodes() {
        let mut log = AlarmLog::new("d1".into());
        log.observe(0.0, Raised::default());
        log.observe(1.0, Raised::of(&[Monitor::NotFollowing]));
        log.observe(2.0, Raised::of(&[Monitor::NotFollowing, Monitor::Outside]));
        log.observe(3.0, Raised::of(&[Monitor::Outside]));
        let episodes: Vec<_> = log.episodes().iter().map(|e| (e.reason, e.from, e.to)).collect();
        assert_eq!(episodes, vec![(Monitor::NotFollowing, 1.0, Some(3.0)), (Monitor::Outside, 2.0, None)]);
        let json = serde_json::to_value(&log.episodes()[0]).expect("serializes");
        assert_eq!(json["reason"], "not_following");
    }
}
