//! The allocation problem the planner solves, in plain numbers.
//!
//! Each defender the planner may place is a [`Candidate`]: an interval of lengths
//! `[2s, ℓ*)` it can hold (64). Each uncovered stretch of a side has a length `L`. A set of
//! candidates covers a stretch when lengths `ℓ_i` inside their intervals add up to `L`
//! (68)-(69), which is possible exactly when `Σ 2s_i <= L < Σ ℓ*_i`.
//!
//! The planner prefers the cover whose smallest *margin* `1 - ℓ_i/ℓ*_i` is largest. For one
//! set on one stretch the best margin has a closed form ([`Load::margin`]):
//! `min(1 - L / Σ ℓ*_i, min_i (1 - 2s_i / ℓ*_i))`, since each defender's margin is at most
//! `1 - 2s_i/ℓ*_i` (at `ℓ_i = 2s_i`) and giving everyone `ℓ_i = (1 - m) ℓ*_i` is possible
//! for every `m` below both terms. [`split`] finds the lengths that reach it while raising
//! every other margin as far as it goes (water filling). Choosing the sets is a max-min
//! partition problem: see [`super::exact`] and [`super::heuristic`].

/// One defender the planner may place, with its interval of lengths shrunk a little so that
/// rounding in the geometry can never push a planned length out of `[2s, ℓ*)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Candidate {
    /// `ℓ*` (25) shrunk by the guard; `f64::INFINITY` when `v_D = v_A` (26).
    pub capacity: f64,
    /// `2s` grown by the guard.
    pub min_length: f64,
}

/// Relative part of the rounding guard on both ends of `[2s, ℓ*)`.
const RELATIVE_GUARD: f64 = 1e-9;

impl Candidate {
    /// `absolute_guard` should exceed the rounding of the polygon's coordinates (a small
    /// multiple of their size times the machine epsilon).
    pub fn new(capacity: Option<f64>, guard: f64, absolute_guard: f64) -> Self {
        let min_length = 2.0 * guard * (1.0 + RELATIVE_GUARD) + absolute_guard;
        let capacity = capacity.map_or(f64::INFINITY, |c| c * (1.0 - RELATIVE_GUARD) - absolute_guard);
        Self { capacity, min_length }
    }

    /// The best margin this defender can ever have, `1 - 2s/ℓ*` (at its shortest length);
    /// 1 when its capacity is unbounded. At most 0 means it can hold nothing.
    pub fn best_margin(&self) -> f64 {
        if self.capacity.is_infinite() {
            1.0
        } else {
            1.0 - self.min_length / self.capacity
        }
    }
}

/// The candidates put on one stretch, with the sums the margin needs.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Load {
    /// Indices into the candidate list.
    pub members: Vec<usize>,
    finite_capacity: f64,
    unbounded: usize,
    min_total: f64,
}

impl Load {
    pub fn is_empty(&self) -> bool {
        self.members.is_empty()
    }

    /// Whether `candidate` can join without the shortest lengths exceeding `length`.
    pub fn fits(&self, length: f64, candidate: &Candidate) -> bool {
        self.min_total + candidate.min_length <= length
    }

    pub fn add(&mut self, index: usize, candidate: &Candidate) {
        self.members.push(index);
        self.account(candidate, 1.0);
    }

    /// Removes `index` (which must be a member).
    pub fn remove(&mut self, index: usize, candidate: &Candidate) {
        if let Some(at) = self.members.iter().position(|&m| m == index) {
            self.members.swap_remove(at);
            self.account(candidate, -1.0);
        }
    }

    fn account(&mut self, candidate: &Candidate, sign: f64) {
        if candidate.capacity.is_infinite() {
            self.unbounded = if sign > 0.0 { self.unbounded + 1 } else { self.unbounded - 1 };
        } else {
            self.finite_capacity += sign * candidate.capacity;
        }
        self.min_total += sign * candidate.min_length;
        if self.members.is_empty() {
            // Keep an empty load exactly empty, whatever the rounding of the sums.
            *self = Load::default();
        }
    }

    /// The best smallest margin this set can have on a stretch of `length` (see the module
    /// doc); `-inf` for an empty set, and at most 0 when the set cannot cover the stretch.
    pub fn margin(&self, length: f64, candidates: &[Candidate]) -> f64 {
        self.margin_after(length, candidates, None, None).unwrap_or(f64::NEG_INFINITY)
    }

    /// The margin after taking `out` away and adding `into` (either optional), or `None`
    /// when `into` does not fit.
    pub fn margin_after(
        &self,
        length: f64,
        candidates: &[Candidate],
        out: Option<usize>,
        into: Option<usize>,
    ) -> Option<f64> {
        let mut finite = self.finite_capacity;
        let mut unbounded = self.unbounded as i64;
        let mut min_total = self.min_total;
        let mut change = |index: usize, sign: f64| {
            let c = &candidates[index];
            if c.capacity.is_infinite() {
                unbounded += sign as i64;
            } else {
                finite += sign * c.capacity;
            }
            min_total += sign * c.min_length;
        };
        out.into_iter().for_each(|i| change(i, -1.0));
        into.into_iter().for_each(|i| change(i, 1.0));
        if into.is_some() && min_total > length {
            return None;
        }
        let members = self.members.iter().copied().filter(|&m| Some(m) != out).chain(into);
        let best = members.map(|m| candidates[m].best_margin()).reduce(f64::min);
        let Some(best) = best else {
            return Some(f64::NEG_INFINITY);
        };
        let by_capacity = if unbounded > 0 { 1.0 } else { 1.0 - length / finite };
        Some(best.min(by_capacity))
    }

