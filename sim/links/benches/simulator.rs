//! Simulator throughput on the paper's Fig. 2 scenario (`scenarios/paper.toml`, planned by
//! the coordinator): steps per second of the world under the law and of its intruder's motion
//! alone (the chain of dependent RK4 stages that an offline run's second thread steps, and
//! so the floor of that run's time), the cost of one oracle
//! step (with and without a crossing), of the adversary's choice of target, and steps per
//! second of the control loop (robust law, 4 ms links) against the adversary.

use std::hint::black_box;

use barrier::Vec2;
use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use judge::oracle::{Guard, Oracle};
use links::control::{default_budget, run_controlled, ControlSettings, LoopLaw};
use links::impair::Impairment;
use links::Links;
use planner::{Plan, Scenario};
use world::motion::IntruderMotion;
use world::run::RunSettings;
use world::simulation::Simulation;

const STEPS: u64 = 1_000;

fn paper() -> (Scenario, Plan) {
    let text = include_str!("../../../scenarios/paper.toml");
    let scenario = Scenario::parse(text, "scenarios/paper.toml").expect("the paper's scenario parses");
    let plan = planner::plan::plan(&scenario).expect("the paper's scenario plans");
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
    let alone = IntruderMotion::new(motion).expect("the paper's motion is valid");
    let dt = scenario.sim.dt;
    group.bench_function("paper_intruder_steps", |b| {
        b.iter_batched(
            || alone.clone(),
            |mut motion| {
                for _ in 0..STEPS {
                    motion.advance(dt);
                    black_box(motion.position());
                }
                motion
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

fn adversary_and_control(c: &mut Criterion) {
    let (scenario, plan) = paper();
    let start = scenario.motion.as_ref().expect("the paper's scenario has a motion").initial_position();
    let spec = planner::MotionSpec::adversary_from(start, 10.0, 0);
    let intruder = IntruderMotion::new(&spec).expect("a valid adversary");
    let sim =
        Simulation::new(&scenario.polygon, &plan, intruder.clone(), scenario.sim.dt).expect("dt is valid");
    let defenders: Vec<Vec2> = plan.assignments.iter().map(|a| a.position).collect();
    let mut group = c.benchmark_group("adversary");
    group.bench_function("candidates_paper_fleet", |b| {
        b.iter(|| black_box(sim.field().candidates(&black_box(start), 10.0, &defenders)))
    });
    let links = Links {
        samples: Impairment::new(0.004, 0.0, 0.0).expect("valid"),
        commands: Impairment::NONE,
        seed: 0,
    };
    let budget = default_budget(1e-4, 1e-3, &links).expect("a valid budget");
    let control = ControlSettings::new(1e-4, 1e-3, LoopLaw::Robust(budget), links).expect("valid settings");
    let settings = RunSettings::new(STEPS as f64 * 1e-4, 1e-4).expect("valid settings");
    group.throughput(Throughput::Elements(STEPS));
    group.bench_function("controlled_robust_steps", |b| {
        b.iter(|| {
            run_controlled(&scenario.polygon, &plan, intruder.clone(), settings, &control, &mut |_, _| {})
                .expect("the robust law is within budget")
        })
    });
    group.finish();
}

criterion_group!(benches, simulator_steps, oracle_step, adversary_and_control);
criterion_main!(benches);
