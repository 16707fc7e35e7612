//! `perimeter demo`: the whole distributed system on this machine, started and stopped
//! together: a router on a free port, the coordinator, one agent process per defender and the
//! sim bridge. It shows the run's progress, prints the bridge's report and writes the plots.
//! Every child is stopped on exit, on error and on Ctrl-C, and dies with this process if it
//! is killed (see [`crate::supervise`]).

use std::io::Write;
use std::net::{Ipv4Addr, SocketAddr, TcpListener};
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{anyhow, bail, Context};
use planner::Scenario;
use protocol::keys;
use protocol::messages::SimClock;
use tokio::io::AsyncReadExt;
use zenoh::config::WhatAmI;

use super::bridge::ClockMode;
use crate::net::{shutdown, Inbox, NetArgs};
use crate::supervise::{wait_for_port, Supervisor};
use crate::Exit;

/// The paper's Fig. 2 scenario, the demo's default.
const PAPER_SCENARIO: &str = include_str!("../../scenarios/paper.toml");

/// The built-in scenario's step in the demo: a tenth of the ticks of the paper's `dt = 1e-4`,
/// so that the lockstep run through Zenoh takes seconds rather than minutes. The paper's run
/// defends every crossing at this step too (`perimeter simulate --dt 0.001` gives the same
/// report as the demo); `--dt 0.0001` runs the paper's own step.
const BUILT_IN_DT: f64 = 1e-3;

/// How long children get to stop after SIGTERM.
const GRACE: Duration = Duration::from_secs(2);

#[derive(clap::Args)]
pub struct Args {
    /// The scenario file (default: the paper's Fig. 2 scenario, built in).
    pub scenario: Option<PathBuf>,
    /// How the bridge keeps time: `lockstep` (the default), tick by tick through Zenoh, or
    /// `realtime`, on the wall clock.
    #[arg(long, value_enum, conflicts_with = "realtime")]
    pub mode: Option<ClockMode>,
    /// The same as `--mode realtime` (the contract's older spelling).
    #[arg(long)]
    pub realtime: bool,
    /// Simulated seconds (default: the scenario's).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Integration step, s (default: the scenario's; 0.001 for the built-in scenario, a tenth
    /// of the paper's ticks).
    #[arg(long)]
    pub dt: Option<f64>,
    /// Where to write the plots and the processes' logs.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Every simulated robot changes its speed at most at this rate, m/s^2, whatever the
    /// scenario declares (passed to the sim bridge: `sim --robot-accel`).
    #[arg(long, value_name = "M_PER_S2", allow_negative_numbers = true)]
    pub robot_accel: Option<f64>,
}

pub async fn run(args: Args) -> anyhow::Result<Exit> {
    let logs = args.out.join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("cannot create {}", logs.display()))?;
    let scenario_path = scenario_file(&args)?;
    let scenario = Scenario::load(&scenario_path)?;
    let mut children = Supervisor::default();
    let result = tokio::select! {
        result = run_children(&args, &scenario_path, &scenario, &logs, &mut children) => result,
        _ = shutdown::install() => Err(anyhow!("interrupted")),
    };
    children.stop_all(GRACE).await;
    let report = result?;
    print!("{report}");
    std::io::stdout().flush().ok();
    Ok(Exit::Success)
}

/// The scenario given, or the built-in one written next to the logs.
fn scenario_file(args: &Args) -> anyhow::Result<PathBuf> {
    match &args.scenario {
        Some(path) => Ok(path.clone()),
        None => {
            let path = args.out.join("paper.toml");
            std::fs::write(&path, PAPER_SCENARIO)
                .with_context(|| format!("cannot write {}", path.display()))?;
            Ok(path)
        }
    }
}

fn free_port() -> anyhow::Result<u16> {
    let listener = TcpListener::bind((Ipv4Addr::LOCALHOST, 0)).context("cannot find a free port")?;
    Ok(listener.local_addr().context("cannot find a free port")?.port())
}

fn strings(items: &[&str]) -> Vec<String> {
    items.iter().map(|s| s.to_string()).collect()
}

