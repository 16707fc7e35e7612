//! A defender's law for a robot that cannot change its speed at once: the paper's (67) at a
//! cruise speed, on barriers that carry the robot's velocity (docs/robust-control.md sections
//! 13-16), with every condition of the theorem checked once, at construction.

use serde::{Deserialize, Serialize};

use super::bounds;
use super::{AccelError, VelocityBounds};
use crate::law::{Barriers, GuardLaw};
use crate::params::{finite, positive, DefenderParams, IntruderLimits};
use crate::robust::Budget;
use crate::{Segment, Vec2};

/// A defender of top speed `v_D` and acceleration `a` bound to a stretch, running at the
/// cruise speed `v_c <= v_D`.
///
/// Its setpoints go to an actuator (D1) that moves the robot's velocity towards them at rate
/// `a`. If the true state starts with the barriers (D3) non-negative (which
/// [`AccelGuardLaw::certifies`] checks from the agent's data) and every premise of the
/// theorem of robust-control.md section 14 holds, the true barriers (D3) stay non-negative, so
/// the paper's (59)/(60) at `v_c` do, and by Proposition 3 the intruder is intercepted.
///
/// Without a [`Budget`] it is the continuous-time law (the paper's setting, with the
/// acceleration limit): no latency, and a hold of at most `1/(2γ)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AccelGuardLaw {
    /// The paper's law at the cruise speed: stretch, `(v_c, s)`, limits and gain.
    cruise: GuardLaw,
    top_speed: f64,
    max_accel: f64,
    budget: Option<Budget>,
    tightening: f64,
}

impl AccelGuardLaw {
    /// Binds `defender` (its top speed `v_D` and guard `s`) to `segment` at the cruise speed
    /// `cruise` (`0 < v_c <= v_D`), for an actuator of acceleration `max_accel`, under
    /// `budget` (`None`: continuous time). Checks (64)'s `ℓ >= 2s`, the budget (D9)
    /// `ρ + 2Δt <= m_a / 2` (without a budget `m_a > 0`), and the gain window (D8)
    /// `2/(m_a - 2ρ) <= γ <= 1/(2Δt)`. `gamma = None` takes the lower end.
    pub fn new(
        segment: Segment,
        defender: DefenderParams,
        limits: IntruderLimits,
        max_accel: f64,
        cruise: f64,
        budget: Option<Budget>,
        gamma: Option<f64>,
    ) -> Result<Self, AccelError> {
        positive("max_accel", max_accel)?;
        if !(finite("cruise speed", cruise)? > 0.0 && cruise <= defender.v_d()) {
            return Err(AccelError::Cruise { cruise, top_speed: defender.v_d() });
        }
        let at_cruise = DefenderParams::new(cruise, defender.s(), &limits)?;
        let length = segment.length();
        let (s, v_a, eps) = (defender.s(), limits.v_a(), limits.epsilon());
        let tightening = budget.map_or(0.0, |b| b.tightening(cruise));
        let tolerance = bounds::accel_tolerance(length, s, cruise, v_a, eps, max_accel);
        let total = bounds::accel_total_budget(tightening, budget.map_or(0.0, |b| b.period()));
        let bound = bounds::accel_gain_lower_bound(length, s, cruise, v_a, eps, max_accel, tightening);
        if length < 2.0 * s || total > tolerance || !(bound.is_finite() && bound > 0.0) {
            return Err(AccelError::BudgetExceeded { length, budget: total, tolerance });
        }
        let gamma = match gamma {
            None => bound,
            Some(g) if finite("gamma", g)? < bound => {
                return Err(AccelError::GainTooSmall { gamma: g, bound })
            }
            Some(g) => g,
        };
        if let Some(period) = budget.map(|b| b.period()) {
            if gamma > bounds::accel_gain_upper_bound(period) {
                return Err(AccelError::PeriodTooLong { gamma, period });
            }
        }
        // (D8) is above (63) at the cruise speed and m_a > 0 puts ℓ below (25) there, so this
        // only repeats those checks.
        let cruise_law = GuardLaw::new(segment, at_cruise, limits, Some(gamma))?;
        Ok(Self { cruise: cruise_law, top_speed: defender.v_d(), max_accel, budget, tightening })
    }

    /// The paper's law at the cruise speed: the stretch, `(v_c, s)`, the limits, the gain.
    pub fn cruise_law(&self) -> &GuardLaw {
        &self.cruise
    }

    /// `v_D`, the robot's top speed.
    pub fn top_speed(&self) -> f64 {
        self.top_speed
    }

    /// `v_c`, the speed the law commands at most.
    pub fn cruise_speed(&self) -> f64 {
        self.cruise.defender().v_d()
    }

    /// `a`, the actuator's acceleration.
    pub fn max_accel(&self) -> f64 {
        self.max_accel
    }

    pub fn budget(&self) -> Option<&Budget> {
        self.budget.as_ref()
    }

    /// The tightening `ρ` (D6).
    pub fn tightening(&self) -> f64 {
        self.tightening
    }

    /// The gain `γ`, inside the window (D8).
    pub fn gamma(&self) -> f64 {
        self.cruise.gamma()
    }

    /// What the stretch leaves of the tolerance after the budget, `m_a/2 - (ρ + 2Δt)`, s.
    pub fn slack(&self) -> f64 {
        let (d, lim) = (self.cruise.defender(), self.cruise.limits());
        let tolerance = bounds::accel_tolerance(
            self.cruise.length(),
            d.s(),
            d.v_d(),
            lim.v_a(),
            lim.epsilon(),
            self.max_accel,
        );
        tolerance - bounds::accel_total_budget(self.tightening, self.budget.map_or(0.0, |b| b.period()))
    }

