//! A network link's impairments on one message stream, as a pure, seeded model: a fixed
//! delay, a random extra delay (jitter), random loss, and the reordering that jitter larger
//! than the interval between messages causes.
//!
//! paper-notes 7 and robust-control.md say what a stale sample and a held command cost; this is
//! how the simulators produce them, reproducibly. A [`Link`] takes `(time, message)` in
//! ([`Link::send`]) and gives out the messages due at a time ([`Link::deliver`]), in the
//! order they arrive. It has no clock of its own and does no I/O, so the offline simulator
//! drives it with simulated time and a networked bridge can drive it with its run clock
//! (lockstep or wall time) between receiving and publishing.
//!
//! Each message sent is lost with probability `loss`; otherwise it arrives
//! `latency + U·jitter` after it was sent, with `U` uniform on `[0, 1]`. Messages are not
//! kept in order: when the jitter exceeds the interval between two messages, the later one
//! can arrive first, as on a real network (a receiver that must act on the newest message
//! has to compare timestamps, not arrival order). Everything random comes from one
//! ChaCha8 generator seeded by the caller, so the same seed and the same sends give the same
//! deliveries on every machine.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use judge::report::control::LinkReport;
use rand::Rng;
use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Two instants closer than this (s) are the same instant: a message due at `t` is delivered
/// at `t` even if rounding put its due time a few ulps later.
pub const CLOCK_RESOLUTION: f64 = 1e-9;

/// Why impairment settings are not usable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ImpairError {
    #[error("{name} must be a finite, non-negative number of seconds, got {value}")]
    BadDelay { name: &'static str, value: f64 },
    #[error("{name} must be a probability in [0, 1], got {value}")]
    BadLoss { name: &'static str, value: f64 },
}

/// The impairments of one link: delays in seconds, loss as a probability.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Impairment {
    pub latency: f64,
    pub jitter: f64,
    pub loss: f64,
}

impl Impairment {
    /// A perfect link: every message arrives at the instant it was sent.
    pub const NONE: Impairment = Impairment { latency: 0.0, jitter: 0.0, loss: 0.0 };

    /// The report's line of a link of these settings that did `counts`.
    pub fn report(&self, counts: LinkCounts) -> LinkReport {
        let Impairment { latency, jitter, loss } = *self;
        let LinkCounts { sent, lost, delivered, reordered } = counts;
        LinkReport { latency, jitter, loss, sent, lost, delivered, reordered }
    }

    /// Validated settings. `names` are the (latency, jitter, loss) names used in errors, e.g.
    /// the command-line flags they came from.
    pub fn named(
        latency: f64,
        jitter: f64,
        loss: f64,
        names: [&'static str; 3],
    ) -> Result<Impairment, ImpairError> {
        for (name, value) in [(names[0], latency), (names[1], jitter)] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(ImpairError::BadDelay { name, value });
            }
        }
        if !(0.0..=1.0).contains(&loss) {
            return Err(ImpairError::BadLoss { name: names[2], value: loss });
        }
        Ok(Impairment { latency, jitter, loss })
    }

    /// [`Impairment::named`] with the field names.
    pub fn new(latency: f64, jitter: f64, loss: f64) -> Result<Impairment, ImpairError> {
        Self::named(latency, jitter, loss, ["latency", "jitter", "loss"])
    }

    /// The longest a delivered message takes: `latency + jitter`.
    pub fn max_delay(&self) -> f64 {
        self.latency + self.jitter
    }

    pub fn is_perfect(&self) -> bool {
        *self == Self::NONE
    }
}

/// What happened to a message given to [`Link::send`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fate {
    Lost,
    /// It will be delivered at this time.
    Due(f64),
}

/// What a link did so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LinkCounts {
    pub sent: u64,
    pub lost: u64,
    pub delivered: u64,
    /// Delivered after a message that was sent later.
    pub reordered: u64,
}

impl std::ops::Add for LinkCounts {
    type Output = LinkCounts;

    fn add(self, other: LinkCounts) -> LinkCounts {
        LinkCounts {
            sent: self.sent + other.sent,
            lost: self.lost + other.lost,
            delivered: self.delivered + other.delivered,
            reordered: self.reordered + other.reordered,
        }
    }
}

/// A message in flight, ordered for a min-heap on (due time, send order).
#[derive(Debug)]
struct InFlight<M> {
    due: f64,
    seq: u64,
    message: M,
}

