//! What the exact search costs at its limit: random fleets of `EXACT_LIMIT` defenders on
//! random polygons of 3 to 12 sides (each side a gap), the worst node count and time.
//! The figure behind `planner::plan::EXACT_LIMIT` (docs/performance.md, "Planner"):
//!
//! ```sh
//! cargo run --release -p planner --example exact_cost [FLEETS]
//! ```

use std::time::Instant;

use planner::plan::{plan_fleet, synthetic, Method, EXACT_LIMIT};

fn main() {
    let fleets: u64 = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(600);
    let (mut worst_nodes, mut worst_time, mut exact, mut gave_up) = (0u64, 0.0f64, 0u64, 0u64);
    for seed in 0..fleets {
        let sides = 3 + (seed % 10) as usize;
        let Ok(instance) = synthetic::instance(seed, sides, EXACT_LIMIT, 1.2) else { continue };
        let started = Instant::now();
        let Ok(plan) = plan_fleet(&instance.polygon, &instance.limits, &instance.fleet, None) else {
            continue;
        };
        let elapsed = started.elapsed().as_secs_f64();
        match plan.search.map(|s| s.method) {
            Some(Method::Exact { nodes }) => {
                exact += 1;
                worst_nodes = worst_nodes.max(nodes);
                worst_time = worst_time.max(elapsed);
            }
            Some(Method::Heuristic { exact_gave_up: true }) => gave_up += 1,
            _ => {}
        }
    }
    println!(
        "{fleets} fleets of {EXACT_LIMIT} on 3-12 sides: {exact} exact (worst {worst_nodes} nodes, {:.3} s), {gave_up} over the node budget",
        worst_time
    );
}
