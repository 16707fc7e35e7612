//! What a defender knows of its own velocity, from nothing but its poses and its own commands
//! ((A9) of docs/robust-control.md section 13), and whether its robot follows them.
//!
//! A driver reports poses, not velocities, and differentiating poses is too coarse for the
//! lags (D2) (a 10 ms pose period leaves the end velocity uncertain by `a · 5 ms`). But an
//! actuator that follows the declared dynamics (D1) is predictable from its setpoints: the
//! agent runs the actuator on its own commands. Since a command may take effect up to `d`
//! after the pose it answers (the lease's latency budget; 0 in lockstep), in the order the
//! commands were sent, it runs two: one on
//! the largest setpoint possibly in effect at each instant, one on the smallest. A rate
//! limiter preserves order (a larger setpoint and a larger start never give a smaller
//! velocity), so the true velocity stays between the two, and so does the distance covered.
//!
//! Each new pose checks that (the **follow check**): the velocity achieved since the previous
//! pose must lie between the two predicted averages, widened by what the poses' own error
//! allows. A robot that accelerates less than it declared, or lags its commands, or is pushed,
//! fails it. The pose also bounds the velocity by itself (an `a`-rate-limited velocity ends
//! within `a · span / 2` of its average over the span), which keeps the interval narrow; a
//! failed check re-synchronises the interval on that measurement.

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

use super::bounds::actuate;

/// The smallest disagreement, in m/s, between an achieved and a predicted velocity that the
/// follow check counts: rounding in positions and times, far below any real lag.
pub const FOLLOW_SLACK: f64 = 1e-6;

/// What a defender knows of its velocity along its stretch: it lies in `[low, high]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VelocityBounds {
    pub low: f64,
    pub high: f64,
}

impl VelocityBounds {
    /// At rest, as every defender starts.
    pub const AT_REST: VelocityBounds = VelocityBounds { low: 0.0, high: 0.0 };

    /// A velocity known exactly.
    pub const fn exact(velocity: f64) -> Self {
        Self { low: velocity, high: velocity }
    }

    /// Whether `velocity` is inside.
    pub fn contains(&self, velocity: f64) -> bool {
        self.low <= velocity && velocity <= self.high
    }

    /// Widened by `by` on both sides and kept inside `[-limit, limit]`.
    fn widened(self, by: f64, limit: f64) -> Self {
        Self { low: (self.low - by).max(-limit), high: (self.high + by).min(limit) }
    }
}

/// The follow check of one interval between two poses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowCheck {
    /// The velocity the poses show, `(along_2 - along_1) / (t_2 - t_1)`, m/s.
    pub achieved: f64,
    /// The average velocities the declared dynamics allow over the interval (before the
    /// widening by the poses' error).
    pub expected: VelocityBounds,
    /// Whether the achieved velocity is within them, widened by the poses' error.
    pub followed: bool,
}

/// A defender's velocity, predicted from its setpoints and checked against its poses.
#[derive(Debug, Clone, PartialEq)]
pub struct VelocityEstimate {
    /// `a`; `INFINITY` for a robot that takes its setpoint at once.
    max_accel: f64,
    /// `v_D`: no velocity is ever outside `[-v_D, v_D]`.
    top_speed: f64,
    /// `d`: how long after the pose it answers a setpoint may take effect.
    delay: f64,
    /// The velocity at the last pose's time.
    bounds: VelocityBounds,
    /// The last pose, `(time, position along the stretch)`.
    last_pose: Option<(f64, f64)>,
    /// The setpoints sent, `(time of the pose it answers, setpoint)`, in that order; the
    /// first is the newest one already surely in effect (or the robot's initial stillness).
    setpoints: VecDeque<(f64, f64)>,
}

impl VelocityEstimate {
    /// A robot at rest, with acceleration `max_accel` (`None`: instant), top speed `top_speed`
    /// and commands that take effect at most `delay` after the pose they answer.
    pub fn new(max_accel: Option<f64>, top_speed: f64, delay: f64) -> Self {
        let mut setpoints = VecDeque::new();
        setpoints.push_back((f64::NEG_INFINITY, 0.0));
        Self {
            max_accel: max_accel.unwrap_or(f64::INFINITY),
            top_speed,
            delay: delay.max(0.0),
            bounds: VelocityBounds::AT_REST,
            last_pose: None,
            setpoints,
        }
    }

