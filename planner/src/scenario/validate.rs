//! From the file's raw structs to a [`Scenario`]: every number finite, every parameter inside
//! the paper's assumptions, every placement on one side of the polygon. Each check fails with
//! one sentence that names the field (and the defender) at fault.

use std::collections::HashMap;
use std::path::Path;

use barrier::robust::Budget;
use barrier::{DefenderParams, IntruderLimits, Polygon, Segment, Vec2};

use super::raw::{
    RawControl, RawDefender, RawExtraIntruder, RawMotion, RawPincerEnd, RawPoint, RawScenario, RawSegment,
    RawSim,
};
use super::{
    DefenderSpec, ExtraIntruder, Layering, MotionSpec, PincerEnd, Placement, Scenario, SimSettings,
    COORDINATE_TOLERANCE, FIRST_INTRUDER,
};

/// The paper's run (Sec. V): 10 s at a 0.1 ms step.
const DEFAULT_SIM: SimSettings = SimSettings { duration: 10.0, dt: 0.0001 };

/// `base` is the directory the files a scenario names are relative to.
pub(super) fn scenario(raw: RawScenario, base: &Path) -> Result<Scenario, String> {
    let limits = intruder_limits(raw.intruder.max_speed, raw.intruder.epsilon)?;
    let motion = raw.intruder.motion.map(|m| motion(m, &limits, base, "intruder.motion")).transpose()?;
    let simultaneous = simultaneous(raw.intruder.simultaneous)?;
    let partial_layer = raw.intruder.partial_layer.unwrap_or(false);
    let cover_margin = cover_margin(raw.intruder.cover_margin, partial_layer)?;
    let layers = Layering { covers: simultaneous, partial: partial_layer, cover_margin };
    let extra = extra_intruders(raw.intruder.extra, motion.is_some(), &limits, base)?;
    check_pincer_pairs(motion.as_ref(), &extra)?;
    let vertices = raw
        .perimeter
        .vertices
        .iter()
        .enumerate()
        .map(|(k, v)| point(&format!("perimeter.vertices[{k}]"), *v))
        .collect::<Result<Vec<_>, _>>()?;
    let polygon = Polygon::new(vertices).map_err(|e| format!("perimeter.vertices: {e}"))?;
    check_unique_ids(&raw.defenders)?;
    let defenders = raw
        .defenders
        .iter()
        .map(|d| defender(d, &polygon, &limits, layers))
        .collect::<Result<Vec<_>, _>>()?;
    let sim = raw.sim.map_or(Ok(DEFAULT_SIM), sim)?;
    let position_error = position_error(raw.intruder.position_error, raw.control.is_some())?;
    let control = raw
        .control
        .map(control)
        .transpose()?
        .map(|budget| budget.with_intruder_error(position_error, limits.v_a()))
        .transpose()
        .map_err(|e| format!("intruder.position_error: {e}"))?;
    Ok(Scenario {
        name: raw.name,
        limits,
        motion,
        extra,
        simultaneous,
        partial_layer,
        cover_margin,
        polygon,
        defenders,
        sim,
        control,
        position_error,
    })
}

/// `intruder.position_error`: a finite distance, at least 0; a positive one needs `[control]`,
/// whose law tightens its barriers by it (the paper's law assumes exact samples).
fn position_error(raw: Option<f64>, has_control: bool) -> Result<f64, String> {
    let error = finite("intruder.position_error", raw.unwrap_or(0.0))?;
    if error < 0.0 {
        return Err(format!("intruder.position_error must not be negative, got {error}"));
    }
    if error > 0.0 && !has_control {
        return Err(format!(
            "intruder.position_error = {error} needs a [control] section: only a law with a timing budget \
             tightens its barriers by the tracker's error (docs/robust-control.md section 13)"
        ));
    }
    Ok(error)
}

/// The keys that make the layers a placement may name, for an error message.
fn named(layers: Layering) -> String {
    let partial =
        if layers.partial { format!(", and the partial layer {}", layers.covers) } else { String::new() };
    format!("intruder.simultaneous = {}{partial}", layers.covers)
}

/// `intruder.cover_margin`: a fraction strictly between 0 and 1, with `partial_layer` only.
fn cover_margin(raw: Option<f64>, partial_layer: bool) -> Result<Option<f64>, String> {
    match raw {
        Some(_) if !partial_layer => Err(
            "intruder.cover_margin needs intruder.partial_layer = true (it is what the covers keep for it)"
                .to_string(),
        ),
        Some(m) if !(m > 0.0 && m < 1.0) => {
            Err(format!("intruder.cover_margin must be a fraction strictly between 0 and 1, got {m}"))
        }
        other => Ok(other),
    }
}

