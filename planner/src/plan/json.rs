//! The `plan --json` report of the interface contract (`docs/design.md`, Part B), as serde
//! types, so that `perimeter plan`, the coordinator service and `status` print the same thing.
//!
//! The contract's fields come first and keep their names; the others are additions the
//! contract allows (optional for a reader).

use barrier::robust::bounds;
use serde::{Deserialize, Serialize};

use super::{Assignment, Method, Plan, Search, Uncovered};

/// The whole report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanReport {
    pub feasible: bool,
    pub intruder: IntruderReport,
    pub assignments: Vec<AssignmentReport>,
    pub uncovered: Vec<StretchReport>,
    pub unused: Vec<String>,
    /// Added: the smallest `1 - ℓ/ℓ*` over the assignments.
    pub margin: Option<f64>,
    /// Added: how the planner placed the defenders without a placement.
    pub search: Option<SearchReport>,
    /// Added: the scenario's `[control]` budget the plan was made for, `null` for the paper's
    /// continuous-time law.
    pub control: Option<PlannedBudget>,
    /// Added: the largest intruder-sample age, in seconds, that every assignment tolerates
    /// (the least of their `max_latency`), at `control.period`, or as `Δt -> 0` when
    /// `control` is `null` (then it is the sum `τ + Δt` tolerated). `null` without any
    /// assignment.
    pub max_latency: Option<f64>,
    /// Added: `intruder.simultaneous`, the number of layers the plan was asked for (each a
    /// complete cover; `docs/multi-intruder.md`).
    #[serde(default = "one")]
    pub layers: usize,
    /// Added: how many intruders at once the fleet guarantees: `layers` when feasible, else the
    /// most layers a plan of this fleet makes feasible (0: not even one).
    #[serde(default)]
    pub guaranteed: usize,
    /// Added: whether the plan has a partial layer (`intruder.partial_layer`): layer `layers`,
    /// made of the defenders the covers do not need.
    #[serde(default)]
    pub partial_layer: bool,
    /// Added: the stretches covered more than `layers` times (the partial layer's, adjacent
    /// stretches joined), where one intruder more is still guaranteed. Empty without a
    /// partial layer: every layer then tiles the perimeter once.
    #[serde(default)]
    pub beyond: Vec<CoveredReport>,
    /// Added (dynamics): what the whole fleet could hold against what the covers need.
    #[serde(default)]
    pub fleet: Option<FleetReport>,
}

/// What the whole fleet could hold, used or not, against what the plan's covers need, in
/// metres (docs/robust-control.md sections 15 and 17).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FleetReport {
    /// The perimeter's length times the number of complete covers.
    pub needed: f64,
    /// The sum of the capacities the plan respects (`null`: some defender is unbounded).
    pub capacity: Option<f64>,
    /// The sum of what each defender can guarantee alone under ANY law, (D13) (`null`: some
    /// defender has no such bound). Below `needed`, no plan of this fleet can hold the
    /// perimeter, whatever its law.
    pub any_law: Option<f64>,
}

/// A stretch of one side.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CoveredReport {
    pub side: usize,
    pub from: [f64; 2],
    pub to: [f64; 2],
    pub length: f64,
}

fn one() -> usize {
    1
}

