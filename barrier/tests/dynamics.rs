//! The acceleration-limited guarantee of docs/robust-control.md sections 13-17, checked in the
//! loop it is about: a robot whose velocity follows its setpoints at rate `a` (D1), commanded
//! every `Δt` from intruder samples up to `τ` old.
//!
//! - One held command, from ANY true state inside the set (D3) `>= 0`, against an intruder
//!   that runs straight at full speed anywhere, keeps the true barriers (D3) non-negative over
//!   the whole hold: the induction step of the theorem of section 14, case by case.
//! - In closed loop against an adversary that knows the true state, no crossing of the
//!   stretch is missed.
//! - Each part is needed: the paper's law on the same robot, or the law built for twice the
//!   robot's acceleration, lets the adversary through.

use barrier::dynamics::bounds::{accel_capacity, actuate, cruise_speed_for};
use barrier::{
    AccelGuardLaw, Budget, DefenderParams, GuardLaw, IntruderLimits, Segment, Vec2, VelocityBounds,
};
use proptest::prelude::*;

const V_A: f64 = 10.0;
const EPS: f64 = 0.001;

/// Robots of Table I with an acceleration: (v_D, s, a).
const ROBOTS: [(f64, f64, f64); 4] =
    [(8.5, 0.5, 40.0), (5.5, 1.5, 15.0), (5.5, 1.0, 40.0), (7.0, 0.5, 100.0)];

fn limits() -> IntruderLimits {
    IntruderLimits::new(V_A, EPS).expect("the paper's limits")
}

/// Robot `robot` on `[0, ℓ] x {0}` with `ℓ` a `share` of the way from `2s` to its capacity
/// under `budget`, at the cruise speed (D11) for that length.
fn law_for(robot: usize, share: f64, budget: Option<Budget>) -> Option<AccelGuardLaw> {
    let (v_d, s, a) = ROBOTS[robot];
    let fixed = budget.map_or(0.0, |b| b.tightening(v_d) + 2.0 * b.period());
    let capacity = accel_capacity(v_d, s, a, V_A, EPS, fixed, 0.0).length?;
    let length = 2.0 * s + share * (capacity - 2.0 * s);
    let segment = Segment::new(Vec2::new(0.0, 0.0), Vec2::new(length, 0.0));
    let defender = DefenderParams::new(v_d, s, &limits()).ok()?;
    let cruise = cruise_speed_for(length, s, v_d, a, 0.0);
    AccelGuardLaw::new(segment, defender, limits(), a, cruise, budget, None).ok()
}

fn true_barriers(law: &AccelGuardLaw, p: f64, v: f64, x_a: &Vec2) -> barrier::Barriers {
    law.barriers(&Vec2::new(p, 0.0), VelocityBounds::exact(v), x_a)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4000))]

    /// The induction step of section 14: from a true state with both barriers (D3) >= 0, the
    /// setpoint computed from a sample up to `v_A τ` off and a velocity interval holding the
    /// true velocity, held for up to `Δt` by the actuator (D1) while the intruder runs
    /// straight at full speed, never lets a true barrier go negative.
    #[test]
    fn one_held_setpoint_keeps_the_true_barriers_non_negative(
        robot in 0usize..4,
        share in 0.02f64..0.98,
        latency in 0.0f64..0.003,
        period in 0.0002f64..0.002,
        where_p in 0.0f64..1.0,
        v_share in -1.0f64..=1.0,
        ax in -12.0f64..18.0,
        ay in -0.3f64..10.0,
        error in 0.0f64..=1.0,
        error_dir in 0.0f64..std::f64::consts::TAU,
        widen_low in 0.0f64..0.3,
        widen_high in 0.0f64..0.3,
        goal in 0usize..4,
        heading in 0.0f64..std::f64::consts::TAU,
        held in 0.0f64..=1.0,
    ) {
        let budget = Budget::new(latency, period).expect("a budget");
        let law = law_for(robot, share, Some(budget));
        prop_assume!(law.is_some());
        let law = law.expect("checked");
        let (v_c, length) = (law.cruise_speed(), law.cruise_law().length());
        let v = v_share * v_c;
        let x_a = Vec2::new(ax, ay);
        // Every position with both true barriers >= 0 (an interval, non-empty by (D5)).
        let at_left = true_barriers(&law, 0.0, v, &x_a);
        let (lo, hi) = (-at_left.h_r * v_c, at_left.h_l * v_c);
        prop_assert!(lo <= hi + 1e-9, "(D5): the safe positions exist: {lo} {hi}");
        let p = lo + where_p * (hi - lo);
        let h0 = true_barriers(&law, p, v, &x_a);
        prop_assert!(h0.min() >= -1e-9, "{h0:?}");
        let sample = x_a + Vec2::new(error_dir.cos(), error_dir.sin()) * (error * V_A * latency);
        let velocity = VelocityBounds {
            low: (v - widen_low * v_c).max(-v_c),
            high: (v + widen_high * v_c).min(v_c),
        };
        let u = law.command(&Vec2::new(p, 0.0), velocity, &sample);
        prop_assert!(u.abs() <= v_c, "the setpoint is within the cruise speed: {u}");
        let direction = match goal {
            0 => (Vec2::new(0.0, 0.0) - x_a).try_normalize(1e-12),
            1 => (Vec2::new(length, 0.0) - x_a).try_normalize(1e-12),
            _ => Some(Vec2::new(heading.cos(), heading.sin())),
        }
        .unwrap_or(Vec2::new(1.0, 0.0));
        let hold = held * period;
        const SUBSTEPS: u32 = 64;
        for k in 1..=SUBSTEPS {
            let t = hold * f64::from(k) / f64::from(SUBSTEPS);
            let (dx, vt) = actuate(v, u, law.max_accel(), t);
            let h = true_barriers(&law, p + dx, vt, &(x_a + direction * (V_A * t)));
            prop_assert!(h.min() >= -1e-9, "after {t} s of {hold}: {h:?} (u {u}, v {v} -> {vt})");
        }
    }
}

