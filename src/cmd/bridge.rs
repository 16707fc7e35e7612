//! `perimeter sim`: the sim bridge. It stands in for the world: it integrates the intruder's
//! motion and each defender's kinematics from the commands the agent processes send, publishes
//! the intruder state and each defender's pose, and judges every crossing with the same
//! interception oracle as `perimeter simulate`. At the end it prints the same report.
//!
//! It learns the assignment from the coordinator (its plan, and the leases the agents hold),
//! so it simulates exactly what the agents act under. In a deployment, a tracker and the
//! robots' drivers take its place; the agents cannot tell the difference.
//!
//! The world is the `bridge` crate's state machine; this shell waits for the start
//! ([`ready`]), feeds the machine what arrives and publishes what it returns ([`feed`]), and
//! prints the report.

mod feed;
mod ready;

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{anyhow, bail, Context};
use bridge::stats::Mode;
use bridge::Settings;
use links::control::{ControlSettings, LoopLaw};
use planner::Scenario;
use protocol::keys;
use protocol::messages::{SimClock, SimReportMsg};
use world::run::RunSettings;
use zenoh::config::WhatAmI;

use super::simulate::options::{self, period_error, seconds, LinkArgs, MotionChoice};
use crate::net::wire::put;
use crate::net::NetArgs;
use crate::Exit;

#[derive(clap::Args)]
pub struct Args {
    /// The scenario file (polygon, intruder motion, `[sim]` settings).
    pub scenario: PathBuf,
    /// How the bridge keeps time: `lockstep`, tick by tick, waiting for every leased defender's
    /// command for each tick (deterministic); `realtime` (the default), on the wall clock with a
    /// zero-order hold of the latest commands.
    #[arg(long, value_enum, conflicts_with = "lockstep")]
    pub mode: Option<ClockMode>,
    /// The same as `--mode lockstep` (the contract's older spelling).
    #[arg(long)]
    pub lockstep: bool,
    /// Simulated seconds (default: the scenario's `[sim] duration`).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Integration step, s (default: the scenario's `[sim] dt`).
    #[arg(long)]
    pub dt: Option<f64>,
    /// Real-time mode: the period at which samples are published and commands applied, s
    /// (default 0.004; what periods a machine sustains: docs/performance.md).
    #[arg(long, value_name = "TIME", value_parser = seconds, allow_hyphen_values = true)]
    pub period: Option<f64>,
    /// Time between the intruder samples the agents answer, a whole number of steps. Lockstep:
    /// a sample every so many ticks, each command held in between (default: every tick). Real
    /// time: the same as --period.
    #[arg(long, value_name = "TIME", value_parser = seconds, allow_hyphen_values = true)]
    pub control_period: Option<f64>,
    /// The intruder: the scenario's motion, or an adversary from where it starts.
    #[arg(long, value_enum, default_value_t = MotionChoice::Scenario)]
    pub motion: MotionChoice,
    /// Seed of the emulated links' impairments and of an adversary's ties.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Every simulated robot changes its speed at most at this rate, m/s^2, whatever the
    /// leases declare: a limit the plan does not know, which the agents' own monitors must
    /// notice (as `simulate --robot-accel`).
    #[arg(long, value_name = "M_PER_S2", allow_negative_numbers = true)]
    pub robot_accel: Option<f64>,
    #[command(flatten)]
    pub links: LinkArgs,
    /// Lockstep: the least wall time per tick, s (none: as fast as the fleet answers). With it
    /// a lockstep run keeps to the wall clock (when the fleet keeps up), so that faults can be
    /// injected at chosen moments while every tick still waits for every command.
    #[arg(long)]
    pub pace: Option<f64>,
    /// Lockstep: how long to wait for the commands of one tick before holding the last ones.
    #[arg(long, default_value_t = 2.0)]
    pub tick_timeout: f64,
    /// Real time: a defender whose last command is older than this is stopped (u = 0), as a
    /// robot's driver would when its controller goes silent, s.
    #[arg(long, default_value_t = 0.25)]
    pub command_timeout: f64,
    /// How long to wait for the coordinator's plan and the agents' leases before starting.
    #[arg(long, default_value_t = 60.0)]
    pub ready_timeout: f64,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Write perimeter.svg, barriers.svg and controls.svg into this directory.
    #[arg(long)]
    pub plots: Option<PathBuf>,
    #[command(flatten)]
    pub net: NetArgs,
}

/// Real time: the default period, s.
const DEFAULT_PERIOD: f64 = 0.004;

/// How a sim bridge keeps time, as `sim --mode` and `demo --mode` name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ClockMode {
    Lockstep,
    Realtime,
}

impl Args {
    /// Whether the bridge runs in lockstep (`--mode lockstep`, or `--lockstep`).
    fn lockstep(&self) -> bool {
        self.lockstep || self.mode == Some(ClockMode::Lockstep)
    }

