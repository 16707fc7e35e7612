//! What the world tells the runtime: the intruder's position (from a tracker, or the sim
//! bridge), each defender's position (from its robot driver, or the sim bridge), and how old
//! the information behind what each defender executes is (its driver, or the sim bridge).

use serde::{Deserialize, Serialize};

use super::checks::{finite, non_negative, optional_point, point, InvalidMessage};
use super::from_coordinator::Tolerance;
use crate::names::{DefenderId, IntruderId};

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
    /// Which intruder the sample is of: a tracker publishes each track it follows, a sim
    /// bridge each intruder it simulates, on the same key.
    pub intruder: IntruderId,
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

/// What a defender's driver (or the sim bridge) measures of the commands it executes: how old
/// the information behind the one it holds is, against its lease's tolerance. Published on
/// `keys::lateness` when the defender becomes late or recovers, and again every half second
/// while it runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Lateness {
    /// Whose commands.
    pub defender: DefenderId,
    /// When the measure was taken, on the run's clock, in seconds.
    pub time: f64,
    /// The command executed is outside the lease's tolerance (its sample was too old when it
    /// took effect, or it has acted too long), or no command is executed: the defender's
    /// stretch has no guarantee until it is back within the tolerance and inside its safe set.
    pub late: bool,
    /// Since when (run clock, s) `late` has had its current value.
    pub since: f64,
    /// The age of the sample behind the command executed when it took effect, in seconds;
    /// `None` when no command is executed.
    pub age: Option<f64>,
    /// How long that command has acted, in seconds (`None`: none).
    pub held: Option<f64>,
    /// The tolerance it is held to (the lease's).
    pub tolerance: Tolerance,
}

impl Lateness {
    /// Refuses non-finite times and negative ages or tolerances.
    pub fn validate(&self) -> Result<(), InvalidMessage> {
        finite("Lateness.time", self.time)?;
        finite("Lateness.since", self.since)?;
        self.age.map_or(Ok(()), |age| finite("Lateness.age", age).map(|_| ()))?;
        self.held.map_or(Ok(()), |held| non_negative("Lateness.held", held))?;
        self.tolerance.validate("Lateness.tolerance")
    }
}
