//! What a defender computes on board, whatever drives it: its velocity from its poses and its
//! own setpoints, the law's setpoint on that estimate, and what its data say of the premises
//! of the guarantee ([`crate::monitors`]).
//!
//! The agent process and the offline simulator both run one per defender, fed the same poses
//! and samples in the same order, so that a lockstep run of agent processes and an offline
//! run compute the same setpoints and raise the same alarms at the same ticks.

use crate::dynamics::{FollowCheck, VelocityBounds, VelocityEstimate};
use crate::law::Barriers;
use crate::monitors::Findings;
use crate::{Law, Vec2};

/// One defender's law, with what it knows of its velocity.
#[derive(Debug, Clone, PartialEq)]
pub struct Onboard {
    law: Law,
    estimate: VelocityEstimate,
    /// The follow check of the newest pose, until a command reads it.
    following: Option<bool>,
}

/// What one command computed: the setpoint, the barriers it saw (untightened, as reported),
/// and the findings of the monitors it can judge: the state outside its safe set or certified
/// inside, and whether the robot followed since the previous pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    pub u: f64,
    pub barriers: Barriers,
    pub findings: Findings,
}

impl Onboard {
    /// A defender at rest running `law`, whose commands take effect at most the law's
    /// tolerated sample age after the pose they answer (0: at once, as in lockstep).
    pub fn new(law: Law) -> Self {
        let top_speed = match &law {
            Law::Accel(limited) => limited.top_speed(),
            Law::Nominal(_) | Law::Robust(_) => law.nominal().defender().v_d(),
        };
        let estimate = VelocityEstimate::new(law.max_accel(), top_speed, law.tolerance().age);
        Self { law, estimate, following: None }
    }

    #[inline]
    pub fn law(&self) -> &Law {
        &self.law
    }

    /// The same defender under `law` from now on (a new lease). On a stretch of the same
    /// direction it keeps what it knows of its velocity and its last pose (re-measured along
    /// the new stretch); on another it starts again at rest, as a robot that changes sides
    /// stops first.
    pub fn rebind(&mut self, law: Law) {
        let (old, new) = (self.law.nominal().segment(), law.nominal().segment());
        let same_direction = old.unit().dot(&new.unit()) > 1.0 - 1e-9;
        let mut next = Onboard::new(law);
        if same_direction {
            next.estimate =
                self.estimate.clone().retuned(&next.estimate, (old.left - new.left).dot(&new.unit()));
            next.following = self.following;
        }
        *self = next;
    }

    /// What the defender knows of its velocity when a command answering its newest pose takes
    /// effect.
    #[inline]
    pub fn velocity(&self) -> VelocityBounds {
        self.estimate.bounds_at_effect()
    }

    /// The pose taken at `time` (run clock, s) at `position`, within `pose_error` (m) of the
    /// truth: the follow check since the previous pose (`None`: the first, or not newer).
    #[inline]
    pub fn pose(&mut self, time: f64, position: &Vec2, pose_error: f64) -> Option<FollowCheck> {
        let along = self.law.nominal().segment().along(position);
        let check = self.estimate.pose(time, along, pose_error);
        if let Some(check) = check {
            self.following = Some(check.followed);
        }
        check
    }

    /// The setpoint answering the pose taken at `pose_time` at `position`, for the intruder
    /// sample `x_a`; the setpoint is remembered as sent.
    pub fn command(&mut self, pose_time: f64, position: &Vec2, x_a: &Vec2) -> Decision {
        self.command_with(pose_time, self.law.nominal().barriers(position, x_a))
    }

    /// [`Onboard::command`] given the paper's barriers (59)/(60) of the law (at its speed) on
    /// that pose and sample, `paper`, computed by the caller: equal to the last bit to
    /// `command` with the barriers it would compute.
    #[inline]
    pub fn command_with(&mut self, pose_time: f64, paper: Barriers) -> Decision {
        let (u, barriers) = self.law.command_on(paper, self.velocity());
        let (outside, certified) = self.law.judge(&barriers);
        self.estimate.command(pose_time, u);
        let findings = Findings {
            outside: Some(outside),
            certified: Some(certified),
            not_following: self.following.take().map(|followed| !followed),
            ..Findings::default()
        };
        Decision { u, barriers, findings }
    }

    /// A setpoint sent that the law did not compute (a degraded agent steering to its neutral
    /// point): remembered, so the follow check expects it.
    pub fn sent(&mut self, pose_time: f64, u: f64) {
        self.estimate.command(pose_time, u);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::bounds::actuate;
    use crate::{AccelGuardLaw, DefenderParams, IntruderLimits, Segment};

    fn accel_law() -> Law {
        let limits = IntruderLimits::new(10.0, 0.001).expect("limits");
        let defender = DefenderParams::new(5.5, 1.5, &limits).expect("robot 7");
        let segment = Segment::new(Vec2::new(0.0, 0.0), Vec2::new(3.1, 0.0));
        Law::Accel(AccelGuardLaw::new(segment, defender, limits, 15.0, 1.2, None, None).expect("holds"))
    }

    /// A robot that follows its setpoints as declared is never found not following, and the
    /// one slower than declared is, at the first pose after a setpoint it cannot reach.
    #[test]
    fn the_follow_finding_comes_with_the_next_command() {
        for (actual, expect_lag) in [(15.0, false), (5.0, true)] {
            let mut onboard = Onboard::new(accel_law());
            let (mut x, mut v, dt) = (1.55, 0.0, 0.001);
            let intruder = Vec2::new(3.05, 0.2);
            let mut lagged = false;
            for k in 0..200 {
                let t = k as f64 * dt;
                onboard.pose(t, &Vec2::new(x, 0.0), 0.0);
                let decision = onboard.command(t, &Vec2::new(x, 0.0), &intruder);
                lagged |= decision.findings.not_following == Some(true);
                let (dx, v1) = actuate(v, decision.u, actual, dt);
                x += dx;
                v = v1;
            }
            assert_eq!(lagged, expect_lag, "robot of {actual} m/s^2");
        }
    }
}
