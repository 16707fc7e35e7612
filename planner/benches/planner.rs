//! The planner's cost: the paper's fleet placed automatically (exact search), and a seeded
//! random star polygon of 10,000 sides with 50,000 defenders (heuristic with bound).

use criterion::{black_box, criterion_group, criterion_main, Criterion};

use planner::plan::{plan, plan_fleet, synthetic};
use planner::Scenario;

fn paper_auto(c: &mut Criterion) {
    let text = include_str!("../../scenarios/paper-auto.toml");
    let scenario = Scenario::parse(text, "paper-auto.toml").expect("scenarios/paper-auto.toml is valid");
    c.bench_function("plan paper-auto (9 defenders, exact)", |b| {
        b.iter(|| plan(black_box(&scenario)).expect("the paper fleet plans"))
    });
}

fn large(c: &mut Criterion) {
    let instance = synthetic::instance(2024, 10_000, 50_000, 1.5).expect("seed 2024 gives a simple polygon");
    let mut group = c.benchmark_group("plan large");
    group.sample_size(10);
    group.bench_function("10000 sides, 50000 defenders (heuristic)", |b| {
        b.iter(|| {
            plan_fleet(black_box(&instance.polygon), &instance.limits, &instance.fleet, None)
                .expect("the synthetic fleet plans")
        })
    });
    group.finish();
}

criterion_group!(benches, paper_auto, large);
criterion_main!(benches);
