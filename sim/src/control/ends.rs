//! The two ends of a defender's control loop over impaired links: where the intruder samples
//! arrive ([`SampleFeed`]) and where the commands take effect ([`Actuator`]).
//!
//! The offline controlled run and the networked sim bridge emulate the same network with
//! these, so that a lockstep run over agent processes and an offline run with the same
//! impairments apply the same commands at the same ticks. Both ends are pure: the caller
//! drives them with its clock (simulated time, or a bridge's wall-clock run time).

use super::report::Observed;
use crate::impair::{Impairment, Link, LinkCounts};

/// A distinct seed per defender and link (0: samples, 1: commands), from the run's seed.
pub fn link_seed(seed: u64, defender: usize, link: u64) -> u64 {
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

/// A command on its way to an actuator: when it was computed, from a sample taken when.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setpoint {
    pub computed_at: f64,
    pub sample_time: f64,
    pub u: f64,
}

/// The receiving end of a command link: the actuator applies the newest command by
/// computation time and holds it until a newer one arrives; before the first, it stands still.
#[derive(Debug)]
pub struct Actuator {
    link: Link<Setpoint>,
    /// The command applied, and since when.
    applied: Option<(Setpoint, f64)>,
}

impl Actuator {
    pub fn new(impairment: Impairment, seed: u64) -> Self {
        Self { link: Link::new(impairment, seed), applied: None }
    }

    /// The controller sends `setpoint` at `now`.
    pub fn send(&mut self, now: f64, setpoint: Setpoint) {
        self.link.send(now, setpoint);
    }

    /// The control held over the step from `now`; what took effect is recorded in `observed`
    /// (the age of its sample, and how long the command it replaced was held).
    pub fn actuate(&mut self, now: f64, observed: &mut Observed) -> f64 {
        for setpoint in self.link.deliver(now) {
            let newer = self.applied.is_none_or(|(held, _)| setpoint.computed_at > held.computed_at);
            if newer {
                if let Some((_, since)) = self.applied {
                    observed.max_hold = observed.max_hold.max(now - since);
                }
                observed.max_sample_age = observed.max_sample_age.max(now - setpoint.sample_time);
                self.applied = Some((setpoint, now));
            }
        }
        self.applied.map_or(0.0, |(setpoint, _)| setpoint.u)
    }

    /// Records in `observed` how long the last command was held when the run ended at `end`.
    pub fn finish(&self, end: f64, observed: &mut Observed) {
        if let Some((_, since)) = self.applied {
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
        let mut observed = Observed::default();
        assert_eq!(actuator.actuate(0.0, &mut observed), 0.0, "still before the first command");
        actuator.send(0.0, Setpoint { computed_at: 0.0, sample_time: 0.0, u: 1.0 });
        assert_eq!(actuator.actuate(0.0005, &mut observed), 0.0);
        assert_eq!(actuator.actuate(0.001, &mut observed), 1.0);
        actuator.send(0.002, Setpoint { computed_at: 0.002, sample_time: 0.0015, u: -2.0 });
        assert_eq!(actuator.actuate(0.0025, &mut observed), 1.0, "held");
        assert_eq!(actuator.actuate(0.003, &mut observed), -2.0);
        assert!((observed.max_hold - 0.002).abs() < 1e-12);
        assert!((observed.max_sample_age - 0.0015).abs() < 1e-12);
        actuator.finish(0.010, &mut observed);
        assert!((observed.max_hold - 0.007).abs() < 1e-12);
        actuator.release();
        assert_eq!(actuator.actuate(0.011, &mut observed), 0.0, "released: stands still");
    }
}
