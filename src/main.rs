//! `perimeter`: perimeter surveillance by set-invariance, as one command-line program.
//!
//! One module per subcommand under [`cmd`]; the logic lives in the workspace's library
//! crates (`barrier`, `coordinator`, `agents`, `sim`, `protocol`), and this binary only
//! parses flags, reads files, runs the Zenoh shell and prints.

mod cmd;
mod net;
mod supervise;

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
    /// The scenario over a range of latencies, the paper's law against the robust one.
    Sweep(cmd::sweep::Args),
    /// A Zenoh router in this process.
    Router(cmd::router::Args),
    /// The coordinator: roster, plan, leases, status.
    Coordinator(cmd::coordinator::Args),
    /// One defender agent.
    Agent(cmd::agent::Args),
    /// The sim bridge: intruder motion, defender kinematics and the interception oracle.
    Sim(cmd::bridge::Args),
    /// The roster, leases and coverage as the coordinator sees them, and who departed.
    Status(cmd::status::Args),
    /// Stop listing a departed (lost or left) defender in the status.
    Forget(cmd::forget::Args),
    /// Router, coordinator, one process per defender and the sim bridge, together.
    Demo(cmd::demo::Args),
    /// Every message of the site into an MCAP file (opens in Foxglove or Lichtblick).
    Record(cmd::record::Args),
    /// A recorded run's report, recomputed from the recording alone.
    Report(cmd::report::Args),
    /// A recording published again on its keys, with its timing.
    Replay(cmd::replay::Args),
    /// The run, live, in a browser: a page, its JSON snapshot and server-sent events.
    View(cmd::view::Args),
}

/// How a command ended, mapped to the process exit status.
pub enum Exit {
    /// Exit 0.
    Success,
    /// Exit 3: the plan was printed, but no assignment covers the perimeter.
    Infeasible,
}

fn main() -> ExitCode {
    init_tracing();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(err) => return usage_error(err),
    };
    let result = match cli.command {
        Command::Plan(args) => cmd::plan::run(args),
        Command::Simulate(args) => cmd::simulate::run(args),
        Command::Sweep(args) => cmd::sweep::run(args),
        Command::Router(args) => networked(Some(net::threads::A_ROUTER_FORWARDS), cmd::router::run(args)),
        Command::Coordinator(args) => networked(zenoh_threads_for(&args.net), cmd::coordinator::run(args)),
        Command::Agent(args) => networked(zenoh_threads_for(&args.net), cmd::agent::run(args)),
        Command::Sim(args) => networked(zenoh_threads_for(&args.net), cmd::bridge::run(args)),
        Command::Status(args) => networked(zenoh_threads_for(&args.net), cmd::status::run(args)),
        Command::Forget(args) => networked(zenoh_threads_for(&args.net), cmd::forget::run(args)),
        Command::Demo(args) => networked(None, cmd::demo::run(args)),
        Command::Record(args) => networked(zenoh_threads_for(&args.net), cmd::record::run(args)),
        Command::Report(args) => cmd::report::run(args),
        Command::Replay(args) => networked(zenoh_threads_for(&args.net), cmd::replay::run(args)),
        Command::View(args) => networked(zenoh_threads_for(&args.net), cmd::view::run(args)),
    };
    match result {
        Ok(Exit::Success) => ExitCode::SUCCESS,
        Ok(Exit::Infeasible) => ExitCode::from(3),
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::FAILURE
        }
    }
}

/// Help and version go to stdout with exit 0; a bad command line is one line on stderr and
/// exit 1, like every other invalid input.
fn usage_error(err: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    if matches!(
        err.kind(),
        ErrorKind::DisplayHelp
            | ErrorKind::DisplayVersion
            | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
    ) {
        print!("{err}");
        return ExitCode::SUCCESS;
    }
    // clap's message runs over lines until a blank one (a missing argument's name is on the
    // second); the usage and tip after it are for a terminal, not for a log.
    let text = err.to_string();
    let message: Vec<&str> = text
        .lines()
        .map(str::trim)
        .take_while(|line| !line.is_empty() && !line.starts_with("Usage:"))
        .collect();
    let message = if message.is_empty() { "invalid command line".to_string() } else { message.join(" ") };
    eprintln!("{message} (see --help)");
    ExitCode::FAILURE
}

/// Runs a networked command on a multi-thread runtime (Zenoh refuses a current-thread one)
/// with few threads ([`net::threads`]), unless `keep_zenohs_threads` says why not (a router;
/// flags that turn Zenoh's batching off). The demo's children choose for themselves.
fn networked(
    keep_zenohs_threads: Option<&str>,
    command: impl std::future::Future<Output = anyhow::Result<Exit>>,
) -> anyhow::Result<Exit> {
    net::threads::zenoh_runtime(keep_zenohs_threads);
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(net::threads::TOKIO_WORKERS)
        .enable_all()
        .build()
        .map_err(|err| anyhow::anyhow!("cannot start the async runtime: {err}"))?;
    runtime.block_on(command)
}

/// Why a client with the flags `net` should keep Zenoh's default threads, if it should.
fn zenoh_threads_for(net: &net::NetArgs) -> Option<&'static str> {
    net.turns_batching_off().then_some(net::threads::BATCHING_IS_OFF)
}

/// Logs go to stderr, filtered by `RUST_LOG` (default: `warn`), so stdout stays a clean
/// report; Zenoh's warnings while a session opens are held back, whatever `RUST_LOG` says
/// ([`net::open_warnings`]).
fn init_tracing() {
    use net::open_warnings::{holder, NotHeld};
    use tracing_subscriber::filter::FilterExt;
    use tracing_subscriber::layer::SubscriberExt;
    use tracing_subscriber::util::SubscriberInitExt;
    use tracing_subscriber::{fmt, EnvFilter, Layer};
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("warn"));
    let ansi = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let printer = fmt::layer().with_writer(std::io::stderr).with_ansi(ansi).with_filter(filter.and(NotHeld));
    tracing_subscriber::registry().with(printer).with(holder()).init();
}
