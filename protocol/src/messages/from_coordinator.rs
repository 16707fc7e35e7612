//! What the coordinator sends: leases to single agents, and the plan and alarms to everyone.
//! (Its reply to a status query is in `status`.)

use std::fmt;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::checks::{finite, non_negative, optional_point, paired, point, positive, InvalidMessage};
use crate::names::{DefenderId, IntruderId};

/// The version of a lease, ordered by `(term, seq)`: a receiver ignores anything older than
/// what it already holds.
///
/// `term` grows each time a coordinator takes charge, `seq` with each plan that coordinator
/// issues, so a plan from a new coordinator beats every plan of the old one.
///
/// On the wire and in JSON an epoch is the pair `[term, seq]` (the contract's
/// `"epoch": [2, 5]`). Postcard writes a pair exactly as it writes a struct of two fields,
/// so this one representation serves both and the frame is what a derived struct would give
/// (a unit test pins this).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct Epoch {
    /// Grows with each coordinator that takes charge.
    pub term: u64,
    /// Grows with each plan issued within a term.
    pub seq: u64,
}

impl fmt::Display for Epoch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}.{}", self.term, self.seq)
    }
}

impl Serialize for Epoch {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        (self.term, self.seq).serialize(serializer)
    }
}

impl<'de> Deserialize<'de> for Epoch {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let (term, seq) = <(u64, u64)>::deserialize(deserializer)?;
        Ok(Self { term, seq })
    }
}

/// Everything an agent needs to run the law (67) on one stretch, with the parameters it was
/// planned for, so the agent can check the plan against what it knows of itself.
///
/// With a timing budget (`period` and `latency_budget`, both or neither) the agent runs the
/// robust law of `docs/robust-control.md` instead: it tightens the barriers by the latency
/// budget, and the gain lies in the window `2/((23) - 2τ) <= γ <= 1/Δt`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Grant {
    /// The polygon side holding the stretch (0-based: side `k` runs from vertex `k` to
    /// vertex `k + 1`).
    pub side: u32,
    /// The stretch's left end `x_L`, in metres.
    pub from: [f64; 2],
    /// The stretch's right end `x_R`, in metres.
    pub to: [f64; 2],
    /// The intruder's top speed `v_A`, in m/s.
    pub intruder_speed: f64,
    /// The smoothing constant `ε` of (4) (0.001 unless the scenario says otherwise).
    pub epsilon: f64,
    /// The gain `γ` of the law (67), at least the bound (63).
    pub gamma: f64,
    /// The guard half-length `s` the plan assumed, in metres.
    pub guard: f64,
    /// The top speed `v_D` the plan assumed, in m/s.
    pub max_speed: f64,
    /// Where the planner would like the defender to start, if it chose a place.
    pub position: Option<[f64; 2]>,
    /// The control period `Δt` the plan assumed, in seconds (`None`: the paper's
    /// continuous-time law). Given together with `latency_budget`.
    pub period: Option<f64>,
    /// The largest intruder-sample age `τ` the plan assumed, in seconds. Given together
    /// with `period`.
    pub latency_budget: Option<f64>,
    /// What the law's guarantee tolerates of the loop that executes it: whoever executes the
    /// commands (a driver, the sim bridge) raises the `late` alarm outside it.
    pub tolerance: Tolerance,
    /// The layer (`0..layers`, docs/multi-intruder.md) whose cover the stretch is part of; 0
    /// in a plan of one layer.
    pub layer: u32,
    /// The intruder whose samples the law answers: its layer's (`i1` in a plan of one layer).
    /// The agent ignores every other track.
    pub intruder: IntruderId,
    /// The robot's acceleration the plan assumed, m/s^2 (`None`: instant velocity, the
    /// paper's). With it the agent runs the acceleration-limited law at `cruise_speed`
    /// (docs/robust-control.md sections 13-16). Given together with `cruise_speed`.
    pub max_accel: Option<f64>,
    /// The speed the acceleration-limited law commands at most, m/s (at most `max_speed`).
    pub cruise_speed: Option<f64>,
    /// The tracker's accuracy the plan assumed, m (`intruder.position_error`): the law
    /// tightens its barriers by it (with a timing budget only).
    pub position_error: f64,
}

/// What a law's guarantee tolerates of a sampled, delayed loop (docs/robust-control.md,
/// section 5): every command acts on an intruder sample at most `age` old at the instant it
/// takes effect, and no command acts longer than `hold`. The paper's law tolerates no
/// latency (`age` 0) and a hold of `1/γ`; the robust law its budget `τ`, `Δt`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Tolerance {
    /// The largest age of the sample behind a command when it takes effect, in seconds.
    pub age: f64,
    /// The longest a command may act before a newer one replaces it, in seconds.
    pub hold: f64,
}