    /// This estimate with the robot and delay of `like` (a new lease's law), its positions
    /// measured from an origin `shift` metres further back along the line.
    pub fn retuned(self, like: &VelocityEstimate, shift: f64) -> Self {
        Self {
            max_accel: like.max_accel,
            top_speed: like.top_speed,
            delay: like.delay,
            last_pose: self.last_pose.map(|(t, along)| (t, along + shift)),
            ..self
        }
    }

    /// The velocity at the last pose's time.
    pub fn bounds(&self) -> VelocityBounds {
        self.bounds
    }

    /// The velocity when a command answering the last pose takes effect, up to `d` later: the
    /// bounds widened by `a d`.
    #[inline]
    pub fn bounds_at_effect(&self) -> VelocityBounds {
        if self.delay == 0.0 {
            return self.bounds;
        }
        self.bounds.widened(self.max_accel * self.delay, self.top_speed)
    }

    /// A setpoint sent in answer to the pose taken at `at` (run clock, s).
    #[inline]
    pub fn command(&mut self, at: f64, setpoint: f64) {
        match self.setpoints.back_mut() {
            // A newer answer to the same pose replaces the older one when it cannot matter:
            // with no delay only the newest is ever in effect.
            Some(last) if last.0 == at && self.delay == 0.0 => last.1 = setpoint,
            _ => self.setpoints.push_back((at, setpoint)),
        }
    }

    /// The pose taken at `at` (run clock, s), `along` the stretch (m), each pose within
    /// `pose_error` (m) of the truth. Returns the follow check of the interval since the last
    /// pose (`None` for the first pose, or one not newer than the last).
    ///
    /// A pose older than the last is a new run of its source (a driver or a simulated world
    /// restarted, its clock from zero again): the estimate starts again from it, at rest, as a
    /// driver starts its robot, without the setpoints of the old run. A robot that was in fact
    /// moving fails the next check.
    #[inline]
    pub fn pose(&mut self, at: f64, along: f64, pose_error: f64) -> Option<FollowCheck> {
        let (t1, x1) = match self.last_pose {
            Some((t1, _)) if at < t1 => {
                *self = Self::new(Some(self.max_accel).filter(|a| a.is_finite()), self.top_speed, self.delay);
                self.last_pose = Some((at, along));
                return None;
            }
            None => {
                self.last_pose = Some((at, along));
                return None;
            }
            Some(last) => last,
        };
        let span = at - t1;
        if span.is_nan() || span <= 0.0 {
            return None;
        }
        self.last_pose = Some((at, along));
        let (moved, end) = self.propagate(t1, at);
        let expected = VelocityBounds { low: moved.low / span, high: moved.high / span };
        let achieved = (along - x1) / span;
        let slack = 2.0 * pose_error / span + FOLLOW_SLACK;
        let followed = expected.low - slack <= achieved && achieved <= expected.high + slack;
        self.bounds = if self.max_accel.is_finite() {
            let measured =
                VelocityBounds::exact(achieved).widened(0.5 * self.max_accel * span + slack, self.top_speed);
            if followed {
                intersect(end, measured).unwrap_or(measured)
            } else {
                measured
            }
        } else {
            // An instant robot's velocity is its setpoint: nothing to re-synchronise.
            end
        };
        self.prune(at);
        Some(FollowCheck { achieved, expected, followed })
    }

