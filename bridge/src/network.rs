//! The network the bridge puts between the world and the agents: `--latency`, `--jitter`,
//! `--loss` on the intruder samples, `--command-latency`, `--command-jitter`,
//! `--command-loss` on each defender's commands, on top of whatever the real network adds.
//!
//! The model is the offline simulator's ([`links::ends`]), with one difference: the
//! tracker's samples go out on one key to every agent, so they cross one link (seeded as the
//! offline run seeds defender 0's), where the offline run gives each defender its own. Each
//! defender's commands cross their own link, seeded as offline. So with a fixed sample delay
//! (no sample jitter or loss) and any command impairments, a lockstep run applies the same
//! commands at the same ticks as `perimeter simulate` with the same flags and seed.
//!
//! In lockstep the links run on simulated time; in real time on the bridge's wall-clock run
//! time, so the agents measure the injected delay in the samples' ages.

use crate::Sighting;
use barrier::Vec2;
use judge::report::control::{LinkReport, WorstTiming};
use links::impair::LinkCounts;
use links::{Actuator, Links, SampleFeed, Setpoint, Stamped};
use serde::Serialize;

/// The samples of one instant as they cross the emulated link.
#[derive(Debug, Clone)]
struct InFlight(Sighting);

impl Stamped for InFlight {
    fn taken_at(&self) -> f64 {
        self.0.time()
    }
}

/// The emulated links and what they did.
pub struct EmulatedNetwork {
    links: Links,
    samples: SampleFeed<InFlight>,
    /// One actuator per simulated defender, by simulation index.
    actuators: Vec<Actuator>,
    observed: WorstTiming,
}

/// What the emulated network did, for the bridge's report.
#[derive(Debug, Clone, Serialize)]
pub struct NetworkReport {
    /// Time between the samples the agents are asked to answer, s.
    pub control_period: f64,
    /// The one sample link (tracker to every agent).
    pub samples: LinkReport,
    /// The command links (agent to actuator), summed over the defenders.
    pub commands: LinkReport,
    pub seed: u64,
    /// Lockstep only (in simulated time): the largest age of the sample behind a command when
    /// it took effect, and the longest a command was held. `null` in real time, where the
    /// agents measure the ages (see `perimeter status`).
    pub observed: Option<WorstTiming>,
}

impl EmulatedNetwork {
    /// The links, with `initial` as the samples every agent starts from.
    pub fn new(links: Links, initial: Sighting) -> Self {
        Self {
            samples: links.sample_feed(0, InFlight(initial)),
            links,
            actuators: Vec::new(),
            observed: WorstTiming::default(),
        }
    }

    /// The tracker's samples, sent at `now`.
    pub fn sense(&mut self, now: f64, samples: Sighting) {
        self.samples.send(now, InFlight(samples));
    }

    /// The newest samples the agents have at `now`.
    pub fn newest_sample(&mut self, now: f64) -> &Sighting {
        &self.samples.newest(now).0
    }

    /// The samples that arrive at `now`, in arrival order.
    pub fn arriving_samples(&mut self, now: f64) -> Vec<Sighting> {
        self.samples.arrivals(now).into_iter().map(|s| s.0).collect()
    }

    /// When the next sample in flight arrives.
    pub fn next_sample_due(&self) -> Option<f64> {
        self.samples.next_due()
    }

    /// Defender `i`'s command, sent at `now`.
    pub fn command(&mut self, i: usize, now: f64, setpoint: Setpoint) {
        self.actuator(i).send(now, setpoint);
    }

    /// The control defender `i`'s actuator holds over the step from `now`, the defender being
    /// at `position`.
    pub fn actuate(&mut self, i: usize, now: f64, position: Vec2) -> f64 {
        self.actuator(i);
        self.actuators[i].actuate(now, position, &mut self.observed)
    }

    /// The command defender `i`'s actuator holds: its sample's time, since when it acts (on
    /// the links' clock) and its own-position error then.
    pub fn in_effect(&self, i: usize) -> Option<links::lateness::InEffect> {
        self.actuators.get(i).and_then(Actuator::in_effect)
    }

    /// The alarms defender `i`'s agent raised with the command its actuator holds.
    pub fn raised(&self, i: usize) -> barrier::Raised {
        self.actuators.get(i).map_or_else(barrier::Raised::default, Actuator::raised)
    }

    /// Defender `i` stopped guarding: its actuator forgets the command it held.
    pub fn release(&mut self, i: usize) {
        if let Some(actuator) = self.actuators.get_mut(i) {
            actuator.release();
        }
    }

    fn actuator(&mut self, i: usize) -> &mut Actuator {
        while self.actuators.len() <= i {
            let actuator = self.links.actuator(self.actuators.len());
            self.actuators.push(actuator);
        }
        &mut self.actuators[i]
    }

    /// The report at the end of a run at time `end`; `observed` only for simulated time.
    pub fn report(&self, control_period: f64, end: f64, simulated_time: bool) -> NetworkReport {
        let mut observed = self.observed;
        for actuator in &self.actuators {
            actuator.finish(end, &mut observed);
        }
        let commands = self.actuators.iter().map(Actuator::counts).fold(LinkCounts::default(), |a, b| a + b);
        NetworkReport {
            control_period,
            samples: self.links.samples.report(self.samples.counts()),
            commands: self.links.commands.report(commands),
            seed: self.links.seed,
            observed: simulated_time.then_some(observed),
        }
    }
}
