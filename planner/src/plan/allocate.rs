//! Which candidate goes to which gap: the search suited to the problem's size (exact up to
//! [`EXACT_LIMIT`] candidates and [`NODE_BUDGET`] nodes, the heuristic with its bound
//! otherwise), then the leftovers offered to the weakest gaps.

use super::model::{self, Allocation, Problem};
use super::{exact, heuristic, Method, Search, Spares, EXACT_LIMIT, NODE_BUDGET};

/// How many of the weakest gaps a leftover defender is offered to.
const FILL_SCAN: usize = 64;

/// Runs the search suited to the problem's size and, for [`Spares::Margins`], offers the
/// leftovers around.
pub(super) fn allocate(problem: &Problem, spares: Spares) -> (Allocation, Option<Search>) {
    if problem.lengths.is_empty() {
        let pool = (0..problem.candidates.len()).collect();
        return (Allocation { loads: Vec::new(), pool }, None);
    }
    let bound = heuristic::upper_bound(problem);
    let mut allocation = heuristic::solve(problem, bound);
    let mut method = Method::Heuristic { exact_gave_up: false };
    let mut exhaustive = false;
    if problem.candidates.len() <= EXACT_LIMIT {
        let outcome = exact::search(problem, allocation.min_margin(problem), NODE_BUDGET);
        if let Some(better) = outcome.better {
            allocation = better;
        }
        exhaustive = outcome.complete;
        method = if exhaustive {
            Method::Exact { nodes: outcome.nodes }
        } else {
            Method::Heuristic { exact_gave_up: true }
        };
    }
    // Filling never lowers a margin, and cannot beat the optimum.
    if spares == Spares::Margins {
        fill(problem, &mut allocation);
    }
    let reached = allocation.min_margin(problem);
    let bound = if exhaustive { reached.max(0.0) } else { bound };
    let search = Search {
        method,
        gaps: problem.lengths.len(),
        candidates: problem.candidates.len(),
        margin: Some(reached).filter(|&m| m > 0.0),
        bound: Some(bound).filter(|b| b.is_finite()),
    };
    (allocation, Some(search))
}

/// Offers each pool candidate (largest capacity first) to the weakest gaps, and puts it on
/// the first whose margin it raises.
pub(super) fn fill(problem: &Problem, allocation: &mut Allocation) {
    let Problem { lengths, candidates } = *problem;
    let margin = |loads: &[model::Load], j: usize| loads[j].margin(lengths[j], candidates);
    let mut ranked: Vec<usize> = (0..lengths.len()).collect();
    ranked.sort_by(|&a, &b| margin(&allocation.loads, a).total_cmp(&margin(&allocation.loads, b)));
    let mut pool = std::mem::take(&mut allocation.pool);
    pool.sort_by(|&a, &b| candidates[b].capacity.total_cmp(&candidates[a].capacity));
    for index in pool {
        let loads = &allocation.loads;
        let target = ranked.iter().take(FILL_SCAN).position(|&j| {
            let now = margin(loads, j);
            loads[j].margin_after(lengths[j], candidates, None, Some(index)).is_some_and(|after| after > now)
        });
        match target {
            Some(at) => {
                let j = ranked.remove(at);
                allocation.loads[j].add(index, &candidates[index]);
                let after = margin(&allocation.loads, j);
                let to = ranked.partition_point(|&k| margin(&allocation.loads, k) < after);
                ranked.insert(to, j);
            }
            None => allocation.pool.push(index),
        }
    }
}
