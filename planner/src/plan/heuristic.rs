//! The planner for large fleets: a greedy allocation, improved by local moves, and an upper
//! bound on what the optimum could reach, so the plan can say how far it may be from it.
//!
//! 1. **Greedy.** Candidates by capacity, largest first (unbounded ones first of all); each
//!    goes to the stretch with the lowest supply `Σℓ*/L` where its `2s` still fits (the
//!    longest stretch among equals). A binary heap keeps the stretches by supply, so this is
//!    `O(n log K)`; a candidate that fits none of the [`GREEDY_TRIES`] least supplied
//!    stretches goes to the pool.
//! 2. **Thresholds.** A stretch's margin never exceeds its members' own `1 - 2s/ℓ*`, so a
//!    defender with a poor one drags down whichever stretch gets it. The greedy is rerun
//!    with only the candidates whose `1 - 2s/ℓ*` reaches a threshold, the threshold
//!    bisected between the margin reached and the bound (at most [`THRESHOLD_ROUNDS`]
//!    rounds); the best allocation is kept.
//! 3. **Local moves** on the weakest stretch `b` (smallest margin), while one raises it:
//!    drop a member (to the pool); take a candidate from the pool (or trade one for a
//!    member); take a member from one of the [`DONORS`] best stretches (or swap one, or
//!    trade one for a member that goes to the pool). A move is kept only if both stretches
//!    it touches end above `b`'s old margin, so the smallest margin never falls. At most
//!    `4 K + 64` moves.
//! 4. **Bound** ([`upper_bound`]): no allocation can beat it, so `bound - margin` is how
//!    much the heuristic may have left on the table.

use std::cmp::Ordering;
use std::collections::{BTreeSet, BinaryHeap};

use super::model::{Allocation, Candidate, Load, Problem};

/// How many of the least supplied stretches the greedy tries for one candidate.
pub(crate) const GREEDY_TRIES: usize = 32;
/// How many of the best stretches the local moves draw on.
pub(crate) const DONORS: usize = 8;
/// How many thresholds the bisection tries at most, and when it stops.
pub(crate) const THRESHOLD_ROUNDS: usize = 8;
const THRESHOLD_PRECISION: f64 = 1e-4;
/// How many pool candidates (largest first) a move looks at.
const POOL_SCAN: usize = 64;

/// Greedy, thresholds and local moves; `bound` is [`upper_bound`] of the problem.
pub(crate) fn solve(problem: &Problem, bound: f64) -> Allocation {
    let order = by_capacity(problem.candidates);
    let mut best = greedy(problem, &order, f64::NEG_INFINITY);
    improve(problem, &mut best);
    let mut best_margin = best.min_margin(problem);
    let (mut lo, mut hi) = (best_margin.max(0.0), bound.min(1.0));
    for _ in 0..THRESHOLD_ROUNDS {
        if hi - lo <= THRESHOLD_PRECISION {
            break;
        }
        let threshold = (lo + hi) / 2.0;
        let allocation = greedy(problem, &order, threshold);
        let margin = allocation.min_margin(problem);
        if margin > best_margin {
            (best, best_margin) = (allocation, margin);
        }
        if margin >= threshold {
            lo = threshold;
        } else {
            hi = threshold;
        }
    }
    improve(problem, &mut best);
    best
}

/// Candidate indices by capacity, largest first (ties: shortest `2s` first).
pub(crate) fn by_capacity(candidates: &[Candidate]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..candidates.len()).collect();
    order.sort_by(|&a, &b| {
        let (ca, cb) = (&candidates[a], &candidates[b]);
        cb.capacity.total_cmp(&ca.capacity).then(ca.min_length.total_cmp(&cb.min_length))
    });
    order
}

/// A stretch in the greedy's heap: the least supplied on top, the longest among equals.
#[derive(Debug, PartialEq)]
struct Supply {
    coverage: f64,
    length: f64,
    stretch: usize,
}

impl Eq for Supply {}

impl Ord for Supply {
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .coverage
            .total_cmp(&self.coverage)
            .then(self.length.total_cmp(&other.length))
            .then(other.stretch.cmp(&self.stretch))
    }
}

