//! The agents of a controlled run: per defender, its law computed on board
//! ([`world::aboard`]), its two impaired links, what its controller last heard of the intruder
//! and what its actuator holds.

use barrier::{AccelGuardLaw, Barriers, DefenderParams, Law, RobustGuardLaw, Vec2};
use planner::{Assignment, Plan};

use crate::control::{fleet_max_latency, ControlError, ControlSettings, LoopLaw};
use crate::ends::{Actuator, SampleFeed, Setpoint, Stamped};
use crate::impair::LinkCounts;
use crate::lateness::{Held, Watch};
use judge::oracle::Standing;
use judge::report::control::{BudgetReport, ControlReport, TolerableLatency, WorstTiming};
use judge::LateEpisode;
use world::aboard::Aboard;
use world::simulation::{Defender, Simulation};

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

/// One defender's loop.
#[derive(Debug)]
struct Agent {
    law: Law,
    /// Its law on board, with its monitors.
    aboard: Aboard,
    samples: SampleFeed<Sample>,
    actuator: Actuator,
    /// Whether what its actuator holds is fresh enough for the law's guarantee.
    watch: Watch,
}

/// Every defender's loop, in the plan's order, and what they saw.
#[derive(Debug)]
pub(crate) struct Agents {
    agents: Vec<Agent>,
    observed: WorstTiming,
}

impl Agents {
    /// The agents of `sim`'s defenders (`plan`'s assignments, in its order), each knowing the
    /// intruder's initial position.
    pub(crate) fn new(
        sim: &Simulation,
        plan: &Plan,
        control: &ControlSettings,
    ) -> Result<Self, ControlError> {
        let links = control.links();
        let start = Sample { time: sim.time(), position: sim.intruder().position() };
        let agents = sim
            .defenders()
            .iter()
            .zip(&plan.assignments)
            .enumerate()
            .map(|(i, (d, a))| {
                let law = law(d, a, control.law())?;
                Ok(Agent {
                    aboard: Aboard::new(law),
                    watch: Watch::new(
                        d.id.clone(),
                        d.law.defender().v_d(),
                        law.tolerance(),
                        Held { side: a.side, stretch: *d.law.segment() },
                    ),
                    law,
                    samples: links.sample_feed(i, start),
                    actuator: links.actuator(i),
                })
            })
            .collect::<Result<Vec<_>, ControlError>>()?;
        Ok(Self { agents, observed: WorstTiming::default() })
    }

    /// The tracker's sample of this tick goes into every sample link.
    /// Each agent's tracker sample at `now`: where `intruder_of(i)` says the intruder agent `i`
    /// follows (its layer's) is.
    pub(crate) fn sense(&mut self, now: f64, intruder_of: impl Fn(usize) -> Vec2) {
        for (i, agent) in self.agents.iter_mut().enumerate() {
            agent.samples.send(now, Sample { time: now, position: intruder_of(i) });
        }
    }

    /// Every agent computes its command from its newest sample and its own position.
    pub(crate) fn command(&mut self, now: f64, defenders: &[Defender]) {
        for (agent, defender) in self.agents.iter_mut().zip(defenders) {
            let newest = *agent.samples.newest(now);
            let u = agent.aboard.command_on(now, &defender.position, &newest.position, now - newest.time);
            let (pose, raised) = (Some(defender.position), agent.aboard.raised());
            let setpoint =
                Setpoint { computed_at: now, sample_time: newest.time, pose, degraded: false, u, raised };
            agent.actuator.send(now, setpoint);
        }
    }

    /// The controls held over this tick's step: each actuator takes the newest command due
    /// (and measures how far its defender is from the position that command used).
    pub(crate) fn actuate(&mut self, now: f64, defenders: &[Defender]) -> Vec<f64> {
        let observed = &mut self.observed;
        self.agents
            .iter_mut()
            .zip(defenders)
            .map(|(agent, defender)| agent.actuator.actuate(now, defender.position, observed))
            .collect()
    }

    /// Where each defender stands over the step from `now` of length `dt`: late, from what each
    /// actuator holds and whether each defender is inside its safe set (`barriers`, in the
    /// same order), and the alarms its agent raised with the command its actuator holds.
    pub(crate) fn standing_over_step(&mut self, now: f64, dt: f64, barriers: &[Barriers]) -> Vec<Standing> {
        self.agents
            .iter_mut()
            .zip(barriers)
            .map(|(agent, b)| {
                agent.watch.observe(now, dt, agent.actuator.in_effect(), b.in_safe_set());
                Standing { late: agent.watch.is_late(), raised: agent.actuator.raised() }
            })
            .collect()
    }

    /// Every episode a defender was late, by defender.
    pub(crate) fn late_episodes(&self) -> Vec<LateEpisode> {
        self.agents.iter().flat_map(|a| a.watch.episodes()).collect()
    }

    /// The control part of the report, at the end of a run at time `end`.
    pub(crate) fn report(&self, plan: &Plan, control: &ControlSettings, end: f64) -> ControlReport {
        let mut observed = self.observed;
        for agent in &self.agents {
            agent.actuator.finish(end, &mut observed);
        }
        let sum = |counts: fn(&Agent) -> LinkCounts| {
            self.agents.iter().map(counts).fold(LinkCounts::default(), |total, c| total + c)
        };
        let links = control.links();
        let budget = match control.law() {
            LoopLaw::Robust(budget) => Some(BudgetReport::new(budget, &self.robust_laws(plan), &observed)),
            LoopLaw::Nominal => None,
        };
        ControlReport {
            law: control.law().name(),
            control_period: control.period(),
            samples: links.samples.report(sum(|a| a.samples.counts())),
            commands: links.commands.report(sum(|a| a.actuator.counts())),
            seed: links.seed,
            tolerance: fleet_max_latency(plan, control.period())
                .map(|(max_latency, bottleneck)| TolerableLatency { max_latency, bottleneck }),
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
                Law::Robust(law) => Some((a.defender.as_str(), law)),
                Law::Nominal(_) | Law::Accel(_) => None,
            })
            .collect()
    }
}

/// The law of one defender: its assignment's, or the robust law on the same stretch (for
/// an acceleration-limited defender, its law with the budget, at the same cruise speed).
fn law(defender: &Defender, assignment: &Assignment, spec: &LoopLaw) -> Result<Law, ControlError> {
    let nominal = defender.law;
    let budget = match spec {
        LoopLaw::Nominal => return Ok(assignment.agent_law()),
        LoopLaw::Robust(budget) => *budget,
    };
    let fails = |reason: String| ControlError::Robust { defender: defender.id.clone(), reason };
    match assignment.accel {
        Some(limited) => {
            let params = DefenderParams::new(limited.top_speed(), nominal.defender().s(), nominal.limits())
                .map_err(|e| fails(e.to_string()))?;
            let (segment, cruise) = (*nominal.segment(), limited.cruise_speed());
            AccelGuardLaw::new(
                segment,
                params,
                *nominal.limits(),
                limited.max_accel(),
                cruise,
                Some(budget),
                None,
            )
            .map(Law::Accel)
            .map_err(|e| fails(e.to_string()))
        }
        None => RobustGuardLaw::new(*nominal.segment(), *nominal.defender(), *nominal.limits(), budget, None)
            .map(Law::Robust)
            .map_err(|e| fails(e.to_string())),
    }
}