/// `intruder.simultaneous`: a whole number, at least 1 (1 when absent).
fn simultaneous(raw: Option<i64>) -> Result<usize, String> {
    let k = raw.unwrap_or(1);
    usize::try_from(k).ok().filter(|&k| k >= 1).ok_or_else(|| {
        format!("intruder.simultaneous must be a whole number of intruders, at least 1, got {k}")
    })
}

/// `[[intruder.extra]]`: each with an id of `[A-Za-z0-9_-]` (at most 64), none of them `i1`
/// (the first intruder's) or used twice, and a valid motion; only beside a first intruder.
fn extra_intruders(
    raw: Vec<RawExtraIntruder>,
    has_first: bool,
    limits: &IntruderLimits,
    base: &Path,
) -> Result<Vec<ExtraIntruder>, String> {
    if !raw.is_empty() && !has_first {
        return Err("intruder.extra needs intruder.motion, the first intruder (i1)".to_string());
    }
    let mut seen = vec![FIRST_INTRUDER.to_string()];
    let mut extra = Vec::with_capacity(raw.len());
    for (k, intruder) in raw.into_iter().enumerate() {
        let at = format!("intruder.extra[{k}]");
        let id = intruder.id;
        let valid = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '-';
        if id.is_empty() || id.len() > 64 || !id.chars().all(valid) {
            return Err(format!("{at}.id must be 1 to 64 characters of [A-Za-z0-9_-], got {id:?}"));
        }
        if seen.contains(&id) {
            return Err(format!("{at}.id {id} is already used (the first intruder is {FIRST_INTRUDER})"));
        }
        let motion = motion(intruder.motion, limits, base, &format!("{at}.motion"))?;
        seen.push(id.clone());
        extra.push(ExtraIntruder { id, motion });
    }
    Ok(extra)
}

/// Every pincer has exactly one partner: the pincer that starts at its `partner`, has its
/// start as `partner` and takes the other end.
fn check_pincer_pairs(first: Option<&MotionSpec>, extra: &[ExtraIntruder]) -> Result<(), String> {
    let intruders = super::intruders_of(first, extra);
    let pincer = |m: &MotionSpec| match m {
        MotionSpec::Pincer { start, partner, end, .. } => Some((*start, *partner, *end)),
        _ => None,
    };
    for (id, motion) in &intruders {
        let Some((start, partner, end)) = pincer(motion) else { continue };
        let partners = intruders
            .iter()
            .filter(|(other, m)| {
                other != id && pincer(m).is_some_and(|(s, p, e)| s == partner && p == start && e != end)
            })
            .count();
        if partners != 1 {
            return Err(format!(
                "intruder {id}: a pincer needs exactly one partner (a pincer that starts at its partner {:?}, names its start {:?} as partner and takes the other end), found {partners}",
                [partner.x, partner.y],
                [start.x, start.y]
            ));
        }
    }
    Ok(())
}

fn finite(field: &str, value: f64) -> Result<f64, String> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(format!("{field} must be a finite number, got {value}"))
    }
}

fn positive(field: &str, value: f64) -> Result<f64, String> {
    if finite(field, value)? > 0.0 {
        Ok(value)
    } else {
        Err(format!("{field} must be positive, got {value}"))
    }
}

fn point(field: &str, RawPoint([x, y]): RawPoint) -> Result<Vec2, String> {
    if x.is_finite() && y.is_finite() {
        Ok(Vec2::new(x, y))
    } else {
        Err(format!("{field} must be a finite point, got [{x}, {y}]"))
    }
}

fn intruder_limits(max_speed: f64, epsilon: f64) -> Result<IntruderLimits, String> {
    positive("intruder.max_speed", max_speed)?;
    finite("intruder.epsilon", epsilon)?;
    IntruderLimits::new(max_speed, epsilon).map_err(|e| format!("intruder: {e}"))
}

