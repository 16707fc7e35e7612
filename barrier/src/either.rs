//! The law a defender runs on its stretch, whichever it is: the paper's (67) ([`GuardLaw`]),
//! with a timing budget the robust law of docs/robust-control.md (R3) ([`RobustGuardLaw`]),
//! which tightens the barriers by the budget, or for a robot that cannot change its speed at
//! once the acceleration-limited law (D7) ([`AccelGuardLaw`]), whose barriers carry the robot's
//! velocity. The agents act under it and the offline simulator runs it; both ask the same
//! questions of it.

use serde::{Deserialize, Serialize};

use crate::dynamics::{AccelGuardLaw, VelocityBounds};
use crate::law::{Barriers, GuardLaw};
use crate::robust::{bounds, Budget, RobustGuardLaw};
use crate::Vec2;

/// One defender's law on one stretch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Law {
    Nominal(GuardLaw),
    Robust(RobustGuardLaw),
    Accel(AccelGuardLaw),
}

/// Slack (s) of the comparisons of barriers with the law's tightening: rounding, far below
/// any real excursion.
pub const BARRIER_SLACK: f64 = 1e-9;

impl Law {
    /// The stretch, defender, limits and gain (for the robust law, its nominal part; for
    /// the acceleration-limited law, the paper's law at its cruise speed).
    pub fn nominal(&self) -> &GuardLaw {
        match self {
            Law::Nominal(law) => law,
            Law::Robust(law) => law.nominal(),
            Law::Accel(law) => law.cruise_law(),
        }
    }

    /// The timing budget the law was built for, if any.
    pub fn budget(&self) -> Option<&Budget> {
        match self {
            Law::Nominal(_) => None,
            Law::Robust(law) => Some(law.budget()),
            Law::Accel(law) => law.budget(),
        }
    }

    /// The robot's acceleration `a` the law was built for (`None`: instant, the paper's (2)).
    pub fn max_accel(&self) -> Option<f64> {
        match self {
            Law::Accel(law) => Some(law.max_accel()),
            Law::Nominal(_) | Law::Robust(_) => None,
        }
    }

    /// How far below zero the barriers on the agent's data may go while the true state is
    /// still safe: the tightening `ρ` (R1)/(D6), 0 for the paper's law.
    pub fn tightening(&self) -> f64 {
        match self {
            Law::Nominal(_) => 0.0,
            Law::Robust(law) => law.tightening(),
            Law::Accel(law) => law.tightening(),
        }
    }

    /// What the barriers `barriers` on the agent's data say of the TRUE state:
    /// `(outside, certified)`. Outside: below `-ρ`, so the truth is below 0 (the premises
    /// holding). Certified: at least `ρ`, so the truth is at least 0.
    #[inline]
    pub fn judge(&self, barriers: &Barriers) -> (bool, bool) {
        let (least, rho) = (barriers.min(), self.tightening());
        (least < -rho - BARRIER_SLACK, least >= rho - BARRIER_SLACK)
    }

    /// The largest sample age `τ` the law is guaranteed for (`None`: the paper's law, which
    /// assumes fresh data).
    pub fn latency_budget(&self) -> Option<f64> {
        self.budget().map(Budget::latency)
    }

    /// What this law's guarantee tolerates of a sampled, delayed loop: [`tolerance`], but a
    /// hold of `1/(2γ)` for the acceleration-limited law without a budget ((D8) of
    /// robust-control.md section 14).
    #[inline]
    pub fn tolerance(&self) -> Tolerance {
        match self {
            Law::Accel(law) => Tolerance { age: law.budget().map_or(0.0, Budget::latency), hold: law.hold() },
            Law::Nominal(_) | Law::Robust(_) => tolerance(self.nominal(), self.budget()),
        }
    }

    /// The barriers the law keeps non-negative, on the pose `x_d`, the velocity `velocity`
    /// and the intruder sample `x_a`, untightened: (59)/(60), or (D3) for the
    /// acceleration-limited law (which alone reads the velocity).
    pub fn barriers(&self, x_d: &Vec2, velocity: VelocityBounds, x_a: &Vec2) -> Barriers {
        match self {
            Law::Accel(law) => law.barriers(x_d, velocity, x_a),
            Law::Nominal(_) | Law::Robust(_) => self.nominal().barriers(x_d, x_a),
        }
    }

    /// The command to hold for the pose `x_d`, the velocity `velocity` and the intruder sample
    /// `x_a`, with the barriers of [`Law::barriers`] (untightened, as an agent reports them).
    pub fn command(&self, x_d: &Vec2, velocity: VelocityBounds, x_a: &Vec2) -> (f64, Barriers) {
        self.command_on(self.nominal().barriers(x_d, x_a), velocity)
    }

