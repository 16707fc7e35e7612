//! `perimeter sweep SCENARIO`: the scenario run over a range of intruder-sample latencies (and
//! control periods) with the paper's law and the robust law (`lab::sweep`), printed as a
//! table (or JSON) and drawn as a plot of missed crossings and true `min h` against latency.
//!
//! Every point is two offline runs through `sim::control`: the same links (latency, the
//! `--jitter` and `--loss` given, perfect commands), the nominal law, and the robust law with
//! the budget those links need, refused ("over budget") where the fleet cannot tolerate it.
//!
//! With `--intruders` it sweeps something else: the number of intruders at once and the
//! fleet's size (`--copies`), one offline run of every intruder per point (`lab::layer_sweep`,
//! docs/multi-intruder.md). With `--accels` it sweeps the robots' acceleration limit: at each,
//! the scenario's plan on robots so limited and a plan made for the limit declared, refused
//! with the fleet's shortfall where none holds (`lab::accel_sweep`).
//!
//! Exit status 0 once the table is printed; 1 for any invalid input.

use std::path::PathBuf;

use anyhow::{anyhow, bail, Context};
use lab::accel_sweep::{sweep_accels, AccelSweepSettings};
use lab::layer_sweep::{sweep_layers, LayerSweepSettings};
use lab::sweep::{sweep_against, SweepError, SweepSettings};
use links::control::ControlError;
use planner::Scenario;

use super::simulate::options::{self, seconds, times, MotionChoice, Times};
use super::simulate::Progress;
use crate::Exit;

/// The latencies swept when neither --latencies nor --from/--to/--step is given: 0 to 20 ms
/// by 1 ms.
const DEFAULT_RANGE: (f64, f64, f64) = (0.0, 0.02, 0.001);
/// The most runs a range may ask for.
const MAX_POINTS: usize = 10_000;

