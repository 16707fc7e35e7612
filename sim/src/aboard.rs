//! What each defender computes on board in an offline run, as its agent process would: the
//! law's setpoint on its own velocity estimate (`barrier::Onboard`) and the monitors of its
//! premises (`barrier::Monitors`), whose alarms ride with the setpoint.
//!
//! Each tick is what an agent does with a lockstep bridge's `World`: its pose first (the
//! follow check of the step that brought it there), then the sample of the intruder it
//! follows, answered with a setpoint; samples and poses are exact and fresh, so the stale
//! monitors hold.

use barrier::{Findings, Law, Monitors, Onboard, Vec2};
use planner::Plan;

use crate::oracle::Standing;
use crate::world::Simulation;

/// One defender's on-board state.
#[derive(Debug, Clone)]
pub(crate) struct Aboard {
    onboard: Onboard,
    monitors: Monitors,
}

impl Aboard {
    /// A defender at rest under `law`.
    pub(crate) fn new(law: Law) -> Self {
        Self { onboard: Onboard::new(law), monitors: Monitors::default() }
    }

    /// The pose at `now`, then the setpoint for it and the intruder at `x_a` (whose paper
    /// barriers (59)/(60) at the law's speed, `paper`, the caller has), with the monitors
    /// updated; returns the setpoint and the monitors now raised.
    pub(crate) fn command(&mut self, now: f64, position: &Vec2, paper: barrier::Barriers) -> (f64, Standing) {
        self.onboard.pose(now, position, 0.0);
        let decision = self.onboard.command_with(now, paper);
        let findings = Findings { stale_sample: Some(false), stale_pose: Some(false), ..decision.findings };
        self.monitors.observe(now, &findings);
        (decision.u, Standing { late: false, raised: self.monitors.raised() })
    }

    /// A setpoint computed from other data than the world's current state (a sample from an
    /// impaired link, `sample_age` old): the pose at `now`, then the setpoint for the sample
    /// `x_a`. The sample is stale, as an agent finds it, when older than the law tolerates.
    pub(crate) fn command_on(&mut self, now: f64, position: &Vec2, x_a: &Vec2, sample_age: f64) -> f64 {
        self.onboard.pose(now, position, 0.0);
        let decision = self.onboard.command(now, position, x_a);
        let stale_sample = self.onboard.law().tolerance().sample_is_stale(sample_age);
        let findings =
            Findings { stale_sample: Some(stale_sample), stale_pose: Some(false), ..decision.findings };
        self.monitors.observe(now, &findings);
        decision.u
    }

    /// The monitors raised now.
    pub(crate) fn raised(&self) -> barrier::Raised {
        self.monitors.raised()
    }
}

/// Every defender's, in the plan's order.
#[derive(Debug, Clone)]
pub(crate) struct Crew {
    members: Vec<Aboard>,
}

impl Crew {
    /// The crew of `plan`, each with its assignment's law.
    pub(crate) fn new(plan: &Plan) -> Self {
        Self { members: plan.assignments.iter().map(|a| Aboard::new(a.agent_law())).collect() }
    }

    /// Every defender's setpoint for the world's current state into `controls`, and where it
    /// stands into `standing` (both replaced).
    pub(crate) fn command(
        &mut self,
        sim: &Simulation,
        controls: &mut Vec<f64>,
        standing: &mut Vec<Standing>,
    ) {
        controls.clear();
        standing.clear();
        let now = sim.time();
        for ((member, defender), paper) in
            self.members.iter_mut().zip(sim.defenders()).zip(sim.paper_barriers())
        {
            let (u, stands) = member.command(now, &defender.position, *paper);
            controls.push(u);
            standing.push(stands);
        }
    }
}
