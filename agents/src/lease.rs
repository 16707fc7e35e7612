//! Which leases an agent accepts, and the law it then acts under.
//!
//! A lease is accepted only when it is addressed to this agent, newer than the one it holds,
//! and granted for this agent's own robot ([`Robot`]: its speed, guard and acceleration, and
//! a tracker no less accurate than the plan assumed); its parameters must pass every check of
//! `barrier::GuardLaw::new` (Proposition 8), when the grant carries a timing budget every
//! check of `barrier::RobustGuardLaw::new` (the budget within the stretch's tolerance, the
//! gain inside the window of `docs/robust-control.md` section 4), and for an
//! acceleration-limited robot every check of `barrier::AccelGuardLaw::new` (sections 13-16).
//! Anything else is refused with a reason, and the agent keeps acting under the lease it
//! already holds.

use barrier::robust::{Budget, RobustGuardLaw};
use barrier::{AccelGuardLaw, DefenderParams, GuardLaw, IntruderLimits, Law, Segment, Vec2};
use protocol::messages::{Epoch, Grant, Lease};
use protocol::DefenderId;

/// What an agent knows of its robot and of the tracker it is told of: what a grant must have
/// been planned for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Robot {
    /// `v_D`.
    pub max_speed: f64,
    /// `s`.
    pub guard: f64,
    /// How fast it changes its speed, m/s^2; `None`: at once.
    pub max_accel: Option<f64>,
    /// The tracker's accuracy, m: a grant planned for less is refused.
    pub position_error: f64,
}

impl Robot {
    /// The robot `grant` was planned for (what a simulator that executes it takes).
    pub fn granted(grant: &Grant) -> Self {
        Self {
            max_speed: grant.max_speed,
            guard: grant.guard,
            max_accel: grant.max_accel,
            position_error: grant.position_error,
        }
    }
}

/// A lease the agent holds, with the law it grants (`None` for a revocation: no stretch).
#[derive(Debug, Clone, PartialEq)]
pub struct HeldLease {
    pub lease: Lease,
    pub law: Option<Law>,
}

impl HeldLease {
    pub fn epoch(&self) -> Epoch {
        self.lease.epoch
    }
}

/// What to do with a received lease.
#[derive(Debug, Clone, PartialEq)]
pub enum LeaseDecision {
    /// A newer, valid lease: act under it from now on.
    Accept(Box<HeldLease>),
    /// The lease already held, received again: acknowledge it again, change nothing.
    Repeat,
    /// Refused; the reason goes back in the acknowledgement.
    Refuse(String),
    /// Addressed to another defender: not ours to answer.
    NotAddressed,
}

/// Decides on `lease` for the agent `me` with the robot `robot`, holding `held`.
pub fn decide(me: &DefenderId, robot: &Robot, held: Option<&HeldLease>, lease: &Lease) -> LeaseDecision {
    if &lease.defender != me {
        return LeaseDecision::NotAddressed;
    }
    if let Some(held) = held {
        let current = held.epoch();
        if lease.epoch == current {
            return if held.lease == *lease {
                LeaseDecision::Repeat
            } else {
                LeaseDecision::Refuse(format!("epoch {current} is already held with other terms"))
            };
        }
        if lease.epoch.term < current.term {
            return LeaseDecision::Refuse(format!(
                "term {} is older than the term {} of the lease held",
                lease.epoch.term, current.term
            ));
        }
        if lease.epoch < current {
            return LeaseDecision::Refuse(format!(
                "epoch {} is older than the epoch {current} held",
                lease.epoch
            ));
        }
    }
    match &lease.grant {
        None => LeaseDecision::Accept(Box::new(HeldLease { lease: lease.clone(), law: None })),
        Some(grant) => match law_of(grant, robot) {
            Ok(law) => LeaseDecision::Accept(Box::new(HeldLease { lease: lease.clone(), law: Some(law) })),
            Err(reason) => LeaseDecision::Refuse(reason),
        },
    }
}