impl PartialOrd for Supply {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// The greedy over `order` (by capacity), with only the candidates whose best margin
/// reaches `threshold` (the others start in the pool).
fn greedy(problem: &Problem, order: &[usize], threshold: f64) -> Allocation {
    let Problem { lengths, candidates } = *problem;
    let mut loads = vec![Load::default(); lengths.len()];
    let mut heap: BinaryHeap<Supply> = lengths
        .iter()
        .enumerate()
        .map(|(stretch, &length)| Supply { coverage: 0.0, length, stretch })
        .collect();
    let mut pool = Vec::new();
    let mut skipped = Vec::with_capacity(GREEDY_TRIES);
    for &index in order {
        let candidate = &candidates[index];
        if candidate.best_margin() < threshold {
            pool.push(index);
            continue;
        }
        let mut placed = false;
        while skipped.len() < GREEDY_TRIES {
            let Some(top) = heap.pop() else { break };
            let load = &mut loads[top.stretch];
            if load.fits(top.length, candidate) {
                load.add(index, candidate);
                heap.push(Supply { coverage: load.coverage(top.length), ..top });
                placed = true;
                break;
            }
            skipped.push(top);
        }
        heap.extend(skipped.drain(..));
        if !placed {
            pool.push(index);
        }
    }
    Allocation { loads, pool }
}

/// A stretch ranked by margin, weakest first.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Ranked(f64, usize);

impl Eq for Ranked {}

impl Ord for Ranked {
    fn cmp(&self, other: &Self) -> Ordering {
        self.0.total_cmp(&other.0).then(self.1.cmp(&other.1))
    }
}

impl PartialOrd for Ranked {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// A change to the weakest stretch `b`, and possibly to a donor.
#[derive(Debug, Clone, Copy)]
enum Move {
    /// Put a member of `b` back in the pool.
    Drop { member: usize },
    /// Take the pool's candidate at `at`.
    Take { at: usize },
    /// Move `member` from `donor` to `b`.
    Shift { donor: usize, member: usize },
    /// Exchange `give` (of `b`) with `take` (of `donor`).
    Swap { donor: usize, give: usize, take: usize },
    /// Put `give` (of `b`) in the pool and take `take` from `donor`.
    Replace { donor: usize, give: usize, take: usize },
    /// Put `give` (of `b`) in the pool and take the pool's candidate at `at`.
    Trade { give: usize, at: usize },
}

struct Search<'a> {
    problem: &'a Problem<'a>,
    allocation: &'a mut Allocation,
    margins: Vec<f64>,
    ranked: BTreeSet<Ranked>,
}

fn improve(problem: &Problem, allocation: &mut Allocation) {
    let candidates = problem.candidates;
    allocation.pool.sort_by(|&a, &b| candidates[b].capacity.total_cmp(&candidates[a].capacity));
    let margins: Vec<f64> = allocation
        .loads
        .iter()
        .zip(problem.lengths)
        .map(|(load, &length)| load.margin(length, candidates))
        .collect();
    let ranked = margins.iter().enumerate().map(|(j, &m)| Ranked(m, j)).collect();
    let mut search = Search { problem, allocation, margins, ranked };
    for _ in 0..4 * problem.lengths.len() + 64 {
        let Some(&Ranked(margin, weakest)) = search.ranked.first() else { break };
        let Some(found) = search.best_move(weakest, margin) else { break };
        search.apply(weakest, found);
    }
}

impl Search<'_> {
    fn margin_after(&self, stretch: usize, out: Option<usize>, into: Option<usize>) -> Option<f64> {
        let length = self.problem.lengths[stretch];
        self.allocation.loads[stretch].margin_after(length, self.problem.candidates, out, into)
    }

    /// The move that leaves the two stretches it touches best off (their smaller margin
    /// largest), if it beats `margin`, the weakest stretch's margin now.
    fn best_move(&self, weakest: usize, margin: f64) -> Option<Move> {
        let mut best: Option<(f64, Move)> = None;
        let mut consider = |value: Option<f64>, found: Move| {
            if let Some(value) = value.filter(|&v| v > margin) {
                if best.is_none_or(|(b, _)| value > b) {
                    best = Some((value, found));
                }
            }
        };
        let members = &self.allocation.loads[weakest].members;
        for &member in members {
            consider(self.margin_after(weakest, Some(member), None), Move::Drop { member });
        }
        for (at, &index) in self.allocation.pool.iter().enumerate().take(POOL_SCAN) {
            consider(self.margin_after(weakest, None, Some(index)), Move::Take { at });
            for &give in members {
                consider(self.margin_after(weakest, Some(give), Some(index)), Move::Trade { give, at });
            }
        }
        for &Ranked(_, donor) in self.ranked.iter().rev().take(DONORS).filter(|r| r.1 != weakest) {
            for &take in &self.allocation.loads[donor].members {
                let donor_after = self.margin_after(donor, Some(take), None);
                let weakest_after = self.margin_after(weakest, None, Some(take));
                consider(both(weakest_after, donor_after), Move::Shift { donor, member: take });
                for &give in members {
                    let weakest_after = self.margin_after(weakest, Some(give), Some(take));
                    let swapped = self.margin_after(donor, Some(take), Some(give));
                    consider(both(weakest_after, swapped), Move::Swap { donor, give, take });
                    consider(both(weakest_after, donor_after), Move::Replace { donor, give, take });
                }
            }
        }
        best.map(|(_, found)| found)
    }

