//! What a defender agent sends: its announcement to the coordinator, its answer to a lease,
//! its control for the driver, and its state on request.

use serde::{Deserialize, Serialize};

use super::checks::{finite, non_negative, optional_point, positive, InvalidMessage};
use super::from_coordinator::{AlarmReason, Epoch, Lease, Tolerance};
use crate::names::DefenderId;

/// The agent tells the coordinator what it can do. Published on `keys::agent_announce` when
/// the agent starts (and repeated until a lease arrives), and with `leaving` when it stops.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Announce {
    /// Who is announcing.
    pub defender: DefenderId,
    /// The defender's top speed `v_D`, in m/s.
    pub max_speed: f64,
    /// The guard half-length `s`, in metres.
    pub guard: f64,
    /// True when the agent is shutting down and gives up any lease.
    pub leaving: bool,
    /// How fast the robot changes its speed, m/s^2 (`None`: at once, the paper's (2)).
    pub max_accel: Option<f64>,
    /// The accuracy of the intruder's tracker the agent was told, m.
    pub position_error: f64,
}

impl Announce {
    /// Refuses a speed, guard or acceleration that is not a positive finite number, and a
    /// negative tracker error.
    pub fn validate(&self) -> Result<(), InvalidMessage> {
        positive("Announce.max_speed", self.max_speed)?;
        positive("Announce.guard", self.guard)?;
        self.max_accel.map_or(Ok(()), |a| positive("Announce.max_accel", a))?;
        non_negative("Announce.position_error", self.position_error)
    }
}

/// The agent accepts or refuses a lease. Published on `keys::agent_ack`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LeaseAck {
    /// Who answers.
    pub defender: DefenderId,
    /// The epoch of the lease answered.
    pub epoch: Epoch,
    /// True when the agent now guards the granted stretch (or holds none, for a revocation).
    pub accepted: bool,
    /// Why the lease was refused (`None` when accepted).
    pub reason: Option<String>,
}

impl LeaseAck {
    /// Nothing numeric to check.
    pub fn validate(&self) -> Result<(), InvalidMessage> {
        Ok(())
    }
}

/// The agent's control for one intruder sample. Published on `keys::agent_command`, read by
/// the robot driver (or the sim bridge).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Command {
    /// Who is to move.
    pub defender: DefenderId,
    /// The tick of the `IntruderSample` this command answers.
    pub tick: u64,
    /// The tick of the defender's own `Pose` it was computed from (a lockstep bridge refuses an
    /// answer computed from an older pose than the one it published for the tick).
    pub pose_tick: u64,
    /// The signed speed along the granted stretch, in m/s, positive from the grant's `from`
    /// (`x_L`) towards its `to` (`x_R`), already clamped to `[-v_D, v_D]`.
    pub u: f64,
    /// The left barrier value `h_L` (59) at the sample.
    pub h_l: f64,
    /// The right barrier value `h_R` (60) at the sample.
    pub h_r: f64,
    /// The epoch of the lease acted under (`None`: no lease, the command holds still).
    pub epoch: Option<Epoch>,
    /// True when the agent is not running the guaranteed law (stale samples, no pose, ...).
    pub degraded: bool,
    /// The age of the intruder sample when the command was computed, in seconds.
    pub sample_age: f64,
    /// The run-clock time of the sample it answers (its `IntruderSample::time`), in seconds:
    /// whoever executes the command measures the age of what it acts on from it.
    pub sample_time: f64,
    /// The wall-clock stamp of that sample (its `IntruderSample::stamp_ns`), in nanoseconds
    /// since the UNIX epoch: the same age on a driver's wall clock.
    pub sample_stamp_ns: u64,
    /// The tolerance of the lease acted under (`Grant::tolerance`): outside it the executor
    /// raises the `late` alarm. `None` without a law.
    pub tolerance: Option<Tolerance>,
    /// The agent's own alarms in force when it computed the command, each at most once, in the
    /// order of [`AlarmReason::RAISED_BY_AGENTS`]: while any is, its stretch has no guarantee
    /// (a miss on it is expected).
    pub alarms: Vec<AlarmReason>,
}

impl Command {
    /// Refuses non-finite controls, barrier values or times, negative ages or tolerances, and
    /// alarms that are not an agent's own, repeated or out of order.
    pub fn validate(&self) -> Result<(), InvalidMessage> {
        finite("Command.u", self.u)?;
        finite("Command.h_l", self.h_l)?;
        finite("Command.h_r", self.h_r)?;
        non_negative("Command.sample_age", self.sample_age)?;
        finite("Command.sample_time", self.sample_time)?;
        self.tolerance.map_or(Ok(()), |t| t.validate("Command.tolerance"))?;
        own_alarms("Command.alarms", self.alarms.iter().copied())
    }
}

