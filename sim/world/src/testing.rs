//! Hand-built polygons and plans for the unit tests, so that they do not depend on the
//! planner.

use barrier::{DefenderParams, GuardLaw, IntruderLimits, Polygon, Segment, Vec2};
use planner::{Assignment, MotionSpec, Plan};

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
    let law = GuardLaw::new(Segment::new(from, to), params, limits, None).expect("test stretches are held");
    Assignment {
        defender: id.to_string(),
        layer: 0,
        side,
        law,
        position,
        capacity: params.capacity(&limits),
        explicit: true,
        // The planner's verdict; the simulator judges initial safety from the barriers itself.
        initially_safe: true,
        budget: None,
        accel: None,
        accel_capacity: None,
        any_law_limit: None,
    }
}

pub fn plan(assignments: Vec<Assignment>) -> Plan {
    Plan {
        feasible: true,
        limits: limits(),
        assignments,
        uncovered: vec![],
        unused: vec![],
        intruders: vec![],
        layers: 1,
        guaranteed: 1,
        partial: false,
        search: None,
        control: None,
        fleet: vec![],
    }
}

/// The square's bottom side held by one defender (`v_D = 8.5`, `s = 0.5`) starting at `x`.
pub fn bottom_plan(x: f64) -> Plan {
    plan(vec![assignment("d1", 0, v(0.0, 0.0), v(4.0, 0.0), (8.5, 0.5), v(x, 0.0))])
}

/// The Fig. 2 polygon (paper-notes 1).
pub fn paper_polygon() -> Polygon {
    Polygon::new(vec![v(-6.0, 5.196152), v(-3.0, 0.0), v(3.0, 0.0), v(6.0, 5.196152), v(0.0, 3.464102)])
        .expect("the corrected Fig. 2 polygon is valid")
}

/// The paper's assignment of Table I (paper-notes 2), each defender at the midpoint of its
/// stretch, as in the caption of Fig. 2.
pub fn paper_plan() -> Plan {
    let p = paper_polygon();
    let vertex = |k: usize| p.vertices()[k];
    let on = |k: usize, along: f64| p.side(k).point_at(along);
    let piece = |id: &str, k: usize, from: f64, to: f64, params: (f64, f64)| {
        let (a, b) = (on(k, from), on(k, to));
        assignment(id, k, a, b, params, (a + b) / 2.0)
    };
    let side3 = p.side(3).length();
    plan(vec![
        assignment("d1", 0, vertex(0), vertex(1), (8.5, 0.5), (vertex(0) + vertex(1)) / 2.0),
        piece("d2", 1, 0.0, 3.0, (7.0, 0.5)),
        piece("d3", 1, 3.0, 6.0, (7.0, 0.5)),
        piece("d4", 2, 0.0, 2.0, (5.5, 0.5)),
        piece("d5", 2, 2.0, 4.0, (5.5, 0.5)),
        piece("d6", 2, 4.0, 6.0, (5.5, 0.5)),
        assignment("d7", 4, vertex(4), vertex(0), (5.5, 1.5), (vertex(4) + vertex(0)) / 2.0),
        piece("d8", 3, side3 - 4.2, side3, (5.5, 1.0)),
        piece("d9", 3, 0.0, side3 - 4.2, (5.5, 0.5)),
    ])
}

/// The paper's intruder (paper-notes 3).
pub fn paper_intruder() -> MotionSpec {
    MotionSpec::Lissajous {
        amplitude: [5.0, 5.0],
        frequency: [5.0, 6.0],
        center: v(0.0, 2.7713),
        theta0: 0.23,
        speed: 10.0,
    }
}
