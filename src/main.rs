//! `perimeter`: perimeter surveillance by set-invariance, as one command-line program.
//!
//! One module per subcommand under [`cmd`]; the logic lives in the workspace's library
//! crates (`barrier`, `coordinator`, `agents`, `sim`, `protocol`), and this binary only
//! parses flags, reads files, runs the network layer and prints.

mod cmd;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "perimeter", version, about = "Perimeter surveillance by set-invariance over Zenoh")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Validate a scenario, plan the assignment and print it.
    Plan(cmd::plan::Args),
    /// Offline, deterministic simulation of plan + law + intruder.
    Simulate(cmd::simulate::Args),
}

/// How a command ended, mapped to the process exit status.
pub enum Outcome {
    /// Exit 0.
    Success,
    /// Exit 3: the plan was printed, but no assignment covers the perimeter.
    Infeasible,
}

fn main() -> ExitCode {
    init_tracing();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Plan(args) => cmd::plan::run(args),
        Command::Simulate(args) => cmd::simulate::run(args),
    };
    match result {
        Ok(Outcome::Success) => ExitCode::SUCCESS,
        Ok(Outcome::Infeasible) => ExitCode::from(3),
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::FAILURE
        }
    }
}

/// Logs go to stderr, filtered by `RUST_LOG` (default: `warn`), so stdout stays a clean
/// report.
fn init_tracing() {
    use tracing_subscriber::EnvFilter;
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("warn"));
    tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stderr).init();
}
