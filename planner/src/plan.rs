//! The planner: fleet + polygon (+ explicit placements) -> which defender guards which
//! stretch of which side, with what gain and from where it starts.
//!
//! 1. **Explicit placements** ([`explicit`]) are checked against (64) (a stretch outside
//!    `[2s, ℓ*)` is an error naming the defender, `ℓ` and `ℓ*`) and against each other
//!    (overlaps are errors). What they leave uncovered are the *gaps*.
//! 2. **The other defenders** are allocated to the gaps ([`model`] says what a good
//!    allocation is): every gap covered exactly by adjacent stretches, one defender each,
//!    `2s_i <= ℓ_i < ℓ*_i`, the smallest margin `1 - ℓ_i/ℓ*_i` as large as possible.
//!    Up to [`EXACT_LIMIT`] candidates the search is exact ([`exact`]); above, or if the
//!    exact search exceeds [`NODE_BUDGET`] nodes, it is the heuristic of [`heuristic`], and
//!    the plan carries an upper bound on the optimum next to the margin reached. Defenders
//!    left over then join the weakest gap whose margin they raise; the others are unused.
//! 3. **Gaps no set can cover** get best effort ([`build`]) and are reported as uncovered
//!    [`Uncovered`] stretches with the length a further defender would have to hold.
//! 4. **Initial positions and detection.** A given position is kept; otherwise the position
//!    maximises `min(h_L, h_R)` against the intruder's initial position (the midpoint when
//!    it is unknown). Each assignment records whether its barriers are non-negative at
//!    `t = 0`, which is the detection condition (53)-(54); a plan with one that is not is
//!    infeasible.
//!
//! The gain is the bound (63) itself.
//!
//! **Layers** (`docs/multi-intruder.md`): for `k` intruders at once the fleet is split into
//! `k` layers, each a complete cover of its own. That is one allocation problem with every
//! layer's gaps side by side (a defender goes to at most one gap, so to at most one layer),
//! solved by the same search, and, when that search is not exhaustive, also layer by layer
//! with the fleet dealt out ([`layers`]), the better kept; the detection condition is checked
//! against every intruder's start. When `k` layers cannot be made, [`Plan::guaranteed`] says
//! how many can. With `intruder.partial_layer` the defenders the covers do not need form one
//! layer more, partial ([`partial`]): its stretches, [`Plan::beyond`], are where one intruder
//! more is still guaranteed.
//!
//! 5. **A timing budget** (the scenario's `[control]`, [`control`]): with one, every capacity
//!    above is the robust capacity `ℓ*(v_D, s, τ + Δt)` of `docs/robust-control.md` (R11), the
//!    gain is the lower end of the window (R4)-(R5) instead of (63), a placement or a
//!    defender the law cannot run at the period on is refused, and each assignment reports
//!    the largest latency it tolerates (R15) at the plan's period. Without one the latencies
//!    are reported for `Δt -> 0`, where (R15) is `δ_max(ℓ) = (23)/2` (R14): the sum
//!    `τ + Δt` the stretch tolerates, from which the period of a deployment is subtracted.

mod allocate;
mod build;
mod control;
mod exact;
mod explicit;
mod heuristic;
pub mod json;
mod layers;
mod model;
mod partial;
pub mod synthetic;
pub mod table;

use barrier::robust::Budget;
use barrier::{AccelGuardLaw, GuardLaw, IntruderLimits, Law, Polygon, Segment, Vec2};

use crate::{DefenderSpec, Layering, Scenario};
use model::{Candidate, Problem};

/// Fleets of at most this many defenders to place are planned by the exact search. Its
/// cost grows like `(gaps + 1)^n` before pruning, so the limit keeps it to a fraction of a
/// second (`examples/exact_cost.rs`, docs/performance.md); [`NODE_BUDGET`] caps the rest.
pub const EXACT_LIMIT: usize = 12;

/// The exact search gives up after this many nodes (its cost is in docs/performance.md), and
/// the heuristic's answer stands, with its bound.
pub const NODE_BUDGET: u64 = 2_000_000;