/// The intruder of a closed-loop run: it knows the true state. It comes down to just outside
/// the line, runs along it at full speed, turning at random (a feint makes the defender
/// reverse), and dives across the moment its projection is on the stretch and outside the
/// guard; below the line it comes back up, and crosses again.
struct Adversary {
    state: u64,
    position: Vec2,
    velocity: Vec2,
    heading: f64,
    next_turn: f64,
    /// When it dives across whatever the guard, so that even a defender it never catches
    /// out is tested.
    next_dive: f64,
}

/// How far outside the line the adversary runs, m.
const RUN_HEIGHT: f64 = 0.05;

impl Adversary {
    fn new(seed: u64, start: Vec2) -> Self {
        Self {
            state: seed,
            position: start,
            velocity: Vec2::zeros(),
            heading: 1.0,
            next_turn: 0.0,
            next_dive: 1.0,
        }
    }

    fn unit(&mut self) -> f64 {
        self.state =
            self.state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        (self.state >> 11) as f64 / (1u64 << 53) as f64
    }

    /// One substep's choice, from the true state: the defender at `p` moving at `v` (its
    /// cruise speed `v_c`), guard `s`, on `[0, length]`.
    fn act(&mut self, t: f64, (p, v, v_c): (f64, f64, f64), s: f64, length: f64) {
        let (x, y) = (self.position.x, self.position.y);
        let diving = self.velocity.y < 0.0 && y > -0.3;
        let exposed = x > 0.0 && x < length && ((x - p).abs() > s || t >= self.next_dive);
        if diving {
            // Committed: on through the line.
        } else if y > 0.0 && y < 2.0 * RUN_HEIGHT && exposed {
            self.velocity = Vec2::new(0.0, -V_A);
            self.next_dive = t + 0.5 + self.unit();
        } else if y <= -0.3 {
            self.velocity = Vec2::new(0.0, V_A);
        } else if y <= 0.0 {
            // Keep diving (or rising) through.
        } else if y > 2.0 * RUN_HEIGHT {
            let goal = Vec2::new(p.clamp(0.0, length), RUN_HEIGHT);
            self.velocity = (goal - self.position).try_normalize(1e-12).unwrap_or(Vec2::new(1.0, 0.0)) * V_A;
        } else {
            // A feint: turn once the defender is committed at speed to following.
            let turn = t >= self.next_turn
                || self.heading * v >= 0.95 * v_c
                || (self.heading < 0.0 && x < 0.05 * length)
                || (self.heading > 0.0 && x > 0.95 * length);
            if turn {
                self.heading = -self.heading;
                self.next_turn = t + 0.03 + 0.4 * self.unit();
            }
            self.velocity = Vec2::new(self.heading * V_A, 0.0);
        }
    }
}

/// What a closed-loop run measured, with the true state.
#[derive(Debug, Default, PartialEq)]
struct Outcome {
    crossings: usize,
    missed: usize,
    min_h: f64,
}

