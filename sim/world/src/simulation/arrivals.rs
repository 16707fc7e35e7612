//! The barriers of every defender, with each intruder arrival time computed once.
//!
//! A defender's barriers `h_L` (59) and `h_R` (60) each need the intruder's smooth arrival
//! time (4) at one end of its stretch, a square root and a division. The stretches of a
//! cover meet end to end, so most ends belong to two of them: a cover of `n` stretches has
//! about `n` ends, not `2n`. [`Arrivals`] keeps each end once per intruder followed there,
//! computes its arrival time once a step, and hands both of a defender's times to
//! [`barrier::GuardLaw::barriers_from_arrivals`]. Ends are shared only where their points, the
//! followed intruder and the intruder limits are equal to the last bit, so every barrier is the
//! one that [`barrier::GuardLaw::barriers`] computes, to the last bit. The times depend on the
//! intruders' positions alone: an offline run computes them on the thread that steps the
//! intruders ahead ([`Ends`], [`crate::ahead`]) and hands them in with the positions
//! ([`Arrivals::barriers_from_times`]).

use barrier::equations::smooth_arrival_time;
use barrier::{Barriers, IntruderLimits, Vec2};

use super::Defender;

/// One end of a stretch, as the intruder that the defenders there follow reaches it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct End {
    point: Vec2,
    intruder: usize,
    /// The limits of the laws that end here (`v_A` and `ε` of (4)).
    limits: IntruderLimits,
}

impl End {
    fn same(&self, other: &End) -> bool {
        let bits = |e: &End| (e.point.x.to_bits(), e.point.y.to_bits());
        let limits = |e: &End| (e.limits.v_a().to_bits(), e.limits.epsilon().to_bits());
        self.intruder == other.intruder && bits(self) == bits(other) && limits(self) == limits(other)
    }
}

/// The distinct ends of the defenders' stretches and, per defender, which are its own.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Arrivals {
    ends: Ends,
    /// Per defender, the indices in `ends` of its left and its right end.
    of: Vec<[usize; 2]>,
    /// The arrival time at each end in the current step (reused from step to step).
    times: Vec<f64>,
}

impl Arrivals {
    /// The ends of `defenders`' stretches, defender `i` following intruder `follows[i]`.
    pub(super) fn new(defenders: &[Defender], follows: &[usize]) -> Self {
        let mut ends: Vec<End> = Vec::new();
        let mut index_of = |end: End| match ends.iter().position(|e| e.same(&end)) {
            Some(k) => k,
            None => {
                ends.push(end);
                ends.len() - 1
            }
        };
        let of = defenders
            .iter()
            .zip(follows)
            .map(|(d, &intruder)| {
                let segment = d.law.segment();
                let end = |point: Vec2| End { point, intruder, limits: *d.law.limits() };
                [index_of(end(segment.left)), index_of(end(segment.right))]
            })
            .collect();
        let times = vec![0.0; ends.len()];
        Self { ends: Ends(ends), of, times }
    }

    /// How many distinct ends there are.
    #[cfg(test)]
    pub(super) fn len(&self) -> usize {
        self.ends.len()
    }

    /// Every defender's barriers against the intruders at `intruders_at`, into `barriers` (one
    /// per defender, in order).
    pub(super) fn barriers_into(
        &mut self,
        defenders: &[Defender],
        intruders_at: &[Vec2],
        barriers: &mut [Barriers],
    ) {
        for (time, arrival) in self.times.iter_mut().zip(self.ends.times(intruders_at)) {
            *time = arrival;
        }
        self.barriers_from_times(defenders, &self.times, barriers);
    }

    /// [`Arrivals::barriers_into`] given the arrival time at each end, `times` (in the order of
    /// [`Arrivals::ends`]), computed elsewhere.
    pub(super) fn barriers_from_times(
        &self,
        defenders: &[Defender],
        times: &[f64],
        barriers: &mut [Barriers],
    ) {
        for ((b, d), &[left, right]) in barriers.iter_mut().zip(defenders).zip(&self.of) {
            *b = d.law.barriers_from_arrivals(&d.position, (times[left], times[right]));
        }
    }

    /// The ends, for a thread that times the intruders' arrivals there itself ([`crate::ahead`]).
    pub(super) fn ends(&self) -> &Ends {
        &self.ends
    }
}

/// The distinct ends of the stretches, in a fixed order: where the intruders' arrival times
/// are computed. The times depend on the intruders' positions alone.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Ends(Vec<End>);

impl Ends {
    /// How many there are.
    pub(crate) fn len(&self) -> usize {
        self.0.len()
    }

    /// The smooth arrival time (4) of its intruder at each end, in order, the intruders at
    /// `intruders_at`.
    pub(crate) fn times<'a>(&'a self, intruders_at: &'a [Vec2]) -> impl Iterator<Item = f64> + 'a {
        self.0.iter().map(|end| {
            let (v_a, epsilon) = (end.limits.v_a(), end.limits.epsilon());
            smooth_arrival_time(&intruders_at[end.intruder], &end.point, v_a, epsilon)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::paper_plan;

    fn paper_defenders() -> Vec<Defender> {
        let plan = paper_plan();
        plan.assignments
            .iter()
            .map(|a| Defender::at_rest(a.defender.clone(), &a.agent_law(), a.position))
            .collect()
    }

    /// The paper's cover: its nine stretches meet end to end, so they have about nine ends,
    /// not eighteen, and the shared times give the barriers computed one by one.
    #[test]
    fn the_papers_cover_shares_its_ends_and_keeps_every_barrier_to_the_last_bit() {
        let defenders = paper_defenders();
        let mut arrivals = Arrivals::new(&defenders, &vec![0; defenders.len()]);
        // Ten: the nine stretches close the pentagon end to end, and at one corner the two
        // sides' ends differ in their last bits, so they are not shared.
        assert!(arrivals.len() <= defenders.len() + 1, "{} ends", arrivals.len());
        let mut barriers = vec![Barriers { h_l: 0.0, h_r: 0.0 }; defenders.len()];
        for x_a in [Vec2::new(0.3, 4.1), Vec2::new(-4.9, 0.01), Vec2::new(12.0, -7.5)] {
            arrivals.barriers_into(&defenders, &[x_a], &mut barriers);
            for (d, b) in defenders.iter().zip(&barriers) {
                let direct = d.law.barriers(&d.position, &x_a);
                assert_eq!((b.h_l.to_bits(), b.h_r.to_bits()), (direct.h_l.to_bits(), direct.h_r.to_bits()));
            }
        }
    }

    /// An end is shared only by defenders that follow the same intruder: with each defender
    /// following one of its own, every end is its own.
    #[test]
    fn ends_of_different_intruders_are_not_shared() {
        let defenders = paper_defenders();
        let own: Vec<usize> = (0..defenders.len()).collect();
        assert_eq!(Arrivals::new(&defenders, &own).len(), 2 * defenders.len());
        let mut arrivals = Arrivals::new(&defenders, &own);
        let intruders: Vec<Vec2> = (0..defenders.len()).map(|k| Vec2::new(k as f64 - 4.0, 3.0)).collect();
        let mut barriers = vec![Barriers { h_l: 0.0, h_r: 0.0 }; defenders.len()];
        arrivals.barriers_into(&defenders, &intruders, &mut barriers);
        for ((d, b), x_a) in defenders.iter().zip(&barriers).zip(&intruders) {
            assert_eq!(*b, d.law.barriers(&d.position, x_a));
        }
    }
}
