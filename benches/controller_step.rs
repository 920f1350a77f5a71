//! One controller step: forward transformation of the measured steering, the
//! control law (39) with its closed-form M^-1, and the tangent, curvature and
//! steering transformations to steering rates. Target: under 1 us for Scooter.

use cobot::cobot::Architecture;
use cobot::control::Sensors;
use cobot::world::{AnyScenario, Scenario, World};
use criterion::measurement::WallTime;
use criterion::{criterion_group, criterion_main, BenchmarkGroup, Criterion};
use nalgebra::SVector;
use std::hint::black_box;

fn scenario(name: &str) -> AnyScenario {
    let text = cobot::cli::BUNDLED.iter().find(|(n, _)| *n == name).unwrap().1;
    World::from_text(name, text, &[]).unwrap().build().unwrap()
}

fn step<A: Architecture<N, C>, const N: usize, const C: usize>(g: &mut BenchmarkGroup<WallTime>, name: &str, s: &Scenario<A, N, C>) {
    let sensors = Sensors { time: 0.0, config: s.plant.config, velocity: s.state.heading * 0.5, steering: s.plant.steering, force: SVector::zeros() };
    g.bench_function(name, |b| {
        b.iter(|| {
            let fwd = s.follower.forward(black_box(&sensors));
            let law = s.follower.law(&sensors, &fwd, black_box(&s.state)).unwrap();
            black_box(s.follower.steer(&sensors, &law, &s.state, 0.5))
        })
    });
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("controller_step");
    if let AnyScenario::Scooter(s) = scenario("scooter_helix") {
        step(&mut g, "scooter", &s);
    }
    if let AnyScenario::Jib(s) = scenario("jib_circle") {
        step(&mut g, "jib", &s);
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