    /// The longest a command may act: the budget's period, or `1/(2γ)` (D8) without one.
    pub fn hold(&self) -> f64 {
        self.budget.map_or(1.0 / (2.0 * self.gamma()), |b| b.period())
    }

    /// The barriers (D3), untightened, for a defender at `x_d` whose velocity lies in
    /// `velocity`, against an intruder at `x_a`.
    #[inline]
    pub fn barriers(&self, x_d: &Vec2, velocity: VelocityBounds, x_a: &Vec2) -> Barriers {
        self.with_velocity(self.cruise.barriers(x_d, x_a), velocity)
    }

    /// (D3) from the paper's barriers (59)/(60) at the cruise speed. The velocity bounds are
    /// taken within `[-v_c, v_c]`, where a robot that follows the law's setpoints stays.
    #[inline]
    pub fn with_velocity(&self, cruise_barriers: Barriers, velocity: VelocityBounds) -> Barriers {
        let v_c = self.cruise_speed();
        let within =
            VelocityBounds { low: velocity.low.clamp(-v_c, v_c), high: velocity.high.clamp(-v_c, v_c) };
        bounds::accel_barriers(cruise_barriers, within, v_c, self.max_accel)
    }

    /// The setpoint (D7) for the tightened barriers.
    #[inline]
    pub fn control(&self, tightened: &Barriers) -> f64 {
        bounds::accel_control(*tightened, self.cruise_speed(), self.gamma())
    }

    /// The setpoint to hold until the next one, (D7) on (D3) less `ρ`.
    pub fn command(&self, x_d: &Vec2, velocity: VelocityBounds, x_a: &Vec2) -> f64 {
        let h = self.barriers(x_d, velocity, x_a);
        self.control(&Barriers { h_l: h.h_l - self.tightening, h_r: h.h_r - self.tightening })
    }

    /// Whether the agent's data proves the TRUE state inside the set (D3) `>= 0` now.
    pub fn certifies(&self, x_d: &Vec2, velocity: VelocityBounds, x_a: &Vec2) -> bool {
        self.barriers(x_d, velocity, x_a).min() >= self.tightening
    }

    /// The detection distance (D12): a sample this far from both ends certifies a start at
    /// rest anywhere on the stretch.
    pub fn detection_distance(&self) -> f64 {
        let (d, lim) = (self.cruise.defender(), self.cruise.limits());
        bounds::accel_detection_distance(
            self.cruise.length(),
            d.s(),
            d.v_d(),
            lim.v_a(),
            lim.epsilon(),
            self.max_accel,
            self.tightening,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parts(length: f64) -> (Segment, DefenderParams, IntruderLimits) {
        let limits = IntruderLimits::new(10.0, 0.001).expect("limits");
        let defender = DefenderParams::new(5.5, 1.5, &limits).expect("robot 7");
        (Segment::new(Vec2::new(0.0, 0.0), Vec2::new(length, 0.0)), defender, limits)
    }

    #[test]
    fn refuses_a_stretch_the_acceleration_cannot_hold() {
        // Robot 7 holds 6.245 with instant velocity, about 3.19 at 15 m/s^2 (cruise 1.2 m/s).
        let (seg, d, lim) = parts(3.1);
        assert!(AccelGuardLaw::new(seg, d, lim, 15.0, 1.2, None, None).is_ok());
        let (seg, d, lim) = parts(3.3);
        let err = AccelGuardLaw::new(seg, d, lim, 15.0, 1.2, None, None).expect_err("over l*_a");
        assert!(matches!(err, AccelError::BudgetExceeded { .. }), "{err}");
        assert!(!err.to_string().contains('\n'));
    }

    #[test]
    fn refuses_a_cruise_speed_above_the_top_speed_and_a_gain_outside_the_window() {
        let (seg, d, lim) = parts(3.0);
        assert!(matches!(
            AccelGuardLaw::new(seg, d, lim, 15.0, 6.0, None, None),
            Err(AccelError::Cruise { .. })
        ));
        let budget = Budget::new(0.002, 0.001).expect("budget");
        let law = AccelGuardLaw::new(seg, d, lim, 15.0, 1.2, Some(budget), None).expect("holds");
        assert!(law.gamma() <= 500.0, "inside 1/(2 dt)");
        assert!(matches!(
            AccelGuardLaw::new(seg, d, lim, 15.0, 1.2, Some(budget), Some(501.0)),
            Err(AccelError::PeriodTooLong { .. })
        ));
        assert!(matches!(
            AccelGuardLaw::new(seg, d, lim, 15.0, 1.2, Some(budget), Some(law.gamma() * 0.9)),
            Err(AccelError::GainTooSmall { .. })
        ));
    }

    #[test]
    fn the_setpoint_stays_within_the_cruise_speed_and_certification_is_the_tightened_set() {
        let (seg, d, lim) = parts(3.0);
        let budget = Budget::new(0.002, 0.001).expect("budget");
        let law = AccelGuardLaw::new(seg, d, lim, 15.0, 1.2, Some(budget), None).expect("holds");
        for (x, y) in [(0.0, 0.1), (3.0, 0.01), (1.5, 9.0), (-4.0, 0.0)] {
            for v in [-1.2, 0.0, 1.2] {
                let (x_d, x_a) = (seg.midpoint(), Vec2::new(x, y));
                let u = law.command(&x_d, VelocityBounds::exact(v), &x_a);
                assert!(u.abs() <= 1.2, "{u}");
                let h = law.barriers(&x_d, VelocityBounds::exact(v), &x_a);
                assert_eq!(law.certifies(&x_d, VelocityBounds::exact(v), &x_a), h.min() >= law.tightening());
            }
        }
    }
}