impl<M> PartialEq for InFlight<M> {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl<M> Eq for InFlight<M> {}

impl<M> PartialOrd for InFlight<M> {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl<M> Ord for InFlight<M> {
    /// Reversed, so that `BinaryHeap` pops the earliest due (then the first sent) first.
    fn cmp(&self, other: &Self) -> Ordering {
        other.due.total_cmp(&self.due).then_with(|| other.seq.cmp(&self.seq))
    }
}

/// One impaired message stream.
#[derive(Debug)]
pub struct Link<M> {
    impairment: Impairment,
    rng: ChaCha8Rng,
    in_flight: BinaryHeap<InFlight<M>>,
    next_seq: u64,
    /// The largest send order delivered so far, for the reordering count.
    newest_delivered: Option<u64>,
    counts: LinkCounts,
}

impl<M> Link<M> {
    pub fn new(impairment: Impairment, seed: u64) -> Self {
        Self {
            impairment,
            rng: ChaCha8Rng::seed_from_u64(seed),
            in_flight: BinaryHeap::new(),
            next_seq: 0,
            newest_delivered: None,
            counts: LinkCounts::default(),
        }
    }

    pub fn impairment(&self) -> &Impairment {
        &self.impairment
    }

    /// Hands `message` to the link at time `sent_at` (s, on the caller's clock). Times need
    /// not increase between calls, but the model is meant for a clock that does.
    pub fn send(&mut self, sent_at: f64, message: M) -> Fate {
        self.counts.sent += 1;
        let Impairment { latency, jitter, loss } = self.impairment;
        // Draw both numbers for every message, so that one setting does not shift the
        // random stream of the other.
        let (drop, spread): (f64, f64) = (self.rng.gen(), self.rng.gen());
        if drop < loss {
            self.counts.lost += 1;
            return Fate::Lost;
        }
        let due = sent_at + latency + spread * jitter;
        self.in_flight.push(InFlight { due, seq: self.next_seq, message });
        self.next_seq += 1;
        Fate::Due(due)
    }

    /// Every message due at or before `now` (within [`CLOCK_RESOLUTION`]), in the order they
    /// arrive (due time, then send order), removed from the link.
    pub fn deliver(&mut self, now: f64) -> Vec<M> {
        let mut due = Vec::new();
        while self.in_flight.peek().is_some_and(|m| m.due <= now + CLOCK_RESOLUTION) {
            let Some(m) = self.in_flight.pop() else { break };
            self.counts.delivered += 1;
            match self.newest_delivered {
                Some(newest) if m.seq < newest => self.counts.reordered += 1,
                _ => self.newest_delivered = Some(m.seq),
            }
            due.push(m.message);
        }
        due
    }

    /// When the next message in flight is due, if any: a real-time caller sleeps until then.
    pub fn next_due(&self) -> Option<f64> {
        self.in_flight.peek().map(|m| m.due)
    }

    /// Messages sent and neither lost nor delivered yet.
    pub fn in_flight(&self) -> usize {
        self.in_flight.len()
    }