/// The timing budget of a plan, in seconds (`docs/robust-control.md`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannedBudget {
    /// `Δt`, the largest time between two commands.
    pub period: f64,
    /// `τ`, the largest age of an intruder sample a command may be computed from.
    pub latency_budget: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IntruderReport {
    pub max_speed: f64,
    pub epsilon: f64,
    /// Added: the initial position the detection check used, when known (the first
    /// intruder's).
    pub position: Option<[f64; 2]>,
    /// Added: every intruder's initial position the detection check used, the first one's
    /// first (empty when unknown).
    #[serde(default)]
    pub starts: Vec<[f64; 2]>,
    /// Added (dynamics): `intruder.position_error`, the tracker's accuracy, m.
    #[serde(default)]
    pub position_error: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AssignmentReport {
    pub defender: String,
    /// Added: the layer (`0..layers`) whose cover this stretch is part of; `layers` for the
    /// partial layer.
    #[serde(default)]
    pub layer: usize,
    pub side: usize,
    pub from: [f64; 2],
    pub to: [f64; 2],
    pub length: f64,
    /// `ℓ*` (25), `null` when `v_D = v_A`.
    pub capacity: Option<f64>,
    /// The gain in use: the bound (63), or with a `[control]` budget the lower end of the
    /// robust window `2/((23) - 2τ)` (R4); for an acceleration-limited defender, the lower end
    /// of its window (D8).
    pub gamma: f64,
    /// `d_LR` (55); (D12) for an acceleration-limited defender.
    pub detection_distance: f64,
    pub position: [f64; 2],
    /// Added: `v_D` and `s`.
    pub max_speed: f64,
    pub guard: f64,
    /// Added: `1 - ℓ/ℓ*` (1 when unbounded).
    pub margin: f64,
    /// Added: whether the scenario fixed the stretch.
    pub explicit: bool,
    /// Added: both barriers non-negative at `t = 0` (the detection condition (53)-(54)).
    pub initially_safe: bool,
    /// Added: `[h_L, h_R]` at `t = 0`, when the intruder's position is known; with several
    /// intruders, the least `h_L` and the least `h_R` over their starts.
    pub barriers: Option<[f64; 2]>,
    /// Added: the capacity the plan respects, `ℓ*(v_D, s, τ + Δt)` (R11) for the plan's
    /// budget; equal to `capacity` without one; `ℓ*_a` (D10) for an acceleration-limited
    /// defender; `null` when unbounded. `margin` is against it.
    pub robust_capacity: Option<f64>,
    /// Added: the upper end `1/Δt` (R5) of the gain window (`1/(2Δt)` (D8) for an
    /// acceleration-limited defender), `null` without a budget.
    pub gamma_max: Option<f64>,
    /// Added: the largest intruder-sample age this stretch tolerates, in seconds, (R15) at
    /// the plan's period, or as `Δt -> 0` without a budget (then `δ_max(ℓ)` (R14)).
    pub max_latency: f64,
    /// Added: what the law's guarantee tolerates of the loop, in seconds: `age`, the largest age
    /// of the intruder sample behind a command when it takes effect, and `hold`, the longest a
    /// command may act (`{"age": 0, "hold": 1/γ}` for the paper's law, the budget `τ`, `Δt` for
    /// the robust one). The lease carries it; outside it the stretch is alarmed as `late`.
    pub tolerance: barrier::Tolerance,
    /// Added (dynamics): the robot's `max_accel`, m/s^2; `null` for the paper's instant
    /// velocity.
    #[serde(default)]
    pub max_accel: Option<f64>,
    /// Added (dynamics): the cruise speed `v_c` the acceleration-limited law commands at most
    /// (D11), m/s; `null` without `max_accel`.
    #[serde(default)]
    pub cruise_speed: Option<f64>,
    /// Added (dynamics): the longest stretch this defender can guarantee alone under ANY
    /// law (D13); `null` when the dash gives no bound.
    #[serde(default)]
    pub any_law_limit: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StretchReport {
    /// Added: the layer whose cover misses this stretch.
    #[serde(default)]
    pub layer: usize,
    pub side: usize,
    pub from: [f64; 2],
    pub to: [f64; 2],
    pub length: f64,
    /// Added: the length one more defender would have to hold (`ℓ* >` it, `2s <=` it).
    pub shortfall: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SearchReport {
    /// `"exact"` or `"heuristic"`.
    pub method: String,
    /// Nodes of the exact search, when it was exhaustive.
    pub nodes: Option<u64>,
    /// Whether the exact search was tried and ran out of nodes.
    pub exact_gave_up: bool,
    pub gaps: usize,
    pub candidates: usize,
    /// The smallest margin over the gaps, when all are covered.
    pub margin: Option<f64>,
    /// No allocation can have a smallest margin above this (see [`Search::bound`]).
    pub bound: Option<f64>,
}

fn xy(p: &barrier::Vec2) -> [f64; 2] {
    [p.x, p.y]
}

impl From<&Plan> for PlanReport {
    fn from(plan: &Plan) -> Self {
        let assignments: Vec<AssignmentReport> =
            plan.assignments.iter().map(|a| AssignmentReport::new(a, &plan.intruders)).collect();
        let margin = assignments.iter().map(|a| a.margin).reduce(f64::min);
        let max_latency = assignments.iter().map(|a| a.max_latency).reduce(f64::min);
        let covers = plan.assignments.iter().filter(|a| a.layer < plan.layers).map(|a| a.law.length());
        let needed = covers.chain(plan.uncovered.iter().map(|s| s.segment.length())).sum();
        let fleet = (!plan.fleet.is_empty()).then(|| FleetReport {
            needed,
            capacity: plan.fleet.iter().map(|m| m.capacity).sum(),
            any_law: plan.fleet.iter().map(|m| m.any_law_limit).sum(),
        });
        PlanReport {
            feasible: plan.feasible,
            intruder: IntruderReport {
                max_speed: plan.limits.v_a(),
                epsilon: plan.limits.epsilon(),
                position: plan.intruders.first().map(xy),
                starts: plan.intruders.iter().map(xy).collect(),
                position_error: plan.control.map_or(0.0, |b| b.intruder_error()),
            },
            assignments,
            uncovered: plan.uncovered.iter().map(StretchReport::from).collect(),
            unused: plan.unused.clone(),
            margin,
            search: plan.search.as_ref().map(SearchReport::from),
            control: plan.control.map(|b| PlannedBudget { period: b.period(), latency_budget: b.latency() }),
            max_latency,
            layers: plan.layers,
            guaranteed: plan.guaranteed,
            partial_layer: plan.partial,
            beyond: plan
                .beyond()
                .iter()
                .map(|(side, s)| CoveredReport {
                    side: *side,
                    from: xy(&s.left),
                    to: xy(&s.right),
                    length: s.length(),
                })
                .collect(),
            fleet,
        }
    }
}

impl AssignmentReport {
    fn new(a: &Assignment, intruders: &[barrier::Vec2]) -> Self {
        let segment = a.law.segment();
        let defender = a.law.defender();
        let law = a.agent_law();
        let at_rest = |x_a| law.barriers(&a.position, barrier::VelocityBounds::AT_REST, x_a);
        let gamma_max = match a.accel {
            Some(_) => a.budget.map(|b| barrier::dynamics::bounds::accel_gain_upper_bound(b.period())),
            None => a.budget.map(|b| bounds::gain_upper_bound(b.period())),
        };
        Self {
            defender: a.defender.clone(),
            layer: a.layer,
            side: a.side,
            from: xy(&segment.left),
            to: xy(&segment.right),
            length: a.law.length(),
            capacity: a.capacity,
            gamma: a.law.gamma(),
            detection_distance: a.accel.map_or(a.law.detection_distance(), |l| l.detection_distance()),
            position: xy(&a.position),
            max_speed: a.top_speed(),
            guard: defender.s(),
            margin: a.margin(),
            explicit: a.explicit,
            initially_safe: a.initially_safe,
            barriers: intruders.iter().map(at_rest).fold(None, |least, b| {
                let [l, r] = least.unwrap_or([f64::INFINITY; 2]);
                Some([l.min(b.h_l), r.min(b.h_r)])
            }),
            robust_capacity: a.robust_capacity(),
            gamma_max,
            max_latency: a.max_latency(),
            tolerance: a.tolerance(),
            max_accel: a.max_accel(),
            cruise_speed: a.accel.map(|l| l.cruise_speed()),
            any_law_limit: a.any_law_limit,
        }
    }
}

impl From<&Uncovered> for StretchReport {
    fn from(s: &Uncovered) -> Self {
        Self {
            layer: s.layer,
            side: s.side,
            from: xy(&s.segment.left),
            to: xy(&s.segment.right),
            length: s.segment.length(),
            shortfall: s.shortfall,
        }
    }
}

impl From<&Search> for SearchReport {
    fn from(s: &Search) -> Self {
        let (method, nodes, exact_gave_up) = match s.method {
            Method::Exact { nodes } => ("exact", Some(nodes), false),
            Method::Heuristic { exact_gave_up } => ("heuristic", None, exact_gave_up),
        };
        Self {
            method: method.to_string(),
            nodes,
            exact_gave_up,
            gaps: s.gaps,
            candidates: s.candidates,
            margin: s.margin,
            bound: s.bound,
        }
    }
}
