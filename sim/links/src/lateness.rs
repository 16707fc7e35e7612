//! Honest lateness: whether what a defender executes is within what its law's guarantee
//! tolerates of a sampled, delayed loop.
//!
//! The theorem of docs/robust-control.md (section 5) holds while every command acts on an
//! intruder sample at most `τ` old at the instant it takes effect (A3), computed from an own
//! position at most `e` from the true one at that instant (A4), and no command acts longer
//! than `Δt` (A2). The two errors enter the proof only through the tightening
//! `ρ = τ + e/v_D` (R1), so what a command needs is its **age**: its sample's age at effect
//! plus its own-position error over `v_D`, at most the lease's [`Tolerance`] `age` (the robust
//! law's `τ`, its budget having `e = 0`; for the paper's law 0) with a hold of at most its
//! `hold` (`Δt`, or `1/γ`). A pose published with a sample and used when the command takes
//! effect later is stale by however far the defender moved in between: no agent here
//! dead-reckons, so that distance counts. So, step by step:
//! - a defender is **late** from the first step over which the command it executes is outside
//!   its tolerance, or marked degraded by its agent (whose own measure found its data too old:
//!   the command is not the law), or over which it executes no command at all: its stretch has
//!   no guarantee from that instant, and a miss on it is expected;
//! - it is **within** again once the command is within the tolerance *and* its state is back
//!   inside its safe set `C_i` (both barriers non-negative): the guarantee is forward
//!   invariance of `C_i`, so it resumes only from a state inside it.
//!
//! [`Watch`] keeps one defender's state and the episodes it was late (the judge's
//! [`LateEpisode`], which the report lists); the offline control
//! loop and the sim bridge feed it the same numbers, so their reports agree.

use barrier::{Segment, Tolerance};
use judge::LateEpisode;

/// The command a defender executes: the run time of the sample behind it, since when it
/// acts, how far (m) the defender was, when it took effect, from the position the command was
/// computed from (`INFINITY` when the executor cannot tell), and whether its agent marked it
/// degraded (its data too old by its own measure: not the law, so never within).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InEffect {
    pub sample_time: f64,
    pub since: f64,
    pub pose_error: f64,
    pub degraded: bool,
}

impl InEffect {
    /// The command's age at effect for a defender of top speed `v_d`: its sample's age plus
    /// its own-position error over `v_d` (A3)-(A4), s.
    pub fn age(&self, v_d: f64) -> f64 {
        self.since - self.sample_time + self.pose_error / v_d
    }
}

/// A change of a defender's lateness.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Transition {
    /// Late from `since` (run time).
    Late { since: f64 },
    /// Within its tolerance again from `since`.
    Within { since: f64 },
}

/// The stretch a defender holds: its side and the segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Held {
    pub side: usize,
    pub stretch: Segment,
}

/// One defender's lateness.
#[derive(Debug, Clone, PartialEq)]
pub struct Watch {
    defender: String,
    /// The defender's top speed `v_D`, m/s: what an own-position error costs in age.
    top_speed: f64,
    tolerance: Tolerance,
    held: Held,
    /// The episode in progress, if late.
    current: Option<LateEpisode>,
    /// Since when the current state (late or within) has held.
    since: f64,
    /// The command observed last, as `(age at effect, held)` at the end of its step.
    last: Option<(f64, f64)>,
    episodes: Vec<LateEpisode>,
}

impl Watch {
    /// A defender of top speed `top_speed` holding `held`, within its `tolerance`.
    pub fn new(defender: impl Into<String>, top_speed: f64, tolerance: Tolerance, held: Held) -> Self {
        Self {
            defender: defender.into(),
            top_speed,
            tolerance,
            held,
            current: None,
            since: 0.0,
            last: None,
            episodes: Vec::new(),
        }
    }

    /// Its lease changed: it holds `held` at top speed `top_speed` and is held to `tolerance`
    /// from now on.
    pub fn set_lease(&mut self, top_speed: f64, tolerance: Tolerance, held: Held) {
        self.top_speed = top_speed;
        self.tolerance = tolerance;
        self.held = held;
    }

    pub fn tolerance(&self) -> Tolerance {
        self.tolerance
    }

