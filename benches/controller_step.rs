//! One controller step: forward transformation of the measured steering, the
//! control law (39) with its closed-form M^-1, and the tangent, curvature and
//! steering transformations to steering rates. Target: under 1 us for Scooter.
//! Also one update of a virtual-fixture set (switching rule and law): Scooter in
//! free mode, and sliding along a wall.
//!
//! The step at the start state flatters it (the forward transformation's
//! rotations converge at once there), so the step is also measured over the
//! states a run visits: every 20th step of the bundled kinematic runs, in one
//! criterion benchmark (the mean), and each state alone for the distribution
//! (median, 90th percentile, largest), printed before criterion runs.
//!
//! A serial arm keeps its last joint solution (Newton's `q = L(R)` starts from
//! it), so timing one state 2000 times would time the cached solution: its step
//! is measured over every state of the run in order, each step starting from the
//! previous step's solution as in a run, each state timed once per pass (the best
//! of 5 passes, less the clock's own cost).

use cobot::control::{ControlEvents, Controller, Mode, Sensors};
use cobot::world::{AnyScenario, Scenario};

mod common;
#[path = "common/timing.rs"]
mod timing;
use criterion::measurement::WallTime;
use criterion::{criterion_group, criterion_main, BenchmarkGroup, Criterion};
use nalgebra::SVector;
use std::hint::black_box;

fn scenario(name: &str) -> AnyScenario {
    common::bundled(name, &[])
}

fn step<A: cobot::plant::Physical<N, C>, const N: usize, const C: usize>(
    g: &mut BenchmarkGroup<WallTime>,
    name: &str,
    s: &Scenario<A, N, C>,
) {
    let sensors = Sensors {
        time: 0.0,
        config: *s.plant.config(),
        velocity: s.state.heading * 0.5,
        steering: *s.plant.steering(),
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

/// The sensed states and follower states of every `every`-th step of a kinematic
/// run.
fn visited<A: cobot::plant::Physical<N, C>, const N: usize, const C: usize>(
    s: &Scenario<A, N, C>,
    every: usize,
) -> Vec<(Sensors<N, C>, cobot::control::FollowerState<N>)> {
    let mut sink = cobot::sim::MemorySink::default();
    s.run(&s.settings, &mut sink, None).unwrap();
    sink.rows
        .iter()
        .step_by(every)
        .map(|r| {
            let sensors = Sensors {
                time: r.time,
                config: r.config,
                velocity: SVector::zeros(),
                steering: r.steering,
                force: SVector::zeros(),
            };
            // The heading: the allowed direction, signed as the run had it.
            let t = s.follower.forward(&sensors).direction;
            let tp = s.follower.path.eval(r.sp).tangent;
            let t = if t.dot(&tp) * r.alignment < 0.0 {
                -t
            } else {
                t
            };
            (
                Sensors {
                    velocity: t * r.speed,
                    ..sensors
                },
                cobot::control::FollowerState {
                    sp: r.sp,
                    dsp: r.dsp,
                    tc: t,
                    heading: t,
                    alignment: r.alignment,
                },
            )
        })
        .collect()
}

fn one<A: cobot::plant::Physical<N, C>, const N: usize, const C: usize>(
    s: &Scenario<A, N, C>,
    sensors: &Sensors<N, C>,
    state: &cobot::control::FollowerState<N>,
) {
    let fwd = s.follower.forward(black_box(sensors));
    if let Ok(law) = s.follower.law(sensors, &fwd, black_box(state)) {
        black_box(s.follower.steer(sensors, &law, state, 0.5));
    }
}

/// Each visited state timed alone (the best of 5 rounds of 2000 calls), and the
/// distribution printed; then all of them in one criterion benchmark.
fn over_visited<A: cobot::plant::Physical<N, C>, const N: usize, const C: usize>(
    g: &mut BenchmarkGroup<WallTime>,
    name: &str,
    s: &Scenario<A, N, C>,
) {
    let states = visited(s, 20);
    let mut ns: Vec<f64> = states
        .iter()
        .map(|(sensors, state)| {
            (0..5)
                .map(|_| {
                    let start = std::time::Instant::now();
                    for _ in 0..2000 {
                        one(s, sensors, state);
                    }
                    start.elapsed().as_secs_f64() * 1e9 / 2000.0
                })
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    timing::distribution(name, "visited states", &mut ns);
    g.bench_function(format!("{name}_visited_states_each"), |b| {
        let mut k = 0;
        b.iter(|| {
            let (sensors, state) = &states[k % states.len()];
            k += 1;
            one(s, sensors, state)
        })
    });
}

/// Every state of the run in order, as a run meets them (see the top).
fn over_run<A: cobot::plant::Physical<N, C>, const N: usize, const C: usize>(
    g: &mut BenchmarkGroup<WallTime>,
    name: &str,
    s: &Scenario<A, N, C>,
) {
    let states = visited(s, 1);
    let clock = timing::clock_cost();
    let mut best = vec![f64::INFINITY; states.len()];
    for _ in 0..5 {
        let run = s.clone();
        for (k, (sensors, state)) in states.iter().enumerate() {
            let start = std::time::Instant::now();
            one(&run, sensors, state);
            best[k] = best[k].min(start.elapsed().as_secs_f64() - clock);
        }
    }
    let mut ns: Vec<f64> = best.iter().map(|t| t * 1e9).collect();
    timing::distribution(name, "states in order", &mut ns);
    let run = s.clone();
    g.bench_function(format!("{name}_states_in_order"), |b| {
        let mut k = 0;
        b.iter(|| {
            let (sensors, state) = &states[k % states.len()];
            k += 1;
            one(&run, sensors, state)
        })
    });
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("controller_step");
    if let AnyScenario::Serial3(s) = scenario("arm3_line") {
        over_run(&mut g, "arm3_line", &s);
    }
    if let AnyScenario::Serial4(s) = scenario("arm4_paper") {
        over_run(&mut g, "arm4_paper", &s);
    }
    if let AnyScenario::Scooter(s) = scenario("scooter_helix") {
        over_visited(&mut g, "scooter_helix", &s);
    }
    if let AnyScenario::Jib(s) = scenario("jib_line") {
        over_visited(&mut g, "jib_line", &s);
    }
    if let AnyScenario::Unicycle(s) = scenario("unicycle_waypoints") {
        over_visited(&mut g, "unicycle_waypoints", &s);
    }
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
                config: *s.plant.config(),
                velocity: v,
                steering: *s.plant.steering(),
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
                steering: *s.plant.steering(),
                force,
            },
            Mode::Wall(0),
        );
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
