//! The links of a run ([`Links`]) and the two ends of a defender's control loop over them:
//! where the intruder samples arrive ([`SampleFeed`]) and where the commands take effect
//! ([`Actuator`]). Each end of defender `i` is built by [`Links::sample_feed`] and
//! [`Links::actuator`], which give it its own seed, so every user emulates the same network.
//!
//! The offline controlled run and the networked sim bridge emulate the same network with
//! these, so that a lockstep run over agent processes and an offline run with the same
//! impairments apply the same commands at the same ticks. Both ends are pure: the caller
//! drives them with its clock (simulated time, or a bridge's wall-clock run time).

use barrier::{Raised, Vec2};

use judge::report::control::WorstTiming;

use crate::impair::{Impairment, Link, LinkCounts};
use crate::lateness::InEffect;

/// The two links of every defender and the seed of their impairments.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Links {
    /// Tracker to agent: the intruder samples.
    pub samples: Impairment,
    /// Agent to actuator: the commands.
    pub commands: Impairment,
    pub seed: u64,
}

impl Links {
    pub const PERFECT: Links = Links { samples: Impairment::NONE, commands: Impairment::NONE, seed: 0 };

    /// The receiving end of defender `defender`'s sample link, whose controller already knows
    /// `initial`.
    pub fn sample_feed<S: Stamped + Clone>(&self, defender: usize, initial: S) -> SampleFeed<S> {
        SampleFeed::new(self.samples, link_seed(self.seed, defender, 0), initial)
    }

    /// The receiving end of defender `defender`'s command link.
    pub fn actuator(&self, defender: usize) -> Actuator {
        Actuator::new(self.commands, link_seed(self.seed, defender, 1))
    }
}

/// A distinct seed per defender and link (0: samples, 1: commands), from the run's seed.
fn link_seed(seed: u64, defender: usize, link: u64) -> u64 {
    seed.wrapping_add((2 * defender as u64 + link).wrapping_mul(0x9E37_79B9_7F4A_7C15))
}

/// What the controller needs of a sample: when it was taken.
pub trait Stamped {
    /// The instant the sample was taken, on the run's clock (s).
    fn taken_at(&self) -> f64;
}

/// The receiving end of a sample link: what arrived, keeping the newest by timestamp (samples
/// may arrive out of order; a controller acts on the newest it has, not the last to arrive).
#[derive(Debug)]
pub struct SampleFeed<S> {
    link: Link<S>,
    newest: S,
}

impl<S: Stamped + Clone> SampleFeed<S> {
    /// A feed whose controller already knows `initial` (the run starts with the intruder in
    /// view).
    pub fn new(impairment: Impairment, seed: u64, initial: S) -> Self {
        Self { link: Link::new(impairment, seed), newest: initial }
    }

    /// The tracker sends `sample` at `now`.
    pub fn send(&mut self, now: f64, sample: S) {
        self.link.send(now, sample);
    }

    /// Takes what is due at `now`; returns the newest sample in hand.
    pub fn newest(&mut self, now: f64) -> &S {
        for sample in self.link.deliver(now) {
            if sample.taken_at() > self.newest.taken_at() {
                self.newest = sample;
            }
        }
        &self.newest
    }

    /// Every sample due at `now`, in arrival order (older ones included, as a network would
    /// hand them over); the newest is remembered.
    pub fn arrivals(&mut self, now: f64) -> Vec<S> {
        let due = self.link.deliver(now);
        for sample in &due {
            if sample.taken_at() > self.newest.taken_at() {
                self.newest = sample.clone();
            }
        }
        due
    }

    /// When the next sample in flight is due, if any.
    pub fn next_due(&self) -> Option<f64> {
        self.link.next_due()
    }

    pub fn counts(&self) -> LinkCounts {
        self.link.counts()
    }
}

/// A command on its way to an actuator: when it was computed, from a sample taken when and
/// from which own position (`None`: the executor cannot tell which, so the command has no
/// guarantee), whether its agent marked it degraded (not the law: no guarantee either), and
/// the alarms its agent had raised with it (its guarantee not in force while it acts).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setpoint {
    pub computed_at: f64,
    pub sample_time: f64,
    pub pose: Option<Vec2>,
    pub degraded: bool,
    pub u: f64,
    pub raised: Raised,
}

/// The receiving end of a command link: the actuator applies the newest command by
/// computation time and holds it until a newer one arrives; before the first, it stands still.
#[derive(Debug)]
pub struct Actuator {
    link: Link<Setpoint>,
    /// The command applied, since when, and how far the defender then was from the position
    /// the command was computed from (m).
    applied: Option<(Setpoint, f64, f64)>,
}

impl Actuator {
    pub fn new(impairment: Impairment, seed: u64) -> Self {
        Self { link: Link::new(impairment, seed), applied: None }
    }

    /// The controller sends `setpoint` at `now`.
    pub fn send(&mut self, now: f64, setpoint: Setpoint) {
        self.link.send(now, setpoint);
    }

    /// The control held over the step from `now`, with the defender at `position`; what took
    /// effect is recorded in `observed` (the age of its sample, and how long the command it
    /// replaced was held).
    pub fn actuate(&mut self, now: f64, position: Vec2, observed: &mut WorstTiming) -> f64 {
        for setpoint in self.link.deliver(now) {
            let newer = self.applied.is_none_or(|(held, ..)| setpoint.computed_at > held.computed_at);
            if newer {
                if let Some((_, since, _)) = self.applied {
                    observed.max_hold = observed.max_hold.max(now - since);
                }
                observed.max_sample_age = observed.max_sample_age.max(now - setpoint.sample_time);
                let pose_error = setpoint.pose.map_or(f64::INFINITY, |pose| (position - pose).norm());
                self.applied = Some((setpoint, now, pose_error));
            }
        }
        self.applied.map_or(0.0, |(setpoint, ..)| setpoint.u)
    }