    /// Runs the two actuators from `t1` to `t2`: the distances they cover and where their
    /// velocities end.
    ///
    /// The pieces end where a setpoint may take effect: at the time `c` of the pose it answers
    /// and at `c + d`. Both are in order along the setpoints, so the next cut is the smaller of
    /// two heads (no list is built: this runs for every defender at every pose).
    fn propagate(&self, t1: f64, t2: f64) -> (VelocityBounds, VelocityBounds) {
        if let Some(&(c, u)) = self.setpoints.back().filter(|_| self.delay == 0.0) {
            if c <= t1 {
                // Without delay the newest setpoint, answering a pose no later than `t1`, is
                // the only one in effect: one piece (what the loop below computes then).
                let (dl, vl) = actuate(self.bounds.low, u, self.max_accel, t2 - t1);
                let (dh, vh) = actuate(self.bounds.high, u, self.max_accel, t2 - t1);
                return (VelocityBounds { low: dl, high: dh }, VelocityBounds { low: vl, high: vh });
            }
        }
        let cut = |k: usize, shift: f64| self.setpoints.get(k).map(|&(c, _)| c + shift);
        let (mut answered, mut delayed) = (0, 0);
        let (mut t, mut velocity, mut moved) = (t1, self.bounds, VelocityBounds::AT_REST);
        loop {
            while cut(answered, 0.0).is_some_and(|c| c <= t) {
                answered += 1;
            }
            while cut(delayed, self.delay).is_some_and(|c| c <= t) {
                delayed += 1;
            }
            let next =
                [cut(answered, 0.0), cut(delayed, self.delay)].into_iter().flatten().fold(t2, f64::min);
            let (smallest, largest) = self.possible_setpoints(t);
            let (dl, vl) = actuate(velocity.low, smallest, self.max_accel, next - t);
            let (dh, vh) = actuate(velocity.high, largest, self.max_accel, next - t);
            moved = VelocityBounds { low: moved.low + dl, high: moved.high + dh };
            velocity = VelocityBounds { low: vl, high: vh };
            if next >= t2 {
                return (moved, velocity);
            }
            t = next;
        }
    }

    /// The smallest and largest setpoint possibly in effect from `t` on (until the next cut):
    /// the newest one answering a pose at least `d` before `t`, and every newer one up to `t`.
    fn possible_setpoints(&self, t: f64) -> (f64, f64) {
        let surely = self.setpoints.iter().rposition(|&(c, _)| c <= t - self.delay).unwrap_or(0);
        self.setpoints
            .iter()
            .skip(surely)
            .take_while(|&&(c, _)| c <= t)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &(_, u)| (lo.min(u), hi.max(u)))
    }

    /// Drops the setpoints that can no longer be in effect after `at`.
    fn prune(&mut self, at: f64) {
        // The setpoints are in order: keep the newest one surely in effect and the later ones.
        while self.setpoints.get(1).is_some_and(|&(c, _)| c <= at - self.delay) {
            self.setpoints.pop_front();
        }
    }
}

