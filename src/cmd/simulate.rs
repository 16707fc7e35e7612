//! `perimeter simulate`: the offline, deterministic simulation of a scenario's plan, the law
//! (67) and the intruder's motion, judged by the interception oracle (`sim` crate).
//!
//! An infeasible plan is simulated all the same (that is how one sees what goes wrong), with
//! a warning on stderr; an invalid scenario or flag is a one-line error and exit 1.

use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{anyhow, Context};
use coordinator::Scenario;
use sim::motion::IntruderMotion;
use sim::run::{run_offline, RunSettings};
use sim::world::SimError;

use crate::Outcome;

#[derive(clap::Args)]
pub struct Args {
    /// The scenario file (TOML).
    pub scenario: PathBuf,
    /// Simulated seconds (default: the scenario's `[sim] duration`).
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Integration step and control period, s (default: the scenario's `[sim] dt`).
    #[arg(long, allow_negative_numbers = true)]
    pub dt: Option<f64>,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Write perimeter.svg, barriers.svg and controls.svg (the paper's Figs. 2-4) into this
    /// directory, created if needed.
    #[arg(long, value_name = "DIR")]
    pub plots: Option<PathBuf>,
}

impl Args {
    /// The flags over the scenario's `[sim]`, validated; errors name where the bad value
    /// came from.
    fn settings(&self, scenario: &Scenario) -> anyhow::Result<RunSettings> {
        let duration = self.duration.unwrap_or(scenario.sim.duration);
        let dt = self.dt.unwrap_or(scenario.sim.dt);
        let origin =
            |flag: bool, name: &str| if flag { format!("--{name}") } else { format!("[sim] {name}") };
        RunSettings::new(duration, dt).map_err(|err| {
            let source = match err {
                SimError::BadDuration(_) => origin(self.duration.is_some(), "duration"),
                SimError::BadStep(_) => origin(self.dt.is_some(), "dt"),
                _ => format!(
                    "{} and {}",
                    origin(self.dt.is_some(), "dt"),
                    origin(self.duration.is_some(), "duration")
                ),
            };
            anyhow!("{source}: {err}")
        })
    }
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    let scenario = Scenario::load(&args.scenario)?;
    let settings = args.settings(&scenario)?;
    let motion = scenario
        .motion
        .as_ref()
        .context("intruder.motion is missing: the simulator needs the intruder's motion")?;
    let intruder = IntruderMotion::new(motion)?;
    let plan = coordinator::plan::plan(&scenario)?;
    if !plan.feasible {
        eprintln!(
            "warning: the plan is infeasible ({} uncovered stretch(es), {} defender(s) not initially safe); simulating it anyway",
            plan.uncovered.len(),
            plan.assignments.iter().filter(|a| !a.initially_safe).count()
        );
    }
    let started = Instant::now();
    let mut progress = Progress::on_terminal();
    let outcome = run_offline(&scenario.polygon, &plan, intruder, settings, &mut |done, total| {
        progress.show(done, total)
    })?;
    progress.finish();
    let report = &outcome.report;
    tracing::info!(
        steps = report.steps,
        crossings = report.crossings,
        missed = report.missed,
        wall_time_s = started.elapsed().as_secs_f64(),
        "simulation done"
    );
    if let Some(dir) = &args.plots {
        sim::plots::write_all(dir, &scenario.polygon, &plan, &outcome.trace)?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(report).context("serializing the report")?);
    } else {
        if let Some(name) = &scenario.name {
            println!("scenario {name}");
        }
        print!("{report}");
    }
    Ok(Outcome::Success)
}

/// A percentage on stderr, only when stderr is a terminal (never in pipes, logs or tests).
struct Progress {
    enabled: bool,
    shown: Option<u64>,
}

impl Progress {
    fn on_terminal() -> Self {
        Self { enabled: std::io::stderr().is_terminal(), shown: None }
    }

    fn show(&mut self, done: u64, total: u64) {
        let percent = done * 100 / total.max(1);
        if self.enabled && self.shown != Some(percent) {
            self.shown = Some(percent);
            let mut err = std::io::stderr().lock();
            // Progress is best effort: a failed write to the terminal is not worth an error.
            let _ = write!(err, "\rsimulating: {percent:>3}%");
            let _ = err.flush();
        }
    }

    fn finish(&mut self) {
        if self.enabled && self.shown.is_some() {
            eprint!("\r{:20}\r", "");
        }
    }
}