async fn run_children(
    args: &Args,
    scenario_path: &Path,
    scenario: &Scenario,
    logs: &Path,
    children: &mut Supervisor,
) -> anyhow::Result<String> {
    let exe = std::env::current_exe().context("cannot find this program's path")?;
    let port = free_port()?;
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let client = strings(&["--connect", &endpoint, "--no-multicast-scouting"]);
    let scenario_arg = scenario_path.to_string_lossy().into_owned();
    let router = strings(&["router", "--listen", &endpoint, "--no-multicast-scouting"]);
    children.spawn("router", &exe, &router, logs, false)?;
    wait_for_port(SocketAddr::from((Ipv4Addr::LOCALHOST, port)), Duration::from_secs(10)).await?;
    eprintln!("router listening on {endpoint}; logs in {}", logs.display());
    children.spawn(
        "coordinator",
        &exe,
        &[strings(&["coordinator", &scenario_arg]), client.clone()].concat(),
        logs,
        false,
    )?;
    for d in &scenario.defenders {
        let mut agent = strings(&[
            "agent",
            "--id",
            &d.id,
            "--max-speed",
            &d.params.v_d().to_string(),
            "--guard",
            &d.params.s().to_string(),
            "--position-error",
            &scenario.position_error.to_string(),
        ]);
        if let Some(a) = d.max_accel {
            agent.extend(strings(&["--max-accel", &a.to_string()]));
        }
        // The agents' default age clock follows the bridge: the run's in lockstep, wall time
        // in real time.
        children.spawn(&format!("agent-{}", d.id), &exe, &[agent, client.clone()].concat(), logs, false)?;
    }
    let mut bridge = strings(&["sim", &scenario_arg, "--plots", &args.out.to_string_lossy()]);
    let realtime = args.realtime || args.mode == Some(ClockMode::Realtime);
    bridge.extend(strings(&["--mode", if realtime { "realtime" } else { "lockstep" }]));
    if args.json {
        bridge.push("--json".into());
    }
    let dt = args.dt.or(args.scenario.is_none().then_some(BUILT_IN_DT));
    for (flag, value) in [("--duration", args.duration), ("--dt", dt), ("--robot-accel", args.robot_accel)] {
        if let Some(v) = value {
            bridge.extend([flag.to_string(), v.to_string()]);
        }
    }
    let duration = args.duration.unwrap_or(scenario.sim.duration);
    eprintln!("started the coordinator and {} agents; running the sim bridge", scenario.defenders.len());
    let progress = tokio::spawn(show_progress(endpoint.clone(), duration));
    let sim = children.spawn("sim", &exe, &[bridge, client].concat(), logs, true)?;
    let mut stdout = sim.child.stdout.take().context("the bridge's stdout is piped")?;
    let mut report = String::new();
    stdout.read_to_string(&mut report).await.context("reading the bridge's report")?;
    let status = sim.child.wait().await.context("waiting for the bridge")?;
    progress.abort();
    eprintln!();
    if !status.success() {
        let log = std::fs::read_to_string(logs.join("sim.log")).unwrap_or_default();
        let last = log.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("");
        bail!("the sim bridge failed ({status}): {last}");
    }
    eprintln!("plots written to {}", args.out.display());
    Ok(report)
}

/// Prints the run clock on stderr as the bridge publishes it.
async fn show_progress(endpoint: String, duration: f64) -> anyhow::Result<()> {
    let net = NetArgs { connect: vec![endpoint], no_multicast_scouting: true, ..NetArgs::default() };
    let site = net.site()?;
    let session = net.open(WhatAmI::Peer).await?;
    let (inbox, mut clocks) = Inbox::new(64);
    let _sub = inbox.subscribe(&session, keys::sim_clock(&site), |c: SimClock| Some(c)).await?;
    while let Some(clock) = clocks.recv().await {
        eprint!("\rsimulated {:6.2} s of {duration} s ({:3.0} %)", clock.time, 100.0 * clock.time / duration);
        std::io::stderr().flush().ok();
    }
    Ok(())
}