fn motion(raw: RawMotion, limits: &IntruderLimits, base: &Path, at: &str) -> Result<MotionSpec, String> {
    let speed = |value: f64| -> Result<f64, String> {
        positive(&format!("{at}.speed"), value)?;
        if value > limits.v_a() {
            return Err(format!(
                "{at}.speed = {value} exceeds intruder.max_speed = {} (the guarantee assumes it never does)",
                limits.v_a()
            ));
        }
        Ok(value)
    };
    match raw {
        RawMotion::Lissajous { amplitude, frequency, center, theta0, speed: v } => {
            let a = point(&format!("{at}.amplitude"), amplitude)?;
            let f = point(&format!("{at}.frequency"), frequency)?;
            if a.x * f.x == 0.0 && a.y * f.y == 0.0 {
                return Err(format!(
                    "{at}: amplitude * frequency is zero on both axes, the curve does not move"
                ));
            }
            Ok(MotionSpec::Lissajous {
                amplitude: [a.x, a.y],
                frequency: [f.x, f.y],
                center: point(&format!("{at}.center"), center)?,
                theta0: finite(&format!("{at}.theta0"), theta0)?,
                speed: speed(v)?,
            })
        }
        RawMotion::Waypoints { points, speed: v, repeat } => {
            if points.is_empty() {
                return Err(format!("{at}.points needs at least 1 waypoint, got none"));
            }
            let points = points
                .iter()
                .enumerate()
                .map(|(k, p)| point(&format!("{at}.points[{k}]"), *p))
                .collect::<Result<Vec<_>, _>>()?;
            Ok(MotionSpec::Waypoints { points, speed: speed(v)?, repeat })
        }
        RawMotion::Still { position } => {
            Ok(MotionSpec::Still { position: point(&format!("{at}.position"), position)? })
        }
        RawMotion::Adversarial { start, speed: v, seed, reaim_every, depth } => {
            let seed = seed.unwrap_or(0);
            let seed = u64::try_from(seed)
                .map_err(|_| format!("{at}.seed must be a non-negative integer, got {seed}"))?;
            let reaim_every = reaim_every.unwrap_or(1);
            let reaim_every = u32::try_from(reaim_every).ok().filter(|&k| k >= 1).ok_or_else(|| {
                format!("{at}.reaim_every must be a whole number of steps, at least 1, got {reaim_every}")
            })?;
            Ok(MotionSpec::Adversarial {
                start: point(&format!("{at}.start"), start)?,
                speed: speed(v.unwrap_or(limits.v_a()))?,
                seed,
                reaim_every,
                depth: positive(
                    &format!("{at}.depth"),
                    depth.unwrap_or(MotionSpec::DEFAULT_ADVERSARY_DEPTH),
                )?,
            })
        }
        RawMotion::Pincer { start, partner, end, speed: v, depth } => Ok(MotionSpec::Pincer {
            start: point(&format!("{at}.start"), start)?,
            partner: point(&format!("{at}.partner"), partner)?,
            end: match end {
                RawPincerEnd::Left => PincerEnd::Left,
                RawPincerEnd::Right => PincerEnd::Right,
            },
            speed: speed(v.unwrap_or(limits.v_a()))?,
            depth: positive(&format!("{at}.depth"), depth.unwrap_or(MotionSpec::DEFAULT_ADVERSARY_DEPTH))?,
        }),
        RawMotion::Replay { file } => {
            let path = base.join(&file);
            let text = std::fs::read_to_string(&path)
                .map_err(|e| format!("{at}.file: cannot read {}: {e}", path.display()))?;
            let track =
                super::track::parse(&text, limits.v_a()).map_err(|e| format!("{at}.file {file}: {e}"))?;
            Ok(MotionSpec::Replay { file: path, track })
        }
    }
}

fn check_unique_ids(defenders: &[RawDefender]) -> Result<(), String> {
    let mut seen: HashMap<&str, usize> = HashMap::new();
    for (k, d) in defenders.iter().enumerate() {
        if d.id.trim().is_empty() {
            return Err(format!("defender #{}: id is empty", k + 1));
        }
        if let Some(first) = seen.insert(d.id.as_str(), k) {
            return Err(format!(
                "defender id {} is used twice (defenders #{} and #{})",
                d.id,
                first + 1,
                k + 1
            ));
        }
    }
    Ok(())
}

