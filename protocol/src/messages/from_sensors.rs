//! What the world tells the runtime: the intruder's position (from a tracker, or the sim
//! bridge) and each defender's position (from its robot driver, or the sim bridge).

use serde::{Deserialize, Serialize};

use super::checks::{finite, optional_point, point, InvalidMessage};
use crate::names::DefenderId;

/// One observation of the intruder. Published on `keys::intruder`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IntruderSample {
    /// Sequence number of the observation; in lockstep runs, the bridge's tick `k`, which the
    /// agents echo in their `Command`.
    pub tick: u64,
    /// When the observation was made, on the run's clock, in seconds.
    pub time: f64,
    /// The intruder's position `x_A`, in metres.
    pub position: [f64; 2],
    /// The intruder's velocity in m/s, when the source estimates it.
    pub velocity: Option<[f64; 2]>,
    /// The publisher's wall clock when it sent the sample, in nanoseconds since the UNIX
    /// epoch, so a receiver can measure the sample's age.
    pub stamp_ns: u64,
    /// The source's world waits for the defenders' answers (a lockstep sim bridge): a sample's
    /// age is the run time since `time`, not the wall-clock time it spent in transit. False for
    /// a tracker and a real-time bridge, whose world runs on its own.
    pub lockstep: bool,
}

impl IntruderSample {
    /// Refuses non-finite times, positions and velocities.
    pub fn validate(&self) -> Result<(), InvalidMessage> {
        finite("IntruderSample.time", self.time)?;
        point("IntruderSample.position", &self.position)?;
        optional_point("IntruderSample.velocity", &self.velocity)
    }
}

/// One observation of a defender's position. Published on `keys::pose`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Whose position this is.
    pub defender: DefenderId,
    /// The tick of the observation (the bridge's tick in lockstep runs).
    pub tick: u64,
    /// When the observation was made, on the run's clock, in seconds.
    pub time: f64,
    /// The defender's position `x_D`, in metres.
    pub position: [f64; 2],
}

impl Pose {
    /// Refuses a non-finite time or position.
    pub fn validate(&self) -> Result<(), InvalidMessage> {
        finite("Pose.time", self.time)?;
        point("Pose.position", &self.position)
    }
}