    /// Puts `index` in the pool, which stays sorted by capacity, largest first.
    fn put_in_pool(&mut self, index: usize) {
        let candidates = self.problem.candidates;
        let capacity = candidates[index].capacity;
        let at = self.allocation.pool.partition_point(|&p| candidates[p].capacity >= capacity);
        self.allocation.pool.insert(at, index);
    }

    fn apply(&mut self, weakest: usize, found: Move) {
        let candidates = self.problem.candidates;
        let shift = |search: &mut Self, from: usize, to: Option<usize>, index: usize| {
            search.allocation.loads[from].remove(index, &candidates[index]);
            match to {
                Some(to) => search.allocation.loads[to].add(index, &candidates[index]),
                None => search.put_in_pool(index),
            }
        };
        let from_pool = |search: &mut Self, at: usize| {
            let index = search.allocation.pool.remove(at);
            search.allocation.loads[weakest].add(index, &candidates[index]);
        };
        let touched = match found {
            Move::Drop { member } => {
                shift(self, weakest, None, member);
                None
            }
            Move::Take { at } => {
                from_pool(self, at);
                None
            }
            Move::Trade { give, at } => {
                from_pool(self, at);
                shift(self, weakest, None, give);
                None
            }
            Move::Shift { donor, member } => {
                shift(self, donor, Some(weakest), member);
                Some(donor)
            }
            Move::Swap { donor, give, take } => {
                shift(self, donor, Some(weakest), take);
                shift(self, weakest, Some(donor), give);
                Some(donor)
            }
            Move::Replace { donor, give, take } => {
                shift(self, donor, Some(weakest), take);
                shift(self, weakest, None, give);
                Some(donor)
            }
        };
        for stretch in std::iter::once(weakest).chain(touched) {
            self.ranked.remove(&Ranked(self.margins[stretch], stretch));
            let margin = self.allocation.loads[stretch].margin(self.problem.lengths[stretch], candidates);
            self.margins[stretch] = margin;
            self.ranked.insert(Ranked(margin, stretch));
        }
    }
}

/// The smaller of two margins, `None` if either move is impossible.
fn both(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    Some(a?.min(b?))
}

/// An upper bound on the smallest stretch margin of any allocation (`-inf` when there are
/// fewer candidates than stretches, `+inf` when there is no stretch). The smaller of:
///
/// - **Supply.** If every stretch has margin at least `m`, only candidates with
///   `1 - 2s/ℓ* >= m` can be used, each stretch needs one, and `L_j <= (1 - m) Σ_{i on j} ℓ*_i`
///   for the stretches without an unbounded member. With the candidates sorted by
///   `1 - 2s/ℓ*`, the `k` best (`k >= K`), `q` of them unbounded, give
///   `m <= min(u_k, 1 - (ΣL - the q longest L) / Σ their finite ℓ*)`; the bound is the best
///   of these over `k`.
/// - **Each stretch alone**, with every candidate whose `2s` fits it:
///   `m <= min(max u_i, 1 - L_j / Σ ℓ*_i)`.
pub(crate) fn upper_bound(problem: &Problem) -> f64 {
    let Problem { lengths, candidates } = *problem;
    supply_bound(lengths, candidates).min(per_stretch_bound(lengths, candidates))
}

