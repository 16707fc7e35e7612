//! Which stretches of the perimeter are guaranteed right now, and the alarms for the rest.
//!
//! A stretch is guaranteed while a live defender holds (has accepted) a lease for it: by
//! Proposition 7 its barriers keep it under the intruder there. Everything else is alarmed as
//! `unguarded`, with the time it became so; an alarm clears when its stretch is held again.
//! (A held stretch whose defender executes stale commands is alarmed as `late` by the
//! coordinator, from its driver's reports.)

use barrier::{Polygon, Segment, Vec2};
use protocol::messages::{Alarm, AlarmReason, Grant};
use protocol::IntruderId;

/// Relative tolerance under which two stretch ends are the same point.
const SAME: f64 = 1e-9;

/// A stretch along one side, as distances from the side's first vertex.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    pub side: usize,
    pub from: f64,
    pub to: f64,
}

/// The stretches of `stretches` on `side`, as `(from, to)` distances along `edge` (that side),
/// `from <= to` whichever way each stretch runs.
pub fn spans_on(edge: &Segment, side: usize, stretches: &[(usize, Segment)]) -> Vec<(f64, f64)> {
    stretches
        .iter()
        .filter(|(s, _)| *s == side)
        .map(|(_, seg)| {
            let (a, b) = (edge.along(&seg.left), edge.along(&seg.right));
            (a.min(b), a.max(b))
        })
        .collect()
}

/// A grant's stretch: its side and segment.
pub fn stretch_of(grant: &Grant) -> (usize, Segment) {
    (grant.side as usize, Segment::new(Vec2::from(grant.from), Vec2::from(grant.to)))
}

/// The length (m) of the perimeter that `stretches`, each `(layer, side, segment)`, leave
/// uncovered, summed over the complete layers `0..layers`.
pub fn unheld_length(polygon: &Polygon, layers: usize, stretches: &[(usize, usize, Segment)]) -> f64 {
    (0..layers.max(1))
        .map(|layer| {
            let in_layer: Vec<(usize, Segment)> =
                stretches.iter().filter(|(l, _, _)| *l == layer).map(|&(_, side, seg)| (side, seg)).collect();
            uncovered(polygon, &in_layer).iter().map(|gap| gap.to - gap.from).sum::<f64>()
        })
        .sum()
}

/// The parts of every side that no stretch in `held` covers.
pub fn uncovered(polygon: &Polygon, held: &[(usize, Segment)]) -> Vec<Interval> {
    let mut out = Vec::new();
    for side in 0..polygon.side_count() {
        let edge = polygon.side(side);
        let length = edge.length();
        let tol = SAME * length.max(1.0);
        let mut spans = spans_on(&edge, side, held);
        spans.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut reached = 0.0;
        for (a, b) in spans {
            if a - reached > tol {
                out.push(Interval { side, from: reached, to: a });
            }
            reached = f64::max(reached, b);
        }
        if length - reached > tol {
            out.push(Interval { side, from: reached, to: length });
        }
    }
    out
}

/// `intervals` cut by `by`: the parts inside some stretch of `by`, and the parts outside all.
pub fn split(
    polygon: &Polygon,
    intervals: Vec<Interval>,
    by: &[(usize, Segment)],
) -> (Vec<Interval>, Vec<Interval>) {
    let (mut inside, mut outside): (Vec<Interval>, Vec<Interval>) = (Vec::new(), Vec::new());
    for interval in intervals {
        let edge = polygon.side(interval.side);
        let tol = SAME * edge.length().max(1.0);
        let mut cuts = spans_on(&edge, interval.side, by);
        cuts.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut reached = interval.from;
        for (a, b) in cuts {
            let (a, b) = (a.max(reached), b.min(interval.to));
            if b - a <= tol {
                continue;
            }
            if a - reached > tol {
                outside.push(Interval { to: a, from: reached, ..interval });
            }
            match inside.last_mut() {
                // Overlapping cuts make one piece.
                Some(last) if last.side == interval.side && a - last.to <= tol => last.to = b,
                _ => inside.push(Interval { from: a, to: b, ..interval }),
            }
            reached = b;
        }
        if interval.to - reached > tol {
            outside.push(Interval { from: reached, ..interval });
        }
    }
    (inside, outside)
}

