//! The fleet: a router, the coordinator for a scenario and one agent process per defender.

use std::path::{Path, PathBuf};

use super::net::client_flags;
use super::router::{Router, RouterKind};
use super::{args, bin, Proc};

/// The defenders of a scenario file: `(id, v_D, s)`.
pub fn defenders_of(scenario: &Path) -> Vec<(String, f64, f64)> {
    let s = planner::Scenario::load(scenario).expect("the test scenario is valid");
    s.defenders.iter().map(|d| (d.id.clone(), d.params.v_d(), d.params.s())).collect()
}

/// The ids of the paper scenario's defenders (`d1` to `d9`).
pub fn paper_ids() -> Vec<String> {
    defenders_of(&super::paper()).into_iter().map(|(id, _, _)| id).collect()
}

/// The flags that tell each defender's agent its robot's dynamics and its tracker's accuracy
/// as `scenario` declares them (`--max-accel`, `--position-error`), by defender id.
pub fn dynamics_flags(scenario: &Path) -> Vec<(String, Vec<String>)> {
    let s = planner::Scenario::load(scenario).expect("the test scenario is valid");
    s.defenders
        .iter()
        .map(|d| {
            let mut flags = Vec::new();
            if let Some(a) = d.max_accel {
                flags.extend(args(&["--max-accel", &a.to_string()]));
            }
            if s.position_error > 0.0 {
                flags.extend(args(&["--position-error", &s.position_error.to_string()]));
            }
            (d.id.clone(), flags)
        })
        .collect()
}

/// The agents' flags to command in JSON (`--command-encoding json`), as programs outside the
/// project read commands.
pub fn json_commands() -> Vec<String> {
    args(&["--command-encoding", "json"])
}

/// `perimeter agent` for one defender, without network flags.
pub fn agent_args(id: &str, v_d: f64, s: f64) -> Vec<String> {
    args(&["agent", "--id", id, "--max-speed", &v_d.to_string(), "--guard", &s.to_string()])
}

/// A process of the fleet, for the flags it gets and the host it runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Member<'a> {
    Coordinator,
    /// The agent of the defender with this id.
    Agent(&'a str),
}

impl Member<'_> {
    /// Its role in the secured deployment (`deploy/zenoh/client-{role}.json5`).
    pub fn role(&self) -> &'static str {
        match self {
            Member::Coordinator => "coordinator",
            Member::Agent(_) => "agent",
        }
    }

    /// Its login in the secured deployment: `coordinator`, or the defender's id.
    pub fn user(&self) -> &str {
        match self {
            Member::Coordinator => "coordinator",
            Member::Agent(id) => id,
        }
    }

    /// The name of its [`Proc`]: `coordinator` or `agent-{id}`.
    pub fn name(&self) -> String {
        match self {
            Member::Coordinator => "coordinator".to_string(),
            Member::Agent(id) => format!("agent-{id}"),
        }
    }
}

/// The coordinator for a scenario and one agent per defender, each its own process.
pub struct Crew {
    pub coordinator: Proc,
    pub agents: Vec<Proc>,
}

impl Crew {
    /// Starts the crew of `scenario`: every member with its client flags `net(member)`, behind
    /// `host(member)` (empty: on this host; see [`Proc::spawn_wrapped`]); every agent also with
    /// `agent_flags`. The router is the caller's.
    pub fn start(
        scenario: &Path,
        net: impl Fn(Member) -> Vec<String>,
        host: impl Fn(Member) -> Vec<String>,
        agent_flags: &[String],
    ) -> Crew {
        let start = |member: Member, mut a: Vec<String>| {
            a.extend(net(member));
            Proc::spawn_wrapped(&member.name(), bin(), &a, &host(member))
        };
        let coordinator = start(Member::Coordinator, args(&["coordinator", &scenario.to_string_lossy()]));
        let dynamics = dynamics_flags(scenario);
        let agents = defenders_of(scenario)
            .iter()
            .zip(dynamics)
            .map(|((id, v, s), (_, declared))| {
                let mut a = agent_args(id, *v, *s);
                a.extend(declared);
                a.extend_from_slice(agent_flags);
                start(Member::Agent(id), a)
            })
            .collect();
        Crew { coordinator, agents }
    }
}

/// Every member on this host.
pub fn here(_: Member) -> Vec<String> {
    Vec::new()
}

/// A router on 127.0.0.1 and the crew of a scenario connected to it (each agent told the
/// dynamics its defender declares).
pub struct Fleet {
    pub router: Router,
    pub coordinator: Proc,
    pub agents: Vec<Proc>,
    pub scenario: PathBuf,
}

impl Fleet {
    /// Starts a router of `kind`, the coordinator for `scenario` and every defender's agent
    /// (with `agent_flags`).
    pub fn start(kind: RouterKind, scenario: &Path, agent_flags: &[String]) -> Fleet {
        let router = Router::start(kind);
        let endpoint = router.endpoint.clone();
        let Crew { coordinator, agents } =
            Crew::start(scenario, |_| client_flags(&endpoint), here, agent_flags);
        Fleet { router, coordinator, agents, scenario: scenario.to_path_buf() }
    }

    pub fn endpoint(&self) -> &str {
        &self.router.endpoint
    }

    /// The agent of defender `id`.
    pub fn agent(&mut self, id: &str) -> &mut Proc {
        let name = Member::Agent(id).name();
        self.agents.iter_mut().find(|a| a.name == name).unwrap_or_else(|| panic!("no agent {id} started"))
    }

    /// Starts one more agent (a spare) with `flags`.
    pub fn start_agent(&mut self, id: &str, v_d: f64, s: f64, flags: &[String]) {
        let mut a = agent_args(id, v_d, s);
        a.extend(client_flags(self.endpoint()));
        a.extend_from_slice(flags);
        self.agents.push(Proc::spawn(&Member::Agent(id).name(), bin(), &a));
    }

    /// Starts another coordinator for the fleet's scenario, named `name`.
    pub fn start_coordinator(&self, name: &str) -> Proc {
        let mut c = args(&["coordinator", &self.scenario.to_string_lossy()]);
        c.extend(client_flags(self.endpoint()));
        Proc::spawn(name, bin(), &c)
    }
}
