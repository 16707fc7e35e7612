//! What only the sim bridge sends: the run clock and the final report.

use serde::{Deserialize, Serialize};

use super::checks::{finite, InvalidMessage};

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