impl Tolerance {
    /// Refuses negative or non-finite times.
    pub fn validate(&self, field: &'static str) -> Result<(), InvalidMessage> {
        non_negative(field, self.age)?;
        non_negative(field, self.hold)
    }
}

impl Grant {
    /// Refuses non-finite points and speeds, gains, guards or periods that are not positive,
    /// a negative `ε` or latency budget, and a period without a latency budget or the other
    /// way round. (Whether the stretch and the budget suit the defender is the agent's to
    /// check, with `barrier`.)
    pub fn validate(&self) -> Result<(), InvalidMessage> {
        point("Grant.from", &self.from)?;
        point("Grant.to", &self.to)?;
        positive("Grant.intruder_speed", self.intruder_speed)?;
        non_negative("Grant.epsilon", self.epsilon)?;
        positive("Grant.gamma", self.gamma)?;
        positive("Grant.guard", self.guard)?;
        positive("Grant.max_speed", self.max_speed)?;
        optional_point("Grant.position", &self.position)?;
        self.tolerance.validate("Grant.tolerance")?;
        non_negative("Grant.position_error", self.position_error)?;
        if let Some((accel, cruise)) =
            paired(("Grant.max_accel", self.max_accel), ("Grant.cruise_speed", self.cruise_speed))?
        {
            positive("Grant.max_accel", accel)?;
            positive("Grant.cruise_speed", cruise)?;
        }
        if let Some((period, latency)) =
            paired(("Grant.period", self.period), ("Grant.latency_budget", self.latency_budget))?
        {
            positive("Grant.period", period)?;
            non_negative("Grant.latency_budget", latency)?;
        }
        Ok(())
    }

    /// The timing budget `(period, latency_budget)`, when the grant has one.
    pub fn budget(&self) -> Option<(f64, f64)> {
        self.period.zip(self.latency_budget)
    }
}

/// The coordinator gives a defender a stretch to guard, or takes it back. Published on
/// `keys::lease`; the agent answers with a `LeaseAck`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Lease {
    /// Whose lease this is.
    pub defender: DefenderId,
    /// The lease's version; an agent ignores a lease older than the one it holds.
    pub epoch: Epoch,
    /// The stretch to guard; `None` revokes: the defender holds no stretch.
    pub grant: Option<Grant>,
}

impl Lease {
    /// Validates the grant, if any.
    pub fn validate(&self) -> Result<(), InvalidMessage> {
        self.grant.as_ref().map_or(Ok(()), Grant::validate)
    }
}

/// One stretch of the plan and who holds it (the contract's `pending` entries have this
/// form too).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannedStretch {
    /// Who is to guard it.
    pub defender: DefenderId,
    /// The polygon side (0-based).
    pub side: u32,
    /// The stretch's left end, in metres.
    pub from: [f64; 2],
    /// The stretch's right end, in metres.
    pub to: [f64; 2],
    /// The layer whose cover it is part of (0 in a plan of one layer). `#[serde(default)]`
    /// lets a reader take JSON without it.
    #[serde(default)]
    pub layer: u32,
}

impl PlannedStretch {
    pub(crate) fn validate(&self) -> Result<(), InvalidMessage> {
        point("PlannedStretch.from", &self.from)?;
        point("PlannedStretch.to", &self.to)
    }
}

/// A stretch of the perimeter (one the plan cannot cover).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StretchMsg {
    /// The polygon side (0-based).
    pub side: u32,
    /// The stretch's left end, in metres.
    pub from: [f64; 2],
    /// The stretch's right end, in metres.
    pub to: [f64; 2],
    /// Since when, on the run's clock in seconds, when known.
    pub since: Option<f64>,
}

impl StretchMsg {
    pub(crate) fn validate(&self) -> Result<(), InvalidMessage> {
        point("StretchMsg.from", &self.from)?;
        point("StretchMsg.to", &self.to)?;
        self.since.map_or(Ok(()), |since| finite("StretchMsg.since", since).map(|_| ()))
    }
}

/// The coordinator's whole plan. Published on `keys::plan` with each new epoch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanAnnouncement {
    /// The plan's epoch (that of the leases it issues).
    pub epoch: Epoch,
    /// Who guards which stretch.
    pub assignments: Vec<PlannedStretch>,
    /// The stretches the plan cannot cover.
    pub uncovered: Vec<StretchMsg>,
    /// Which intruder each layer's leases of this epoch follow, in layer order: one entry per
    /// layer of the plan.
    pub layers: Vec<LayerFollowing>,
}

