//! The robust guarantee of `docs/robust-control.md`, simulated in the loop it is about.
//!
//! The agent commands at instants at most `Δt` apart and holds the command (zero-order
//! hold); each command is computed from an intruder sample up to `τ` old and an own-position
//! estimate up to `e` off. Between commands the motion is integrated exactly (the intruder's
//! velocity is piecewise constant, the defender's is the held command), and the TRUE barriers
//! (59)/(60) are checked at every substep. The intruder is an adversary that knows the true
//! state and mostly runs at full speed for the endpoint whose true barrier is lowest.
//!
//! The constructed cases show that each condition is needed: the nominal law under the same
//! delay, a tightening of half the latency, and a gain with `γ Δt > 1` all let the intruder
//! through.

use barrier::robust::bounds::{budget_tolerance, max_latency, robust_capacity};
use barrier::{Budget, DefenderParams, GuardLaw, IntruderLimits, RobustError, RobustGuardLaw, Segment, Vec2};
use proptest::prelude::*;

/// SplitMix64: the simulation's own randomness (ages, pose errors, the adversary's choices),
/// seeded by proptest so that a failing case replays.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`.
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }
}

/// One stretch of the intruder's path at constant velocity.
struct Leg {
    start: f64,
    from: Vec2,
    velocity: Vec2,
}

/// The intruder's whole path, kept so that stale samples can be read back.
struct Path {
    legs: Vec<Leg>,
}

impl Path {
    fn new(start: f64, from: Vec2, velocity: Vec2) -> Self {
        Self { legs: vec![Leg { start, from, velocity }] }
    }

    fn at(&self, t: f64) -> Vec2 {
        let i = self.legs.partition_point(|leg| leg.start <= t).saturating_sub(1);
        let leg = &self.legs[i];
        leg.from + leg.velocity * (t - leg.start)
    }

    fn turn(&mut self, t: f64, velocity: Vec2) {
        let from = self.at(t);
        self.legs.push(Leg { start: t, from, velocity });
    }
}

/// How the agent senses: the sample ages and pose errors it gets are drawn within the
/// budget; `worst` pins the age at `τ` (the pose error is then drawn at its extremes).
#[derive(Clone, Copy)]
struct Sensing {
    latency: f64,
    pose_error: f64,
    period: f64,
    worst: bool,
    jitter: bool,
}

impl Sensing {
    fn age(&self, rng: &mut Rng) -> f64 {
        if self.worst || rng.chance(0.5) {
            self.latency
        } else {
            rng.range(0.0, self.latency)
        }
    }

    fn pose_offset(&self, rng: &mut Rng) -> f64 {
        let sign = if rng.chance(0.5) { 1.0 } else { -1.0 };
        if self.worst || rng.chance(0.5) {
            sign * self.pose_error
        } else {
            sign * rng.range(0.0, self.pose_error)
        }
    }

    /// The time to the next command: `Δt`, or with jitter anything in `[Δt/2, Δt]`.
    fn gap(&self, rng: &mut Rng) -> f64 {
        if self.jitter && rng.chance(0.3) {
            rng.range(0.5, 1.0) * self.period
        } else {
            self.period
        }
    }
}

/// What a run measured with the TRUE state.
#[derive(Debug, Default)]
struct Measured {
    min_h: f64,
    max_abs_u: f64,
    crossings: usize,
    missed: usize,
}

/// The intruder's choice of velocity when it turns, from the true state.
type Intruder<'a> = dyn FnMut(&mut Rng, &Vec2, &Vec2) -> Vec2 + 'a;

/// The sampled closed loop around one defender: `law` gives the TRUE barriers and the
/// geometry; the command under test is passed to [`Loop::run`].
struct Loop<'a> {
    law: &'a GuardLaw,
    sensing: Sensing,
    periods: usize,
    substeps: usize,
    /// The chance that the intruder turns at each substep.
    turn_chance: f64,
}