fn intersect(a: VelocityBounds, b: VelocityBounds) -> Option<VelocityBounds> {
    let (low, high) = (a.low.max(b.low), a.high.min(b.high));
    (low <= high).then_some(VelocityBounds { low, high })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A robot of acceleration `a` that executes each setpoint `delays[k]` after the pose it
    /// answers, in the order they were sent (a late one holds back the ones after it), sampled
    /// every `dt`: its true velocities and positions at each pose.
    fn run_robot(a: f64, dt: f64, setpoints: &[f64], delays: &[f64]) -> Vec<(f64, f64, f64)> {
        let fine = dt / 50.0;
        let mut effect = Vec::with_capacity(setpoints.len());
        for (k, delay) in delays.iter().enumerate() {
            let own = k as f64 * dt + delay;
            effect.push(effect.last().map_or(own, |&before: &f64| before.max(own)));
        }
        let (mut v, mut x) = (0.0, 0.0);
        let mut poses = vec![(0.0, x, v)];
        for k in 0..setpoints.len() {
            for step in 0..50 {
                let t = k as f64 * dt + f64::from(step) * fine;
                // The setpoint in effect: the newest whose effect time has come.
                let u = effect.iter().rposition(|&e| e <= t + 1e-12).map_or(0.0, |j| setpoints[j]);
                let (dx, v1) = actuate(v, u, a, fine);
                x += dx;
                v = v1;
            }
            poses.push(((k + 1) as f64 * dt, x, v));
        }
        poses
    }

    #[test]
    fn without_delay_the_estimate_is_the_robot() {
        let (a, dt) = (15.0, 0.001);
        let setpoints: Vec<f64> = (0..400).map(|k| if (k / 60) % 2 == 0 { 5.0 } else { -5.0 }).collect();
        let mut est = VelocityEstimate::new(Some(a), 5.5, 0.0);
        est.pose(0.0, 0.0, 0.0);
        let (mut v, mut x) = (0.0, 0.0);
        for (k, &u) in setpoints.iter().enumerate() {
            est.command(k as f64 * dt, u);
            let (dx, v1) = actuate(v, u, a, dt);
            x += dx;
            v = v1;
            let check = est.pose((k + 1) as f64 * dt, x, 0.0).expect("a second pose");
            assert!(check.followed, "step {k}: {check:?}");
            assert!((est.bounds().low - v).abs() < 1e-9 && (est.bounds().high - v).abs() < 1e-9);
        }
    }

    /// A world restarted (its clock from zero again, its robot at rest where it starts): the
    /// estimate starts again, and the next check passes for a robot at rest and fails for one
    /// that moves.
    #[test]
    fn a_pose_older_than_the_last_starts_the_estimate_again() {
        let (a, dt) = (40.0, 0.001);
        let mut est = VelocityEstimate::new(Some(a), 5.5, 0.0);
        est.pose(0.0, 0.0, 0.0);
        for k in 0..100 {
            est.command(k as f64 * dt, 5.0);
            est.pose((k + 1) as f64 * dt, 0.0, 0.0);
        }
        assert!(est.bounds().high > 0.0, "it was told to move: {:?}", est.bounds());
        assert_eq!(est.pose(0.0, 1.0, 0.0), None, "a new run: no check across it");
        assert_eq!(est.bounds(), VelocityBounds::AT_REST);
        est.command(0.0, 0.0);
        assert!(est.pose(dt, 1.0, 0.0).is_some_and(|c| c.followed), "at rest, as it started");
        let mut moving = est.clone();
        moving.command(dt, 0.0);
        assert!(moving.pose(2.0 * dt, 1.01, 0.0).is_some_and(|c| !c.followed), "10 m/s is not rest");
    }

    #[test]
    fn with_delays_up_to_d_the_bounds_hold_the_true_velocity() {
        let (a, dt, d) = (40.0, 0.01, 0.012);
        let setpoints: Vec<f64> = (0..120).map(|k| 4.0 * ((k as f64) * 0.37).sin()).collect();
        for seed in 0..5u64 {
            let delays: Vec<f64> =
                (0..setpoints.len()).map(|k| d * (((k as u64 * 7 + seed * 13) % 11) as f64 / 10.0)).collect();
            let poses = run_robot(a, dt, &setpoints, &delays);
            let mut est = VelocityEstimate::new(Some(a), 5.5, d);
            est.pose(poses[0].0, poses[0].1, 0.0);
            for (k, &u) in setpoints.iter().enumerate() {
                est.command(poses[k].0, u);
                let (t, x, v) = poses[k + 1];
                let check = est.pose(t, x, 0.0).expect("a second pose");
                assert!(check.followed, "seed {seed} step {k}: {check:?}");
                let b = est.bounds();
                assert!(b.low - 1e-9 <= v && v <= b.high + 1e-9, "seed {seed} step {k}: {v} outside {b:?}");
            }
        }
    }

    #[test]
    fn a_robot_slower_than_declared_fails_the_check_and_is_resynchronised() {
        let (declared, actual, dt) = (40.0, 15.0, 0.001);
        let mut est = VelocityEstimate::new(Some(declared), 8.5, 0.0);
        est.pose(0.0, 0.0, 0.0);
        let (mut v, mut x) = (0.0, 0.0);
        let mut failed = None;
        for k in 0..100 {
            est.command(k as f64 * dt, 8.0);
            let (dx, v1) = actuate(v, 8.0, actual, dt);
            x += dx;
            v = v1;
            let check = est.pose((k + 1) as f64 * dt, x, 0.0).expect("a second pose");
            if !check.followed {
                failed.get_or_insert(k);
                assert!(est.bounds().contains(v), "re-synchronised on the pose: {v} in {:?}", est.bounds());
            }
        }
        assert_eq!(failed, Some(0), "the first millisecond already shows 15 m/s^2 is not 40");
    }

    #[test]
    fn an_instant_robot_is_checked_against_its_setpoints() {
        let mut est = VelocityEstimate::new(None, 8.5, 0.0);
        est.pose(0.0, 0.0, 0.0);
        est.command(0.0, 2.0);
        assert!(est.pose(0.01, 0.02, 0.0).expect("checked").followed);
        est.command(0.01, -2.0);
        let check = est.pose(0.02, 0.02, 0.0).expect("checked");
        assert!(!check.followed, "it stood still instead of reversing: {check:?}");
        // The poses' own error widens the check: 1 cm over 10 ms is 2 m/s either way.
        est.command(0.02, -2.0);
        assert!(est.pose(0.03, 0.0, 0.005).expect("checked").followed);
    }
}