/// The intruder one layer of the plan follows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LayerFollowing {
    /// The layer (`0..layers`).
    pub layer: u32,
    /// The intruder its leases name (`Grant::intruder`).
    pub intruder: IntruderId,
}

impl PlanAnnouncement {
    /// Refuses non-finite points and times.
    pub fn validate(&self) -> Result<(), InvalidMessage> {
        self.assignments.iter().try_for_each(PlannedStretch::validate)?;
        self.uncovered.iter().try_for_each(StretchMsg::validate)
    }
}

/// Why a stretch is without the guarantee. `outside` to `not_following` are raised by the stretch's own
/// agent, whose monitors watch the premises of its guarantee (docs/design.md, "The agents
/// watch their own guarantee"); the coordinator holds each as an alarm on its stretch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AlarmReason {
    /// No live defender holds an accepted lease for it (lost, vanished, switching, never
    /// planned).
    Unguarded,
    /// Its defender holds it, but executes commands from information older than its lease's
    /// tolerance (or none at all): the loop is too slow for the guarantee.
    Late,
    /// The alarm's intruder has no layer: there are more tracks than layers, and the whole
    /// perimeter is without the guarantee against it (docs/multi-intruder.md).
    Outnumbered,
    /// The alarm's intruder has a layer, but the layer has not switched to it yet: some
    /// defender of the layer is still outside its safe set `C_i` for it. The whole perimeter
    /// is without the guarantee against it until the layer follows it.
    Switching,
    /// Its agent's data put its state outside the safe set its lease's law guarantees: the
    /// barriers on them are below what the law tolerates (`-ρ`).
    Outside,
    /// The intruder sample its agent acts on is older than its lease's tolerance, on the
    /// agent's own clock.
    StaleSample,
    /// Its agent's own pose is older than its lease's tolerance allows, or poses stopped.
    StalePose,
    /// Its robot does not follow its agent's commands within the declared dynamics: the
    /// velocity between two poses is not one the commands and `max_accel` allow.
    NotFollowing,
    /// A lost defender's stretch that no lease fits: the neighbours could reach it, but only
    /// under a lease whose tolerance is below what their loops were measured to need (their
    /// command hold and sample age), which would be `late` from its first command.
    Unfit,
}

impl AlarmReason {
    /// The reasons an agent raises about itself (its monitors), in this order on the wire.
    pub const RAISED_BY_AGENTS: [AlarmReason; 4] =
        [AlarmReason::Outside, AlarmReason::StaleSample, AlarmReason::StalePose, AlarmReason::NotFollowing];

    /// Whether an agent raises this reason about itself.
    pub fn raised_by_agents(self) -> bool {
        Self::RAISED_BY_AGENTS.contains(&self)
    }
}

impl fmt::Display for AlarmReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            AlarmReason::Unguarded => "unguarded",
            AlarmReason::Late => "late",
            AlarmReason::Outnumbered => "outnumbered",
            AlarmReason::Switching => "switching",
            AlarmReason::Outside => "outside",
            AlarmReason::StaleSample => "stale_sample",
            AlarmReason::StalePose => "stale_pose",
            AlarmReason::NotFollowing => "not_following",
            AlarmReason::Unfit => "unfit",
        })
    }
}

/// A stretch of the perimeter without the guarantee, and why: the contract's `alarms` entries.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Alarm {
    /// The polygon side (0-based).
    pub side: u32,
    /// The stretch's left end, in metres.
    pub from: [f64; 2],
    /// The stretch's right end, in metres.
    pub to: [f64; 2],
    /// Since when, on the run's clock in seconds, when known.
    pub since: Option<f64>,
    pub reason: AlarmReason,
    /// The defender whose stretch it is, for a `late` alarm and those its agent raises.
    pub defender: Option<DefenderId>,
    /// The intruder the alarm is about; `None`: every intruder (the alarms of a plan of one
    /// layer). Against the other intruders the stretch keeps its guarantee. `#[serde(default)]`
    /// lets a reader take JSON without it.
    #[serde(default)]
    pub intruder: Option<IntruderId>,
}

impl Alarm {
    /// Whether the alarm applies to a crossing by `intruder`.
    pub fn applies_to(&self, intruder: &str) -> bool {
        self.intruder.as_ref().is_none_or(|id| id.as_str() == intruder)
    }
}

