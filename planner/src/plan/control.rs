//! What the scenario's `[control]` budget changes in a plan (`docs/robust-control.md`).
//!
//! An agent that commands every `Δt` from intruder samples up to `τ` old keeps the guarantee
//! on a subsegment only if the budget `δ = τ + Δt` is at most `δ_max(ℓ) = (23)/2` (R6);
//! equivalently `ℓ` must stay below the robust capacity `ℓ*(v_D, s, δ)` (R11), and then the
//! gain window `2/((23) - 2τ) <= γ <= 1/Δt` (R4)-(R5) is not empty. So with a budget the
//! planner allocates with the robust capacity, binds each subsegment with
//! [`RobustGuardLaw::new`] (which checks all of it and picks the lowest admissible gain), and
//! reports for each assignment the largest latency it tolerates (R15). Without a budget all
//! of this reduces to the paper's: capacity (25), gain (63), and latencies for `Δt -> 0`.
//!
//! The pose is taken as exact (`e = 0`): the agents run on the pose their driver reports.

use barrier::robust::{bounds, Budget, RobustError, RobustGuardLaw};
use barrier::{DefenderParams, GuardLaw, IntruderLimits, ParamError, Segment};

use super::{fmt_ms, fmt_num, PlanError};
use crate::DefenderSpec;

/// The budget `δ = τ + Δt` (R6) of `control` for a defender of speed `v_d`; 0 without one.
fn delta(control: Option<&Budget>, v_d: f64) -> f64 {
    control.map_or(0.0, |b| b.total(v_d))
}

/// The control period the latencies are reported for: the budget's, or 0 (`Δt -> 0`).
pub(crate) fn period(control: Option<&Budget>) -> f64 {
    control.map_or(0.0, Budget::period)
}

/// The capacity the plan must respect: `ℓ*(v_D, s, δ)` (R11)-(R12) with the budget, which is
/// (25) itself without one. `None` when unbounded.
pub(crate) fn capacity(
    params: &DefenderParams,
    limits: &IntruderLimits,
    control: Option<&Budget>,
) -> Option<f64> {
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

/// The law on `segment`: with a budget, the robust law's nominal part (its gain is the lower
/// end of the window (R4)-(R5)); without, the gain (63).
pub(crate) fn bind(
    segment: Segment,
    params: DefenderParams,
    limits: IntruderLimits,
    control: Option<&Budget>,
) -> Result<GuardLaw, RobustError> {
    match control {
        None => Ok(GuardLaw::new(segment, params, limits, None)?),
        Some(budget) => Ok(*RobustGuardLaw::new(segment, params, limits, *budget, None)?.nominal()),
    }
}

/// The largest intruder-sample age `law`'s subsegment tolerates (R15) at the plan's period
/// (or as `Δt -> 0` without a budget), with an exact pose.
pub(crate) fn max_latency(law: &GuardLaw, control: Option<&Budget>) -> f64 {
    let (d, lim) = (law.defender(), law.limits());
    bounds::max_latency(law.length(), d.s(), d.v_d(), lim.v_a(), lim.epsilon(), period(control), 0.0)
}

/// Refuses a defender the planner is to place that cannot run at the period on any
/// subsegment: even its shortest, `ℓ = 2s`, needs `δ < δ_max(2s)` (R13).
pub(crate) fn check_span(
    spec: &DefenderSpec,
    limits: &IntruderLimits,
    control: Option<&Budget>,
) -> Result<(), PlanError> {
    let Some(budget) = control else { return Ok(()) };
    let (v_d, s) = (spec.params.v_d(), spec.params.s());
    let tolerance = bounds::span_tolerance(s, v_d, limits.v_a(), limits.epsilon());
    if delta(control, v_d) < tolerance {
        return Ok(());
    }
    let largest = tolerance - budget.tightening(v_d);
    Err(PlanError::Invalid(format!(
        "defender {}: the law cannot run at control.period = {} s with control.latency_budget = {} s on any subsegment, not even its shortest (2s = {}): {}",
        spec.id,
        budget.period(),
        budget.latency(),
        fmt_num(2.0 * s),
        largest_period(largest, budget, tolerance)
    )))
}

/// The message for an explicit subsegment the budget refuses: it names `ℓ`, the robust and
/// nominal capacities, the period and the largest admissible period (R16). (Both say the same
/// thing: `ℓ < ℓ*(δ)` iff `Δt < δ_max(ℓ) - τ`, robust-control.md sections 7-8.)
pub(crate) fn placement_error(
    spec: &DefenderSpec,
    limits: &IntruderLimits,
    control: Option<&Budget>,
    length: f64,
    err: &RobustError,
) -> PlanError {
    let id = &spec.id;
    let Some(budget) = control else {
        return PlanError::Invalid(format!("defender {id}: {err}"));
    };
    let params = &spec.params;
    let (v_d, s, v_a, eps) = (params.v_d(), params.s(), limits.v_a(), limits.epsilon());
    let shown = |c: Option<f64>| c.map_or("unbounded".to_string(), fmt_num);
    let tolerance = bounds::budget_tolerance(length, s, v_d, v_a, eps);
    let largest = bounds::max_period_for(length, s, v_d, v_a, eps, budget.tightening(v_d));
    PlanError::Invalid(format!(
        "defender {id}: subsegment length {} is not below its robust capacity l* = {} for control.latency_budget = {} s and control.period = {} s (nominal l* = {}), so the law cannot run at that period there: {}",
        fmt_num(length),
        shown(capacity(params, limits, control)),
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

/// `err` as the [`ParamError`] of (64), when it is one.
pub(crate) fn param_error(err: &RobustError) -> Option<&ParamError> {
    match err {
        RobustError::Param(p) => Some(p),
        _ => None,
    }
}