/// The planner's answer.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    pub feasible: bool,
    pub limits: IntruderLimits,
    /// In layer order, then side order, then along the side.
    pub assignments: Vec<Assignment>,
    pub uncovered: Vec<Uncovered>,
    pub unused: Vec<String>,
    /// The intruders' initial positions the detection check used (the first intruder's
    /// first); empty when unknown.
    pub intruders: Vec<Vec2>,
    /// How many layers, each a complete cover, the plan was asked for: the number of
    /// intruders it guarantees at once when feasible.
    pub layers: usize,
    /// How many intruders at once this fleet can guarantee, at most `layers`: `layers` when
    /// the plan is feasible, else the most layers a plan of the same fleet makes feasible
    /// (0 when not even one).
    pub guaranteed: usize,
    /// Whether the plan has a partial layer, layer `layers` ([`Plan::beyond`]).
    pub partial: bool,
    /// How the defenders without a placement were allocated; `None` when the explicit
    /// placements left nothing to cover.
    pub search: Option<Search>,
    /// The timing budget the plan was made for (the scenario's `[control]`); `None`: the
    /// paper's continuous-time law.
    pub control: Option<Budget>,
    /// What each defender of the fleet could hold, used or not (empty when the plan was not
    /// made from a fleet, as a plan rebuilt from leases).
    pub fleet: Vec<FleetMember>,
}

/// What one defender of the fleet could hold: the capacity the plan respects, and what no law
/// lets it hold alone beyond (D13).
#[derive(Debug, Clone, PartialEq)]
pub struct FleetMember {
    pub defender: String,
    /// `None`: unbounded.
    pub capacity: Option<f64>,
    /// `None`: no bound from the dash.
    pub any_law_limit: Option<f64>,
}

/// One defender on one stretch.
#[derive(Debug, Clone, PartialEq)]
pub struct Assignment {
    pub defender: String,
    /// The layer (`0..layers`) whose cover the stretch is part of.
    pub layer: usize,
    pub side: usize,
    /// The stretch, the defender's parameters and the gain in use (with a budget, the
    /// lower end of the robust window (R4)-(R5), and the law is `barrier::RobustGuardLaw`
    /// with [`Assignment::budget`]).
    pub law: GuardLaw,
    /// The initial position.
    pub position: Vec2,
    /// `ℓ*` (25), `None` when `v_D = v_A`.
    pub capacity: Option<f64>,
    /// Whether the scenario fixed this stretch (rather than the planner).
    pub explicit: bool,
    /// Whether both barriers are non-negative at `t = 0` against every intruder's initial
    /// position (the detection condition (53)-(54)); `true` when no position is known.
    pub initially_safe: bool,
    /// The timing budget this stretch was planned with (the plan's), `None` for the
    /// paper's continuous-time law. The lease carries it to the agent.
    pub budget: Option<Budget>,
    /// For a defender with `max_accel`, the acceleration-limited law it runs
    /// (docs/robust-control.md sections 13-17); [`Assignment::law`] is then that law's paper
    /// law at its cruise speed.
    pub accel: Option<AccelGuardLaw>,
    /// `ℓ*_a` (D10) for an acceleration-limited defender, the capacity its margin is against.
    pub accel_capacity: Option<f64>,
    /// The longest stretch this defender can guarantee alone under ANY law (D13); `None`:
    /// the dash gives no bound.
    pub any_law_limit: Option<f64>,
}

impl Assignment {
    /// The capacity the plan respects: `ℓ*_a` (D10) for an acceleration-limited defender, the
    /// robust `ℓ*(v_D, s, τ + Δt)` (R11) with a budget, `ℓ*` (25) without; `None` when
    /// unbounded.
    pub fn robust_capacity(&self) -> Option<f64> {
        match self.accel {
            Some(_) => self.accel_capacity,
            None => {
                let spec = DefenderSpec::new(self.defender.clone(), *self.law.defender());
                control::capacity(&spec, self.law.limits(), self.budget.as_ref())
            }
        }
    }

    /// The robot's top speed `v_D` (for an acceleration-limited defender, above the cruise speed
    /// of [`Assignment::law`]).
    pub fn top_speed(&self) -> f64 {
        self.accel.map_or(self.law.defender().v_d(), |a| a.top_speed())
    }

