//! What a controlled run adds to the simulation report (`control` in the JSON): the law, the
//! period, each link's settings and what it did, the fleet's tolerance, the robust law's
//! budget, and the largest sample age and hold the run actually saw.

use std::fmt;

use barrier::robust::Budget;
use barrier::RobustGuardLaw;
use serde::{Deserialize, Serialize};

/// The `control` section of a report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControlReport {
    pub law: LawName,
    /// Time between commands, s.
    pub control_period: f64,
    /// The intruder samples' link (tracker to agent), summed over the defenders.
    pub samples: LinkReport,
    /// The commands' link (agent to actuator), summed over the defenders.
    pub commands: LinkReport,
    /// The seed of the links' impairments.
    pub seed: u64,
    /// The fleet's largest tolerable latency at this period, (R15); `null` without defenders.
    pub tolerance: Option<TolerableLatency>,
    /// The robust law's budget; `null` for the nominal law.
    pub budget: Option<BudgetReport>,
    pub observed: WorstTiming,
}

/// Which law the agents of a controlled run ran, by name (`law` in the JSON; the control
/// loop's `LoopLaw` is that law with what it is built for).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LawName {
    /// The paper's law (48)/(67), saturated, with the gain (63).
    Nominal,
    /// The robust law of robust-control.md: tightened barriers, gain in the window (R4)-(R5).
    Robust,
}

impl fmt::Display for LawName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            LawName::Nominal => "nominal",
            LawName::Robust => "robust",
        })
    }
}

impl std::str::FromStr for LawName {
    type Err = String;

    /// A law by the name [`fmt::Display`] gives it.
    fn from_str(name: &str) -> Result<Self, String> {
        match name {
            "nominal" => Ok(LawName::Nominal),
            "robust" => Ok(LawName::Robust),
            other => Err(format!("no law is named {other:?} (nominal or robust)")),
        }
    }
}

/// One link: its settings and its counts (`links::impair` fills it in).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LinkReport {
    pub latency: f64,
    pub jitter: f64,
    pub loss: f64,
    pub sent: u64,
    pub lost: u64,
    pub delivered: u64,
    pub reordered: u64,
}

/// The fleet's largest tolerable latency at the run's period (`tolerance` in the JSON): the
/// least (R15) `τ_max = δ_max(ℓ) - Δt` over the fleet, and whose it is. (Not a law's
/// tolerance, `barrier::Tolerance`, which bounds a command's age and hold.)
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TolerableLatency {
    /// s; negative when the period alone exceeds some stretch's tolerance.
    pub max_latency: f64,
    pub bottleneck: String,
}

/// The robust law's budget and how much of the tolerance it leaves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BudgetReport {
    /// `τ`, s.
    pub latency: f64,
    /// `Δt`, s.
    pub period: f64,
    /// The least `δ_max(ℓ) - (τ + Δt)` over the fleet, s (non-negative: the law was built).
    pub slack: f64,
    /// The defender with that least slack.
    pub bottleneck: String,
    /// Whether the run kept to the budget: every sample age and hold it observed within
    /// `τ` and `Δt` (loss, or command jitter above the period, can break it). The guarantee
    /// holds only if it did.
    pub held: bool,
}

/// Slack (s) when comparing what a run observed with its budget.
const OBSERVED_SLACK: f64 = 1e-9;

impl BudgetReport {
    pub fn new(budget: &Budget, laws: &[(&str, RobustGuardLaw)], observed: &WorstTiming) -> Self {
        let (slack, bottleneck) = laws
            .iter()
            .map(|(id, law)| (law.slack(), id.to_string()))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap_or((f64::INFINITY, String::new()));
        let held = observed.max_sample_age <= budget.latency() + OBSERVED_SLACK
            && observed.max_hold <= budget.period() + OBSERVED_SLACK;
        Self { latency: budget.latency(), period: budget.period(), slack, bottleneck, held }
    }
}

/// The worst timing the run saw (`observed` in the JSON), to compare with the budget.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct WorstTiming {
    /// The largest age of the sample behind a command when that command took effect, s.
    pub max_sample_age: f64,
    /// The longest a command was held before a newer one took effect (or the run ended), s.
    pub max_hold: f64,
}

fn ms(seconds: f64) -> String {
    format!("{:.3} ms", seconds * 1e3)
}

impl fmt::Display for LinkReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "latency {} + jitter {}, loss {}: {} sent, {} lost, {} reordered",
            ms(self.latency),
            ms(self.jitter),
            self.loss,
            self.sent,
            self.lost,
            self.reordered
        )
    }
}

impl fmt::Display for ControlReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "law:                {} every {}", self.law, ms(self.control_period))?;
        writeln!(f, "samples link:       {}", self.samples)?;
        writeln!(f, "commands link:      {}", self.commands)?;
        if let Some(t) = &self.tolerance {
            writeln!(
                f,
                "tolerable latency:  {} at this period (bottleneck {})",
                ms(t.max_latency),
                t.bottleneck
            )?;
        }
        if let Some(b) = &self.budget {
            writeln!(
                f,
                "robust budget:      latency {}, period {}, slack {} (bottleneck {}); {}",
                ms(b.latency),
                ms(b.period),
                ms(b.slack),
                b.bottleneck,
                if b.held { "the run kept to it" } else { "the run BROKE it: no guarantee" }
            )?;
        }
        writeln!(
            f,
            "observed:           sample age up to {}, commands held up to {}",
            ms(self.observed.max_sample_age),
            ms(self.observed.max_hold)
        )
    }
}
