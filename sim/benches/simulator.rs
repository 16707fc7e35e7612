//! Simulator throughput on the paper's Fig. 2 scenario (`scenarios/paper.toml`, planned by
//! the coordinator): steps per second of the world under the law, and the cost of one
//! oracle step (with and without a crossing).

use std::hint::black_box;

use barrier::Vec2;
use coordinator::{Plan, Scenario};
use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use sim::motion::IntruderMotion;
use sim::oracle::{Guard, Oracle};
use sim::world::Simulation;

const STEPS: u64 = 1_000;

fn paper() -> (Scenario, Plan) {
    let text = include_str!("../../scenarios/paper.toml");
    let scenario = Scenario::parse(text, "scenarios/paper.toml").expect("the paper's scenario parses");
    let plan = coordinator::plan::plan(&scenario).expect("the paper's scenario plans");
    (scenario, plan)
}

fn simulator_steps(c: &mut Criterion) {
    let (scenario, plan) = paper();
    let motion = scenario.motion.as_ref().expect("the paper's scenario has a motion");
    let intruder = IntruderMotion::new(motion).expect("the paper's motion is valid");
    let sim = Simulation::new(&scenario.polygon, &plan, intruder, scenario.sim.dt).expect("dt is valid");
    let mut group = c.benchmark_group("simulator");
    group.throughput(Throughput::Elements(STEPS));
    group.bench_function("paper_fig2_steps", |b| {
        b.iter_batched(
            || sim.clone(),
            |mut sim| {
                for _ in 0..STEPS {
                    let u = sim.law_controls();
                    sim.advance(&u).expect("the law's controls are valid");
                }
                sim
            },
            BatchSize::SmallInput,
        )
    });
    group.finish();
}

fn oracle_step(c: &mut Criterion) {
    let (scenario, plan) = paper();
    let guards: Vec<Guard> = plan
        .assignments
        .iter()
        .map(|a| Guard { side: a.side, stretch: *a.law.segment(), s: a.law.defender().s() })
        .collect();
    let oracle = Oracle::new(&scenario.polygon, guards);
    let defenders: Vec<Vec2> = plan.assignments.iter().map(|a| a.position).collect();
    // A step of 1 mm straight across side 1 at x = -1.5 (under d2), and one inside.
    let across = (Vec2::new(-1.5, -0.0005), Vec2::new(-1.5, 0.0005));
    let inside = (Vec2::new(0.0, 1.0), Vec2::new(0.0, 1.001));
    let mut group = c.benchmark_group("oracle");
    for (name, (x0, x1)) in [("step_with_crossing", across), ("step_without_crossing", inside)] {
        group.bench_function(name, |b| {
            b.iter_batched(
                || oracle.clone(),
                |mut oracle| black_box(oracle.observe(0.0, 1e-4, &x0, &x1, &defenders, &defenders)),
                BatchSize::SmallInput,
            )
        });
    }
    group.finish();
}

criterion_group!(benches, simulator_steps, oracle_step);
criterion_main!(benches);