    /// The robot's acceleration, `None` when it takes any speed at once.
    pub fn max_accel(&self) -> Option<f64> {
        self.accel.map(|a| a.max_accel())
    }

    /// The law an agent runs on this assignment: the acceleration-limited law, or the paper's
    /// law with the plan's gain (an agent under a lease with a budget builds the robust law
    /// from it, `barrier::RobustGuardLaw`).
    pub fn agent_law(&self) -> Law {
        self.accel.map_or(Law::Nominal(self.law), Law::Accel)
    }

    /// `1 - ℓ/ℓ*` with the capacity the plan respects ([`Assignment::robust_capacity`]): how
    /// far below it the defender works (1 when unbounded).
    pub fn margin(&self) -> f64 {
        self.robust_capacity().map_or(1.0, |c| 1.0 - self.law.length() / c)
    }

    /// The largest intruder-sample age this stretch tolerates, (R15) of robust-control.md
    /// with an exact pose, at the budget's period, or as `Δt -> 0` without a budget (then it
    /// is `δ_max(ℓ)` (R14), the sum `τ + Δt` it tolerates). In seconds.
    pub fn max_latency(&self) -> f64 {
        control::max_latency(&self.law, self.accel.as_ref(), self.budget.as_ref())
    }

    /// What this assignment's law tolerates of a sampled, delayed loop
    /// (`barrier::Law::tolerance`): what its lease carries, and what a driver checks.
    pub fn tolerance(&self) -> barrier::Tolerance {
        control::tolerance(&self.law, self.accel.as_ref(), self.budget.as_ref())
    }
}

impl Plan {
    /// The stretches covered more than `layers` times, where one intruder more is still
    /// guaranteed: the partial layer's stretches, adjacent ones joined, in side order then
    /// along the side. Empty without a partial layer (every layer tiles the perimeter once).
    pub fn beyond(&self) -> Vec<(usize, Segment)> {
        let mut stretches: Vec<(usize, Segment)> = Vec::new();
        for a in self.assignments.iter().filter(|a| a.layer == self.layers) {
            let segment = *a.law.segment();
            match stretches.last_mut() {
                Some((side, last)) if *side == a.side && last.right == segment.left => {
                    last.right = segment.right
                }
                _ => stretches.push((a.side, segment)),
            }
        }
        stretches
    }

    /// The largest intruder-sample age every assignment tolerates (the minimum of
    /// [`Assignment::max_latency`]), with the assignment that sets it; `None` without any.
    pub fn max_latency(&self) -> Option<(f64, &Assignment)> {
        self.assignments.iter().map(|a| (a.max_latency(), a)).min_by(|a, b| a.0.total_cmp(&b.0))
    }
}

/// A stretch of a side that no defender of a layer covers with the guarantee.
#[derive(Debug, Clone, PartialEq)]
pub struct Uncovered {
    pub layer: usize,
    pub side: usize,
    pub segment: Segment,
    /// The capacity that would be needed, beyond what is assigned, to cover it: one more
    /// defender with `ℓ* > shortfall` and `2s <= shortfall` would (it is the stretch's
    /// length, as the defenders already there keep their stretches).
    pub shortfall: f64,
}

/// How the defenders without a placement were allocated.
#[derive(Debug, Clone, PartialEq)]
pub struct Search {
    pub method: Method,
    /// Gaps the explicit placements left.
    pub gaps: usize,
    /// Defenders that could hold some length of some gap.
    pub candidates: usize,
    /// The smallest margin over the gaps, when every gap is covered.
    pub margin: Option<f64>,
    /// No allocation of these defenders has a smallest margin above this: the optimum itself
    /// after an exhaustive search, and at most 0 when no allocation covers every gap. `None`
    /// when there are fewer usable defenders than gaps.
    pub bound: Option<f64>,
}

/// Which search produced the allocation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Exhaustive branch and bound: the allocation is optimal.
    Exact { nodes: u64 },
    /// Greedy and local moves; `exact_gave_up` when the exact search ran out of nodes.
    Heuristic { exact_gave_up: bool },
}

/// Why no plan can be made from the input (as opposed to an infeasible plan, which is a
/// [`Plan`] with `feasible == false`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error("{0}")]
    Invalid(String),
}

