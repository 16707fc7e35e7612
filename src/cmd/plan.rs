//! `perimeter plan SCENARIO [--json]`: validates the scenario, plans the assignment and prints
//! it, as a table (the default) or as the contract's JSON report.
//!
//! Exit status: 0 when the plan is feasible, 3 when it is not (the report is printed all the
//! same), 1 when the scenario is invalid or cannot be planned (one line on stderr).

use std::io::Write;

use anyhow::Context;
use planner::plan::{json::PlanReport, plan, table};
use planner::Scenario;

use crate::Exit;

#[derive(clap::Args)]
pub struct Args {
    /// The scenario file (TOML).
    pub scenario: std::path::PathBuf,
    /// Print the report as JSON (the contract's `plan --json` shape).
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> anyhow::Result<Exit> {
    let scenario = Scenario::load(&args.scenario)?;
    let plan = plan(&scenario).with_context(|| args.scenario.display().to_string())?;
    tracing::info!(
        scenario = %args.scenario.display(),
        feasible = plan.feasible,
        assignments = plan.assignments.len(),
        uncovered = plan.uncovered.len(),
        "planned"
    );
    let text = if args.json {
        serde_json::to_string_pretty(&PlanReport::from(&plan)).context("cannot encode the report")? + "\n"
    } else {
        table::render(&plan, scenario.name.as_deref())
    };
    std::io::stdout().lock().write_all(text.as_bytes()).context("cannot write the report")?;
    Ok(if plan.feasible { Exit::Success } else { Exit::Infeasible })
}