impl Loop<'_> {
    /// Every period, `command(pose estimate, stale sample)` is computed and held; within the
    /// period, exact substeps check the true barriers and whether the intruder crosses the
    /// stretch outside the guard (the claim of Proposition 3).
    fn run(
        &self,
        command: &dyn Fn(&Vec2, &Vec2) -> f64,
        intruder: &mut Intruder,
        path: &mut Path,
        start_along: f64,
        rng: &mut Rng,
    ) -> Measured {
        let seg = *self.law.segment();
        let normal = Vec2::new(-seg.unit().y, seg.unit().x);
        let side = |x: &Vec2| (x - seg.left).dot(&normal);
        let (mut t, mut along) = (0.0, start_along);
        let mut out = Measured { min_h: f64::INFINITY, ..Measured::default() };
        for _ in 0..self.periods {
            let sample = path.at(t - self.sensing.age(rng));
            let estimate = seg.point_at(along + self.sensing.pose_offset(rng));
            let u = command(&estimate, &sample);
            out.max_abs_u = out.max_abs_u.max(u.abs());
            let dt = self.sensing.gap(rng) / self.substeps as f64;
            for _ in 0..self.substeps {
                let (x_before, along_before) = (path.at(t), along);
                t += dt;
                along += u * dt;
                let x_a = path.at(t);
                out.min_h = out.min_h.min(self.law.barriers(&seg.point_at(along), &x_a).min());
                let (y0, y1) = (side(&x_before), side(&x_a));
                if y0 * y1 < 0.0 || (y1 == 0.0 && y0 != 0.0) {
                    let f = y0 / (y0 - y1);
                    let cross = seg.along(&(x_before + (x_a - x_before) * f));
                    if (0.0..=self.law.length()).contains(&cross) {
                        out.crossings += 1;
                        let guard_at = along_before + (along - along_before) * f;
                        let s = self.law.defender().s();
                        out.missed += usize::from((cross - guard_at).abs() > s + 1e-9);
                    }
                }
                if rng.chance(self.turn_chance) {
                    let v = intruder(rng, &seg.point_at(along), &x_a);
                    path.turn(t, v);
                }
            }
        }
        out
    }
}

fn random_direction(rng: &mut Rng) -> Vec2 {
    let a = rng.range(0.0, std::f64::consts::TAU);
    Vec2::new(a.cos(), a.sin())
}

/// Full speed for a point just inside the endpoint whose true barrier is lowest (sometimes
/// the other one, as a feint), or a random velocity of speed at most `v_A`.
fn adversary(law: &GuardLaw) -> impl FnMut(&mut Rng, &Vec2, &Vec2) -> Vec2 + '_ {
    move |rng, x_d, x_a| {
        let v_a = law.limits().v_a();
        let seg = law.segment();
        let h = law.barriers(x_d, x_a);
        let pick = rng.unit();
        if pick < 0.25 {
            return random_direction(rng) * (v_a * rng.unit());
        }
        let to_right = (h.h_r < h.h_l) != (pick < 0.4);
        let inset = 0.01 * law.length();
        let target = if to_right { seg.point_at(law.length() - inset) } else { seg.point_at(inset) };
        let d = target - x_a;
        if d.norm() < 1e-9 {
            random_direction(rng) * v_a
        } else {
            d * (v_a / d.norm())
        }
    }
}

/// A robust law drawn inside every assumption, with its budget split at random into latency,
/// pose error and period, and a gain anywhere in the window.
#[derive(Debug, Clone)]
struct Case {
    law: RobustGuardLaw,
    seed: u64,
    radius: f64,
    start: f64,
}

fn arb_case() -> impl Strategy<Value = Case> {
    let physics = (1.0..20.0f64, 0.0..0.01f64, 0.1..1.05f64, 0.05..2.0f64, 0.0..0.999f64);
    let budget = (0.05..0.999f64, 0.05..1.0f64, 0.0..1.0f64, 0.0..1.0f64);
    let layout = (-10.0..10.0f64, -10.0..10.0f64, 0.0..std::f64::consts::TAU);
    (physics, budget, layout, any::<u64>(), 0.0..1.0f64, 0.001..0.999f64).prop_filter_map(
        "outside the assumptions",
        |(
            (v_a, eps, ratio, s, frac),
            (total_frac, period_share, pose_share, gain_frac),
            (x, y, angle),
            seed,
            radius,
            start,
        )| {
            let limits = IntruderLimits::new(v_a, eps).ok()?;
            let defender = DefenderParams::new(ratio.min(1.0) * v_a, s, &limits).ok()?;
            let v_d = defender.v_d();
            let cap = defender.capacity(&limits).unwrap_or(2.0 * s + 20.0);
            let length = 2.0 * s + frac * (cap - 2.0 * s);
            let total = total_frac * budget_tolerance(length, s, v_d, v_a, eps);
            let period = period_share * total;
            let rho = total - period;
            let pose_error = if pose_share < 0.5 { 0.0 } else { pose_share * rho * v_d };
            let latency = rho - pose_error / v_d;
            let budget = Budget::new(latency.max(0.0), period).ok()?.with_pose_error(pose_error).ok()?;
            let left = Vec2::new(x, y);
            let segment = Segment::new(left, left + Vec2::new(angle.cos(), angle.sin()) * length);
            let lowest = RobustGuardLaw::new(segment, defender, limits, budget, None).ok()?;
            let gamma = lowest.gamma() + gain_frac * (1.0 / period - lowest.gamma());
            let law = RobustGuardLaw::new(segment, defender, limits, budget, Some(gamma)).ok()?;
            Some(Case { law, seed, radius, start })
        },
    )
}

