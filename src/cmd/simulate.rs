//! `perimeter simulate`: the offline, deterministic simulation of a scenario's plan, the law
//! (67) and the intruder's motion, judged by the interception oracle (`judge` crate).
//!
//! An infeasible plan is simulated all the same (that is how one sees what goes wrong), with
//! a warning on stderr; an invalid scenario or flag is a one-line error and exit 1.
//!
//! With any of the control flags ([`options::ControlArgs`]) the agents command at their own
//! period over impaired links, with the paper's law or the robust one (`links::control`), and
//! the report gains a `control` section; without them it is the contract's run.
//!
//! Every intruder of the scenario runs (`[[intruder.extra]]`, docs/multi-intruder.md), each
//! layer of the plan following its own; `--motion adversarial` replaces the first one only.
//! With the control flags each agent senses its layer's intruder over its own links.

pub mod options;

use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use links::control::run_controlled_against;
use planner::Scenario;
use world::run::{run_offline_against, Outcome};

use self::options::{ControlArgs, MotionChoice};
use crate::Exit;

#[derive(clap::Args)]
pub struct Args {
    /// The scenario file (TOML).
    pub scenario: PathBuf,
    /// Simulated seconds (default: the scenario's `[sim] duration`).
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Integration step (and, without --control-period, control period), s (default: the
    /// scenario's `[sim] dt`).
    #[arg(long, allow_negative_numbers = true)]
    pub dt: Option<f64>,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Write perimeter.svg, barriers.svg and controls.svg (the paper's Figs. 2-4) into this
    /// directory, created if needed.
    #[arg(long, value_name = "DIR")]
    pub plots: Option<PathBuf>,
    /// The intruder: the scenario's motion, or an adversary from where it starts.
    #[arg(long, value_enum, default_value_t = MotionChoice::Scenario)]
    pub motion: MotionChoice,
    /// Seed of the links' impairments and of an adversary's ties from --motion adversarial.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Every simulated robot changes its speed at most at this rate, m/s^2, whatever the
    /// scenario declares: a limit the plan does not know, which the defenders' own monitors
    /// must notice (docs/design.md, "The agents watch their own guarantee").
    #[arg(long, value_name = "M_PER_S2", allow_negative_numbers = true)]
    pub robot_accel: Option<f64>,
    #[command(flatten)]
    pub control: ControlArgs,
}

pub fn run(args: Args) -> anyhow::Result<Exit> {
    let scenario = Scenario::load(&args.scenario)?;
    let settings = options::run_settings(&scenario, args.duration, args.dt)?
        .with_robot_accel(options::robot_accel(args.robot_accel)?);
    let motion = options::motion(&scenario, args.motion, args.seed)?;
    let control = args.control.any().then(|| args.control.settings(settings.dt(), args.seed)).transpose()?;
    let intruders = options::intruders(&scenario, &motion)?;
    let plan = planner::plan::plan(&scenario)?;
    if !plan.feasible {
        eprintln!(
            "warning: the plan is infeasible ({} uncovered stretch(es), {} defender(s) not initially safe); simulating it anyway",
            plan.uncovered.len(),
            plan.assignments.iter().filter(|a| !a.initially_safe).count()
        );
    }
    let started = Instant::now();
    let mut progress = Progress::on_terminal("simulating");
    let mut show = |done, total| progress.show(done, total);
    let outcome: Outcome = match &control {
        None => run_offline_against(&scenario.polygon, &plan, intruders, settings, &mut show)?,
        Some(control) => {
            run_controlled_against(&scenario.polygon, &plan, intruders, settings, control, &mut show)
                .map_err(options::period_error)?
        }
    };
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
        lab::plots::write_all(dir, &scenario.polygon, &plan, &outcome.trace)?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(report).context("serializing the report")?);
    } else {
        if let Some(name) = &scenario.name {
            println!("scenario {name}");
        }
        print!("{report}");
    }
    Ok(Exit::Success)
}

/// A percentage on stderr, only when stderr is a terminal (never in pipes, logs or tests).
pub(crate) struct Progress {
    what: &'static str,
    enabled: bool,
    shown: Option<u64>,
}

impl Progress {
    /// Progress of `what` ("simulating", "sweeping").
    pub(crate) fn on_terminal(what: &'static str) -> Self {
        Self { what, enabled: std::io::stderr().is_terminal(), shown: None }
    }

    pub(crate) fn show(&mut self, done: u64, total: u64) {
        let percent = done * 100 / total.max(1);
        if self.enabled && self.shown != Some(percent) {
            self.shown = Some(percent);
            let mut err = std::io::stderr().lock();
            // Progress is best effort: a failed write to the terminal is not worth an error.
            let _ = write!(err, "\r{}: {percent:>3}%", self.what);
            let _ = err.flush();
        }
    }

    pub(crate) fn finish(&mut self) {
        if self.enabled && self.shown.is_some() {
            eprint!("\r{:20}\r", "");
        }
    }
}