    /// [`Law::command`] given the paper's barriers (59)/(60) of [`Law::nominal`] on the pose and
    /// the sample, for a caller that has them.
    #[inline]
    pub fn command_on(&self, paper: Barriers, velocity: VelocityBounds) -> (f64, Barriers) {
        let barriers = match self {
            Law::Accel(law) => law.with_velocity(paper, velocity),
            Law::Nominal(_) | Law::Robust(_) => paper,
        };
        let tightened = bounds::tightened_barriers(barriers, self.tightening());
        let u = match self {
            Law::Nominal(law) => law.control(&barriers),
            Law::Robust(law) => law.control(&tightened),
            Law::Accel(law) => law.control(&tightened),
        };
        (u, barriers)
    }
}

/// What a law's guarantee tolerates of a sampled, delayed loop: the theorem of
/// docs/robust-control.md (section 5) holds while every command acts on an intruder sample at
/// most `age` old at the instant it takes effect (A2), and no command acts longer than `hold`
/// before a newer one replaces it (A3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Tolerance {
    /// The largest age of the sample behind a command when it takes effect, s.
    pub age: f64,
    /// The longest a command may act, s.
    pub hold: f64,
}

/// Slack (s) of the comparisons with a tolerance, for times computed on a tick grid.
const SLACK: f64 = 1e-9;

impl Tolerance {
    /// Whether a command that took effect `age_at_effect` after its sample was taken, and has
    /// acted for `held`, is within the tolerance.
    pub fn admits(&self, age_at_effect: f64, held: f64) -> bool {
        age_at_effect <= self.age + SLACK && held <= self.hold + SLACK
    }

    /// Whether a sample `age` old when a command is computed from it is older than the
    /// tolerance admits (the `stale_sample` monitor's test).
    #[inline]
    pub fn sample_is_stale(&self, age: f64) -> bool {
        age > self.age + SLACK
    }

    /// The longest a sample or a pose may be missing: the age the tolerance admits plus the
    /// longest a command may act.
    #[inline]
    pub fn silence(&self) -> f64 {
        self.age + self.hold + SLACK
    }
}

/// The tolerance of the law on `nominal`'s stretch:
/// - with a timing budget (the robust law), the budget it was built for: samples up to `τ`
///   old, commands held up to `Δt` (R4)-(R6);
/// - without one (the paper's law, (63) or any larger gain), no latency at all and a hold of
///   up to `1/γ` (R5), which is `δ_max(ℓ)` (R14) for the gain (63): section 5's remark on the
///   nominal law. A command computed from a sample older than the instant it takes effect is
///   outside the paper's guarantee however small the delay (docs/sweep.md: an adversary finds
///   0.5 ms).
pub fn tolerance(nominal: &GuardLaw, budget: Option<&Budget>) -> Tolerance {
    match budget {
        Some(budget) => Tolerance { age: budget.latency(), hold: budget.period() },
        None => Tolerance { age: 0.0, hold: bounds::max_period(nominal.gamma()) },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{DefenderParams, IntruderLimits, Segment};

    /// Robot 1 of Table I on its 6-long side.
    fn robot_one() -> GuardLaw {
        let limits = IntruderLimits::new(10.0, 0.001).expect("the paper's limits");
        let params = DefenderParams::new(8.5, 0.5, &limits).expect("robot 1");
        let side = Segment::new(Vec2::new(-6.0, 5.196152), Vec2::new(-3.0, 0.0));
        GuardLaw::new(side, params, limits, None).expect("robot 1 holds side 1")
    }

    #[test]
    fn the_papers_law_tolerates_no_latency_and_a_hold_of_delta_max() {
        let nominal = robot_one();
        let paper = Law::Nominal(nominal).tolerance();
        assert_eq!(paper.age, 0.0);
        assert!((paper.hold - 5.7824e-3).abs() < 1e-7, "δ_max(6) = 1/γ(63) = 5.78 ms: {}", paper.hold);
        assert!(paper.admits(0.0, 0.005) && !paper.admits(0.0, 0.006) && !paper.admits(1e-4, 0.0001));
    }

    #[test]
    fn the_robust_law_tolerates_its_budget() {
        let nominal = robot_one();
        let budget = Budget::new(0.004, 0.001).expect("a budget");
        let robust =
            RobustGuardLaw::new(*nominal.segment(), *nominal.defender(), *nominal.limits(), budget, None)
                .expect("4 + 1 ms is within robot 1's 5.78 ms");
        let t = Law::Robust(robust).tolerance();
        assert_eq!((t.age, t.hold), (0.004, 0.001));
        assert!(t.admits(0.004, 0.001) && !t.admits(0.0041, 0.0) && !t.admits(0.0, 0.0011));
    }
}