/// Plans `scenario` in `intruder.simultaneous` layers (and the partial one after them with
/// `intruder.partial_layer`), with every intruder where its motion starts, for the timing
/// budget of its `[control]` (if it has one).
pub fn plan(scenario: &Scenario) -> Result<Plan, PlanError> {
    let request = Request {
        polygon: &scenario.polygon,
        limits: &scenario.limits,
        fleet: &scenario.defenders,
        intruders: &scenario.intruder_starts(),
        control: scenario.control,
        layering: scenario.layering(),
    };
    plan_layers(&request)
}

/// What the planner is asked: a fleet on a polygon against intruders of these limits,
/// starting at `intruders` (empty when unknown), for agents with the timing budget `control`
/// (`None`: the paper's continuous-time law), in the layers of `layering`: its complete covers,
/// and with a partial layer the defenders the covers do not need to keep its `cover_margin`
/// (`None`: the best smallest margin their search reaches; [`partial`]).
#[derive(Debug, Clone, Copy)]
pub struct Request<'a> {
    pub polygon: &'a Polygon,
    pub limits: &'a IntruderLimits,
    pub fleet: &'a [DefenderSpec],
    pub intruders: &'a [Vec2],
    pub control: Option<Budget>,
    pub layering: Layering,
}

/// Plans `request`; when its layers cannot all be made, also finds how many can
/// ([`Plan::guaranteed`]), by planning the same fleet in fewer layers.
pub fn plan_layers(request: &Request) -> Result<Plan, PlanError> {
    let mut plan = plan_once(request)?;
    if !plan.feasible {
        let with = |covers| Request { layering: Layering { covers, ..request.layering }, ..*request };
        plan.guaranteed = (1..request.layering.covers)
            .rev()
            .find(|&fewer| plan_once(&with(fewer)).is_ok_and(|p| p.feasible))
            .unwrap_or(0);
    }
    Ok(plan)
}

/// Plans `fleet` on `polygon` for the paper's continuous-time law; `intruder_at` is the
/// intruder's position at `t = 0`, if known.
pub fn plan_fleet(
    polygon: &Polygon,
    limits: &IntruderLimits,
    fleet: &[DefenderSpec],
    intruder_at: Option<Vec2>,
) -> Result<Plan, PlanError> {
    plan_fleet_with_control(polygon, limits, fleet, intruder_at, None)
}

/// Plans `fleet` on `polygon` for agents with the timing budget `control` (`None`: the
/// paper's continuous-time law, as [`plan_fleet`]).
pub fn plan_fleet_with_control(
    polygon: &Polygon,
    limits: &IntruderLimits,
    fleet: &[DefenderSpec],
    intruder_at: Option<Vec2>,
    control: Option<Budget>,
) -> Result<Plan, PlanError> {
    let intruders: Vec<Vec2> = intruder_at.into_iter().collect();
    plan_layers(&Request {
        polygon,
        limits,
        fleet,
        intruders: &intruders,
        control,
        layering: Layering::covers(1),
    })
}