    /// The capacity still missing for margin `target` on a stretch of `length`:
    /// `L / (1 - target) - Σ ℓ*_i`, or 0 with an unbounded member.
    pub fn deficit(&self, length: f64, target: f64) -> f64 {
        if self.unbounded > 0 {
            0.0
        } else {
            length / (1.0 - target) - self.finite_capacity
        }
    }

    /// The length left once every member holds its shortest length.
    pub fn room(&self, length: f64) -> f64 {
        length - self.min_total
    }

    /// The smallest `1 - 2s/ℓ*` among the members (`+inf` when empty).
    pub fn weakest_member(&self, candidates: &[Candidate]) -> f64 {
        self.members.iter().map(|&m| candidates[m].best_margin()).fold(f64::INFINITY, f64::min)
    }

    /// `Σ ℓ*_i / L`, infinite with an unbounded member: how well the stretch is supplied.
    pub fn coverage(&self, length: f64) -> f64 {
        if self.unbounded > 0 {
            f64::INFINITY
        } else {
            self.finite_capacity / length
        }
    }
}

/// The stretches to cover and the candidates to cover them with.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Problem<'a> {
    pub lengths: &'a [f64],
    pub candidates: &'a [Candidate],
}

/// Candidates put on stretches (`loads[j]` on stretch `j`); `pool` holds the others.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Allocation {
    pub loads: Vec<Load>,
    pub pool: Vec<usize>,
}

impl Allocation {
    /// The smallest stretch margin (`+inf` when there is no stretch).
    pub fn min_margin(&self, problem: &Problem) -> f64 {
        self.loads
            .iter()
            .zip(problem.lengths)
            .map(|(load, &length)| load.margin(length, problem.candidates))
            .fold(f64::INFINITY, f64::min)
    }
}

/// The lengths (in the order of `members`) that cover `length` with the largest smallest
/// margin, every other margin raised as far as it goes. Requires `Σ min_length <= length`
/// and a non-empty set; with bounded capacities the margin is positive only when
/// `length < Σ capacity` (the caller checks [`Load::margin`]).
///
/// With an unbounded member, the bounded ones take their shortest length (their best
/// margin) and the unbounded ones share the rest. Otherwise every member gets
/// `max(2s_i, t ℓ*_i)` with the `t` that makes the sum `length`.
pub(crate) fn split(length: f64, members: &[Candidate]) -> Vec<f64> {
    let unbounded = members.iter().filter(|c| c.capacity.is_infinite()).count();
    let min_total: f64 = members.iter().map(|c| c.min_length).sum();
    if unbounded > 0 {
        let share = (length - min_total) / unbounded as f64;
        return members
            .iter()
            .map(|c| if c.capacity.is_infinite() { c.min_length + share } else { c.min_length })
            .collect();
    }
    let t = fill_level(length, members);
    members.iter().map(|c| c.min_length.max(t * c.capacity)).collect()
}

/// The `t` with `Σ max(2s_i, t ℓ*_i) = length`: start with everyone proportional, then pin
/// the members whose shortest length is above their share, largest ratio first.
fn fill_level(length: f64, members: &[Candidate]) -> f64 {
    let mut by_ratio: Vec<&Candidate> = members.iter().collect();
    by_ratio.sort_by(|a, b| (b.min_length / b.capacity).total_cmp(&(a.min_length / a.capacity)));
    let mut free_capacity: f64 = members.iter().map(|c| c.capacity).sum();
    let mut pinned_length = 0.0;
    let mut t = length / free_capacity;
    for c in &by_ratio[..by_ratio.len().saturating_sub(1)] {
        if c.min_length / c.capacity <= t {
            break;
        }
        free_capacity -= c.capacity;
        pinned_length += c.min_length;
        t = (length - pinned_length) / free_capacity;
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cand(capacity: f64, min_length: f64) -> Candidate {
        Candidate { capacity, min_length }
    }

    #[test]
    fn margin_is_the_closed_form() {
        let cands = [cand(4.0, 1.0), cand(2.0, 1.0)];
        let mut load = Load::default();
        assert_eq!(load.margin(3.0, &cands), f64::NEG_INFINITY);
        load.add(0, &cands[0]);
        assert_eq!(load.margin(3.0, &cands), 0.25);
        load.add(1, &cands[1]);
        // 1 - 3/6 = 0.5, but candidate 1 is at best 1 - 1/2 = 0.5 too.
        assert_eq!(load.margin(3.0, &cands), 0.5);
        assert_eq!(load.margin_after(3.0, &cands, Some(1), None), Some(0.25));
        assert!(!load.fits(2.5, &cand(1.0, 0.6)));
        load.remove(0, &cands[0]);
        load.remove(1, &cands[1]);
        assert_eq!(load, Load::default());
    }

    #[test]
    fn split_equalises_margins_and_pins_short_ones() {
        let members = [cand(4.0, 1.0), cand(2.0, 0.2)];
        let lengths = split(3.0, &members);
        assert!((lengths[0] - 2.0).abs() < 1e-12 && (lengths[1] - 1.0).abs() < 1e-12, "{lengths:?}");
        // The second one must hold at least 1.5, above its proportional share.
        let members = [cand(4.0, 0.5), cand(2.0, 1.5)];
        let lengths = split(3.0, &members);
        assert!((lengths[1] - 1.5).abs() < 1e-12 && (lengths.iter().sum::<f64>() - 3.0).abs() < 1e-12);
    }

    #[test]
    fn split_with_an_unbounded_member() {
        let members = [cand(4.0, 1.0), cand(f64::INFINITY, 0.5)];
        assert_eq!(split(10.0, &members), vec![1.0, 9.0]);
    }
}