    /// The bridge's settings from the flags and the scenario's `[sim]` section.
    fn settings(&self, scenario: &Scenario) -> anyhow::Result<Settings> {
        let duration = self.duration.unwrap_or(scenario.sim.duration);
        let dt = self.dt.unwrap_or(scenario.sim.dt);
        let run = RunSettings::new(duration, dt).map_err(|err| anyhow!("--duration/--dt: {err}"))?;
        let period = self.period(dt)?;
        for (flag, value) in [
            ("--period", period),
            ("--tick-timeout", self.tick_timeout),
            ("--ready-timeout", self.ready_timeout),
            ("--command-timeout", self.command_timeout),
        ] {
            if !(value.is_finite() && value > 0.0) {
                bail!("{flag} must be a positive number of seconds, got {value}");
            }
        }
        if let Some(pace) = self.pace.filter(|p| !(p.is_finite() && *p > 0.0)) {
            bail!("--pace must be a positive number of seconds, got {pace}");
        }
        if period < dt {
            bail!("--period {period} is shorter than the integration step dt = {dt}");
        }
        let links = self.links.links(self.seed)?;
        let lockstep = self.lockstep();
        let control_period = if lockstep { self.control_period.unwrap_or(dt) } else { period };
        let control =
            ControlSettings::new(dt, control_period, LoopLaw::Nominal, links).map_err(period_error)?;
        Ok(Settings {
            mode: if lockstep { Mode::Lockstep } else { Mode::Realtime },
            duration: run.duration(),
            steps: run.steps(),
            dt,
            period,
            control_period,
            steps_per_command: control.steps_per_command(),
            links,
            tick_timeout: self.tick_timeout,
            command_timeout: self.command_timeout,
            pace: self.pace,
            robot_accel: crate::cmd::simulate::options::robot_accel(self.robot_accel)?,
        })
    }

    /// The real-time period: --period or --control-period (one of them, or both equal).
    fn period(&self, dt: f64) -> anyhow::Result<f64> {
        match (self.period, self.control_period) {
            (Some(p), Some(c)) if p != c && !self.lockstep() => {
                bail!("--period {p} and --control-period {c} disagree: in real time they are the same")
            }
            (Some(p), _) => Ok(p),
            (None, Some(c)) if !self.lockstep() => Ok(c),
            _ => Ok(DEFAULT_PERIOD.max(dt)),
        }
    }
}

pub async fn run(args: Args) -> anyhow::Result<Exit> {
    let scenario = Scenario::load(&args.scenario)?;
    let settings = args.settings(&scenario)?;
    let motion = options::motion(&scenario, args.motion, args.seed)?;
    let intruders = options::intruders(&scenario, &motion)?;
    let site = args.net.site()?;
    let session = args.net.open(WhatAmI::Peer).await?;
    let _token = session
        .liveliness()
        .declare_token(keys::alive_sim(&site))
        .await
        .map_err(|err| anyhow!("cannot declare liveliness: {err}"))?;
    let ready_timeout = Duration::from_secs_f64(args.ready_timeout);
    let start = ready::wait_for_start(&session, &site, &scenario, ready_timeout).await?;
    let plan = start.plan.clone();
    tracing::info!(defenders = plan.assignments.len(), mode = %settings.mode, "starting the run");
    let machine = bridge::Bridge::new(&scenario.polygon, start, intruders, settings)?;
    let bridge::Outcome { run: outcome, stats } = feed::run(&session, &site, machine).await?;
    let mut value = serde_json::to_value(&outcome.report).context("serializing the report")?;
    if let Some(map) = value.as_object_mut() {
        map.insert("bridge".into(), serde_json::to_value(&stats).context("serializing the bridge stats")?);
    }
    let json = serde_json::to_string_pretty(&value).context("serializing the report")?;
    put(&session, &keys::sim_report(&site), &SimReportMsg { json: json.clone() }).await?;
    let done = SimClock {
        tick: outcome.report.steps,
        time: outcome.report.steps as f64 * outcome.report.dt,
        done: true,
    };
    put(&session, &keys::sim_clock(&site), &done).await?;
    if let Some(dir) = &args.plots {
        lab::plots::write_all(dir, &scenario.polygon, &plan, &outcome.trace)
            .map_err(|err| anyhow!("--plots {}: {err}", dir.display()))?;
    }
    if args.json {
        println!("{json}");
    } else {
        print!("{}", outcome.report);
        let s = &stats;
        println!(
            "bridge: {} mode, {:.2} s wall time, {} tick timeouts ({} commands missing), lag {:.3} s, {} undecodable messages",
            s.mode, s.wall_time, s.tick_timeouts, s.missing_commands, s.lag, s.dropped
        );
        let links = &settings.links;
        let impaired = !(links.samples.is_perfect() && links.commands.is_perfect());
        if let Some(n) = s.network.as_ref().filter(|_| impaired) {
            println!("emulated samples link:  {}", n.samples);
            println!("emulated commands link: {}", n.commands);
        }
        if let Some(l) = &s.command_latency {
            println!(
                "sample -> all commands: p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms over {} samples ({} unanswered)",
                l.p50 * 1e3, l.p99 * 1e3, l.max * 1e3, l.samples, s.unanswered_samples
            );
        }
    }
    session.close().await.map_err(|err| anyhow!("closing the session: {err}"))?;
    Ok(Exit::Success)
}