/// `seconds` of the loop: every `period` the command `command(p, v, sample)` (from a sample
/// `latency` old) is held by an actuator of acceleration `robot_accel`; the true barriers of
/// `law` are measured, and every crossing of `[0, ℓ] x {0}` is judged against the guard.
fn closed_loop(
    law: &AccelGuardLaw,
    robot_accel: f64,
    command: &dyn Fn(f64, f64, &Vec2) -> f64,
    (latency, period): (f64, f64),
    seconds: f64,
    seed: u64,
) -> Outcome {
    let (s, length) = (law.cruise_law().defender().s(), law.cruise_law().length());
    let substeps = 20usize;
    let dt = period / substeps as f64;
    let lag = (latency / dt).round() as usize;
    let mut adversary = Adversary::new(seed, Vec2::new(length / 2.0, 12.0));
    let (mut p, mut v, mut u) = (length / 2.0, 0.0, 0.0);
    let mut history = vec![adversary.position; lag + 1];
    let mut outcome = Outcome { min_h: f64::INFINITY, ..Outcome::default() };
    for step in 0..(seconds / dt) as usize {
        let h = true_barriers(law, p, v, &adversary.position);
        outcome.min_h = outcome.min_h.min(h.min());
        if step % substeps == 0 {
            u = command(p, v, &history[0]);
        }
        adversary.act(step as f64 * dt, (p, v, law.cruise_speed()), s, length);
        let before = adversary.position;
        adversary.position += adversary.velocity * dt;
        let (dx, v1) = actuate(v, u, robot_accel, dt);
        p += dx;
        v = v1;
        if before.y.signum() != adversary.position.y.signum() && before.y != 0.0 {
            let f = before.y / (before.y - adversary.position.y);
            let x = before.x + f * (adversary.position.x - before.x);
            if (0.0..=length).contains(&x) {
                outcome.crossings += 1;
                outcome.missed += usize::from((x - p).abs() > s + 1e-9);
            }
        }
        history.remove(0);
        history.push(adversary.position);
    }
    outcome
}

#[test]
fn in_closed_loop_no_crossing_is_missed_and_the_true_barriers_hold() {
    for robot in 0..ROBOTS.len() {
        for seed in 0..6 {
            let budget = Budget::new(0.002, 0.001).expect("a budget");
            let law = law_for(robot, 0.9, Some(budget)).expect("holds at 90% of its capacity");
            let run = |p: f64, v: f64, sample: &Vec2| {
                law.command(&Vec2::new(p, 0.0), VelocityBounds::exact(v), sample)
            };
            let outcome = closed_loop(&law, law.max_accel(), &run, (0.002, 0.001), 20.0, seed);
            assert!(outcome.crossings > 0, "robot {robot} seed {seed}: the adversary crossed: {outcome:?}");
            assert_eq!(outcome.missed, 0, "robot {robot} seed {seed}: {outcome:?}");
            assert!(outcome.min_h >= -1e-9, "robot {robot} seed {seed}: {outcome:?}");
        }
    }
}

/// Each part of the law is needed, on an acceleration-limited robot: the paper's law (top
/// speed, no lags) misses on a stretch the acceleration-limited law holds; and the paper's law
/// slowed to the cruise speed (no lags) takes on a stretch beyond `ℓ*_a` that it cannot hold.
#[test]
fn the_velocity_in_the_barriers_is_needed() {
    let mut paper_missed = 0;
    let mut slowed_missed = 0;
    for (robot, &(v_d, s, a)) in ROBOTS.iter().enumerate() {
        let law = law_for(robot, 0.9, None).expect("holds at 90% of its capacity");
        let segment = *law.cruise_law().segment();
        let defender = DefenderParams::new(v_d, s, &limits()).expect("valid");
        let paper = GuardLaw::new(segment, defender, limits(), None).expect("within the paper's capacity");
        let paper_run =
            |p: f64, _: f64, sample: &Vec2| paper.control(&paper.barriers(&Vec2::new(p, 0.0), sample));
        // Beyond l*_a, halfway to what the lag-free law at the cruise speed claims.
        let cruise = law.cruise_speed();
        let slow = DefenderParams::new(cruise, s, &limits()).expect("valid");
        let claimed = slow.capacity(&limits()).expect("bounded");
        let capacity = accel_capacity(v_d, s, a, V_A, EPS, 0.0, 0.0).length.expect("bounded");
        let beyond = Segment::new(Vec2::new(0.0, 0.0), Vec2::new(0.5 * (capacity + claimed), 0.0));
        let slowed = GuardLaw::new(beyond, slow, limits(), None).expect("within its own capacity");
        let slowed_run =
            |p: f64, _: f64, sample: &Vec2| slowed.control(&slowed.barriers(&Vec2::new(p, 0.0), sample));
        let judge = AccelGuardLaw::new(beyond, defender, limits(), 1e9, cruise, None, None).expect("a judge");
        for seed in 0..6 {
            let timing = (0.0, 1e-4);
            let paper_outcome = closed_loop(&law, a, &paper_run, timing, 20.0, seed);
            let slowed_outcome = closed_loop(&judge, a, &slowed_run, timing, 20.0, seed);
            println!("robot {robot} seed {seed}: paper {paper_outcome:?}, slowed {slowed_outcome:?}");
            paper_missed += paper_outcome.missed;
            slowed_missed += slowed_outcome.missed;
        }
    }
    assert!(paper_missed > 0, "the paper's law lost no crossing to the adversary");
    assert!(slowed_missed > 0, "the lag-free law at the cruise speed lost no crossing beyond l*_a");
}
