//! The agents of a controlled run: per defender, its law, its two impaired links, what its
//! controller last heard of the intruder and what its actuator holds.

use barrier::{GuardLaw, RobustGuardLaw, Vec2};
use coordinator::Plan;

use super::ends::{link_seed, Actuator, SampleFeed, Setpoint, Stamped};
use super::report::{BudgetReport, ControlReport, LinkReport, Observed, Tolerance};
use super::{fleet_max_latency, ControlError, ControlSettings, Controller};
use crate::impair::LinkCounts;
use crate::world::{Defender, Simulation};

/// An intruder sample: where the tracker saw it, and when.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Sample {
    time: f64,
    position: Vec2,
}

impl Stamped for Sample {
    fn taken_at(&self) -> f64 {
        self.time
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum AgentLaw {
    Nominal(GuardLaw),
    Robust(RobustGuardLaw),
}

impl AgentLaw {
    fn command(&self, x_d: &Vec2, x_a_sample: &Vec2) -> f64 {
        match self {
            AgentLaw::Nominal(law) => law.control(&law.barriers(x_d, x_a_sample)),
            AgentLaw::Robust(law) => law.command(x_d, x_a_sample),
        }
    }
}

/// One defender's loop.
#[derive(Debug)]
struct Agent {
    law: AgentLaw,
    samples: SampleFeed<Sample>,
    actuator: Actuator,
}

/// Every defender's loop, in the plan's order, and what they saw.
#[derive(Debug)]
pub(super) struct Agents {
    agents: Vec<Agent>,
    observed: Observed,
}

impl Agents {
    /// The agents of `sim`'s defenders, each knowing the intruder's initial position.
    pub(super) fn new(sim: &Simulation, control: &ControlSettings) -> Result<Self, ControlError> {
        let links = control.links;
        let start = Sample { time: sim.time(), position: sim.intruder().position() };
        let agents = sim
            .defenders()
            .iter()
            .enumerate()
            .map(|(i, d)| {
                Ok(Agent {
                    law: law(d, &control.controller)?,
                    samples: SampleFeed::new(links.samples, link_seed(links.seed, i, 0), start),
                    actuator: Actuator::new(links.commands, link_seed(links.seed, i, 1)),
                })
            })
            .collect::<Result<Vec<_>, ControlError>>()?;
        Ok(Self { agents, observed: Observed::default() })
    }

    /// The tracker's sample of this tick goes into every sample link.
    pub(super) fn sense(&mut self, now: f64, intruder: Vec2) {
        for agent in &mut self.agents {
            agent.samples.send(now, Sample { time: now, position: intruder });
        }
    }

    /// Every agent computes its command from its newest sample and its own position.
    pub(super) fn command(&mut self, now: f64, defenders: &[Defender]) {
        for (agent, defender) in self.agents.iter_mut().zip(defenders) {
            let newest = *agent.samples.newest(now);
            let u = agent.law.command(&defender.position, &newest.position);
            agent.actuator.send(now, Setpoint { computed_at: now, sample_time: newest.time, u });
        }
    }

    /// The controls held over this tick's step: each actuator takes the newest command due.
    pub(super) fn actuate(&mut self, now: f64) -> Vec<f64> {
        let observed = &mut self.observed;
        self.agents.iter_mut().map(|agent| agent.actuator.actuate(now, observed)).collect()
    }

    /// The control part of the report, at the end of a run at time `end`.
    pub(super) fn report(&self, plan: &Plan, control: &ControlSettings, end: f64) -> ControlReport {
        let mut observed = self.observed;
        for agent in &self.agents {
            agent.actuator.finish(end, &mut observed);
        }
        let sum = |counts: fn(&Agent) -> LinkCounts| {
            self.agents.iter().map(counts).fold(LinkCounts::default(), |total, c| total + c)
        };
        let links = &control.links;
        let budget = match control.controller {
            Controller::Robust(budget) => {
                Some(BudgetReport::new(&budget, &self.robust_laws(plan), &observed))
            }
            Controller::Nominal => None,
        };
        ControlReport {
            law: control.controller.law(),
            control_period: control.period,
            samples: LinkReport::new(&links.samples, sum(|a| a.samples.counts())),
            commands: LinkReport::new(&links.commands, sum(|a| a.actuator.counts())),
            seed: links.seed,
            tolerance: fleet_max_latency(plan, control.period)
                .map(|(max_latency, bottleneck)| Tolerance { max_latency, bottleneck }),
            budget,
            observed,
        }
    }

    /// Each robust law with its defender's id.
    fn robust_laws<'p>(&self, plan: &'p Plan) -> Vec<(&'p str, RobustGuardLaw)> {
        self.agents
            .iter()
            .zip(&plan.assignments)
            .filter_map(|(agent, a)| match agent.law {
                AgentLaw::Robust(law) => Some((a.defender.as_str(), law)),
                AgentLaw::Nominal(_) => None,
            })
            .collect()
    }
}

/// The law of one defender: its assignment's, or the robust law on the same subsegment.
fn law(defender: &Defender, controller: &Controller) -> Result<AgentLaw, ControlError> {
    let nominal = defender.law;
    match controller {
        Controller::Nominal => Ok(AgentLaw::Nominal(nominal)),
        Controller::Robust(budget) => {
            RobustGuardLaw::new(*nominal.segment(), *nominal.defender(), *nominal.limits(), *budget, None)
                .map(AgentLaw::Robust)
                .map_err(|source| ControlError::Robust { defender: defender.id.clone(), source })
        }
    }
}
