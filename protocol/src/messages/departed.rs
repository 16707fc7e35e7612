//! Defenders that left the coordinator's roster, as `perimeter status` lists them, and the
//! coordinator's answer to `perimeter forget`.
//!
//! Once a defender is lost or has left, the coordinator drops it from its roster and re-plans;
//! without this list an operator asking "who is gone" would find the answer only in the view.
//! So the status keeps naming each departed defender, with when, why and what it held, until
//! an operator forgets it, it comes back, or the coordinator's timeout runs out
//! (docs/design.md Part B, "departed").

use serde::{Deserialize, Serialize};

use super::checks::{finite, non_negative, point, InvalidMessage};
use super::status::LeaseSummary;
use crate::names::DefenderId;

/// Why a defender left the roster.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DepartureReason {
    /// Its liveliness token vanished and stayed away for the coordinator's grace (a crash, a
    /// hang past its liveliness lease, a link that stayed down).
    Lost,
    /// It announced its departure (an agent stopped with SIGTERM or SIGINT).
    Left,
}

impl std::fmt::Display for DepartureReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            DepartureReason::Lost => "lost",
            DepartureReason::Left => "left",
        })
    }
}

/// One departed defender: who, why, when the coordinator dropped it, and what it held then.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Departed {
    /// Who.
    pub defender: DefenderId,
    /// Why: `lost` or `left`.
    pub reason: DepartureReason,
    /// For `lost`: how long its token was given to come back, in seconds (its token vanished
    /// this long before `since`); `null` for `left`.
    pub grace: Option<f64>,
    /// When the coordinator dropped it from the roster, in seconds of the run's clock (the
    /// clock of the alarms' `since`).
    pub since: f64,
    /// The same instant on the coordinator's wall clock, in seconds since the UNIX epoch.
    pub since_unix: f64,
    /// The lease it held then (epoch, side and stretch), `null` when it held none.
    pub held: Option<LeaseSummary>,
}

/// The coordinator's answer to a forget query on `keys::forget`: the departed defender it
/// forgot, or `null` when that defender was not departed (nothing was forgotten).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Forgotten {
    /// The defender the query named.
    pub defender: DefenderId,
    /// What the status listed of it, now forgotten.
    pub departed: Option<Departed>,
}

impl Departed {
    /// Refuses non-finite times and points, a negative grace or wall-clock time, a `lost`
    /// without its grace and a `left` with one.
    pub fn validate(&self) -> Result<(), InvalidMessage> {
        finite("Departed.since", self.since)?;
        non_negative("Departed.since_unix", self.since_unix)?;
        match (self.reason, self.grace) {
            (DepartureReason::Lost, Some(grace)) => non_negative("Departed.grace", grace)?,
            (DepartureReason::Left, None) => {}
            (DepartureReason::Lost, None) => {
                return Err(InvalidMessage::Inconsistent {
                    field: "Departed.grace",
                    why: "is missing for a lost defender",
                })
            }
            (DepartureReason::Left, Some(_)) => {
                return Err(InvalidMessage::Inconsistent {
                    field: "Departed.grace",
                    why: "is given for a defender that left",
                })
            }
        }
        if let Some(lease) = &self.held {
            point("Departed.held.from", &lease.from)?;
            point("Departed.held.to", &lease.to)?;
        }
        Ok(())
    }
}

impl Forgotten {
    /// Refuses what [`Departed::validate`] refuses, and a record of another defender than the
    /// one the answer is about.
    pub fn validate(&self) -> Result<(), InvalidMessage> {
        match &self.departed {
            Some(d) if d.defender != self.defender => Err(InvalidMessage::Inconsistent {
                field: "Forgotten.departed",
                why: "names another defender than Forgotten.defender",
            }),
            Some(d) => d.validate(),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::Epoch;

    fn lost() -> Departed {
        Departed {
            defender: DefenderId::new("d5").expect("valid id"),
            reason: DepartureReason::Lost,
            grace: Some(0.25),
            since: 3.5,
            since_unix: 1_767_225_600.25,
            held: Some(LeaseSummary {
                epoch: Epoch { term: 1, seq: 9 },
                side: 2,
                from: [3.0, 0.0],
                to: [1.0, 0.0],
            }),
        }
    }

    #[test]
    fn serializes_with_the_contract_field_names() {
        let json = serde_json::to_value(lost()).expect("serializes");
        let expected: serde_json::Value = serde_json::from_str(
            r#"{ "defender": "d5", "reason": "lost", "grace": 0.25, "since": 3.5,
                 "since_unix": 1767225600.25,
                 "held": { "epoch": [1, 9], "side": 2, "from": [3.0, 0.0], "to": [1.0, 0.0] } }"#,
        )
        .expect("JSON");
        assert_eq!(json, expected);
    }

    #[test]
    fn a_reason_and_its_grace_come_together() {
        assert_eq!(lost().validate(), Ok(()));
        let left = Departed { reason: DepartureReason::Left, grace: None, held: None, ..lost() };
        assert_eq!(left.validate(), Ok(()));
        assert!(Departed { grace: None, ..lost() }.validate().is_err());
        assert!(Departed { grace: Some(0.25), ..left }.validate().is_err());
        assert!(Departed { grace: Some(-1.0), ..lost() }.validate().is_err());
        assert!(Departed { since: f64::NAN, ..lost() }.validate().is_err());
    }

    #[test]
    fn an_answer_names_the_defender_it_is_about() {
        let d5 = lost().defender;
        assert_eq!(Forgotten { defender: d5.clone(), departed: Some(lost()) }.validate(), Ok(()));
        assert_eq!(Forgotten { defender: d5, departed: None }.validate(), Ok(()));
        let d2 = DefenderId::new("d2").expect("valid id");
        assert!(Forgotten { defender: d2, departed: Some(lost()) }.validate().is_err());
    }
}
