//! One defender bound to one stretch: the validated combination of (64), (63) and the law
//! (67), evaluated on positions.

use serde::{Deserialize, Serialize};

use crate::equations;
use crate::params::{finite, DefenderParams, IntruderLimits, ParamError};
use crate::{Segment, Vec2};

/// The two barrier values of one defender, `h_L` (59) and `h_R` (60).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Barriers {
    pub h_l: f64,
    pub h_r: f64,
}

impl Barriers {
    /// Whether the state is in the safe set `C` (33)/(61): both barriers non-negative.
    pub fn in_safe_set(&self) -> bool {
        self.h_l >= 0.0 && self.h_r >= 0.0
    }

    /// `min(h_L, h_R)`.
    #[inline]
    pub fn min(&self) -> f64 {
        self.h_l.min(self.h_r)
    }
}

/// A defender assigned to the stretch `x_L -> x_R`, with a gain that satisfies (63).
///
/// Construction checks every assumption of Proposition 8; after that, evaluation cannot fail.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GuardLaw {
    segment: Segment,
    l_hat: Vec2,
    defender: DefenderParams,
    limits: IntruderLimits,
    gamma: f64,
}

impl GuardLaw {
    /// Binds `defender` to `segment`. `gamma = None` uses the bound (63) itself; a given gain
    /// must be finite and at least that bound.
    pub fn new(
        segment: Segment,
        defender: DefenderParams,
        limits: IntruderLimits,
        gamma: Option<f64>,
    ) -> Result<Self, ParamError> {
        for (name, p) in [("segment start", segment.left), ("segment end", segment.right)] {
            finite(name, p.x)?;
            finite(name, p.y)?;
        }
        let length = segment.length();
        defender.check_length(length, &limits)?;
        let bound =
            equations::gain_lower_bound(length, defender.s(), defender.v_d(), limits.v_a(), limits.epsilon());
        let gamma = match gamma {
            None => bound,
            Some(g) if finite("gamma", g)? >= bound => g,
            Some(g) => return Err(ParamError::GainTooSmall { gamma: g, bound }),
        };
        Ok(Self { segment, l_hat: segment.unit(), defender, limits, gamma })
    }

    #[inline]
    pub fn segment(&self) -> &Segment {
        &self.segment
    }

    #[inline]
    pub fn defender(&self) -> &DefenderParams {
        &self.defender
    }

    #[inline]
    pub fn limits(&self) -> &IntruderLimits {
        &self.limits
    }

    /// The gain `γ` in use.
    #[inline]
    pub fn gamma(&self) -> f64 {
        self.gamma
    }

    /// `ℓ`, the stretch's length.
    pub fn length(&self) -> f64 {
        self.segment.length()
    }

    /// `h_L` (59) and `h_R` (60) for the defender at `x_d` and the intruder at `x_a`.
    #[inline]
    pub fn barriers(&self, x_d: &Vec2, x_a: &Vec2) -> Barriers {
        let seg = &self.segment;
        Barriers {
            h_l: equations::h_left(x_a, x_d, &seg.left, &self.l_hat, &self.defender, &self.limits),
            h_r: equations::h_right(x_a, x_d, &seg.right, &self.l_hat, &self.defender, &self.limits),
        }
    }

    /// [`GuardLaw::barriers`] given the intruder's smooth arrival times (4) at `x_L` and `x_R`,
    /// `(T_A,L, T_A,R)`, for a caller that computes each arrival time once for every stretch
    /// that ends there. Equal to the last bit to `barriers` with the same times.
    #[inline]
    pub fn barriers_from_arrivals(&self, x_d: &Vec2, (t_l, t_r): (f64, f64)) -> Barriers {
        let seg = &self.segment;
        Barriers {
            h_l: equations::h_left_from_arrival(t_l, x_d, &seg.left, &self.l_hat, &self.defender),
            h_r: equations::h_right_from_arrival(t_r, x_d, &seg.right, &self.l_hat, &self.defender),
        }
    }

    /// The law (67) without saturation: inside `C` it already lies in `[-v_D, v_D]`.
    #[inline]
    pub fn control_unclamped(&self, barriers: &Barriers) -> f64 {
        equations::control_law(barriers.h_l, barriers.h_r, self.defender.v_d(), self.gamma)
    }

    /// The law (67), saturated at `[-v_D, v_D]` (paper-notes 6): what a robot executes.
    #[inline]
    pub fn control(&self, barriers: &Barriers) -> f64 {
        equations::clamp_control(self.control_unclamped(barriers), self.defender.v_d())
    }

    /// The detection distance `d_LR` (55) for any initial position on the stretch.
    pub fn detection_distance(&self) -> f64 {
        let d = &self.defender;
        equations::detection_distance(self.length(), d.s(), d.v_d(), self.limits.v_a(), self.limits.epsilon())
    }

    /// The detection distances (53), (54) from `x_L` and `x_R` for a defender starting at `x_d`.
    pub fn detection_distances_at(&self, x_d: &Vec2) -> (f64, f64) {
        let d = &self.defender;
        let along = self.segment.along(x_d);
        let (v_a, eps) = (self.limits.v_a(), self.limits.epsilon());
        (
            equations::detection_distance_from(along, d.s(), d.v_d(), v_a, eps),
            equations::detection_distance_from(self.length() - along, d.s(), d.v_d(), v_a, eps),
        )
    }