/// The alarms in force, each with the run time it was raised.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Alarms {
    active: Vec<(Interval, f64)>,
}

impl Alarms {
    /// Sets the alarmed stretches to `now_uncovered` at run time `now`: a stretch already
    /// alarmed keeps its `since`. Returns whether anything changed.
    pub fn update(&mut self, now_uncovered: Vec<Interval>, now: f64) -> bool {
        let same = |a: &Interval, b: &Interval| {
            a.side == b.side && (a.from - b.from).abs() <= SAME * 1e3 && (a.to - b.to).abs() <= SAME * 1e3
        };
        let next: Vec<(Interval, f64)> = now_uncovered
            .into_iter()
            .map(|i| {
                let since = self.active.iter().find(|(a, _)| same(a, &i)).map_or(now, |(_, t)| *t);
                (i, since)
            })
            .collect();
        let changed = next.len() != self.active.len()
            || next.iter().zip(&self.active).any(|((a, t), (b, u))| !same(a, b) || t != u);
        self.active = next;
        changed
    }

    /// The alarms as published, with their ends as points, for `reason` against `intruder`
    /// (`None`: every intruder).
    pub fn messages(
        &self,
        polygon: &Polygon,
        reason: AlarmReason,
        intruder: Option<&IntruderId>,
    ) -> Vec<Alarm> {
        self.active
            .iter()
            .map(|(i, since)| {
                let edge = polygon.side(i.side);
                Alarm {
                    side: i.side as u32,
                    from: edge.point_at(i.from).into(),
                    to: edge.point_at(i.to).into(),
                    since: Some(*since),
                    reason,
                    defender: None,
                    intruder: intruder.cloned(),
                }
            })
            .collect()
    }

    pub fn is_empty(&self) -> bool {
        self.active.is_empty()
    }
}

/// Every side whole: the stretches without the guarantee against an intruder no layer
/// follows.
pub fn whole(polygon: &Polygon) -> Vec<Interval> {
    (0..polygon.side_count())
        .map(|side| Interval { side, from: 0.0, to: polygon.side(side).length() })
        .collect()
}

/// What one set of alarms is about: an intruder (`None`: every intruder) and a reason.
pub type Subject = (Option<IntruderId>, AlarmReason);

/// The alarms in force for every subject, each set keeping its own `since`s.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct AlarmSets {
    sets: Vec<(Subject, Alarms)>,
}

impl AlarmSets {
    /// Sets the alarmed stretches of every subject in `next` at run time `now` (a subject not
    /// in `next` has none).
    pub fn update(&mut self, next: Vec<(Subject, Vec<Interval>)>, now: f64) {
        let mut sets = Vec::with_capacity(next.len());
        for (subject, stretches) in next {
            let mut alarms =
                self.sets.iter().find(|(s, _)| *s == subject).map(|(_, a)| a.clone()).unwrap_or_default();
            alarms.update(stretches, now);
            sets.push((subject, alarms));
        }
        self.sets = sets;
    }