/// The law a grant describes, for the robot `robot`: the acceleration-limited law when the
/// grant has an acceleration, else the robust law when it has a timing budget, the nominal one
/// otherwise.
pub fn law_of(grant: &Grant, robot: &Robot) -> Result<Law, String> {
    let (v_d, s) = (robot.max_speed, robot.guard);
    if grant.max_speed != v_d || grant.guard != s {
        return Err(format!(
            "granted for v_D = {}, s = {} but this defender has v_D = {v_d}, s = {s}",
            grant.max_speed, grant.guard
        ));
    }
    if grant.max_accel != robot.max_accel {
        let shown =
            |a: Option<f64>| a.map_or("none (instant velocity)".to_string(), |a| format!("{a} m/s^2"));
        return Err(format!(
            "granted for max_accel {} but this robot's is {}",
            shown(grant.max_accel),
            shown(robot.max_accel)
        ));
    }
    if grant.position_error < robot.position_error {
        return Err(format!(
            "granted for a tracker accurate to {} m but this agent's tracker is accurate to {} m",
            grant.position_error, robot.position_error
        ));
    }
    let limits = IntruderLimits::new(grant.intruder_speed, grant.epsilon).map_err(|e| e.to_string())?;
    let params = DefenderParams::new(v_d, s, &limits).map_err(|e| e.to_string())?;
    let segment = Segment::new(Vec2::from(grant.from), Vec2::from(grant.to));
    let gamma = Some(grant.gamma);
    let budget = match (grant.period, grant.latency_budget) {
        (None, None) => None,
        (Some(period), Some(latency)) => Some(
            Budget::new(latency, period)
                .and_then(|b| b.with_intruder_error(grant.position_error, limits.v_a()))
                .map_err(|e| format!("grant budget: {e}"))?,
        ),
        _ => return Err("the grant gives only one of period and latency_budget".to_string()),
    };
    if let (Some(a), Some(cruise)) = (grant.max_accel, grant.cruise_speed) {
        return AccelGuardLaw::new(segment, params, limits, a, cruise, budget, gamma)
            .map(Law::Accel)
            .map_err(|e| e.to_string());
    }
    match budget {
        None => GuardLaw::new(segment, params, limits, gamma).map(Law::Nominal).map_err(|e| e.to_string()),
        Some(budget) => RobustGuardLaw::new(segment, params, limits, budget, gamma)
            .map(Law::Robust)
            .map_err(|e| e.to_string()),
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use protocol::messages::Tolerance;

    pub fn id(name: &str) -> DefenderId {
        DefenderId::new(name).expect("valid test id")
    }

    pub fn grant() -> Grant {
        Grant {
            side: 0,
            from: [0.0, 0.0],
            to: [6.0, 0.0],
            intruder_speed: 10.0,
            epsilon: 0.001,
            gamma: 200.0,
            guard: 0.5,
            max_speed: 8.5,
            position: Some([3.0, 0.0]),
            period: None,
            latency_budget: None,
            tolerance: Tolerance { age: 0.0, hold: 0.0057824 },
            layer: 0,
            intruder: protocol::IntruderId::first(),
            max_accel: None,
            cruise_speed: None,
            position_error: 0.0,
        }
    }

    /// Robot 1 of Table I: v_D = 8.5, s = 0.5, instant velocity, exact tracker.
    pub fn robot() -> Robot {
        Robot { max_speed: 8.5, guard: 0.5, max_accel: None, position_error: 0.0 }
    }

    /// The grant of [`grant`] with a budget of `latency` s at a 1 ms period and the lowest
    /// gain of the robust window (R4) for it.
    pub fn robust_grant(latency: f64) -> Grant {
        let limits = IntruderLimits::new(10.0, 0.001).expect("valid limits");
        let params = DefenderParams::new(8.5, 0.5, &limits).expect("valid defender");
        let segment = Segment::new(Vec2::new(0.0, 0.0), Vec2::new(6.0, 0.0));
        let budget = Budget::new(latency, 0.001).expect("valid budget");
        let law = RobustGuardLaw::new(segment, params, limits, budget, None).expect("within the tolerance");
        Grant { gamma: law.gamma(), period: Some(0.001), latency_budget: Some(latency), ..grant() }
    }

    pub fn lease(name: &str, term: u64, seq: u64) -> Lease {
        Lease { defender: id(name), epoch: Epoch { term, seq }, grant: Some(grant()) }
    }

    fn held(term: u64, seq: u64) -> HeldLease {
        match decide(&id("d1"), &robot(), None, &lease("d1", term, seq)) {
            LeaseDecision::Accept(h) => *h,
            other => panic!("expected accept, got {other:?}"),
        }
    }

    #[test]
    fn accepts_a_first_valid_lease() {
        assert!(matches!(held(1, 1).law, Some(Law::Nominal(_))));
    }

    #[test]
    fn a_grant_with_a_budget_gives_the_robust_law() {
        let law = law_of(&robust_grant(0.004), &robot()).expect("a valid robust grant");
        let Law::Robust(robust) = law else { panic!("expected the robust law, got {law:?}") };
        assert_eq!(robust.budget(), &Budget::new(0.004, 0.001).expect("valid"));
        assert_eq!(law.latency_budget(), Some(0.004));
        assert_eq!(law.nominal().gamma(), robust.gamma());
        let (x_d, x_a) = (Vec2::new(3.0, 0.0), Vec2::new(5.9, 0.3));
        let (u, barriers) = law.command(&x_d, barrier::VelocityBounds::AT_REST, &x_a);
        assert_eq!(u, robust.command(&x_d, &x_a));
        assert_eq!(barriers, robust.nominal().barriers(&x_d, &x_a), "the reported barriers are untightened");
    }

    #[test]
    fn a_budget_the_stretch_cannot_take_or_a_gain_outside_the_window_is_refused() {
        // δ_max(6) = 5.78 ms for this defender: 5 ms of latency plus 1 ms of period is too much.
        let over = Grant { latency_budget: Some(0.005), ..robust_grant(0.004) };
        let reason = law_of(&over, &robot()).expect_err("over the tolerance");
        assert!(reason.contains("exceeds the tolerance"), "{reason}");
        let weak = Grant { gamma: 200.0, ..robust_grant(0.004) };
        let reason = law_of(&weak, &robot()).expect_err("below the robust bound");
        assert!(reason.contains("below the robust bound"), "{reason}");
        let hot = Grant { gamma: 1001.0, ..robust_grant(0.004) };
        let reason = law_of(&hot, &robot()).expect_err("gamma * period > 1");
        assert!(reason.contains("overshoot"), "{reason}");
        let half = Grant { latency_budget: None, ..robust_grant(0.004) };
        assert!(law_of(&half, &robot()).is_err());
        let negative = Grant { latency_budget: Some(-0.001), ..robust_grant(0.004) };
        let reason = law_of(&negative, &robot()).expect_err("a negative latency");
        assert!(reason.contains("latency must be non-negative"), "{reason}");
    }

    #[test]
    fn ignores_leases_for_others() {
        assert_eq!(decide(&id("d1"), &robot(), None, &lease("d2", 1, 1)), LeaseDecision::NotAddressed);
    }

    #[test]
    fn accepts_only_newer_epochs() {
        let h = held(2, 5);
        assert!(matches!(
            decide(&id("d1"), &robot(), Some(&h), &lease("d1", 2, 6)),
            LeaseDecision::Accept(_)
        ));
        assert!(matches!(
            decide(&id("d1"), &robot(), Some(&h), &lease("d1", 3, 0)),
            LeaseDecision::Accept(_)
        ));
        assert_eq!(decide(&id("d1"), &robot(), Some(&h), &lease("d1", 2, 5)), LeaseDecision::Repeat);
        let LeaseDecision::Refuse(reason) = decide(&id("d1"), &robot(), Some(&h), &lease("d1", 2, 4)) else {
            panic!("an older seq must be refused")
        };
        assert!(reason.contains("older"), "{reason}");
        let LeaseDecision::Refuse(reason) = decide(&id("d1"), &robot(), Some(&h), &lease("d1", 1, 9)) else {
            panic!("an older term must be refused")
        };
        assert!(reason.contains("term 1"), "{reason}");
    }

    #[test]
    fn refuses_a_conflicting_lease_with_the_same_epoch() {
        let h = held(2, 5);
        let mut other = lease("d1", 2, 5);
        other.grant.as_mut().expect("has grant").to = [5.0, 0.0];
        assert!(matches!(decide(&id("d1"), &robot(), Some(&h), &other), LeaseDecision::Refuse(_)));
    }

    #[test]
    fn refuses_grants_for_another_robot_or_outside_the_theory() {
        let LeaseDecision::Refuse(reason) =
            decide(&id("d1"), &Robot { max_speed: 7.0, ..robot() }, None, &lease("d1", 1, 1))
        else {
            panic!("a grant for other parameters must be refused")
        };
        assert!(reason.contains("v_D = 7"), "{reason}");
        let mut too_long = lease("d1", 1, 1);
        too_long.grant.as_mut().expect("has grant").to = [7.0, 0.0];
        let LeaseDecision::Refuse(reason) = decide(&id("d1"), &robot(), None, &too_long) else {
            panic!("an over-capacity grant must be refused")
        };
        assert!(reason.contains("capacity"), "{reason}");
        let mut weak = lease("d1", 1, 1);
        weak.grant.as_mut().expect("has grant").gamma = 1.0;
        assert!(matches!(decide(&id("d1"), &robot(), None, &weak), LeaseDecision::Refuse(_)));
    }

    #[test]
    fn a_revocation_is_accepted_and_grants_nothing() {
        let h = held(1, 1);
        let revoke = Lease { defender: id("d1"), epoch: Epoch { term: 1, seq: 2 }, grant: None };
        let LeaseDecision::Accept(now) = decide(&id("d1"), &robot(), Some(&h), &revoke) else {
            panic!("a newer revocation is accepted")
        };
        assert!(now.law.is_none());
    }
}