/// The estimated arc position of the defender at the start, inside the tightened set for the
/// first sample (that interval always meets the stretch, robust-control.md section 5).
fn certified_start(law: &RobustGuardLaw, sample: &Vec2, f: f64) -> f64 {
    let seg = law.nominal().segment();
    let h = law.tightened_barriers(&seg.left, sample);
    let v_d = law.nominal().defender().v_d();
    // h̃_L falls and h̃_R rises at rate 1/v_D along the segment.
    let (lo, hi) = ((-h.h_r * v_d).max(0.0), (h.h_l * v_d).min(law.nominal().length()));
    lo + f * (hi - lo)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

    /// The theorem of robust-control.md section 5: started in the tightened set, the sampled,
    /// delayed loop with the robust law keeps the TRUE barriers non-negative at every substep,
    /// never commands more than v_D, and (Proposition 3) misses no crossing.
    #[test]
    fn robust_law_keeps_the_true_barriers_non_negative(case in arb_case()) {
        let law = &case.law;
        let nominal = law.nominal();
        let b = law.budget();
        let mut rng = Rng(case.seed);
        let sensing = Sensing {
            latency: b.latency(), pose_error: b.pose_error(), period: b.period(), worst: false, jitter: true,
        };
        let periods = 1200;
        let v_a = nominal.limits().v_a();
        let reach = (v_a * b.period() * periods as f64 / 3.0).min(2.0 * nominal.length());
        let x0 = nominal.segment().midpoint() + random_direction(&mut rng) * (case.radius * reach);
        let v0 = random_direction(&mut rng) * (v_a * rng.unit());
        let mut path = Path::new(-b.latency() - b.period(), x0 - v0 * (b.latency() + b.period()), v0);
        let first_sample = path.at(-sensing.age(&mut rng));
        let estimate = certified_start(law, &first_sample, case.start);
        let along = estimate - sensing.pose_offset(&mut rng);
        prop_assert!(law.certifies(&nominal.segment().point_at(estimate), &first_sample));
        let sim = Loop { law: nominal, sensing, periods, substeps: 10, turn_chance: 0.2 };
        let out = sim.run(&|x_d, x_a| law.command(x_d, x_a), &mut adversary(nominal), &mut path, along, &mut rng);
        prop_assert!(out.min_h >= -1e-9, "true min h = {} ({out:?})", out.min_h);
        prop_assert!(out.max_abs_u <= nominal.defender().v_d(), "{out:?}");
        prop_assert_eq!(out.missed, 0, "{:?}", out);
    }
}

/// Table I robot 1 on `(0,0) -> (6,0)` and an intruder running straight, at full speed, for
/// a point 2 mm inside `x_R` from 4 above it, then on through the segment.
fn straight_run(
    command: &dyn Fn(&Vec2, &Vec2) -> f64,
    law: &GuardLaw,
    sensing: Sensing,
    start: f64,
) -> Measured {
    let v_a = law.limits().v_a();
    let aim = Vec2::new(5.998, 0.0);
    let down = Vec2::new(0.0, -v_a);
    let x0 = aim + Vec2::new(0.0, 4.0);
    let mut path = Path::new(-1.0, x0 - down, down);
    let periods = (0.45 / sensing.period).round() as usize;
    let sim = Loop { law, sensing, periods, substeps: 20, turn_chance: 0.0 };
    sim.run(command, &mut |_, _, _| down, &mut path, start, &mut Rng(1))
}

