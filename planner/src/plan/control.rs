//! What the scenario's `[control]` budget and each defender's `max_accel` change in a plan
//! (`docs/robust-control.md`).
//!
//! An agent that commands every `Δt` from intruder samples up to `τ` old keeps the guarantee
//! on a stretch only if the budget `δ = τ + Δt` is at most `δ_max(ℓ) = (23)/2` (R6);
//! equivalently `ℓ` must stay below the robust capacity `ℓ*(v_D, s, δ)` (R11), and then the
//! gain window `2/((23) - 2τ) <= γ <= 1/Δt` (R4)-(R5) is not empty. So with a budget the
//! planner allocates with the robust capacity, binds each stretch with
//! [`RobustGuardLaw::new`] (which checks all of it and picks the lowest admissible gain), and
//! reports for each assignment the largest latency it tolerates (R15). Without a budget all
//! of this reduces to the paper's: capacity (25), gain (63), and latencies for `Δt -> 0`.
//!
//! A defender with `max_accel` runs the acceleration-limited law instead (sections 13-17): its
//! capacity is `ℓ*_a` (D10), the best over cruise speeds, and each of its stretches is bound
//! with [`AccelGuardLaw::new`] at the cruise speed that leaves it the most budget (D11).
//!
//! The pose is taken as exact (`e = 0`): the agents run on the pose their driver reports.

use barrier::dynamics::bounds::{self as accel, AccelCapacity};
use barrier::robust::{bounds, Budget, RobustError, RobustGuardLaw};
use barrier::{
    AccelError, AccelGuardLaw, GuardLaw, IntruderLimits, Law, ParamError, Segment, Tolerance, Vec2,
};

use super::{fmt_ms, fmt_num, PlanError};
use crate::DefenderSpec;

/// The law a plan binds to a stretch: the paper's (with the robust gain under a budget),
/// or for an acceleration-limited defender the paper's at its cruise speed, with the
/// acceleration-limited law it is part of.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Bound {
    pub law: GuardLaw,
    pub accel: Option<AccelGuardLaw>,
}

/// Why a stretch cannot be bound.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum BindError {
    Robust(RobustError),
    Accel(AccelError),
}

impl std::fmt::Display for BindError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BindError::Robust(e) => e.fmt(f),
            BindError::Accel(e) => e.fmt(f),
        }
    }
}

/// The part of the acceleration-limited budget (D9) that does not depend on the cruise speed,
/// `τ + e_A / v_A + 2 Δt` (0 without a budget).
fn fixed_budget(control: Option<&Budget>, v_d: f64) -> f64 {
    control.map_or(0.0, |b| accel::accel_total_budget(b.tightening(v_d), b.period()))
}

/// `spec`'s capacity under its acceleration limit and the plan's budget, with the cruise speed
/// that reaches it (D10); `None` without a limit.
pub(crate) fn accel_capacity(
    spec: &DefenderSpec,
    limits: &IntruderLimits,
    control: Option<&Budget>,
) -> Option<AccelCapacity> {
    let a = spec.max_accel?;
    let (v_d, s) = (spec.params.v_d(), spec.params.s());
    Some(accel::accel_capacity(v_d, s, a, limits.v_a(), limits.epsilon(), fixed_budget(control, v_d), 0.0))
}

/// The longest stretch `spec` can guarantee alone under any law (D13): the dash bound for
/// its acceleration (or instant velocity) and top speed; `None` when there is none.
pub(crate) fn any_law_limit(spec: &DefenderSpec, limits: &IntruderLimits) -> Option<f64> {
    let (v_d, s) = (spec.params.v_d(), spec.params.s());
    accel::dash_limit(s, spec.max_accel.unwrap_or(f64::INFINITY), v_d, limits.v_a())
}

/// The budget `δ = τ + Δt` (R6) of `control` for a defender of speed `v_d`; 0 without one.
fn delta(control: Option<&Budget>, v_d: f64) -> f64 {
    control.map_or(0.0, |b| b.total(v_d))
}

/// The control period the latencies are reported for: the budget's, or 0 (`Δt -> 0`).
pub(crate) fn period(control: Option<&Budget>) -> f64 {
    control.map_or(0.0, Budget::period)
}

/// The capacity the plan must respect: `ℓ*_a` (D10) for an acceleration-limited defender,
/// else `ℓ*(v_D, s, δ)` (R11)-(R12) with the budget, which is (25) itself without one. `None`
/// when unbounded.
pub(crate) fn capacity(
    spec: &DefenderSpec,
    limits: &IntruderLimits,
    control: Option<&Budget>,
) -> Option<f64> {
    if let Some(limited) = accel_capacity(spec, limits, control) {
        return limited.length;
    }
    let params = &spec.params;
    match control {
        None => params.capacity(limits),
        Some(budget) => bounds::robust_capacity(
            params.v_d(),
            params.s(),
            limits.v_a(),
            limits.epsilon(),
            budget.total(params.v_d()),
        ),
    }
}

