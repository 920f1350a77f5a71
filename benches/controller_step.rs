//! One controller step: forward transformation of the measured steering, the
//! control law (39) with its closed-form M^-1, and the tangent, curvature and
//! steering transformations to steering rates. Target: under 1 us for Scooter.
//! Also one update of a virtual-fixture set (switching rule and law): Scooter in
//! free mode, and sliding along a wall.

use cobot::control::{ControlEvents, Controller, Mode, Sensors};
use cobot::world::{AnyScenario, Scenario, World};
use criterion::measurement::WallTime;
use criterion::{criterion_group, criterion_main, BenchmarkGroup, Criterion};
use nalgebra::SVector;
use std::hint::black_box;

fn scenario(name: &str) -> AnyScenario {
    let text = cobot::world::bundled::WORLDS
        .iter()
        .find(|(n, _)| *n == name)
        .unwrap()
        .1;
    World::from_text(name, text, &[]).unwrap().build().unwrap()
}

fn step<A: cobot::plant::Physical<N, C>, const N: usize, const C: usize>(
    g: &mut BenchmarkGroup<WallTime>,
    name: &str,
    s: &Scenario<A, N, C>,
) {
    let sensors = Sensors {
        time: 0.0,
        config: s.plant.config,
        velocity: s.state.heading * 0.5,
        steering: s.plant.steering,
        force: SVector::zeros(),
    };
    g.bench_function(name, |b| {
        b.iter(|| {
            let fwd = s.follower.forward(black_box(&sensors));
            let law = s.follower.law(&sensors, &fwd, black_box(&s.state)).unwrap();
            black_box(s.follower.steer(&sensors, &law, &s.state, 0.5))
        })
    });
}

/// One fixture-set update at `sensors` (which keep it in `mode`).
fn fixture_step<A: cobot::plant::Physical<N, C>, const N: usize, const C: usize>(
    g: &mut BenchmarkGroup<WallTime>,
    name: &str,
    s: &Scenario<A, N, C>,
    sensors: Sensors<N, C>,
    mode: Mode,
) {
    let mut set = s.fixtures.clone().unwrap();
    let fwd = set.forward(&sensors);
    set.update(&sensors, &fwd, 1e-3, &mut ControlEvents::default())
        .unwrap();
    assert_eq!(set.mode(), mode, "{name}");
    g.bench_function(name, |b| {
        b.iter(|| {
            let fwd = set.forward(black_box(&sensors));
            let out = set.update(&sensors, &fwd, 1e-3, &mut ControlEvents::default());
            set.advance(1e-3);
            black_box(out)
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
    if let AnyScenario::Scooter(s) = scenario("scooter_wall") {
        // Moving at 0.5 m/s along x under a push at 30 degrees: free mode.
        let v = SVector::<f64, 3>::new(0.5, 0.0, 0.0);
        let force = SVector::<f64, 3>::new(8.66, 5.0, 0.0);
        fixture_step(
            &mut g,
            "scooter_free_mode",
            &s,
            Sensors {
                time: 0.0,
                config: s.plant.config,
                velocity: v,
                steering: s.plant.steering,
                force,
            },
            Mode::Free,
        );
        // A tenth of a millimetre past the wall, sliding along it, pushed into it.
        let on = SVector::<f64, 3>::new(1.0, 0.2501, 0.0);
        fixture_step(
            &mut g,
            "scooter_on_wall",
            &s,
            Sensors {
                time: 0.0,
                config: on,
                velocity: v,
                steering: s.plant.steering,
                force,
            },
            Mode::Wall(0),
        );
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
