//! What only the sim bridge sends: the world at every tick, the run clock and the final
//! report.

use serde::{Deserialize, Serialize};

use super::checks::{finite, InvalidMessage};
use super::from_sensors::{IntruderSample, Pose};

/// The simulated world at one instant, as the sim bridge publishes it: the intruder sample the
/// agents are to answer and every guarding defender's pose, together. Published on
/// `keys::sim_world`. It carries what a tracker (`keys::intruder`) and the robots' drivers
/// (`keys::pose`) would publish apart, in one message instead of one plus one per defender,
/// and an agent answering the sample always has its pose of the same instant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct World {
    /// The first intruder's sample (`i1`).
    pub sample: IntruderSample,
    pub poses: Vec<Pose>,
    /// The samples of the other intruders the bridge simulates, of the same tick, in the
    /// scenario's order (docs/multi-intruder.md): each agent answers its lease's intruder.
    pub others: Vec<IntruderSample>,
}

impl World {
    /// Every intruder's sample, the first intruder's first.
    pub fn samples(&self) -> impl Iterator<Item = &IntruderSample> {
        std::iter::once(&self.sample).chain(&self.others)
    }

    /// Validates every sample and every pose.
    pub fn validate(&self) -> Result<(), InvalidMessage> {
        self.samples().try_for_each(IntruderSample::validate)?;
        self.poses.iter().try_for_each(Pose::validate)
    }
}

/// The sim bridge's run clock. Published on `keys::sim_clock`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimClock {
    /// The current integration step.
    pub tick: u64,
    /// The run's clock, in seconds.
    pub time: f64,
    /// True once, when the run has ended.
    pub done: bool,
}

impl SimClock {
    /// Refuses a non-finite time.
    pub fn validate(&self) -> Result<(), InvalidMessage> {
        finite("SimClock.time", self.time).map(|_| ())
    }
}

/// The sim bridge's final report. Published on `keys::sim_report`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimReportMsg {
    /// The report as the contract's `sim --json` text (the same JSON `simulate --json`
    /// prints), carried verbatim so the report has one definition, in `sim`.
    pub json: String,
}

impl SimReportMsg {
    /// Nothing numeric to check: the text is the reader's to parse.
    pub fn validate(&self) -> Result<(), InvalidMessage> {
        Ok(())
    }
}