impl Alarm {
    pub(crate) fn validate(&self) -> Result<(), InvalidMessage> {
        point("Alarm.from", &self.from)?;
        point("Alarm.to", &self.to)?;
        self.since.map_or(Ok(()), |since| finite("Alarm.since", since).map(|_| ()))
    }
}

/// The stretches that no defender covers with the guarantee right now. Published on
/// `keys::alarms` whenever the set changes, and again every second.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Alarms {
    /// The epoch of the plan the alarms are measured against.
    pub epoch: Epoch,
    /// The alarms in force.
    pub alarms: Vec<Alarm>,
}

impl Alarms {
    /// Refuses non-finite points and times.
    pub fn validate(&self) -> Result<(), InvalidMessage> {
        self.alarms.iter().try_for_each(Alarm::validate)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn epochs_order_by_term_then_seq() {
        let e = |term, seq| Epoch { term, seq };
        assert!(e(1, 9) < e(2, 0));
        assert!(e(2, 0) < e(2, 1));
        assert_eq!(e(3, 4).max(e(3, 2)), e(3, 4));
        assert_eq!(e(2, 5).to_string(), "2.5");
    }

    #[test]
    fn epoch_is_a_pair_in_json_and_a_plain_struct_in_postcard() {
        #[derive(Serialize)]
        struct Derived {
            term: u64,
            seq: u64,
        }
        let epoch = Epoch { term: 300, seq: 5 };
        assert_eq!(serde_json::to_string(&epoch).expect("serializes"), "[300,5]");
        assert_eq!(serde_json::from_str::<Epoch>("[300,5]").expect("parses"), epoch);
        let derived = postcard::to_stdvec(&Derived { term: 300, seq: 5 }).expect("serializes");
        assert_eq!(postcard::to_stdvec(&epoch).expect("serializes"), derived);
        assert_eq!(derived, [0xac, 0x02, 0x05]);
    }

    /// A valid grant without a timing budget on [0, 6] x {0}.
    fn nominal_grant() -> Grant {
        let on_side_0 = crate::fixtures::grant([0.0, 0.0], [6.0, 0.0]);
        Grant {
            side: 0,
            gamma: 561.0,
            max_speed: 8.5,
            tolerance: Tolerance { age: 0.0, hold: 0.0057 },
            ..on_side_0
        }
    }

    #[test]
    fn a_revocation_is_always_valid_and_a_bad_grant_is_not() {
        let defender = DefenderId::new("d1").expect("valid id");
        let mut lease = Lease { defender, epoch: Epoch::default(), grant: None };
        assert_eq!(lease.validate(), Ok(()));
        lease.grant = Some(Grant { to: [1.0, 0.0], gamma: 0.0, ..nominal_grant() });
        assert_eq!(lease.validate(), Err(InvalidMessage::NotPositive { field: "Grant.gamma", value: 0.0 }));
    }

    #[test]
    fn a_budget_needs_both_halves_and_sane_numbers() {
        let nominal = nominal_grant();
        assert_eq!(nominal.validate(), Ok(()));
        assert_eq!(nominal.budget(), None);
        let robust = Grant { period: Some(0.001), latency_budget: Some(0.004), ..nominal.clone() };
        assert_eq!(robust.validate(), Ok(()));
        assert_eq!(robust.budget(), Some((0.001, 0.004)));
        let no_latency = Grant { latency_budget: Some(0.0), ..robust.clone() };
        assert_eq!(no_latency.validate(), Ok(()), "a zero latency budget is a budget");
        let cases = [
            (Some(0.0), Some(0.004), InvalidMessage::NotPositive { field: "Grant.period", value: 0.0 }),
            (
                Some(0.001),
                Some(-1e-3),
                InvalidMessage::Negative { field: "Grant.latency_budget", value: -1e-3 },
            ),
            (
                Some(0.001),
                None,
                InvalidMessage::Unpaired { field: "Grant.period", missing: "Grant.latency_budget" },
            ),
            (
                None,
                Some(0.004),
                InvalidMessage::Unpaired { field: "Grant.latency_budget", missing: "Grant.period" },
            ),
        ];
        for (period, latency_budget, expected) in cases {
            let grant = Grant { period, latency_budget, ..nominal.clone() };
            assert_eq!(grant.validate(), Err(expected), "{period:?} {latency_budget:?}");
        }
        let nan = Grant { period: Some(f64::NAN), ..robust };
        assert!(matches!(nan.validate(), Err(InvalidMessage::NotFinite { field: "Grant.period", .. })));
    }
}
