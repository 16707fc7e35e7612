//! The coordinator's reply to a status query on `keys::status`: what `perimeter status`
//! prints.
//!
//! These types are the contract's `status --json` (design Part B) as well as a wire message:
//! serialized with `serde_json` they give exactly the contract's field names, with `null` for
//! absent options and epochs as `[term, seq]`. Fields beyond the contract (`uncovered`,
//! `dropped`, `sample_age_max`, `departed`) are additions, which the contract allows. Never put a `serde` attribute that
//! changes the shape (`skip_serializing_if`, `flatten`, ...) on these types: postcard needs
//! every field, in order.

use serde::{Deserialize, Serialize};

use super::checks::{non_negative, optional_point, point, InvalidMessage};
use super::departed::Departed;
use super::from_agent::RaisedAlarm;
use super::from_coordinator::{Alarm, Epoch, PlannedStretch, StretchMsg};
use crate::names::DefenderId;

/// The coordinator's view of the whole site.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StatusReport {
    /// The coordinator's current term (see `Epoch`).
    pub term: u64,
    /// The sequence number of its current plan.
    pub seq: u64,
    /// Every defender the coordinator knows of.
    pub defenders: Vec<DefenderStatus>,
    /// The stretches without the guarantee right now, and why.
    pub alarms: Vec<Alarm>,
    /// Stretches planned for a defender that has not acknowledged its lease yet.
    pub pending: Vec<PlannedStretch>,
    /// Stretches the plan cannot cover at all.
    pub uncovered: Vec<StretchMsg>,
    /// How many undecodable messages the coordinator has received.
    pub dropped: u64,
    /// The defenders lost or left, no longer in `defenders`, until an operator forgets them,
    /// they come back, or the coordinator's timeout runs out; by id. `#[serde(default)]` lets
    /// a reader take JSON without it.
    #[serde(default)]
    pub departed: Vec<Departed>,
}

/// One defender, as the coordinator sees it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DefenderStatus {
    /// Who.
    pub defender: DefenderId,
    /// Whether its liveliness token is present.
    pub alive: bool,
    /// Whether it last reported running without the guarantee.
    pub degraded: bool,
    /// The lease it was given, `null` when it holds none.
    pub lease: Option<LeaseSummary>,
    /// Whether it accepted that lease.
    pub acknowledged: bool,
    /// Its latest barrier values `[h_L, h_R]`, when known.
    pub h: Option<[f64; 2]>,
    /// The median age of the intruder samples it received recently, in seconds, when known
    /// (its `AgentState.sample_age_p50`).
    pub sample_age: Option<f64>,
    /// The largest age of the intruder samples it received, in seconds, when known (its
    /// `AgentState.sample_age_max`). `#[serde(default)]` lets a reader take JSON without it.
    #[serde(default)]
    pub sample_age_max: Option<f64>,
    /// Whether its newest sample arrived older than its lease's latency budget: the budget
    /// alarm (`AgentState.budget_exceeded`), when known.
    #[serde(default)]
    pub budget_exceeded: Option<bool>,
    /// How many samples arrived over the budget so far (`AgentState.over_budget_samples`).
    #[serde(default)]
    pub over_budget_samples: Option<u64>,
    /// Whether its driver reports the information behind what it executes older than its
    /// lease's tolerance (`Lateness::late`); `null` before any report.
    #[serde(default)]
    pub late: Option<bool>,
    /// Its agent's own alarms in force (its latest `AgentAlarms`), `[]` when none or before
    /// any report.
    #[serde(default)]
    pub raised: Vec<RaisedAlarm>,
}

/// A lease without its law parameters: which stretch, under which epoch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LeaseSummary {
    /// The lease's epoch, `[term, seq]` in JSON.
    pub epoch: Epoch,
    /// The polygon side (0-based).
    pub side: u32,
    /// The stretch's left end, in metres.
    pub from: [f64; 2],
    /// The stretch's right end, in metres.
    pub to: [f64; 2],
}

impl StatusReport {
    /// Refuses non-finite points, barrier values and times, and negative ages.
    pub fn validate(&self) -> Result<(), InvalidMessage> {
        self.defenders.iter().try_for_each(DefenderStatus::validate)?;
        self.alarms.iter().try_for_each(Alarm::validate)?;
        self.pending.iter().try_for_each(PlannedStretch::validate)?;
        self.uncovered.iter().try_for_each(StretchMsg::validate)?;
        self.departed.iter().try_for_each(Departed::validate)
    }
}