    /// Observes the step `[t, t + dt]`: `command` is what the defender executes over it
    /// (`None`: nothing), `in_safe_set` whether its state at `t` is inside `C_i`. Returns a
    /// change of state.
    pub fn observe(
        &mut self,
        t: f64,
        dt: f64,
        command: Option<InEffect>,
        in_safe_set: bool,
    ) -> Option<Transition> {
        self.last = command.map(|c| (c.age(self.top_speed), t + dt - c.since));
        let degraded = command.is_some_and(|c| c.degraded);
        let within = !degraded && self.last.is_some_and(|(age, held)| self.tolerance.admits(age, held));
        match &mut self.current {
            Some(episode) => {
                if !(within && in_safe_set) {
                    if let Some((age, held)) = self.last {
                        episode.worst_age = Some(episode.worst_age.map_or(age, |w| w.max(age)));
                        episode.worst_held = Some(episode.worst_held.map_or(held, |w| w.max(held)));
                    }
                    episode.uncommanded |= self.last.is_none();
                    episode.degraded |= degraded;
                    return None;
                }
                let mut ended = self.current.take()?;
                ended.to = Some(t);
                self.episodes.push(ended);
                self.since = t;
                Some(Transition::Within { since: t })
            }
            None if !within => {
                self.current = Some(LateEpisode {
                    defender: self.defender.clone(),
                    side: self.held.side,
                    stretch: [self.held.stretch.left.into(), self.held.stretch.right.into()],
                    from: t,
                    to: None,
                    worst_age: self.last.map(|(age, _)| age),
                    worst_held: self.last.map(|(_, held)| held),
                    uncommanded: self.last.is_none(),
                    degraded,
                    tolerance: self.tolerance,
                });
                self.since = t;
                Some(Transition::Late { since: t })
            }
            None => None,
        }
    }

    /// The defender stopped guarding at `t`: an episode in progress ends there (its stretch
    /// is the coordinator's to alarm from now on).
    pub fn stop(&mut self, t: f64) {
        if let Some(mut episode) = self.current.take() {
            episode.to = Some(t);
            self.episodes.push(episode);
        }
        self.since = t;
    }

    pub fn is_late(&self) -> bool {
        self.current.is_some()
    }

    /// Since when the current state has held, s.
    pub fn since(&self) -> f64 {
        self.since
    }

    /// The command observed last: its age when it took effect ([`InEffect::age`]), and how
    /// long it had acted by the end of the step, s (`None`: no command).
    pub fn last(&self) -> Option<(f64, f64)> {
        self.last
    }