    pub fn counts(&self) -> LinkCounts {
        self.counts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Sends `n` messages (their index) every `interval` s and collects (arrival, index),
    /// polling every `poll` s.
    fn run(impairment: Impairment, seed: u64, n: usize, interval: f64, poll: f64) -> Vec<(f64, usize)> {
        let mut link = Link::new(impairment, seed);
        let mut arrivals = Vec::new();
        let horizon = n as f64 * interval + impairment.max_delay() + 1.0;
        let mut sent = 0;
        let mut now = 0.0;
        while now <= horizon {
            while sent < n && sent as f64 * interval <= now + CLOCK_RESOLUTION {
                link.send(sent as f64 * interval, sent);
                sent += 1;
            }
            arrivals.extend(link.deliver(now).into_iter().map(|k| (now, k)));
            now += poll;
        }
        assert_eq!(link.in_flight(), 0);
        arrivals
    }

    #[test]
    fn rejects_bad_settings_naming_them() {
        assert_eq!(
            Impairment::new(-1.0, 0.0, 0.0),
            Err(ImpairError::BadDelay { name: "latency", value: -1.0 })
        );
        assert!(matches!(
            Impairment::new(0.0, f64::NAN, 0.0),
            Err(ImpairError::BadDelay { name: "jitter", .. })
        ));
        let e = Impairment::named(0.0, 0.0, 1.5, ["--latency", "--jitter", "--loss"]).unwrap_err();
        assert_eq!(e.to_string(), "--loss must be a probability in [0, 1], got 1.5");
        assert!(Impairment::new(0.0, 0.0, 1.0).is_ok());
    }

    #[test]
    fn a_fixed_delay_keeps_order_and_delays_exactly() {
        let mut link = Link::new(Impairment::new(0.02, 0.0, 0.0).unwrap(), 1);
        for k in 0..5 {
            assert_eq!(link.send(k as f64 * 0.001, k), Fate::Due(k as f64 * 0.001 + 0.02));
        }
        assert!(link.deliver(0.0199).is_empty());
        assert_eq!(link.next_due(), Some(0.02));
        assert_eq!(link.deliver(0.022), vec![0, 1, 2]);
        assert_eq!(link.deliver(1.0), vec![3, 4]);
        assert_eq!(link.counts(), LinkCounts { sent: 5, lost: 0, delivered: 5, reordered: 0 });
    }

    #[test]
    fn the_same_seed_gives_the_same_deliveries() {
        let imp = Impairment::new(0.005, 0.01, 0.2).unwrap();
        let a = run(imp, 42, 500, 0.001, 0.0005);
        assert_eq!(a, run(imp, 42, 500, 0.001, 0.0005));
        assert_ne!(a, run(imp, 43, 500, 0.001, 0.0005));
    }

    #[test]
    fn delays_stay_within_latency_plus_jitter() {
        let imp = Impairment::new(0.004, 0.003, 0.0).unwrap();
        let mut link = Link::new(imp, 7);
        let mut spread = (f64::INFINITY, 0.0f64);
        for k in 0..2_000 {
            let sent = k as f64 * 0.001;
            let Fate::Due(due) = link.send(sent, k) else { panic!("no loss configured") };
            let delay = due - sent;
            assert!((0.004..=0.007 + 1e-15).contains(&delay), "{delay}");
            spread = (spread.0.min(delay), spread.1.max(delay));
        }
        assert!(spread.0 < 0.0041 && spread.1 > 0.0069, "the jitter is used over its range: {spread:?}");
    }

    #[test]
    fn the_loss_rate_is_about_right() {
        let mut link = Link::new(Impairment::new(0.0, 0.0, 0.1).unwrap(), 3);
        let n = 20_000;
        let lost = (0..n).filter(|&k| link.send(k as f64, k) == Fate::Lost).count();
        // Binomial(20000, 0.1): standard deviation 42; 5 of them either way.
        assert!((lost as f64 - 2_000.0).abs() < 212.0, "lost {lost} of {n}");
        assert_eq!(link.counts().lost, lost as u64);
        assert_eq!(link.in_flight(), n - lost);
    }

    #[test]
    fn reorders_only_when_the_jitter_exceeds_the_interval() {
        let in_order = |arrivals: &[(f64, usize)]| arrivals.windows(2).all(|w| w[0].1 < w[1].1);
        let below = run(Impairment::new(0.002, 0.0009, 0.0).unwrap(), 5, 2_000, 0.001, 0.0001);
        assert_eq!(below.len(), 2_000);
        assert!(in_order(&below), "jitter 0.9 ms < 1 ms interval: never reordered");
        let above = run(Impairment::new(0.002, 0.005, 0.0).unwrap(), 5, 2_000, 0.001, 0.0001);
        assert_eq!(above.len(), 2_000);
        assert!(!in_order(&above), "jitter 5 ms > 1 ms interval: some overtake");
    }

    mod properties {
        use super::*;
        use proptest::prelude::*;

        proptest! {
            /// Whatever the settings and the send times, every message not lost is delivered
            /// exactly once, no earlier than `latency` and no later than `latency + jitter`
            /// after it was sent, and the deliveries come out in due-time order.
            #[test]
            fn every_message_arrives_once_within_its_delay(
                latency in 0.0..0.05f64,
                jitter in 0.0..0.05f64,
                loss in 0.0..1.0f64,
                seed in any::<u64>(),
                gaps in prop::collection::vec(0.0..0.01f64, 1..200),
            ) {
                let mut link = Link::new(Impairment::new(latency, jitter, loss).unwrap(), seed);
                let mut sent_at = Vec::new();
                let mut due = Vec::new();
                let mut t = 0.0;
                for (k, gap) in gaps.iter().enumerate() {
                    t += gap;
                    sent_at.push(t);
                    if let Fate::Due(at) = link.send(t, k) {
                        due.push((k, at));
                    }
                }
                let arrivals = link.deliver(t + latency + jitter + 1.0);
                prop_assert_eq!(arrivals.len(), due.len());
                prop_assert_eq!(link.counts().lost as usize, gaps.len() - due.len());
                let mut expected: Vec<(usize, f64)> = due.clone();
                expected.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
                prop_assert_eq!(arrivals, expected.iter().map(|e| e.0).collect::<Vec<_>>());
                for (k, at) in due {
                    let delay = at - sent_at[k];
                    prop_assert!(delay >= latency - 1e-15 && delay <= latency + jitter + 1e-15);
                }
            }
        }
    }

    #[test]
    fn counts_the_reordered_deliveries() {
        let mut link = Link::new(Impairment::NONE, 0);
        // Simulate a late message by sending it with an earlier timestamp after another.
        link.send(0.5, "late");
        link.send(0.1, "early");
        assert_eq!(link.deliver(1.0), vec!["early", "late"]);
        assert_eq!(link.counts().reordered, 1);
    }
}
