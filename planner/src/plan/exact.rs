//! The exact planner for small fleets: branch and bound over "candidate -> stretch or
//! pool", largest capacity first, looking only for allocations that beat a target margin.
//!
//! **Bound.** At each node, for the target margin `m` (the best so far, plus a hair):
//! every member already placed must have `1 - 2s/ℓ* >= m`; a stretch still short of
//! `L / (1 - m)` capacity has a *deficit*; only the candidates left with `1 - 2s/ℓ* >= m`
//! can fill deficits, each stretch with some deficit needs at least one of them, and the
//! ones whose `2s` fits the stretch's room must hold enough. And, with the `d` deficits
//! largest first and the `r` capacities left largest first: the `k` largest deficits can
//! draw on at most `r - (d - k)` candidates (each other deficit needs one), so their sum
//! cannot exceed the `r - d + k` largest capacities; and those candidates must be able to
//! make up `k` stretches each short of the `k`-th deficit, one per candidate at least that
//! large and at least two per stretch for the smaller ones (pooled). This last count makes
//! the bound exact when every stretch needs exactly one more defender (a bottleneck
//! assignment). A node that fails any of these is cut.
//!
//! **Symmetry.** Identical candidates take stretches in non-decreasing order, and among
//! empty stretches of one length only the first is tried: each allocation is then reached
//! in one canonical form only.
//!
//! The search is exhaustive unless it visits more than its node budget; the caller then
//! falls back to the heuristic's answer and says so.

use super::model::{Allocation, Candidate, Load, Problem};

/// A margin must beat the best so far by this much to count as better.
const IMPROVEMENT: f64 = 1e-12;

/// What the search found.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Found {
    /// An allocation whose smallest margin beats the target, the best found; `None` when
    /// there is none (if `complete`) or none was found.
    pub better: Option<Allocation>,
    /// Whether the search was exhaustive (within the node budget).
    pub complete: bool,
    pub nodes: u64,
}

/// Looks for the allocation with the largest smallest margin, among those above `beat`
/// (and above 0: a cover needs a positive margin).
pub(crate) fn search(problem: &Problem, beat: f64, node_budget: u64) -> Found {
    let mut order = super::heuristic::by_capacity(problem.candidates);
    order.retain(|&i| problem.candidates[i].best_margin() > 0.0);
    let mut tree = Tree {
        problem,
        loads: vec![Load::default(); problem.lengths.len()],
        choices: vec![0; order.len()],
        order,
        target: beat.max(0.0) + IMPROVEMENT,
        best: None,
        nodes: 0,
        node_budget,
    };
    tree.descend(0);
    let complete = tree.nodes <= node_budget;
    let better = tree.best.map(|loads| {
        let placed: Vec<bool> = (0..problem.candidates.len())
            .map(|i| loads.iter().any(|load: &Load| load.members.contains(&i)))
            .collect();
        let pool = (0..problem.candidates.len()).filter(|&i| !placed[i]).collect();
        Allocation { loads, pool }
    });
    Found { better, complete, nodes: tree.nodes }
}

struct Tree<'a> {
    problem: &'a Problem<'a>,
    /// Candidates in the order they are decided.
    order: Vec<usize>,
    loads: Vec<Load>,
    /// The choice at each depth: a stretch, or `loads.len()` for the pool.
    choices: Vec<usize>,
    target: f64,
    best: Option<Vec<Load>>,
    nodes: u64,
    node_budget: u64,
}

impl Tree<'_> {
    fn descend(&mut self, depth: usize) {
        self.nodes += 1;
        if self.nodes > self.node_budget || !self.may_beat(depth) {
            return;
        }
        if depth == self.order.len() {
            let margin = self.min_margin();
            if margin >= self.target {
                self.best = Some(self.loads.clone());
                self.target = margin + IMPROVEMENT;
            }
            return;
        }
        let index = self.order[depth];
        let candidate = self.problem.candidates[index];
        for choice in self.choices_for(depth, &candidate) {
            self.choices[depth] = choice;
            if let Some(load) = self.loads.get_mut(choice) {
                load.add(index, &candidate);
                self.descend(depth + 1);
                self.loads[choice].remove(index, &candidate);
            } else {
                self.descend(depth + 1);
            }
            if self.nodes > self.node_budget {
                return;
            }
        }
    }

    fn min_margin(&self) -> f64 {
        let Problem { lengths, candidates } = *self.problem;
        self.loads
            .iter()
            .zip(lengths)
            .map(|(l, &len)| l.margin(len, candidates))
            .fold(f64::INFINITY, f64::min)
    }

    /// The stretches `candidate` may take at `depth` (least supplied first, canonical forms
    /// only), then the pool.
    fn choices_for(&self, depth: usize, candidate: &Candidate) -> Vec<usize> {
        let lengths = self.problem.lengths;
        let floor = match depth.checked_sub(1) {
            Some(previous) if self.problem.candidates[self.order[previous]] == *candidate => {
                self.choices[previous]
            }
            _ => 0,
        };
        let mut stretches: Vec<usize> = (floor..lengths.len())
            .filter(|&j| self.loads[j].fits(lengths[j], candidate))
            .filter(|&j| {
                // Among empty stretches of one length, only the first.
                !self.loads[j].is_empty()
                    || !(0..j).any(|i| self.loads[i].is_empty() && lengths[i] == lengths[j])
            })
            .collect();
        stretches.sort_by(|&a, &b| {
            self.loads[a].coverage(lengths[a]).total_cmp(&self.loads[b].coverage(lengths[b]))
        });
        stretches.push(lengths.len());
        stretches
    }

    /// The bound of the module doc: whether some completion of this node could reach the
    /// target margin.
    fn may_beat(&self, depth: usize) -> bool {
        let Problem { lengths, candidates } = *self.problem;
        let target = self.target;
        if target > 1.0 {
            return false;
        }
        // Largest capacity first, as `order` is.
        let left: Vec<&Candidate> = self.order[depth..]
            .iter()
            .map(|&i| &candidates[i])
            .filter(|c| c.best_margin() >= target)
            .collect();
        let mut deficits = Vec::new();
        for (load, &length) in self.loads.iter().zip(lengths) {
            if load.weakest_member(candidates) < target {
                return false;
            }
            let deficit = load.deficit(length, target);
            if deficit > 0.0 {
                let room = load.room(length);
                let fitting: f64 = left.iter().filter(|c| c.min_length <= room).map(|c| c.capacity).sum();
                if fitting < deficit {
                    return false;
                }
                deficits.push(deficit);
            }
        }
        enough_left(&mut deficits, &left)
    }
}