/// One plan of `request`, with [`Plan::guaranteed`] as `layers` or 0 by its verdict.
fn plan_once(request: &Request) -> Result<Plan, PlanError> {
    let Request { polygon, limits, fleet, intruders, control, layering } = *request;
    let Layering { covers: layers, partial, cover_margin } = layering;
    if layers == 0 {
        return Err(PlanError::Invalid("a plan needs at least one layer".to_string()));
    }
    let mut ids = std::collections::HashSet::new();
    if let Some(twice) = fleet.iter().find(|spec| !ids.insert(spec.id.as_str())) {
        return Err(PlanError::Invalid(format!("defender id {} appears twice in the fleet", twice.id)));
    }
    let budget = control.as_ref();
    let (fixed, gaps) = explicit::fixed(polygon, limits, fleet, budget, layering.count())?;
    let (gaps, partial_gaps): (Vec<_>, Vec<_>) = gaps.into_iter().partition(|g| g.layer < layers);
    let mut assignments = Vec::with_capacity(fleet.len());
    for f in &fixed {
        let given = fleet[f.index].placement.and_then(|p| p.position);
        let place = Place { layer: f.layer, side: f.side, given, explicit: true };
        assignments.push(assignment(&fleet[f.index], place, f.law, intruders, control));
    }
    let auto: Vec<usize> = (0..fleet.len()).filter(|&i| fleet[i].placement.is_none()).collect();
    for &i in &auto {
        control::check_span(&fleet[i], limits, budget)?;
    }
    let absolute_guard = 1e-12 * polygon_scale(polygon);
    let lengths: Vec<f64> = gaps.iter().map(|g| g.length()).collect();
    let longest = gaps.iter().chain(&partial_gaps).map(|g| g.length()).fold(0.0, f64::max);
    let candidate = |i: usize| {
        let capacity = control::capacity(&fleet[i], limits, budget);
        Candidate::new(capacity, fleet[i].params.s(), absolute_guard)
    };
    let (usable, candidates): (Vec<usize>, Vec<Candidate>) = auto
        .iter()
        .map(|&i| (i, candidate(i)))
        .filter(|(_, c)| c.best_margin() > 0.0 && c.min_length <= longest)
        .unzip();
    let problem = Problem { lengths: &lengths, candidates: &candidates };
    let gap_layers: Vec<usize> = gaps.iter().map(|g| g.layer).collect();
    let spares = if partial { Spares::Partial } else { Spares::Margins };
    let (mut allocation, search) =
        layers::better(&problem, allocate::allocate(&problem, spares), &gap_layers, layers, spares);
    let floor = partial::floor(cover_margin.unwrap_or_else(|| allocation.min_margin(&problem)));
    let search = if partial {
        partial::trim(&problem, &mut allocation, floor);
        let margin = Some(allocation.min_margin(&problem)).filter(|&m| m > 0.0);
        search.map(|s| Search { margin, ..s })
    } else {
        search
    };
    let mut uncovered = Vec::new();
    for (gap, load) in gaps.iter().zip(&allocation.loads) {
        let (pieces, rest) = build::lay_out(polygon, gap, load, &candidates);
        for piece in pieces {
            let spec = &fleet[usable[piece.candidate]];
            let place = Place { layer: gap.layer, side: gap.side, given: None, explicit: false };
            assignments.push(planned(spec, piece.segment, place, request)?);
        }
        uncovered.extend(rest);
    }
    let mut pool = allocation.pool;
    for placed in partial::lay_out(polygon, &partial_gaps, &candidates, &mut pool, floor) {
        let spec = &fleet[usable[placed.piece.candidate]];
        let place =
            Place { layer: layers, side: partial_gaps[placed.gap].side, given: None, explicit: false };
        let a = planned(spec, placed.piece.segment, place, request)?;
        // A stretch is guaranteed only from a safe start: a defender that would not start
        // inside its safe set stays unused rather than hold a stretch the plan cannot promise.
        if a.initially_safe {
            assignments.push(a);
        }
    }
    assignments.sort_by(|a, b| {
        let along = |x: &Assignment| polygon.side(x.side).along(&x.law.segment().left);
        (a.layer, a.side).cmp(&(b.layer, b.side)).then(along(a).total_cmp(&along(b)))
    });
    let assigned: std::collections::HashSet<&str> = assignments.iter().map(|a| a.defender.as_str()).collect();
    let unused = fleet
        .iter()
        .filter(|spec| !assigned.contains(spec.id.as_str()))
        .map(|spec| spec.id.clone())
        .collect();
    let feasible = uncovered.is_empty() && assignments.iter().all(|a| a.initially_safe);
    let guaranteed = if feasible { layers } else { 0 };
    let intruders = intruders.to_vec();
    let fleet = fleet
        .iter()
        .map(|spec| FleetMember {
            defender: spec.id.clone(),
            capacity: control::capacity(spec, limits, budget),
            any_law_limit: control::any_law_limit(spec, limits),
        })
        .collect();
    Ok(Plan {
        feasible,
        limits: *limits,
        assignments,
        uncovered,
        unused,
        intruders,
        layers,
        guaranteed,
        partial,
        search,
        control,
        fleet,
    })
}

/// What the defenders beyond the covers' needs are for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Spares {
    /// Each joins the weakest gap whose margin it raises ([`fill`]).
    Margins,
    /// They are left in the pool, for the partial layer ([`partial`]).
    Partial,
}

