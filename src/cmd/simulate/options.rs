//! Flags shared by `simulate` and `sweep`: times with units, the run's duration and step, the
//! intruder's motion, and the control loop (period, law, impaired links, budget).

use anyhow::{anyhow, bail, Context};
use barrier::robust::Budget;
use judge::report::control::LawName;
use links::control::{default_budget, ControlError, ControlSettings, LoopLaw};
use links::impair::Impairment;
use links::Links;
use planner::{MotionSpec, Scenario};
use world::motion::IntruderMotion;
use world::run::RunSettings;
use world::simulation::SimError;

/// A time: seconds as a bare number (`0.004`), or a number with a unit (`4ms`, `4 ms`,
/// `500us`, `1s`).
pub fn seconds(text: &str) -> Result<f64, String> {
    let (number, unit) = split_unit(text.trim());
    let value: f64 = number.trim().parse().map_err(|_| {
        format!("{text:?} is not a time: give seconds (0.004) or a number with s, ms or us (4ms)")
    })?;
    Ok(value * unit.unwrap_or(1.0))
}

/// The number and the unit's factor, if the text ends with one.
fn split_unit(text: &str) -> (&str, Option<f64>) {
    for (suffix, factor) in [("ms", 1e-3), ("us", 1e-6), ("µs", 1e-6), ("s", 1.0)] {
        if let Some(number) = text.strip_suffix(suffix) {
            return (number, Some(factor));
        }
    }
    (text, None)
}

/// A list of times, as one flag value (clap would take a `Vec` for repeated flags).
#[derive(Clone, Debug, PartialEq)]
pub struct Times(pub Vec<f64>);

/// A comma-separated list of times. Either every value has its unit, or none has, or only
/// the last one does and it applies to all (`0,1,2,5ms`).
pub fn times(text: &str) -> Result<Times, String> {
    seconds_list(text).map(Times)
}

fn seconds_list(text: &str) -> Result<Vec<f64>, String> {
    let items: Vec<&str> = text.split(',').map(str::trim).collect();
    if items.iter().any(|i| i.is_empty()) {
        return Err(format!("{text:?} has an empty item: give times separated by commas (0,1,2ms)"));
    }
    let with_unit: Vec<bool> = items.iter().map(|i| split_unit(i).1.is_some()).collect();
    let last_only = with_unit.iter().rev().skip(1).all(|u| !u) && with_unit.last() == Some(&true);
    if last_only && items.len() > 1 {
        let (_, factor) = split_unit(items[items.len() - 1]);
        let factor = factor.expect("the last item has a unit (checked)");
        return items.iter().map(|i| Ok(seconds(split_unit(i).0)? * factor)).collect();
    }
    if with_unit.iter().any(|u| *u) && !with_unit.iter().all(|u| *u) {
        return Err(format!(
            "{text:?} mixes times with and without units: give a unit on every value or only at the end"
        ));
    }
    items.iter().map(|i| seconds(i)).collect()
}

/// The run's duration and step: the flags over the scenario's `[sim]`, validated; errors
/// name where the bad value came from.
pub fn run_settings(
    scenario: &Scenario,
    duration: Option<f64>,
    dt: Option<f64>,
) -> anyhow::Result<RunSettings> {
    let origin = |flag: bool, name: &str| if flag { format!("--{name}") } else { format!("[sim] {name}") };
    let (from_duration, from_dt) = (duration.is_some(), dt.is_some());
    RunSettings::new(duration.unwrap_or(scenario.sim.duration), dt.unwrap_or(scenario.sim.dt)).map_err(
        |err| {
            let source = match err {
                SimError::BadDuration(_) => origin(from_duration, "duration"),
                SimError::BadStep(_) => origin(from_dt, "dt"),
                _ => format!("{} and {}", origin(from_dt, "dt"), origin(from_duration, "duration")),
            };
            anyhow!("{source}: {err}")
        },
    )
}

/// `--robot-accel`: a positive finite acceleration, m/s^2, when given.
pub fn robot_accel(value: Option<f64>) -> anyhow::Result<Option<f64>> {
    match value {
        Some(a) if !(a.is_finite() && a > 0.0) => {
            Err(anyhow!("--robot-accel must be a positive number of m/s^2, got {a}"))
        }
        other => Ok(other),
    }
}