fn defender(
    raw: &RawDefender,
    polygon: &Polygon,
    limits: &IntruderLimits,
    layers: Layering,
) -> Result<DefenderSpec, String> {
    let id = &raw.id;
    let in_defender = |e: String| format!("defender {id}: {e}");
    positive("max_speed", raw.max_speed).map_err(in_defender)?;
    positive("guard", raw.guard).map_err(in_defender)?;
    let params =
        DefenderParams::new(raw.max_speed, raw.guard, limits).map_err(|e| in_defender(e.to_string()))?;
    let placement = match (raw.segment, raw.position) {
        (None, None) => None,
        (None, Some(_)) => {
            return Err(in_defender(
                "position needs a segment (the planner chooses the position of a defender it places)"
                    .to_string(),
            ))
        }
        (Some(segment), position) => Some(placement(polygon, segment, position).map_err(in_defender)?),
    };
    let placement = match (placement, raw.layer) {
        (_, None) => placement,
        (None, Some(_)) => {
            return Err(in_defender(
                "layer needs a segment (the planner chooses the layer of a defender it places)".to_string(),
            ))
        }
        (Some(p), Some(layer)) => {
            let layer = usize::try_from(layer).ok().filter(|&j| j < layers.count()).ok_or_else(|| {
                in_defender(format!(
                    "layer must be from 0 to {} ({}), got {layer}",
                    layers.count() - 1,
                    named(layers)
                ))
            })?;
            Some(Placement { layer, ..p })
        }
    };
    let max_accel = raw.max_accel.map(|a| positive("max_accel", a)).transpose().map_err(in_defender)?;
    Ok(DefenderSpec { id: id.clone(), params, placement, max_accel })
}

/// Finds the side that holds both points (within the tolerance), projects them onto it,
/// snaps them to a vertex within the tolerance, and orients the segment like the side.
fn placement(
    polygon: &Polygon,
    RawSegment([p, q]): RawSegment,
    position: Option<RawPoint>,
) -> Result<Placement, String> {
    let (p, q) = (point("segment start", p)?, point("segment end", q)?);
    if (p - q).norm() <= COORDINATE_TOLERANCE {
        return Err(format!(
            "segment [{}, {}] has zero length (its ends are within the tolerance {COORDINATE_TOLERANCE})",
            show(&p),
            show(&q)
        ));
    }
    let side = polygon.side_containing(&p, &q, COORDINATE_TOLERANCE).ok_or_else(|| {
        format!(
            "segment [{}, {}] does not lie on one side of the perimeter (tolerance {COORDINATE_TOLERANCE})",
            show(&p),
            show(&q)
        )
    })?;
    let edge = polygon.side(side);
    let (a, b) = (snapped_along(&edge, &p), snapped_along(&edge, &q));
    let segment = Segment::new(point_on(&edge, a.min(b)), point_on(&edge, a.max(b)));
    let position = position
        .map(|raw| {
            let x = point("position", raw)?;
            if segment.distance_to(&x) > COORDINATE_TOLERANCE {
                return Err(format!(
                    "position {} is not on its segment [{}, {}] (tolerance {COORDINATE_TOLERANCE})",
                    show(&x),
                    show(&segment.left),
                    show(&segment.right)
                ));
            }
            Ok(segment.point_at(segment.along(&x).clamp(0.0, segment.length())))
        })
        .transpose()?;
    Ok(Placement { side, segment, position, layer: 0 })
}

/// Arc length of `p`'s projection on `edge`, clamped to it and snapped to an end within the
/// tolerance.
fn snapped_along(edge: &Segment, p: &Vec2) -> f64 {
    let length = edge.length();
    let along = edge.along(p).clamp(0.0, length);
    if along <= COORDINATE_TOLERANCE {
        0.0
    } else if along >= length - COORDINATE_TOLERANCE {
        length
    } else {
        along
    }
}

/// The point at `along` on `edge`, exactly a vertex at either end.
fn point_on(edge: &Segment, along: f64) -> Vec2 {
    if along <= 0.0 {
        edge.left
    } else if along >= edge.length() {
        edge.right
    } else {
        edge.point_at(along)
    }
}

fn show(p: &Vec2) -> String {
    format!("[{}, {}]", p.x, p.y)
}

fn sim(raw: RawSim) -> Result<SimSettings, String> {
    let duration = positive("sim.duration", raw.duration.unwrap_or(DEFAULT_SIM.duration))?;
    let dt = positive("sim.dt", raw.dt.unwrap_or(DEFAULT_SIM.dt))?;
    if dt > duration {
        return Err(format!("sim.dt = {dt} exceeds sim.duration = {duration}"));
    }
    Ok(SimSettings { duration, dt })
}

/// `[control]`: `period > 0` and `latency_budget >= 0`, finite, in seconds.
fn control(raw: RawControl) -> Result<Budget, String> {
    let period = positive("control.period", raw.period)?;
    let latency = finite("control.latency_budget", raw.latency_budget)?;
    if latency < 0.0 {
        return Err(format!("control.latency_budget must not be negative, got {latency}"));
    }
    Budget::new(latency, period).map_err(|e| format!("control: {e}"))
}