    /// The command held: the time of its sample and since when it acts (on the caller's
    /// clock); `None` when none is held.
    pub fn in_effect(&self) -> Option<InEffect> {
        self.applied.map(|(setpoint, since, pose_error)| InEffect {
            sample_time: setpoint.sample_time,
            since,
            pose_error,
            degraded: setpoint.degraded,
        })
    }

    /// The alarms its agent had raised with the command held (none when none is held).
    pub fn raised(&self) -> Raised {
        self.applied.map_or(Raised::default(), |(setpoint, ..)| setpoint.raised)
    }

    /// Records in `observed` how long the last command was held when the run ended at `end`.
    pub fn finish(&self, end: f64, observed: &mut WorstTiming) {
        if let Some((_, since, _)) = self.applied {
            observed.max_hold = observed.max_hold.max(end - since);
        }
    }

    /// Stops the actuator: the held command is dropped (a robot whose controller went away
    /// stands still until a new command arrives).
    pub fn release(&mut self) {
        self.applied = None;
    }

    pub fn counts(&self) -> LinkCounts {
        self.link.counts()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Clone, Copy, PartialEq)]
    struct At(f64);

    impl Stamped for At {
        fn taken_at(&self) -> f64 {
            self.0
        }
    }

    #[test]
    fn a_feed_keeps_the_newest_by_timestamp_not_by_arrival() {
        let mut feed = SampleFeed::new(Impairment::NONE, 0, At(0.0));
        feed.send(0.2, At(0.2));
        feed.send(0.2, At(0.1));
        assert_eq!(feed.arrivals(0.2), vec![At(0.2), At(0.1)]);
        assert_eq!(*feed.newest(0.3), At(0.2));
    }

    #[test]
    fn a_delayed_feed_gives_the_initial_sample_until_the_first_arrives() {
        let delay = Impairment::new(0.002, 0.0, 0.0).unwrap();
        let mut feed = SampleFeed::new(delay, 0, At(0.0));
        feed.send(0.001, At(0.001));
        assert_eq!(*feed.newest(0.002), At(0.0));
        assert_eq!(feed.next_due(), Some(0.003));
        assert_eq!(*feed.newest(0.003), At(0.001));
    }

    #[test]
    fn an_actuator_holds_the_newest_command_and_records_age_and_hold() {
        let delay = Impairment::new(0.001, 0.0, 0.0).unwrap();
        let mut actuator = Actuator::new(delay, 0);
        let mut observed = WorstTiming::default();
        let here = Vec2::zeros();
        assert_eq!(actuator.actuate(0.0, here, &mut observed), 0.0, "still before the first command");
        actuator.send(
            0.0,
            Setpoint {
                computed_at: 0.0,
                sample_time: 0.0,
                pose: Some(here),
                degraded: false,
                u: 1.0,
                raised: Raised::default(),
            },
        );
        assert_eq!(actuator.actuate(0.0005, here, &mut observed), 0.0);
        assert_eq!(actuator.actuate(0.001, here, &mut observed), 1.0);
        actuator.send(
            0.002,
            Setpoint {
                computed_at: 0.002,
                sample_time: 0.0015,
                pose: Some(here),
                degraded: false,
                u: -2.0,
                raised: Raised::default(),
            },
        );
        assert_eq!(actuator.actuate(0.0025, here, &mut observed), 1.0, "held");
        assert_eq!(actuator.actuate(0.003, here, &mut observed), -2.0);
        assert!((observed.max_hold - 0.002).abs() < 1e-12);
        assert!((observed.max_sample_age - 0.0015).abs() < 1e-12);
        actuator.finish(0.010, &mut observed);
        assert!((observed.max_hold - 0.007).abs() < 1e-12);
        actuator.release();
        assert_eq!(actuator.actuate(0.011, here, &mut observed), 0.0, "released: stands still");
    }

    #[test]
    fn an_actuator_measures_how_far_the_defender_moved_from_the_pose_a_command_used() {
        let delay = Impairment::new(0.002, 0.0, 0.0).unwrap();
        let mut actuator = Actuator::new(delay, 0);
        let mut observed = WorstTiming::default();
        let computed_from = Vec2::new(1.0, 0.0);
        actuator.send(
            0.0,
            Setpoint {
                computed_at: 0.0,
                sample_time: 0.0,
                pose: Some(computed_from),
                degraded: false,
                u: 1.0,
                raised: Raised::default(),
            },
        );
        // 2 ms later the defender, still under the command before, has moved 3 cm.
        actuator.actuate(0.002, Vec2::new(1.03, 0.0), &mut observed);
        let effect = actuator.in_effect().expect("in effect");
        assert!((effect.pose_error - 0.03).abs() < 1e-12, "{effect:?}");
        actuator.send(
            0.002,
            Setpoint {
                computed_at: 0.002,
                sample_time: 0.002,
                pose: None,
                degraded: false,
                u: 0.0,
                raised: Raised::default(),
            },
        );
        actuator.actuate(0.004, Vec2::new(1.05, 0.0), &mut observed);
        assert_eq!(actuator.in_effect().map(|e| e.pose_error), Some(f64::INFINITY), "an unknown pose");
    }
}
