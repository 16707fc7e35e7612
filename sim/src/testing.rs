//! Hand-built polygons and plans for the unit tests, so that they do not depend on the
//! planner.

use barrier::{DefenderParams, GuardLaw, IntruderLimits, Polygon, Segment, Vec2};
use coordinator::{Assignment, Plan};

pub fn v(x: f64, y: f64) -> Vec2 {
    Vec2::new(x, y)
}

/// The 4 x 4 square, counter-clockwise; side 0 is the bottom, from (0, 0) to (4, 0).
pub fn square() -> Polygon {
    Polygon::new(vec![v(0.0, 0.0), v(4.0, 0.0), v(4.0, 4.0), v(0.0, 4.0)]).expect("a square is a polygon")
}

/// `v_A = 10`, `ε = 0.001`, as in the paper.
pub fn limits() -> IntruderLimits {
    IntruderLimits::new(10.0, 0.001).expect("the paper's intruder limits are valid")
}

/// Defender `id` with speed `v_d` and guard `s` on `from -> to` of `side`, starting at
/// `position`, with the gain (63).
pub fn assignment(
    id: &str,
    side: usize,
    from: Vec2,
    to: Vec2,
    (v_d, s): (f64, f64),
    position: Vec2,
) -> Assignment {
    let limits = limits();
    let params = DefenderParams::new(v_d, s, &limits).expect("test defender parameters are valid");
    let law = GuardLaw::new(Segment::new(from, to), params, limits, None).expect("test subsegments are held");
    Assignment {
        defender: id.to_string(),
        side,
        law,
        position,
        capacity: params.capacity(&limits),
        explicit: true,
    }
}

pub fn plan(assignments: Vec<Assignment>) -> Plan {
    Plan { feasible: true, limits: limits(), assignments, uncovered: vec![], unused: vec![] }
}

/// The square's bottom side held by one defender (`v_D = 8.5`, `s = 0.5`) starting at `x`.
pub fn bottom_plan(x: f64) -> Plan {
    plan(vec![assignment("d1", 0, v(0.0, 0.0), v(4.0, 0.0), (8.5, 0.5), v(x, 0.0))])
}