    /// Every episode, the one in progress last (open).
    pub fn episodes(&self) -> Vec<LateEpisode> {
        self.episodes.iter().chain(&self.current).cloned().collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use barrier::Vec2;

    /// The paper's law of robot 1: no latency, a hold of up to 5.78 ms.
    const PAPER: Tolerance = Tolerance { age: 0.0, hold: 0.005_78 };
    const DT: f64 = 1e-3;

    fn bottom() -> Held {
        Held { side: 0, stretch: Segment::new(Vec2::new(0.0, 0.0), Vec2::new(4.0, 0.0)) }
    }

    /// Robot 1's top speed, m/s.
    const V_D: f64 = 8.5;

    fn acting(sample_time: f64, since: f64) -> Option<InEffect> {
        Some(InEffect { sample_time, since, pose_error: 0.0, degraded: false })
    }

    #[test]
    fn a_command_on_a_sample_of_its_own_instant_is_within_while_its_hold_is() {
        let mut w = Watch::new("d1", V_D, PAPER, bottom());
        for k in 0..5 {
            let t = k as f64 * DT;
            assert_eq!(w.observe(t, DT, acting(0.0, 0.0), true), None, "held for {} ms", (k + 1));
        }
        assert_eq!(
            w.observe(0.005, DT, acting(0.0, 0.0), true),
            Some(Transition::Late { since: 0.005 }),
            "6 ms > 5.78"
        );
        assert!(w.is_late());
    }

    #[test]
    fn any_latency_is_outside_the_papers_law() {
        let mut w = Watch::new("d1", V_D, PAPER, bottom());
        assert_eq!(
            w.observe(0.010, DT, acting(0.0099, 0.010), true),
            Some(Transition::Late { since: 0.010 })
        );
        let robust = Tolerance { age: 0.004, hold: 0.001 };
        let mut r = Watch::new("d1", V_D, robust, bottom());
        assert_eq!(r.observe(0.010, DT, acting(0.006, 0.010), true), None, "4 ms old at effect: within");
        assert_eq!(
            r.observe(0.011, DT, acting(0.006, 0.010), true),
            Some(Transition::Late { since: 0.011 }),
            "held 2 ms"
        );
        assert_eq!(r.episodes()[0].worst_held, Some(0.002));
    }

    #[test]
    fn a_stale_own_position_counts_as_age() {
        let robust = Tolerance { age: 0.004, hold: 0.002 };
        let mut w = Watch::new("d1", V_D, robust, bottom());
        // A fresh sample, but the pose behind it 3 cm off: 3.5 ms of age at 8.5 m/s.
        let off =
            |e: f64| Some(InEffect { sample_time: 0.010, since: 0.010, pose_error: e, degraded: false });
        assert_eq!(w.observe(0.010, DT, off(0.03), true), None, "3.5 ms <= 4 ms");
        let (age, _) = w.last().expect("a command");
        assert!((age - 0.03 / V_D).abs() < 1e-12);
        // The same sample 1 ms older: 4.5 ms.
        let older = Some(InEffect { sample_time: 0.009, since: 0.010, pose_error: 0.03, degraded: false });
        assert_eq!(w.observe(0.010, DT, older, true), Some(Transition::Late { since: 0.010 }));
        let mut unknown = Watch::new("d2", V_D, robust, bottom());
        let unknown_pose =
            Some(InEffect { sample_time: 0.010, since: 0.010, pose_error: f64::INFINITY, degraded: false });
        assert!(unknown.observe(0.010, DT, unknown_pose, true).is_some(), "an unknown pose has no guarantee");
    }

    #[test]
    fn a_degraded_command_is_late_however_fresh() {
        let mut w = Watch::new("d1", V_D, PAPER, bottom());
        let degraded = Some(InEffect { sample_time: 0.0, since: 0.0, pose_error: 0.0, degraded: true });
        assert_eq!(w.observe(0.0, DT, degraded, true), Some(Transition::Late { since: 0.0 }));
        assert_eq!(
            w.observe(0.001, DT, acting(0.001, 0.001), true),
            Some(Transition::Within { since: 0.001 })
        );
        assert!(w.episodes()[0].degraded);
    }

    #[test]
    fn no_command_at_all_is_late() {
        let mut w = Watch::new("d1", V_D, PAPER, bottom());
        assert_eq!(w.observe(0.0, DT, None, true), Some(Transition::Late { since: 0.0 }));
        assert_eq!(
            w.observe(0.001, DT, acting(0.001, 0.001), true),
            Some(Transition::Within { since: 0.001 })
        );
        let e = &w.episodes()[0];
        assert_eq!(
            (e.from, e.to, e.worst_age, e.worst_held, e.uncommanded),
            (0.0, Some(0.001), None, None, true)
        );
        let mut later = Watch::new("d2", V_D, PAPER, bottom());
        later.observe(0.0, DT, None, true);
        later.observe(0.001, DT, acting(0.0, 0.001), true);
        let e = &later.episodes()[0];
        assert_eq!(
            (e.worst_age, e.uncommanded),
            (Some(0.001), true),
            "the worst of the steps with a command"
        );
    }

    #[test]
    fn within_again_only_inside_the_safe_set() {
        let mut w = Watch::new("d1", V_D, PAPER, bottom());
        w.observe(1.0, DT, acting(0.97, 1.0), true);
        assert_eq!(
            w.observe(1.1, DT, acting(1.1, 1.1), false),
            None,
            "a fresh command, but outside C_i: still late"
        );
        assert!(w.is_late());
        assert_eq!(w.observe(1.2, DT, acting(1.2, 1.2), true), Some(Transition::Within { since: 1.2 }));
        assert_eq!(w.since(), 1.2);
        let e = &w.episodes()[0];
        assert_eq!((e.from, e.to), (1.0, Some(1.2)));
        assert!((e.worst_age.expect("commands throughout") - 0.03).abs() < 1e-12);
        assert!(e.covers(1.1, 0, Vec2::new(3.0, 0.0)), "a crossing of its stretch during the episode");
        assert!(!e.covers(1.2, 0, Vec2::new(3.0, 0.0)), "not after it");
        assert!(
            !e.covers(1.1, 1, Vec2::new(3.0, 0.0)) && !e.covers(1.1, 0, Vec2::new(5.0, 0.0)),
            "nor elsewhere"
        );
    }

    #[test]
    fn stopping_ends_an_episode() {
        let mut w = Watch::new("d1", V_D, PAPER, bottom());
        w.observe(0.0, DT, None, true);
        w.stop(0.5);
        assert!(!w.is_late());
        assert_eq!(w.episodes()[0].to, Some(0.5));
        let mut within = Watch::new("d2", V_D, PAPER, bottom());
        within.stop(0.5);
        assert!(within.episodes().is_empty());
    }
}