/// The size of the polygon's coordinates, for the rounding guard.
fn polygon_scale(polygon: &Polygon) -> f64 {
    polygon.vertices().iter().map(|v| v.abs().max()).fold(1.0, f64::max)
}

/// Where an assignment goes: its layer and side, the position the scenario gives (if any),
/// and whether the scenario fixed the stretch.
struct Place {
    layer: usize,
    side: usize,
    given: Option<Vec2>,
    explicit: bool,
}

/// The assignment of `spec` to the planner's stretch `segment` at `place`.
fn planned(
    spec: &DefenderSpec,
    segment: Segment,
    place: Place,
    request: &Request,
) -> Result<Assignment, PlanError> {
    let Request { limits, intruders, control, .. } = *request;
    let law = control::bind(segment, spec, *limits, control.as_ref()).map_err(|e| {
        PlanError::Invalid(format!("defender {}: internal planner error, invalid stretch: {e}", spec.id))
    })?;
    Ok(assignment(spec, place, law, intruders, control))
}

fn assignment(
    spec: &DefenderSpec,
    place: Place,
    bound: control::Bound,
    intruders: &[Vec2],
    budget: Option<Budget>,
) -> Assignment {
    let Place { layer, side, given, explicit } = place;
    let control::Bound { law, accel } = bound;
    let position = given.unwrap_or_else(|| law.best_position_against(intruders));
    // A defender starts at rest: the acceleration-limited barriers (D3) carry its lags at 0.
    let agent_law = accel.map_or(Law::Nominal(law), Law::Accel);
    let at_rest = |x_a: &Vec2| agent_law.barriers(&position, barrier::VelocityBounds::AT_REST, x_a);
    let initially_safe = intruders.iter().all(|x_a| at_rest(x_a).in_safe_set());
    Assignment {
        defender: spec.id.clone(),
        layer,
        side,
        law,
        position,
        capacity: spec.params.capacity(law.limits()),
        explicit,
        initially_safe,
        budget,
        accel,
        accel_capacity: control::accel_capacity(spec, law.limits(), budget.as_ref()).and_then(|c| c.length),
        any_law_limit: control::any_law_limit(spec, law.limits()),
    }
}

/// The capacity a plan respects for `spec` with the timing budget `control`: `ℓ*_a` (D10) for
/// an acceleration-limited defender, the robust `ℓ*(v_D, s, τ + Δt)` (R11) with a budget, `ℓ*`
/// (25) without; `None` when unbounded. What a re-plan may stretch a deployed defender to.
pub fn capacity(spec: &DefenderSpec, limits: &IntruderLimits, control: Option<&Budget>) -> Option<f64> {
    control::capacity(spec, limits, control)
}

/// The longest stretch of at most `up_to` m on which `spec` runs a law, under the plan's
/// budget `control`, that tolerates the loop `need` (its commands' measured age at effect and
/// hold); `None` when no stretch does. How far a re-plan may stretch a defender whose loop is
/// measured: a longer lease would be `late` from its first command.
pub fn longest_tolerating(
    spec: &DefenderSpec,
    limits: &IntruderLimits,
    control: Option<&Budget>,
    need: &barrier::Tolerance,
    up_to: f64,
) -> Option<f64> {
    control::longest_tolerating(spec, limits, control, need, up_to)
}

/// A duration in seconds, for a message or a table, in milliseconds (by [`fmt_num`]).
pub fn fmt_ms(seconds: f64) -> String {
    format!("{} ms", fmt_num(1e3 * seconds))
}

/// A number for a message or a table: at most four decimals, trailing zeros dropped (and
/// scientific notation below 0.001).
pub fn fmt_num(x: f64) -> String {
    if x != 0.0 && x.abs() < 1e-3 {
        return format!("{x:.2e}");
    }
    let s = format!("{x:.4}");
    let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.') } else { &s };
    if s == "-0" {
        "0".to_string()
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod robust_tests;

#[cfg(test)]
mod layer_tests;

#[cfg(test)]
mod partial_tests;

#[cfg(test)]
mod accel_tests;

#[cfg(test)]
mod fit_tests;