#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("fleet_sweep").args(["intruders", "accels"])))]
pub struct Args {
    /// The scenario file (TOML).
    pub scenario: PathBuf,
    /// The intruder-sample latencies, comma-separated: 0,1,2,5ms (a unit at the end applies
    /// to all; bare numbers are seconds). Default: 0 to 20 ms by 1 ms.
    #[arg(long, value_name = "LIST", value_parser = times, conflicts_with_all = ["from", "to", "step"], allow_hyphen_values = true)]
    pub latencies: Option<Times>,
    /// The first latency of a range (with --to and --step).
    #[arg(long, value_name = "TIME", value_parser = seconds, allow_hyphen_values = true)]
    pub from: Option<f64>,
    /// The last latency of a range.
    #[arg(long, value_name = "TIME", value_parser = seconds, allow_hyphen_values = true)]
    pub to: Option<f64>,
    /// The step of a range.
    #[arg(long, value_name = "TIME", value_parser = seconds, allow_hyphen_values = true)]
    pub step: Option<f64>,
    /// The control periods, comma-separated, each a whole number of steps (default: the step).
    #[arg(long, value_name = "LIST", value_parser = times, allow_hyphen_values = true)]
    pub periods: Option<Times>,
    /// Extra random delay of each sample at every point, uniform in [0, TIME].
    #[arg(long, value_name = "TIME", value_parser = seconds, default_value = "0", allow_hyphen_values = true)]
    pub jitter: f64,
    /// Probability that a sample is lost, at every point.
    #[arg(long, value_name = "P", default_value_t = 0.0, allow_negative_numbers = true)]
    pub loss: f64,
    /// Seed of the links' impairments and of an adversary's ties.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Simulated seconds per run (default: the scenario's `[sim] duration`).
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Integration step, s (default: the scenario's `[sim] dt`).
    #[arg(long, allow_negative_numbers = true)]
    pub dt: Option<f64>,
    /// The intruder: the scenario's motion, or an adversary from where it starts.
    #[arg(long, value_enum, default_value_t = MotionChoice::Scenario)]
    pub motion: MotionChoice,
    /// Write the plot (SVG) of missed crossings and true min h against latency to FILE.
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
    /// Sweep the number of intruders at once instead of latencies: the first N of the
    /// scenario's intruders, for each N of the comma-separated list (1,2,3).
    #[arg(long, value_name = "LIST", value_delimiter = ',', conflicts_with_all = ["latencies", "from", "to", "step", "periods", "jitter", "loss", "plot"])]
    pub intruders: Option<Vec<usize>>,
    /// Sweep the robots' acceleration limit instead of latencies, m/s^2, comma-separated
    /// (`none`: the paper's instant velocity): at each, the scenario's plan on robots so
    /// limited, and a plan made for the limit declared (docs/robust-control.md section 17).
    #[arg(long, value_name = "LIST", value_delimiter = ',', value_parser = accel, allow_hyphen_values = true, conflicts_with_all = ["latencies", "from", "to", "step", "periods", "jitter", "loss", "plot", "intruders"])]
    pub accels: Option<Vec<Accel>>,
    /// With --intruders or --accels: the fleet sizes, as copies of the scenario's defenders,
    /// each placed by the planner (comma-separated; default 1; with --accels, one copy runs
    /// the scenario's own placements where the limit is undeclared).
    #[arg(long, value_name = "LIST", value_delimiter = ',', requires = "fleet_sweep", default_value = "1")]
    pub copies: Vec<usize>,
    /// Print the sweep as JSON.
    #[arg(long)]
    pub json: bool,
}

impl Args {
    /// The latencies: the list, the range, or the default range.
    fn latencies(&self) -> anyhow::Result<Vec<f64>> {
        if let Some(Times(list)) = &self.latencies {
            return Ok(list.clone());
        }
        let (from, to, step) = match (self.from, self.to, self.step) {
            (Some(from), Some(to), Some(step)) => (from, to, step),
            (None, None, None) => DEFAULT_RANGE,
            _ => bail!("--from, --to and --step go together: give all three, or --latencies"),
        };
        if !(from.is_finite() && to.is_finite() && from <= to) {
            bail!("--from {from} and --to {to}: need finite times with --from <= --to");
        }
        if !(step.is_finite() && step > 0.0) {
            bail!("--step must be a positive time, got {step}");
        }
        let count = ((to - from) / step + 1e-9).floor() + 1.0;
        if count > MAX_POINTS as f64 {
            bail!("--from {from} --to {to} --step {step} asks for {count} latencies, more than {MAX_POINTS}");
        }
        Ok((0..count as usize).map(|k| from + k as f64 * step).collect())
    }
}

pub fn run(args: Args) -> anyhow::Result<Exit> {
    let scenario = Scenario::load(&args.scenario)?;
    if let Some(intruders) = args.intruders.clone() {
        return run_layers(&args, &scenario, intruders);
    }
    if let Some(accels) = args.accels.clone() {
        return run_accels(&args, &scenario, accels);
    }
    let run = options::run_settings(&scenario, args.duration, args.dt)?;
    let first = options::motion(&scenario, args.motion, args.seed)?;
    let intruders = options::intruder_specs(&scenario, &first);
    let settings = SweepSettings {
        latencies: args.latencies()?,
        periods: args.periods.clone().map_or_else(|| vec![run.dt()], |Times(list)| list),
        jitter: args.jitter,
        loss: args.loss,
        seed: args.seed,
        run,
    };
    let plan = planner::plan::plan(&scenario)?;
    if !plan.feasible {
        eprintln!(
            "warning: the plan is infeasible ({} uncovered stretch(es)); sweeping it anyway",
            plan.uncovered.len()
        );
    }
    let mut progress = Progress::on_terminal("sweeping");
    let mut report = sweep_against(&scenario.polygon, &plan, &intruders, &settings, &mut |done, total| {
        progress.show(done as u64, total as u64)
    })
    .map_err(flag_error)?;
    progress.finish();
    report.scenario = scenario.name.clone();
    tracing::info!(runs = report.rows.len(), "sweep done");
    if let Some(path) = &args.plot {
        lab::plots::write_sweep(path, &report)?;
    }
    print_report(&report, args.json)
}

/// The sweep over intruders at once (`intruders`) and fleet sizes (`--copies`).
fn run_layers(args: &Args, scenario: &Scenario, intruders: Vec<usize>) -> anyhow::Result<Exit> {
    let run = options::run_settings(scenario, args.duration, args.dt)?;
    let settings = LayerSweepSettings {
        copies: args.copies.clone(),
        intruders,
        adversarial: args.motion == MotionChoice::Adversarial,
        seed: args.seed,
        run,
    };
    let mut progress = Progress::on_terminal("sweeping");
    let report =
        sweep_layers(scenario, &settings, &mut |done, total| progress.show(done as u64, total as u64))
            .map_err(|err| anyhow!("{err}"))?;
    progress.finish();
    tracing::info!(runs = report.rows.len(), "sweep done");
    print_report(&report, args.json)
}

/// An acceleration limit of `--accels`: m/s^2, or none.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Accel(Option<f64>);

fn accel(text: &str) -> Result<Accel, String> {
    let text = text.trim();
    if text == "none" {
        return Ok(Accel(None));
    }
    match text.parse::<f64>() {
        Ok(a) if a.is_finite() && a > 0.0 => Ok(Accel(Some(a))),
        _ => Err(format!("{text:?} is not an acceleration limit: give a positive number of m/s^2, or none")),
    }
}

/// The sweep over acceleration limits (`accels`) and fleet sizes (`--copies`).
fn run_accels(args: &Args, scenario: &Scenario, accels: Vec<Accel>) -> anyhow::Result<Exit> {
    let run = options::run_settings(scenario, args.duration, args.dt)?;
    let first = options::motion(scenario, args.motion, args.seed)?;
    let intruders = options::intruder_specs(scenario, &first);
    let settings = AccelSweepSettings {
        accels: accels.into_iter().map(|Accel(a)| a).collect(),
        copies: args.copies.clone(),
        run,
    };
    let mut progress = Progress::on_terminal("sweeping");
    let report = sweep_accels(scenario, &intruders, &settings, &mut |done, total| {
        progress.show(done as u64, total as u64)
    })
    .map_err(|err| anyhow!("{err}"))?;
    progress.finish();
    tracing::info!(runs = report.rows.len(), "sweep done");
    print_report(&report, args.json)
}

/// Prints a sweep's report as JSON (`--json`) or as its table.
fn print_report(report: &(impl serde::Serialize + std::fmt::Display), json: bool) -> anyhow::Result<Exit> {
    if json {
        println!("{}", serde_json::to_string_pretty(report).context("serializing the sweep")?);
    } else {
        print!("{report}");
    }
    Ok(Exit::Success)
}

/// A sweep error, named after the flag it came from.
fn flag_error(err: SweepError) -> anyhow::Error {
    match err {
        SweepError::Impair(_, e) if e.to_string().starts_with("latency") => {
            anyhow!("--latencies: {e}")
        }
        SweepError::Impair(_, e) => anyhow!("--{e}"),
        SweepError::Run {
            source: source @ (ControlError::BadPeriod(_) | ControlError::PeriodNotWholeSteps { .. }),
            ..
        } => {
            anyhow!("--periods: {source}")
        }
        other => anyhow!("{other}"),
    }
}