/// Which intruder to simulate.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum MotionChoice {
    /// The scenario's `[intruder.motion]`.
    #[default]
    Scenario,
    /// An adversary (`kind = "adversarial"`) from where the scenario's motion starts, at
    /// `intruder.max_speed`, its ties broken with `--seed`.
    Adversarial,
}

/// The intruder's motion for `choice`.
pub fn motion(scenario: &Scenario, choice: MotionChoice, seed: u64) -> anyhow::Result<MotionSpec> {
    let motion = scenario.motion.as_ref().context(
        "intruder.motion is missing: the simulator needs the intruder's motion (and where it starts)",
    )?;
    Ok(match choice {
        MotionChoice::Scenario => motion.clone(),
        MotionChoice::Adversarial => {
            MotionSpec::adversary_from(motion.initial_position(), scenario.limits.v_a(), seed)
        }
    })
}

/// Every intruder of the run with its id and motion, the first first ([`Scenario::intruders`]),
/// the first one's motion being `first` (as [`motion`] chose it).
pub fn intruder_specs(scenario: &Scenario, first: &MotionSpec) -> Vec<(String, MotionSpec)> {
    let specs = scenario.intruders().into_iter().enumerate();
    specs.map(|(k, (id, motion))| (id.to_string(), if k == 0 { first } else { motion }.clone())).collect()
}

/// [`intruder_specs`], ready to run.
pub fn intruders(scenario: &Scenario, first: &MotionSpec) -> anyhow::Result<Vec<(String, IntruderMotion)>> {
    let mut intruders = Vec::new();
    for (k, (id, spec)) in intruder_specs(scenario, first).into_iter().enumerate() {
        let what = if k == 0 { "intruder.motion".to_string() } else { format!("intruder {id}") };
        intruders.push((id, IntruderMotion::new(&spec).context(what)?));
    }
    Ok(intruders)
}

/// `--law`: the paper's law (`nominal`, the default) or the robust law of
/// docs/robust-control.md for the budget of `--budget-latency` and `--budget-period` (by
/// default what the links and the period need), by the name the report gives it.
fn law_name() -> impl clap::builder::TypedValueParser<Value = LawName> {
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(["nominal", "robust"]).try_map(|name| name.parse::<LawName>())
}

/// The impairments of the links between the tracker, the agents and the actuators: delay,
/// jitter (which reorders), loss. Shared by `simulate`, `sweep` and the sim bridge.
#[derive(clap::Args, Debug, Default)]
pub struct LinkArgs {
    /// Fixed delay of the intruder samples the agents see.
    #[arg(long, value_name = "TIME", value_parser = seconds, allow_hyphen_values = true)]
    pub latency: Option<f64>,
    /// Extra random delay of each sample, uniform in [0, TIME] (reorders them when it exceeds
    /// the step).
    #[arg(long, value_name = "TIME", value_parser = seconds, allow_hyphen_values = true)]
    pub jitter: Option<f64>,
    /// Probability that a sample is lost.
    #[arg(long, value_name = "P", allow_negative_numbers = true)]
    pub loss: Option<f64>,
    /// Fixed delay of the commands, from agent to actuator.
    #[arg(long, value_name = "TIME", value_parser = seconds, allow_hyphen_values = true)]
    pub command_latency: Option<f64>,
    /// Extra random delay of each command, uniform in [0, TIME].
    #[arg(long, value_name = "TIME", value_parser = seconds, allow_hyphen_values = true)]
    pub command_jitter: Option<f64>,
    /// Probability that a command is lost.
    #[arg(long, value_name = "P", allow_negative_numbers = true)]
    pub command_loss: Option<f64>,
}

impl LinkArgs {
    /// Whether any flag is given.
    pub fn any(&self) -> bool {
        let given = [self.latency, self.jitter, self.loss];
        let more = [self.command_latency, self.command_jitter, self.command_loss];
        given.iter().chain(&more).any(Option::is_some)
    }

    /// The links these flags describe, seeded with `seed`.
    pub fn links(&self, seed: u64) -> anyhow::Result<Links> {
        let or_zero = |v: Option<f64>| v.unwrap_or(0.0);
        let samples = Impairment::named(
            or_zero(self.latency),
            or_zero(self.jitter),
            or_zero(self.loss),
            ["--latency", "--jitter", "--loss"],
        )?;
        let commands = Impairment::named(
            or_zero(self.command_latency),
            or_zero(self.command_jitter),
            or_zero(self.command_loss),
            ["--command-latency", "--command-jitter", "--command-loss"],
        )?;
        Ok(Links { samples, commands, seed })
    }
}

