//! What each defender computes on board in an offline run, as its agent process would: the
//! law's setpoint on its own velocity estimate (`barrier::Onboard`) and the monitors of its
//! premises (`barrier::Monitors`), whose alarms ride with the setpoint.
//!
//! Each tick is what an agent does with a lockstep bridge's `World`: its pose first (the
//! follow check of the step that brought it there), then the sample of the intruder it
//! follows, answered with a setpoint; samples and poses are exact and fresh, so the stale
//! monitors hold.
//!
//! A robot of instant velocity under a law that does not use its velocity (the paper's and the
//! robust law), in a world that moves it exactly as commanded (no `--robot-accel`), follows by
//! construction: the world's actuator is the estimate's model, so the follow check always
//! passes and the estimate changes no setpoint. [`Crew`] then skips the estimate (half the
//! cost of an offline run of the paper's fleet) and computes the rest as the agent does; the
//! test `the_shortcut_of_robots_that_follow_gives_the_full_crews_report` holds it to that.

use barrier::{Findings, Law, Monitors, Onboard, Vec2, VelocityBounds};
use planner::Plan;

use crate::simulation::Simulation;
use judge::oracle::Standing;

/// One defender's on-board state.
#[derive(Debug, Clone)]
pub struct Aboard {
    onboard: Onboard,
    monitors: Monitors,
    /// Its robot follows by construction (module documentation): no estimate is kept.
    follows_by_construction: bool,
}

impl Aboard {
    /// A defender at rest under `law`.
    pub fn new(law: Law) -> Self {
        Self { onboard: Onboard::new(law), monitors: Monitors::default(), follows_by_construction: false }
    }

    /// A defender at rest under `law` on a robot the world moves exactly as commanded, at once
    /// (module documentation): the estimate is skipped where the law does not use it.
    fn following_by_construction(law: Law) -> Self {
        let follows_by_construction = law.max_accel().is_none();
        Self { follows_by_construction, ..Self::new(law) }
    }

    /// The pose at `now`, then the setpoint for it and the intruder at `x_a` (whose paper
    /// barriers (59)/(60) at the law's speed, `paper`, the caller has), with the monitors
    /// updated; returns the setpoint and the monitors now raised.
    pub(crate) fn command(&mut self, now: f64, position: &Vec2, paper: barrier::Barriers) -> (f64, Standing) {
        let (u, findings) = if self.follows_by_construction {
            let law = self.onboard.law();
            let (u, barriers) = law.command_on(paper, VelocityBounds::AT_REST);
            let (outside, certified) = law.judge(&barriers);
            let (outside, certified, not_following) = (Some(outside), Some(certified), Some(false));
            (u, Findings { outside, certified, not_following, ..Findings::default() })
        } else {
            self.onboard.pose(now, position, 0.0);
            let decision = self.onboard.command_with(now, paper);
            (decision.u, decision.findings)
        };
        let findings = Findings { stale_sample: Some(false), stale_pose: Some(false), ..findings };
        self.monitors.observe(now, &findings);
        (u, Standing { late: false, raised: self.monitors.raised() })
    }

    /// A setpoint computed from other data than the world's current state (a sample from an
    /// impaired link, `sample_age` old): the pose at `now`, then the setpoint for the sample
    /// `x_a`. The sample is stale, as an agent finds it, when older than the law tolerates.
    pub fn command_on(&mut self, now: f64, position: &Vec2, x_a: &Vec2, sample_age: f64) -> f64 {
        self.onboard.pose(now, position, 0.0);
        let decision = self.onboard.command(now, position, x_a);
        let stale_sample = self.onboard.law().tolerance().sample_is_stale(sample_age);
        let findings =
            Findings { stale_sample: Some(stale_sample), stale_pose: Some(false), ..decision.findings };
        self.monitors.observe(now, &findings);
        decision.u
    }

    /// The monitors raised now.
    pub fn raised(&self) -> barrier::Raised {
        self.monitors.raised()
    }
}

/// Every defender's, in the plan's order.
#[derive(Debug, Clone)]
pub(crate) struct Crew {
    members: Vec<Aboard>,
}

impl Crew {
    /// The crew of `plan`, each with its assignment's law, on robots the world limits to
    /// `robot_accel` (`None`: as each defender declares).
    pub(crate) fn new(plan: &Plan, robot_accel: Option<f64>) -> Self {
        let aboard = |law: Law| match robot_accel {
            None => Aboard::following_by_construction(law),
            Some(_) => Aboard::new(law),
        };
        Self { members: plan.assignments.iter().map(|a| aboard(a.agent_law())).collect() }
    }

    /// [`Crew::new`] without the shortcut: every defender keeps its estimate.
    #[cfg(test)]
    pub(crate) fn estimating(plan: &Plan) -> Self {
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