    /// Every alarm in force, subject by subject.
    pub fn messages(&self, polygon: &Polygon) -> Vec<Alarm> {
        self.sets
            .iter()
            .flat_map(|((intruder, reason), alarms)| alarms.messages(polygon, *reason, intruder.as_ref()))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use barrier::Vec2;

    fn square() -> Polygon {
        let v = Vec2::new;
        Polygon::new(vec![v(0.0, 0.0), v(6.0, 0.0), v(6.0, 6.0), v(0.0, 6.0)]).unwrap()
    }

    fn on_bottom(a: f64, b: f64) -> (usize, Segment) {
        (0, Segment::new(Vec2::new(a, 0.0), Vec2::new(b, 0.0)))
    }

    #[test]
    fn the_uncovered_parts_of_each_side() {
        let gaps = uncovered(&square(), &[on_bottom(0.0, 2.0), on_bottom(4.0, 6.0)]);
        assert_eq!(gaps[0], Interval { side: 0, from: 2.0, to: 4.0 });
        assert_eq!(gaps.len(), 4, "the middle of side 0 and sides 1-3: {gaps:?}");
        let all = uncovered(&square(), &[on_bottom(0.0, 6.0)]);
        assert!(all.iter().all(|g| g.side != 0));
    }

    #[test]
    fn an_interval_is_split_into_what_a_cut_covers_and_the_rest() {
        let gap = Interval { side: 0, from: 1.0, to: 5.0 };
        let (inside, outside) = split(&square(), vec![gap], &[on_bottom(2.0, 3.0), on_bottom(4.5, 9.0)]);
        assert_eq!(
            inside,
            [Interval { side: 0, from: 2.0, to: 3.0 }, Interval { side: 0, from: 4.5, to: 5.0 }]
        );
        assert_eq!(
            outside,
            [Interval { side: 0, from: 1.0, to: 2.0 }, Interval { side: 0, from: 3.0, to: 4.5 }]
        );
        let (joined, _) = split(&square(), vec![gap], &[on_bottom(2.0, 3.5), on_bottom(3.0, 4.0)]);
        assert_eq!(joined, [Interval { side: 0, from: 2.0, to: 4.0 }], "overlapping cuts make one piece");
        let (inside, outside) = split(&square(), vec![gap], &[]);
        assert!(inside.is_empty() && outside == [gap], "nothing cut");
        let other = Interval { side: 1, ..gap };
        assert_eq!(split(&square(), vec![other], &[on_bottom(0.0, 6.0)]).1, [other], "another side");
    }

    #[test]
    fn an_alarm_keeps_its_since_until_it_clears() {
        let mut alarms = Alarms::default();
        let gap = Interval { side: 0, from: 2.0, to: 4.0 };
        assert!(alarms.update(vec![gap], 1.5));
        assert!(!alarms.update(vec![gap], 2.5), "the same alarm: no change");
        assert_eq!(alarms.messages(&square(), AlarmReason::Unguarded, None)[0].since, Some(1.5));
        assert!(alarms.update(Vec::new(), 3.0), "cleared");
        assert!(alarms.is_empty());
        assert!(alarms.update(vec![gap], 4.0));
        assert_eq!(
            alarms.messages(&square(), AlarmReason::Unguarded, None)[0].since,
            Some(4.0),
            "raised again: a new since"
        );
    }

    #[test]
    fn each_subject_keeps_its_own_alarms_and_sinces() {
        let i2 = IntruderId::new("i2").expect("a valid id");
        let gap = Interval { side: 0, from: 2.0, to: 4.0 };
        let mut sets = AlarmSets::default();
        let outnumbered = (Some(i2.clone()), AlarmReason::Outnumbered);
        sets.update(
            vec![((None, AlarmReason::Unguarded), vec![gap]), (outnumbered.clone(), whole(&square()))],
            1.0,
        );
        sets.update(vec![((None, AlarmReason::Unguarded), vec![]), (outnumbered, whole(&square()))], 2.0);
        let alarms = sets.messages(&square());
        assert_eq!(alarms.len(), 4, "the unguarded gap cleared; i2 is outnumbered on every side");
        assert!(alarms
            .iter()
            .all(|a| a.reason == AlarmReason::Outnumbered && a.intruder.as_ref() == Some(&i2)));
        assert!(alarms.iter().all(|a| a.since == Some(1.0)), "kept from the first update");
        assert!(alarms[0].applies_to("i2") && !alarms[0].applies_to("i1"));
    }
}
