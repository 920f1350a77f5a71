//! One controller step: forward transformation of the measured steering, the
//! control law (39) with its closed-form M^-1, and the tangent, curvature and
//! steering transformations to steering rates. Target: under 1 us for Scooter.

use cobot::control::Sensors;
use cobot::world::{AnyScenario, World};
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::SVector;
use std::hint::black_box;

fn scenario(name: &str) -> AnyScenario {
    let text = cobot::cli::BUNDLED.iter().find(|(n, _)| *n == name).unwrap().1;
    World::from_text(name, text, &[]).unwrap().build().unwrap()
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("controller_step");
    match scenario("scooter_helix") {
        AnyScenario::Scooter(s) => {
            let sensors = Sensors { time: 0.0, config: s.plant.config, velocity: s.state.heading * 0.5, steering: s.plant.steering, force: SVector::zeros() };
            g.bench_function("scooter", |b| {
                b.iter(|| {
                    let law = s.follower.law(black_box(&sensors), black_box(&s.state)).unwrap();
                    black_box(s.follower.steer(&sensors, &law, &s.state, 0.5))
                })
            });
        }
        _ => unreachable!(),
    }
    match scenario("jib_circle") {
        AnyScenario::Jib(s) => {
            let sensors = Sensors { time: 0.0, config: s.plant.config, velocity: s.state.heading * 0.5, steering: s.plant.steering, force: SVector::zeros() };
            g.bench_function("jib", |b| {
                b.iter(|| {
                    let law = s.follower.law(black_box(&sensors), black_box(&s.state)).unwrap();
                    black_box(s.follower.steer(&sensors, &law, &s.state, 0.5))
                })
            });
        }
        _ => unreachable!(),
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
