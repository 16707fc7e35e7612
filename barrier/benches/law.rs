//! One evaluation of the barriers and the clamped law (67): the agents' hot path.

use barrier::{DefenderParams, GuardLaw, IntruderLimits, Segment, Vec2};
use criterion::{black_box, criterion_group, criterion_main, Criterion};

fn control_law(c: &mut Criterion) {
    let limits = IntruderLimits::new(10.0, 0.001).expect("valid limits");
    let defender = DefenderParams::new(8.5, 0.5, &limits).expect("valid defender");
    let segment = Segment::new(Vec2::new(-6.0, 5.196152), Vec2::new(-3.0, 0.0));
    let law = GuardLaw::new(segment, defender, limits, None).expect("valid law");
    let x_d = Vec2::new(-4.5, 2.598076);
    let x_a = Vec2::new(1.2, 4.9);
    c.bench_function("barriers + clamped law (67)", |b| {
        b.iter(|| {
            let h = law.barriers(black_box(&x_d), black_box(&x_a));
            law.control(&h)
        })
    });
    c.bench_function("capacity (25)", |b| {
        b.iter(|| barrier::equations::capacity(black_box(8.5), black_box(0.5), 10.0, 0.001))
    });
}

criterion_group!(benches, control_law);
criterion_main!(benches);