/// The law on `segment`: for an acceleration-limited defender, the acceleration-limited law at
/// the cruise speed (D11) with the lowest gain of its window (D8); with a budget, the robust
/// law's nominal part (its gain is the lower end of the window (R4)-(R5)); without, the gain
/// (63).
pub(crate) fn bind(
    segment: Segment,
    spec: &DefenderSpec,
    limits: IntruderLimits,
    control: Option<&Budget>,
) -> Result<Bound, BindError> {
    let params = spec.params;
    if let Some(a) = spec.max_accel {
        let cruise = accel::cruise_speed_for(segment.length(), params.s(), params.v_d(), a, 0.0);
        let law = AccelGuardLaw::new(segment, params, limits, a, cruise, control.copied(), None)
            .map_err(BindError::Accel)?;
        return Ok(Bound { law: *law.cruise_law(), accel: Some(law) });
    }
    let law = match control {
        None => GuardLaw::new(segment, params, limits, None).map_err(|e| BindError::Robust(e.into()))?,
        Some(budget) => {
            *RobustGuardLaw::new(segment, params, limits, *budget, None).map_err(BindError::Robust)?.nominal()
        }
    };
    Ok(Bound { law, accel: None })
}

/// The largest intruder-sample age the stretch of `law` (with `accel` when the defender is
/// acceleration-limited) tolerates at the plan's period (or as `Δt -> 0` without a budget),
/// with an exact pose: (R15), or for the acceleration-limited law what (D9) leaves,
/// `m_a / 2 - 2 Δt - e_A / v_A`.
pub(crate) fn max_latency(law: &GuardLaw, accel: Option<&AccelGuardLaw>, control: Option<&Budget>) -> f64 {
    let (d, lim) = (law.defender(), law.limits());
    match accel {
        Some(limited) => limited.slack() + control.map_or(0.0, Budget::latency),
        None => {
            bounds::max_latency(law.length(), d.s(), d.v_d(), lim.v_a(), lim.epsilon(), period(control), 0.0)
                - control.map_or(0.0, |b| b.tightening(d.v_d()) - b.latency())
        }
    }
}

/// What the law of `law` (with `accel` when the defender is acceleration-limited) tolerates of
/// a sampled, delayed loop under the plan's budget `control`: what its lease carries
/// (`barrier::Law::tolerance`).
pub(crate) fn tolerance(
    law: &GuardLaw,
    accel: Option<&AccelGuardLaw>,
    control: Option<&Budget>,
) -> Tolerance {
    match accel {
        Some(limited) => Law::Accel(*limited).tolerance(),
        None => barrier::either::tolerance(law, control),
    }
}

/// The tolerance of the law a plan binds for `spec` to a stretch of `length` m under `control`
/// (it depends on the length alone, not on where the stretch lies); `None` when no law binds.
pub(crate) fn tolerance_at(
    spec: &DefenderSpec,
    limits: &IntruderLimits,
    control: Option<&Budget>,
    length: f64,
) -> Option<Tolerance> {
    let stretch = Segment::new(Vec2::new(0.0, 0.0), Vec2::new(length, 0.0));
    let bound = bind(stretch, spec, *limits, control).ok()?;
    Some(tolerance(&bound.law, bound.accel.as_ref(), control))
}

/// Bisection steps of [`longest_tolerating`]: the bracket shrinks to `2^-50` of `up_to`.
const FIT_STEPS: usize = 50;

