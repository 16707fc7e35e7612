//! The placements a scenario fixes: checked against (64) (and, with a `[control]` budget,
//! against the robust capacity and the gain window, [`super::control`]), against each other,
//! and turned into the *gaps* (intervals of sides) they leave for the planner.

use barrier::robust::Budget;
use barrier::{IntruderLimits, ParamError, Polygon, Segment};

use super::{control, fmt_num, PlanError};
use crate::scenario::COORDINATE_TOLERANCE;
use crate::DefenderSpec;

/// Part of side `side` from arc length `from` to `to` (from vertex `side`), in layer `layer`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Gap {
    pub layer: usize,
    pub side: usize,
    pub from: f64,
    pub to: f64,
}

impl Gap {
    pub fn length(&self) -> f64 {
        self.to - self.from
    }
}

/// A fixed placement, validated: fleet index, layer, side, and the law on its stretch.
#[derive(Debug, Clone)]
pub(crate) struct Fixed {
    pub index: usize,
    pub layer: usize,
    pub side: usize,
    pub law: control::Bound,
}

/// Validates every explicit placement of `fleet` and returns them with the gaps they leave in
/// each of the `layers` layers (layer by layer, side by side). Ends closer than a billionth of
/// the side's length count as shared (rounding), so two placements given with the same
/// endpoint leave no gap. Placements of different layers may overlap; of one layer, not.
pub(crate) fn fixed(
    polygon: &Polygon,
    limits: &IntruderLimits,
    fleet: &[DefenderSpec],
    budget: Option<&Budget>,
    layers: usize,
) -> Result<(Vec<Fixed>, Vec<Gap>), PlanError> {
    let mut fixed = Vec::new();
    let sides = polygon.side_count();
    let mut per_side: Vec<Vec<(f64, f64, usize)>> = vec![Vec::new(); sides * layers];
    for (index, spec) in fleet.iter().enumerate() {
        let Some(placement) = &spec.placement else { continue };
        let layer = placement.layer;
        if layer >= layers {
            return Err(PlanError::Invalid(format!(
                "defender {}: layer {layer} does not exist (the plan has {layers} layer(s))",
                spec.id
            )));
        }
        let (side, from, to, segment) = on_side(polygon, spec, placement.side, &placement.segment)?;
        let law =
            control::bind(segment, spec, *limits, budget).map_err(|e| match control::param_error(&e) {
                Some(p) => length_error(spec, limits, p),
                None => control::placement_error(spec, limits, budget, segment.length(), &e),
            })?;
        per_side[layer * sides + side].push((from, to, index));
        fixed.push(Fixed { index, layer, side, law });
    }
    let mut gaps = Vec::new();
    for (slot, intervals) in per_side.iter_mut().enumerate() {
        let (layer, side) = (slot / sides, slot % sides);
        let in_layer = if layers > 1 { format!(" in layer {layer}") } else { String::new() };
        intervals.sort_by(|a, b| a.0.total_cmp(&b.0));
        let length = polygon.side(side).length();
        let rounding = 1e-9 * length.max(1.0);
        let mut reached = 0.0;
        let mut last: Option<usize> = None;
        for &(from, to, index) in intervals.iter() {
            if from < reached - rounding {
                let previous = last.map_or("", |i| fleet[i].id.as_str());
                return Err(PlanError::Invalid(format!(
                    "defenders {previous} and {} overlap on side {side}{in_layer} (from {} to {} along it)",
                    fleet[index].id,
                    fmt_num(from),
                    fmt_num(reached)
                )));
            }
            if from - reached > rounding {
                gaps.push(Gap { layer, side, from: reached, to: from });
            }
            reached = to;
            last = Some(index);
        }
        if length - reached > rounding {
            gaps.push(Gap { layer, side, from: reached, to: length });
        }
    }
    Ok((fixed, gaps))
}

/// The placement's side, its ends' arc lengths on it, and the segment oriented like it.
fn on_side(
    polygon: &Polygon,
    spec: &DefenderSpec,
    side: usize,
    segment: &Segment,
) -> Result<(usize, f64, f64, Segment), PlanError> {
    let id = &spec.id;
    if side >= polygon.side_count() {
        return Err(PlanError::Invalid(format!(
            "defender {id}: placement side {side} does not exist (the perimeter has {} sides)",
            polygon.side_count()
        )));
    }
    let edge = polygon.side(side);
    let off = [segment.left, segment.right].iter().any(|p| edge.distance_to(p) > COORDINATE_TOLERANCE);
    if off {
        return Err(PlanError::Invalid(format!("defender {id}: placement segment is not on side {side}")));
    }
    let (a, b) = (edge.along(&segment.left), edge.along(&segment.right));
    let oriented = if a <= b { *segment } else { Segment::new(segment.right, segment.left) };
    Ok((side, a.min(b), a.max(b), oriented))
}

/// The message for a stretch that (64) refuses, naming the defender, `ℓ` and `ℓ*`.
fn length_error(spec: &DefenderSpec, limits: &IntruderLimits, err: &ParamError) -> PlanError {
    let id = &spec.id;
    let message = match *err {
        ParamError::OverCapacity { length, capacity } => format!(
            "defender {id}: stretch length {} is not below its capacity l* = {} (64); shorten it or add a defender",
            fmt_num(length),
            fmt_num(capacity)
        ),
        ParamError::StretchTooShort { length, min } => format!(
            "defender {id}: stretch length {} is shorter than its span 2s = {} (64)",
            fmt_num(length),
            fmt_num(min)
        ),
        _ => format!(
            "defender {id}: {err} (capacity l* = {})",
            spec.params.capacity(limits).map_or("unbounded".to_string(), fmt_num)
        ),
    };
    PlanError::Invalid(message)
}