fn supply_bound(lengths: &[f64], candidates: &[Candidate]) -> f64 {
    let stretches = lengths.len();
    if stretches == 0 {
        return f64::INFINITY;
    }
    let mut longest_first = lengths.to_vec();
    longest_first.sort_by(|a, b| b.total_cmp(a));
    let total: f64 = lengths.iter().sum();
    // The longest `q` lengths' sums, for q = 0..=K.
    let mut longest_sum = vec![0.0; stretches + 1];
    for (q, &length) in longest_first.iter().enumerate() {
        longest_sum[q + 1] = longest_sum[q] + length;
    }
    let mut by_best_margin: Vec<&Candidate> = candidates.iter().collect();
    by_best_margin.sort_by(|a, b| b.best_margin().total_cmp(&a.best_margin()));
    let (mut finite, mut unbounded) = (0.0, 0usize);
    let mut bound = f64::NEG_INFINITY;
    for (k, c) in by_best_margin.iter().enumerate() {
        if c.capacity.is_infinite() {
            unbounded += 1;
        } else {
            finite += c.capacity;
        }
        if k + 1 < stretches {
            continue;
        }
        let rest = total - longest_sum[unbounded.min(stretches)];
        let by_supply = if unbounded >= stretches || rest <= 0.0 { 1.0 } else { 1.0 - rest / finite };
        bound = bound.max(c.best_margin().min(by_supply));
    }
    bound
}

fn per_stretch_bound(lengths: &[f64], candidates: &[Candidate]) -> f64 {
    let mut by_min: Vec<&Candidate> = candidates.iter().collect();
    by_min.sort_by(|a, b| a.min_length.total_cmp(&b.min_length));
    // Prefix sums over candidates with the shortest `2s`: capacity, unbounded, best margin.
    let mut prefix = Vec::with_capacity(by_min.len() + 1);
    prefix.push((0.0, 0usize, f64::NEG_INFINITY));
    for c in &by_min {
        let &(finite, unbounded, best) = prefix.last().expect("prefix starts non-empty");
        prefix.push(if c.capacity.is_infinite() {
            (finite, unbounded + 1, best.max(1.0))
        } else {
            (finite + c.capacity, unbounded, best.max(c.best_margin()))
        });
    }
    lengths
        .iter()
        .map(|&length| {
            let fitting = by_min.partition_point(|c| c.min_length <= length);
            let (finite, unbounded, best) = prefix[fitting];
            let by_supply = if unbounded > 0 { 1.0 } else { 1.0 - length / finite };
            best.min(by_supply)
        })
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cand(capacity: f64, min_length: f64) -> Candidate {
        Candidate { capacity, min_length }
    }

    #[test]
    fn greedy_covers_two_sides() {
        let candidates = [cand(4.0, 0.5), cand(3.0, 0.5), cand(3.0, 0.5)];
        let lengths = [3.5, 5.0];
        let problem = Problem { lengths: &lengths, candidates: &candidates };
        let allocation = solve(&problem, upper_bound(&problem));
        // The greedy gives 4 + 3 to the 5 and a lone 3 to the 3.5 (which cannot hold it); a
        // swap ends with the 4 alone on 3.5 (1 - 3.5/4 = 0.125) and 3 + 3 on 5 (0.167), the
        // optimum.
        assert_eq!(allocation.loads[0].members, vec![0]);
        assert!((allocation.min_margin(&problem) - 0.125).abs() < 1e-12);
        assert!(upper_bound(&problem) >= allocation.min_margin(&problem));
    }

    #[test]
    fn bound_of_too_few_candidates_is_minus_infinity() {
        let candidates = [cand(4.0, 0.5)];
        let lengths = [1.0, 1.0];
        assert_eq!(upper_bound(&Problem { lengths: &lengths, candidates: &candidates }), f64::NEG_INFINITY);
    }

    #[test]
    fn bound_counts_unbounded_candidates_once_per_stretch() {
        // One unbounded candidate takes the longer stretch; the other needs 1 - 2/4.
        let candidates = [cand(f64::INFINITY, 0.5), cand(4.0, 0.5)];
        let lengths = [10.0, 2.0];
        let problem = Problem { lengths: &lengths, candidates: &candidates };
        assert!((upper_bound(&problem) - 0.5).abs() < 1e-12);
        assert!((solve(&problem, upper_bound(&problem)).min_margin(&problem) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn local_moves_drop_a_member_that_holds_the_margin_down() {
        // The greedy puts both on the one stretch; the small one (best margin 0.1) drags it
        // down, and the big one alone does better (1 - 2/4 = 0.5).
        let candidates = [cand(4.0, 0.5), cand(1.0, 0.9)];
        let lengths = [2.0];
        let problem = Problem { lengths: &lengths, candidates: &candidates };
        let allocation = solve(&problem, upper_bound(&problem));
        assert_eq!(allocation.loads[0].members, vec![0]);
        assert_eq!(allocation.pool, vec![1]);
    }
}