/// The longest stretch of at most `up_to` m on which `spec` runs a law that tolerates `need`
/// (a loop whose commands take effect `need.age` after their samples and act up to
/// `need.hold`), found by bisection: the tolerance shrinks as the stretch grows (the gain
/// (63) grows with `ℓ`, and `1/γ` is the hold it tolerates). `None` when not even a stretch
/// of `2s` tolerates it (no length does: the paper's law tolerates no latency at all).
pub(crate) fn longest_tolerating(
    spec: &DefenderSpec,
    limits: &IntruderLimits,
    control: Option<&Budget>,
    need: &Tolerance,
    up_to: f64,
) -> Option<f64> {
    let fits = |length: f64| {
        tolerance_at(spec, limits, control, length).is_some_and(|t| t.admits(need.age, need.hold))
    };
    if fits(up_to) {
        return Some(up_to);
    }
    let shortest = (2.0 * spec.params.s()).min(up_to);
    if !fits(shortest) {
        return None;
    }
    let (mut lo, mut hi) = (shortest, up_to);
    for _ in 0..FIT_STEPS {
        let mid = 0.5 * (lo + hi);
        if fits(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(lo)
}

/// Refuses a defender the planner is to place that cannot run at the period on any
/// stretch: even its shortest, `ℓ = 2s`, needs `δ < δ_max(2s)` (R13) (for an
/// acceleration-limited defender, `τ + e_A/v_A + 2Δt < δ_max(2s)`, (D9) as `v_c -> 0`).
pub(crate) fn check_span(
    spec: &DefenderSpec,
    limits: &IntruderLimits,
    control: Option<&Budget>,
) -> Result<(), PlanError> {
    let Some(budget) = control else { return Ok(()) };
    let (v_d, s) = (spec.params.v_d(), spec.params.s());
    let tolerance = bounds::span_tolerance(s, v_d, limits.v_a(), limits.epsilon());
    let needed = if spec.max_accel.is_some() { fixed_budget(control, v_d) } else { delta(control, v_d) };
    if needed < tolerance {
        return Ok(());
    }
    let largest = tolerance - budget.tightening(v_d);
    Err(PlanError::Invalid(format!(
        "defender {}: the law cannot run at control.period = {} s with control.latency_budget = {} s on any stretch, not even its shortest (2s = {}): {}",
        spec.id,
        budget.period(),
        budget.latency(),
        fmt_num(2.0 * s),
        largest_period(largest, budget, tolerance)
    )))
}

/// The message for an explicit stretch the budget refuses: it names `ℓ`, the robust and
/// nominal capacities, the period and the largest admissible period (R16). (Both say the same
/// thing: `ℓ < ℓ*(δ)` iff `Δt < δ_max(ℓ) - τ`, robust-control.md sections 7-8.)
pub(crate) fn placement_error(
    spec: &DefenderSpec,
    limits: &IntruderLimits,
    control: Option<&Budget>,
    length: f64,
    err: &BindError,
) -> PlanError {
    let id = &spec.id;
    let shown = |c: Option<f64>| c.map_or("unbounded".to_string(), fmt_num);
    if let (Some(a), BindError::Accel(_)) = (spec.max_accel, err) {
        return PlanError::Invalid(format!(
            "defender {id}: stretch length {} is not below its capacity l*_a = {} at max_accel = {a} m/s^2 \
             (robust-control.md (D10); with instant velocity l* = {}); no law lets this defender alone hold more \
             than {} (D13): shorten it or add a defender",
            fmt_num(length),
            shown(capacity(spec, limits, control)),
            shown(spec.params.capacity(limits)),
            shown(any_law_limit(spec, limits)),
        ));
    }
    let Some(budget) = control else {
        return PlanError::Invalid(format!("defender {id}: {err}"));
    };
    let params = &spec.params;
    let (v_d, s, v_a, eps) = (params.v_d(), params.s(), limits.v_a(), limits.epsilon());
    let tolerance = bounds::budget_tolerance(length, s, v_d, v_a, eps);
    let largest = bounds::max_period_for(length, s, v_d, v_a, eps, budget.tightening(v_d));
    PlanError::Invalid(format!(
        "defender {id}: stretch length {} is not below its robust capacity l* = {} for control.latency_budget = {} s and control.period = {} s (nominal l* = {}), so the law cannot run at that period there: {}",
        fmt_num(length),
        shown(capacity(spec, limits, control)),
        budget.latency(),
        budget.period(),
        shown(params.capacity(limits)),
        largest_period(largest, budget, tolerance)
    ))
}

/// "the largest admissible period is ..." or why there is none.
fn largest_period(largest: f64, budget: &Budget, tolerance: f64) -> String {
    if largest > 0.0 {
        format!("the largest admissible period is {} (robust-control.md (R16))", fmt_ms(largest))
    } else {
        format!(
            "no period is admissible, the latency budget {} s alone reaches the tolerance delta_max = {} (robust-control.md (R14))",
            budget.latency(),
            fmt_ms(tolerance)
        )
    }
}

/// `err` as the [`ParamError`] of (64), when it is one (for a defender without an
/// acceleration limit: the acceleration-limited law's own (64) is its capacity (D10)).
pub(crate) fn param_error(err: &BindError) -> Option<&ParamError> {
    match err {
        BindError::Robust(RobustError::Param(p)) => Some(p),
        _ => None,
    }
}
