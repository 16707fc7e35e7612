//! A second start for a layered plan: the candidates dealt round-robin by capacity into one
//! group per layer, and each layer planned on its own with its group (exactly, when the group
//! is small). A fleet of `k` like copies then gets one copy per layer, each placed as the best
//! single-layer plan of one copy, which the joint search over all layers' gaps does not find
//! by itself. The better of the two allocations is kept, so this never makes a plan worse.

use super::allocate::{allocate, fill};
use super::model::{Allocation, Candidate, Load, Problem};
use super::{heuristic, Method, Search, Spares};

/// The better of `joint` (the joint search's allocation, with its `search`) and the dealt
/// one, for gaps in the layers `gap_layers` (one per gap) of a `layers`-layer plan, the
/// leftovers used as `spares` says. An exhaustive joint search is already optimal and is kept
/// as it is.
pub(super) fn better(
    problem: &Problem,
    joint: (Allocation, Option<Search>),
    gap_layers: &[usize],
    layers: usize,
    spares: Spares,
) -> (Allocation, Option<Search>) {
    let (allocation, search) = joint;
    let exhaustive = matches!(search.as_ref().map(|s| s.method), Some(Method::Exact { .. }));
    if layers < 2 || exhaustive {
        return (allocation, search);
    }
    let mut dealt = dealt(problem, gap_layers, layers, spares);
    if spares == Spares::Margins {
        fill(problem, &mut dealt);
    }
    let reached = dealt.min_margin(problem);
    if reached <= allocation.min_margin(problem) {
        return (allocation, search);
    }
    let search = search.map(|s| Search { margin: Some(reached).filter(|&m| m > 0.0), ..s });
    (dealt, search)
}

/// Each layer planned alone with every `layers`-th candidate by capacity.
fn dealt(problem: &Problem, gap_layers: &[usize], layers: usize, spares: Spares) -> Allocation {
    let order = heuristic::by_capacity(problem.candidates);
    let mut loads = vec![Load::default(); problem.lengths.len()];
    let mut pool = Vec::new();
    for layer in 0..layers {
        let gaps: Vec<usize> = (0..problem.lengths.len()).filter(|&j| gap_layers[j] == layer).collect();
        let group: Vec<usize> = order.iter().copied().skip(layer).step_by(layers).collect();
        let lengths: Vec<f64> = gaps.iter().map(|&j| problem.lengths[j]).collect();
        let candidates: Vec<Candidate> = group.iter().map(|&i| problem.candidates[i]).collect();
        let (alone, _) = allocate(&Problem { lengths: &lengths, candidates: &candidates }, spares);
        for (&j, load) in gaps.iter().zip(&alone.loads) {
            for &member in &load.members {
                loads[j].add(group[member], &problem.candidates[group[member]]);
            }
        }
        pool.extend(alone.pool.iter().map(|&member| group[member]));
    }
    Allocation { loads, pool }
}