/// The control loop's flags. None given: the law at every step with perfect links (the
/// contract's `simulate`).
#[derive(clap::Args, Debug, Default)]
pub struct ControlArgs {
    /// Time between commands, held in between (zero-order hold); a whole number of steps
    /// (default: every step). Times take a unit: 1ms, 500us, 0.001.
    #[arg(long, value_name = "TIME", value_parser = seconds, allow_hyphen_values = true)]
    pub control_period: Option<f64>,
    /// The agents' law: `nominal` (the paper's, the default) or `robust`.
    #[arg(long, value_parser = law_name())]
    pub law: Option<LawName>,
    #[command(flatten)]
    pub links: LinkArgs,
    /// The robust law's latency budget τ (default: both links' latency + jitter, rounded up
    /// to the step).
    #[arg(long, value_name = "TIME", value_parser = seconds, allow_hyphen_values = true)]
    pub budget_latency: Option<f64>,
    /// The robust law's period budget Δt (default: the control period + the command jitter).
    #[arg(long, value_name = "TIME", value_parser = seconds, allow_hyphen_values = true)]
    pub budget_period: Option<f64>,
}

impl ControlArgs {
    /// Whether any flag asks for the control loop.
    pub fn any(&self) -> bool {
        let given = [self.control_period, self.budget_latency, self.budget_period];
        self.law.is_some() || self.links.any() || given.iter().any(Option::is_some)
    }

    /// The control settings for a run at step `dt`.
    pub fn settings(&self, dt: f64, seed: u64) -> anyhow::Result<ControlSettings> {
        let links = self.links.links(seed)?;
        let period = self.control_period.unwrap_or(dt);
        let controller = match self.law.unwrap_or(LawName::Nominal) {
            LawName::Nominal => {
                if self.budget_latency.is_some() || self.budget_period.is_some() {
                    bail!("--budget-latency and --budget-period are for --law robust");
                }
                LoopLaw::Nominal
            }
            LawName::Robust => LoopLaw::Robust(self.budget(dt, period, &links)?),
        };
        ControlSettings::new(dt, period, controller, links).map_err(period_error)
    }

    fn budget(&self, dt: f64, period: f64, links: &Links) -> anyhow::Result<Budget> {
        let default = default_budget(dt, period, links).map_err(period_error)?;
        let latency = self.budget_latency.unwrap_or(default.latency());
        let hold = self.budget_period.unwrap_or(default.period());
        Budget::new(latency, hold).map_err(|e| anyhow!("--budget-latency/--budget-period: {e}"))
    }
}

/// A period error, named after its flag.
pub fn period_error(err: ControlError) -> anyhow::Error {
    match err {
        ControlError::BadPeriod(_) | ControlError::PeriodNotWholeSteps { .. } => {
            anyhow!("--control-period: {err}")
        }
        other => anyhow!("{other}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_take_units() {
        assert_eq!(seconds("0.004"), Ok(0.004));
        assert_eq!(seconds("4ms"), Ok(0.004));
        assert_eq!(seconds(" 4 ms "), Ok(0.004));
        assert_eq!(seconds("500us"), Ok(0.0005));
        assert_eq!(seconds("2s"), Ok(2.0));
        assert!(seconds("4xs").unwrap_err().contains("\"4xs\" is not a time"));
    }

    #[test]
    fn lists_take_one_unit_at_the_end_or_one_each() {
        assert_eq!(seconds_list("0,1,2,5ms"), Ok(vec![0.0, 0.001, 0.002, 0.005]));
        assert_eq!(seconds_list("1ms,2ms"), Ok(vec![0.001, 0.002]));
        assert_eq!(seconds_list("0.001, 0.002"), Ok(vec![0.001, 0.002]));
        assert_eq!(seconds_list("3ms"), Ok(vec![0.003]));
        assert!(seconds_list("1ms,2").unwrap_err().contains("mixes"));
        assert!(seconds_list("1,,2").unwrap_err().contains("empty item"));
    }
}