/// Whether `reasons` are an agent's own alarms, each at most once, in the order of
/// [`AlarmReason::RAISED_BY_AGENTS`].
fn own_alarms(field: &'static str, reasons: impl Iterator<Item = AlarmReason>) -> Result<(), InvalidMessage> {
    let mut last = None;
    for reason in reasons {
        if !reason.raised_by_agents() || last.is_some_and(|before| before >= reason) {
            return Err(InvalidMessage::NotAgentAlarms { field });
        }
        last = Some(reason);
    }
    Ok(())
}

/// One of an agent's own alarms, and since when it is raised.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RaisedAlarm {
    pub reason: AlarmReason,
    /// Since when, on the run's clock (the pose clock of the agent), in seconds.
    pub since: f64,
}

/// The agent's own alarms: what its monitors find of the premises of its guarantee.
/// Published on `keys::agent_alarms` at each change and every half second while it holds a
/// lease; the coordinator alarms the agent's stretch for each.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AgentAlarms {
    pub defender: DefenderId,
    /// When the agent looked, on the run's clock, in seconds.
    pub time: f64,
    /// The lease's epoch the alarms are about (`None`: it holds none, and raises nothing).
    pub epoch: Option<Epoch>,
    /// The alarms in force, in the order of [`AlarmReason::RAISED_BY_AGENTS`]; empty: none.
    pub raised: Vec<RaisedAlarm>,
}

impl AgentAlarms {
    /// Refuses non-finite times and reasons that are not an agent's own (or repeated).
    pub fn validate(&self) -> Result<(), InvalidMessage> {
        finite("AgentAlarms.time", self.time)?;
        for alarm in &self.raised {
            finite("AgentAlarms.raised.since", alarm.since)?;
        }
        own_alarms("AgentAlarms.raised", self.raised.iter().map(|a| a.reason))
    }
}

/// The agent's reply to a query on `keys::agent_state`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AgentState {
    /// Who replies.
    pub defender: DefenderId,
    /// The defender's top speed `v_D`, in m/s.
    pub max_speed: f64,
    /// The guard half-length `s`, in metres.
    pub guard: f64,
    /// The lease the agent holds, if any.
    pub lease: Option<Lease>,
    /// True when the agent is not running the guaranteed law.
    pub degraded: bool,
    /// The latest barrier values `[h_L, h_R]`, once the agent has computed any.
    pub h: Option<[f64; 2]>,
    /// The median age of recent intruder samples on arrival, in seconds (0 before any).
    pub sample_age_p50: f64,
    /// The largest age of recent intruder samples on arrival, in seconds (0 before any).
    pub sample_age_max: f64,
    /// How many undecodable messages the agent has received.
    pub dropped: u64,
    /// The alarm of the robust law: the latest intruder sample was older on arrival than the
    /// latency budget of the lease, so the agent runs degraded (holds its neutral point)
    /// until a sample within the budget arrives.
    pub budget_exceeded: bool,
    /// How many intruder samples arrived older than the lease's latency budget.
    pub over_budget_samples: u64,
    /// The robot's acceleration, m/s^2 (`None`: instant), as in its announcement.
    pub max_accel: Option<f64>,
    /// The tracker's accuracy the agent was told, m, as in its announcement.
    pub position_error: f64,
    /// Its own alarms in force (as its latest `AgentAlarms`).
    pub raised: Vec<RaisedAlarm>,
}

impl AgentState {
    /// Refuses a non-positive speed or guard, non-finite barrier values, negative ages, and
    /// an invalid grant in the lease.
    pub fn validate(&self) -> Result<(), InvalidMessage> {
        positive("AgentState.max_speed", self.max_speed)?;
        positive("AgentState.guard", self.guard)?;
        if let Some(lease) = &self.lease {
            lease.validate()?;
        }
        optional_point("AgentState.h", &self.h)?;
        non_negative("AgentState.sample_age_p50", self.sample_age_p50)?;
        non_negative("AgentState.sample_age_max", self.sample_age_max)?;
        self.max_accel.map_or(Ok(()), |a| positive("AgentState.max_accel", a))?;
        non_negative("AgentState.position_error", self.position_error)?;
        own_alarms("AgentState.raised", self.raised.iter().map(|a| a.reason))
    }
}