    /// The position on the stretch that maximises `min(h_L, h_R)` against an intruder at
    /// `x_a`. `h_L` falls and `h_R` rises at rate `1/v_D` as the defender moves right, so the
    /// best point equalises them (clamped to the stretch).
    pub fn best_position(&self, x_a: &Vec2) -> Vec2 {
        self.best_position_against(std::slice::from_ref(x_a))
    }

    /// The position that maximises the least barrier `min_j min(h_L, h_R)` against intruders
    /// at `intruders` (the midpoint when there are none). Every `h_L` falls and every `h_R`
    /// rises at the same rate `1/v_D` as the defender moves right, so the least of each is
    /// `A - p/v_D` and `B + p/v_D` with `A`, `B` the least values at the left end, and the best
    /// point equalises those two (clamped to the stretch).
    pub fn best_position_against(&self, intruders: &[Vec2]) -> Vec2 {
        if intruders.is_empty() {
            return self.neutral_position();
        }
        let at_left = intruders.iter().map(|x_a| self.barriers(&self.segment.left, x_a));
        let (a, b) = at_left.fold((f64::INFINITY, f64::INFINITY), |(a, b), h| (a.min(h.h_l), b.min(h.h_r)));
        let along = (a - b) * self.defender.v_d() / 2.0;
        self.segment.point_at(along.clamp(0.0, self.length()))
    }

    /// The point best against an intruder of unknown position: the midpoint, where both
    /// barriers have the same defender term.
    pub fn neutral_position(&self) -> Vec2 {
        self.segment.midpoint()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law(length: f64) -> GuardLaw {
        let limits = IntruderLimits::new(10.0, 0.001).unwrap();
        let defender = DefenderParams::new(8.5, 0.5, &limits).unwrap();
        let seg = Segment::new(Vec2::new(0.0, 0.0), Vec2::new(length, 0.0));
        GuardLaw::new(seg, defender, limits, None).unwrap()
    }

    #[test]
    fn barriers_from_shared_arrival_times_are_the_barriers_to_the_last_bit() {
        let law = law(6.0);
        for (x_d, x_a) in [(2.0, [1.0, 7.0]), (0.7, [-3.0, 0.2]), (5.9, [6.0, 1e-3]), (3.0, [3.0, 40.0])] {
            let (x_d, x_a) = (Vec2::new(x_d, 0.0), Vec2::new(x_a[0], x_a[1]));
            let (seg, limits) = (law.segment(), law.limits());
            let arrival = |x_p| equations::smooth_arrival_time(&x_a, x_p, limits.v_a(), limits.epsilon());
            let times = (arrival(&seg.left), arrival(&seg.right));
            let (direct, shared) = (law.barriers(&x_d, &x_a), law.barriers_from_arrivals(&x_d, times));
            assert_eq!(direct.h_l.to_bits(), shared.h_l.to_bits(), "{direct:?} {shared:?}");
            assert_eq!(direct.h_r.to_bits(), shared.h_r.to_bits(), "{direct:?} {shared:?}");
        }
    }

    #[test]
    fn best_position_equalises_the_barriers() {
        let law = law(6.0);
        let x_a = Vec2::new(1.0, 7.0);
        let b = law.barriers(&law.best_position(&x_a), &x_a);
        assert!((b.h_l - b.h_r).abs() < 1e-12, "{b:?}");
    }

    #[test]
    fn best_position_against_several_intruders_maximises_the_least_barrier() {
        let law = law(6.0);
        let intruders = [Vec2::new(1.0, 7.0), Vec2::new(5.5, 3.0), Vec2::new(-2.0, 9.0)];
        let least = |p: &Vec2| {
            intruders
                .iter()
                .map(|x| law.barriers(p, x))
                .map(|b| b.h_l.min(b.h_r))
                .fold(f64::INFINITY, f64::min)
        };
        let best = least(&law.best_position_against(&intruders));
        for k in 0..=600 {
            let p = law.segment().point_at(6.0 * f64::from(k) / 600.0);
            assert!(least(&p) <= best + 1e-12, "at {p:?}: {} > {best}", least(&p));
        }
        assert_eq!(law.best_position_against(&intruders[..1]), law.best_position(&intruders[0]));
        assert_eq!(law.best_position_against(&[]), law.neutral_position());
    }

    #[test]
    fn refuses_a_gain_below_the_bound() {
        let limits = IntruderLimits::new(10.0, 0.001).unwrap();
        let defender = DefenderParams::new(8.5, 0.5, &limits).unwrap();
        let seg = Segment::new(Vec2::new(0.0, 0.0), Vec2::new(6.0, 0.0));
        assert!(matches!(
            GuardLaw::new(seg, defender, limits, Some(1.0)),
            Err(ParamError::GainTooSmall { .. })
        ));
        assert!(matches!(
            GuardLaw::new(seg, defender, limits, Some(f64::INFINITY)),
            Err(ParamError::NonFinite { .. })
        ));
    }

    #[test]
    fn detection_distances_at_an_end_match_d_lr() {
        let law = law(6.0);
        let (_, from_right) = law.detection_distances_at(&law.segment().left);
        assert!((from_right - law.detection_distance()).abs() < 1e-12);
    }
}