impl DefenderStatus {
    fn validate(&self) -> Result<(), InvalidMessage> {
        if let Some(lease) = &self.lease {
            point("LeaseSummary.from", &lease.from)?;
            point("LeaseSummary.to", &lease.to)?;
        }
        optional_point("DefenderStatus.h", &self.h)?;
        self.sample_age.map_or(Ok(()), |age| non_negative("DefenderStatus.sample_age", age))?;
        self.sample_age_max.map_or(Ok(()), |age| non_negative("DefenderStatus.sample_age_max", age))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::{AlarmReason, DepartureReason};

    fn id(name: &str) -> DefenderId {
        DefenderId::new(name).expect("valid id")
    }

    /// The example of the contract (design Part B), with the fields added since.
    #[test]
    fn serializes_to_the_contract_json() {
        let report = StatusReport {
            term: 2,
            seq: 5,
            defenders: vec![DefenderStatus {
                defender: id("d1"),
                alive: true,
                degraded: false,
                lease: Some(LeaseSummary {
                    epoch: Epoch { term: 2, seq: 5 },
                    side: 0,
                    from: [-6.0, 5.196152],
                    to: [-3.0, 0.0],
                }),
                acknowledged: true,
                h: Some([0.41, 0.37]),
                sample_age: Some(0.002),
                sample_age_max: Some(0.004),
                budget_exceeded: Some(false),
                over_budget_samples: Some(3),
                late: Some(false),
                raised: vec![RaisedAlarm { reason: AlarmReason::NotFollowing, since: 4.5 }],
            }],
            alarms: vec![Alarm {
                side: 3,
                from: [6.0, 5.196152],
                to: [3.9, 4.46],
                since: Some(12.5),
                reason: AlarmReason::Unguarded,
                defender: None,
                intruder: None,
            }],
            pending: vec![PlannedStretch {
                defender: id("d10"),
                side: 3,
                from: [0.0, 0.0],
                to: [0.0, 0.0],
                layer: 0,
            }],
            uncovered: vec![],
            dropped: 0,
            departed: vec![Departed {
                defender: id("d5"),
                reason: DepartureReason::Left,
                grace: None,
                since: 7.25,
                since_unix: 1_767_225_600.5,
                held: None,
            }],
        };
        let expected: serde_json::Value = serde_json::from_str(
            r#"{ "term": 2, "seq": 5,
              "defenders": [
                { "defender": "d1", "alive": true, "degraded": false,
                  "lease": { "epoch": [2, 5], "side": 0, "from": [-6.0, 5.196152], "to": [-3.0, 0.0] },
                  "acknowledged": true, "h": [0.41, 0.37], "sample_age": 0.002,
                  "sample_age_max": 0.004, "budget_exceeded": false, "over_budget_samples": 3,
                  "late": false, "raised": [ { "reason": "not_following", "since": 4.5 } ] } ],
              "alarms": [ { "side": 3, "from": [6.0, 5.196152], "to": [3.9, 4.46], "since": 12.5,
                            "reason": "unguarded", "defender": null, "intruder": null } ],
              "pending": [ { "defender": "d10", "side": 3, "from": [0.0, 0.0], "to": [0.0, 0.0],
                             "layer": 0 } ],
              "uncovered": [], "dropped": 0,
              "departed": [ { "defender": "d5", "reason": "left", "grace": null, "since": 7.25,
                              "since_unix": 1767225600.5, "held": null } ] }"#,
        )
        .expect("the contract example is JSON");
        assert_eq!(serde_json::to_value(&report).expect("serializes"), expected);
    }

    #[test]
    fn a_defender_without_lease_or_readings_has_nulls() {
        let status = DefenderStatus {
            defender: id("d2"),
            alive: false,
            degraded: true,
            lease: None,
            acknowledged: false,
            h: None,
            sample_age: None,
            sample_age_max: None,
            budget_exceeded: None,
            over_budget_samples: None,
            late: None,
            raised: vec![],
        };
        let json = serde_json::to_value(&status).expect("serializes");
        assert_eq!(json["lease"], serde_json::Value::Null);
        assert_eq!(json["h"], serde_json::Value::Null);
        assert_eq!(json["sample_age"], serde_json::Value::Null);
        assert_eq!(json["sample_age_max"], serde_json::Value::Null);
        assert_eq!(status.validate(), Ok(()));
    }

    #[test]
    fn a_status_without_departed_still_reads() {
        let old = r#"{ "term": 1, "seq": 2, "defenders": [], "alarms": [], "pending": [],
                       "uncovered": [], "dropped": 0 }"#;
        let status: StatusReport = serde_json::from_str(old).expect("an older coordinator's JSON parses");
        assert_eq!(status.departed, vec![]);
    }

    #[test]
    fn json_without_the_largest_age_still_reads_and_a_negative_one_is_refused() {
        let old = r#"{ "defender": "d3", "alive": true, "degraded": false, "lease": null,
                       "acknowledged": false, "h": null, "sample_age": 0.001 }"#;
        let status: DefenderStatus = serde_json::from_str(old).expect("an older reader's JSON parses");
        assert_eq!(status.sample_age_max, None);
        let bad = DefenderStatus { sample_age_max: Some(-0.5), ..status };
        assert_eq!(
            bad.validate(),
            Err(InvalidMessage::Negative { field: "DefenderStatus.sample_age_max", value: -0.5 })
        );
    }
}