fn robot_one() -> (Segment, DefenderParams, IntruderLimits) {
    let limits = IntruderLimits::new(10.0, 0.001).expect("valid limits");
    let defender = DefenderParams::new(8.5, 0.5, &limits).expect("Table I robot 1");
    (Segment::new(Vec2::new(0.0, 0.0), Vec2::new(6.0, 0.0)), defender, limits)
}

/// The middle of the certified starts for the first sample of [`straight_run`], so that
/// where the barriers end up is the law's doing, not the start's.
fn mid_start(law: &RobustGuardLaw, latency: f64) -> f64 {
    let first_sample = Vec2::new(5.998, 4.0 + law.nominal().limits().v_a() * latency);
    certified_start(law, &first_sample, 0.5)
}

const TAU: f64 = 0.003;
const DT: f64 = 0.001;

fn delayed(latency: f64, period: f64) -> Sensing {
    Sensing { latency, pose_error: 0.0, period, worst: true, jitter: false }
}

/// Same delay, same start, same intruder: the robust law intercepts, the nominal law (with
/// its gain (63) and a period it handles without delay) lets the intruder through, by about
/// the distance v_D τ the latency costs.
#[test]
fn nominal_law_fails_under_the_delay_the_robust_law_survives() {
    let (seg, d, lim) = robot_one();
    let robust = RobustGuardLaw::new(seg, d, lim, Budget::new(TAU, DT).unwrap(), None).unwrap();
    let nominal = GuardLaw::new(seg, d, lim, None).unwrap();
    let start = mid_start(&robust, TAU);
    let sensing = delayed(TAU, DT);

    let safe = straight_run(&|x_d, x_a| robust.command(x_d, x_a), robust.nominal(), sensing, start);
    assert!(safe.min_h >= -1e-9, "{safe:?}");
    assert_eq!((safe.crossings, safe.missed), (1, 0), "{safe:?}");

    let naive =
        straight_run(&|x_d, x_a| nominal.control(&nominal.barriers(x_d, x_a)), &nominal, sensing, start);
    assert!(naive.min_h < -0.8 * TAU, "the nominal law should lose about τ: {naive:?}");
    assert_eq!((naive.crossings, naive.missed), (1, 1), "{naive:?}");
}

/// The tightening is tight: against the straight run at full speed with samples exactly τ old,
/// the robust law keeps the true h_R barely above zero, and a law tightened for τ/2 misses.
#[test]
fn tightening_by_the_latency_is_needed_and_enough() {
    let (seg, d, lim) = robot_one();
    let robust = RobustGuardLaw::new(seg, d, lim, Budget::new(TAU, DT).unwrap(), None).unwrap();
    let start = mid_start(&robust, TAU);
    let safe = straight_run(&|x_d, x_a| robust.command(x_d, x_a), robust.nominal(), delayed(TAU, DT), start);
    assert!((0.0..0.05 * TAU).contains(&safe.min_h.max(0.0)) && safe.min_h >= -1e-9, "{safe:?}");

    let half = RobustGuardLaw::new(seg, d, lim, Budget::new(TAU / 2.0, DT).unwrap(), None).unwrap();
    let short = straight_run(&|x_d, x_a| half.command(x_d, x_a), half.nominal(), delayed(TAU, DT), start);
    assert!(short.min_h < -0.4 * TAU, "{short:?}");
    assert_eq!((short.crossings, short.missed), (1, 1), "{short:?}");
}