/// The counting conditions of the module doc, on `left` sorted by capacity, largest first.
fn enough_left(deficits: &mut [f64], left: &[&Candidate]) -> bool {
    let (d, r) = (deficits.len(), left.len());
    if d > r {
        return false;
    }
    deficits.sort_by(|a, b| b.total_cmp(a));
    let mut capacity: f64 = left[..r - d].iter().map(|c| c.capacity).sum();
    let mut needed = 0.0;
    for (k, &deficit) in deficits.iter().enumerate() {
        needed += deficit;
        capacity += left[r - d + k].capacity;
        if needed > capacity || coverable(deficit, &left[..r - d + k + 1]) <= k {
            return false;
        }
    }
    true
}

/// How many stretches, each short of `deficit`, the candidates `usable` (largest first)
/// could make up at most: one per candidate of at least `deficit`, and the smaller ones
/// pooled, at least two per stretch.
fn coverable(deficit: f64, usable: &[&Candidate]) -> usize {
    let large = usable.partition_point(|c| c.capacity >= deficit);
    let small = &usable[large..];
    let pooled = (small.iter().map(|c| c.capacity).sum::<f64>() / deficit).floor() as usize;
    large + pooled.min(small.len() / 2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::heuristic;

    fn cand(capacity: f64, min_length: f64) -> Candidate {
        Candidate { capacity, min_length }
    }

    #[test]
    fn finds_the_optimum_the_greedy_misses() {
        // Two stretches of 5; capacities 4, 3, 3, 3.  Best: {4, 3} / {3, 3} -> 1 - 5/6.
        let candidates = [cand(4.0, 0.2), cand(3.0, 0.2), cand(3.0, 0.2), cand(3.0, 0.2)];
        let lengths = [5.0, 5.0];
        let problem = Problem { lengths: &lengths, candidates: &candidates };
        let outcome = search(&problem, 0.0, 1_000_000);
        assert!(outcome.complete);
        let best = outcome.better.unwrap();
        assert!((best.min_margin(&problem) - (1.0 - 5.0 / 6.0)).abs() < 1e-12);
        assert!(best.pool.is_empty());
        // Nothing beats it.
        let again = search(&problem, best.min_margin(&problem), 1_000_000);
        assert!(again.complete && again.better.is_none());
        assert!(heuristic::upper_bound(&problem) >= best.min_margin(&problem) - 1e-12);
    }

    #[test]
    fn proves_infeasibility() {
        let candidates = [cand(2.0, 0.2), cand(2.0, 0.2)];
        let lengths = [3.0, 1.0, 1.0];
        let outcome = search(&Problem { lengths: &lengths, candidates: &candidates }, 0.0, 1_000_000);
        assert!(outcome.complete && outcome.better.is_none());
    }

    #[test]
    fn stops_at_the_node_budget() {
        let candidates: Vec<Candidate> = (0..10).map(|i| cand(1.0 + i as f64 * 0.1, 0.01)).collect();
        let lengths = [1.0, 1.1, 1.2, 1.3];
        let outcome = search(&Problem { lengths: &lengths, candidates: &candidates }, 0.0, 5);
        assert!(!outcome.complete);
    }

    #[test]
    fn the_counting_conditions_match_deficits_to_capacities() {
        let (a, b) = (cand(2.0, 0.1), cand(2.0, 0.1));
        // Deficits 3 and 0.5 with two capacities of 2: the deficit of 3 gets one of them only.
        assert!(!enough_left(&mut [0.5, 3.0], &[&a, &b]));
        assert!(enough_left(&mut [1.5, 2.0], &[&a, &b]));
        assert!(!enough_left(&mut [0.1, 0.1, 0.1], &[&a, &b]));
        // Two deficits of 2.5: the sums (5 <= 5.4) pass, but only one candidate reaches 2.5
        // and the two small ones pooled (2.4) cannot make up the second.
        let (big, small) = (cand(3.0, 0.1), cand(1.2, 0.1));
        assert!(!enough_left(&mut [2.5, 2.5], &[&big, &small, &small]));
        assert!(enough_left(&mut [2.5, 2.5], &[&big, &big, &small]));
    }
}