/// γ Δt <= 1 is needed even without delay: with γ = 3/Δt the held command overshoots and the
/// true barrier goes negative; RobustGuardLaw refuses that gain, and its own passes.
#[test]
fn gain_above_one_over_the_period_overshoots() {
    let (seg, d, lim) = robot_one();
    let period = 0.005;
    let budget = Budget::new(0.0, period).unwrap();
    assert!(matches!(
        RobustGuardLaw::new(seg, d, lim, budget, Some(3.0 / period)),
        Err(RobustError::PeriodTooLong { .. })
    ));
    let fast = GuardLaw::new(seg, d, lim, Some(3.0 / period)).unwrap();
    let robust = RobustGuardLaw::new(seg, d, lim, budget, None).unwrap();
    let start = mid_start(&robust, 0.0);
    let exact = delayed(0.0, period);
    let over = straight_run(&|x_d, x_a| fast.control(&fast.barriers(x_d, x_a)), &fast, exact, start);
    // How far below zero one overshoot lands depends on the phase of the samples (anywhere in
    // (-(γΔt - 1)/γ, 0)); that it lands below zero, and lets the intruder through, does not.
    assert!(over.min_h < -1e-5, "{over:?}");
    assert_eq!((over.crossings, over.missed), (1, 1), "{over:?}");
    let ok = straight_run(&|x_d, x_a| robust.command(x_d, x_a), robust.nominal(), exact, start);
    assert!(ok.min_h >= -1e-9, "{ok:?}");
}

/// The paper's fleet (Table I with the placements of Sec. V): each placement's tolerance
/// δ_max = (23)/2, checked against the barriers themselves at the worst intruder position
/// (the midpoint), and the fleet's largest latency at Δt = 1 ms, which every placement
/// accepts and one refuses a microsecond later.
#[test]
fn paper_fleet_tolerates_the_smallest_placement_budget() {
    let limits = IntruderLimits::new(10.0, 0.001).unwrap();
    let fleet = [
        (6.0, 8.5, 0.5),
        (3.0, 7.0, 0.5),
        (3.0, 7.0, 0.5),
        (2.0, 5.5, 0.5),
        (2.0, 5.5, 0.5),
        (2.0, 5.5, 0.5),
        (6.245, 5.5, 1.5),
        (4.2, 5.5, 1.0),
        (2.045, 5.5, 0.5),
    ];
    let period = 0.001;
    let mut fleet_latency = f64::INFINITY;
    println!("robot  l      v_D  s    l*(0)   l*(1ms) l*(5ms) l*(10ms) delta_max[ms] tau_max@1ms[ms]");
    for (i, &(length, v_d, s)) in fleet.iter().enumerate() {
        let defender = DefenderParams::new(v_d, s, &limits).unwrap();
        let seg = Segment::new(Vec2::new(0.0, 0.0), Vec2::new(length, 0.0));
        let law = GuardLaw::new(seg, defender, limits, None).unwrap();
        let mid = law.barriers(&seg.point_at(0.3 * length), &seg.midpoint());
        let tolerance = budget_tolerance(length, s, v_d, 10.0, 0.001);
        assert!(((mid.h_l + mid.h_r) / 2.0 - tolerance).abs() < 1e-12);
        assert!((tolerance - 1.0 / law.gamma()).abs() < 1e-12, "δ_max = 1/γ(63)");
        let tau = max_latency(length, s, v_d, 10.0, 0.001, period, 0.0);
        fleet_latency = fleet_latency.min(tau);
        let cap = |delta| robust_capacity(v_d, s, 10.0, 0.001, delta).unwrap();
        println!(
            "{:<6} {length:<6} {v_d:<4} {s:<4} {:.4}  {:.4}  {:.4}  {:.4}   {:.4}        {:.4}",
            i + 1,
            cap(0.0),
            cap(0.001),
            cap(0.005),
            cap(0.010),
            tolerance * 1e3,
            tau * 1e3
        );
    }
    println!("fleet: largest tolerable latency at 1 ms period = {:.4} ms", fleet_latency * 1e3);
    // Robot 1 (l = 6 of 6.6553) is the tightest: about 5.78 ms of budget.
    assert!((fleet_latency - (budget_tolerance(6.0, 0.5, 8.5, 10.0, 0.001) - period)).abs() < 1e-15);
    for &(length, v_d, s) in &fleet {
        let defender = DefenderParams::new(v_d, s, &limits).unwrap();
        let seg = Segment::new(Vec2::new(0.0, 0.0), Vec2::new(length, 0.0));
        let at =
            |tau: f64| RobustGuardLaw::new(seg, defender, limits, Budget::new(tau, period).unwrap(), None);
        assert!(at(fleet_latency * (1.0 - 1e-9)).is_ok());
        if length == 6.0 {
            assert!(matches!(at(fleet_latency + 1e-6), Err(RobustError::BudgetExceeded { .. })));
        }
    }
}
