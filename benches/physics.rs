//! The physics-backed plant: one control period of the rapier Scooter (servos,
//! velocity projection, rapier step), and a whole 20 s Scooter run at 1 kHz
//! through the sampled loop, with the rows at the step's midpoint (the plant's
//! scheme) and at its start (the first-order scheme it replaced), in one run.
//! Targets: the run at least 100 times faster than real time on one core; the
//! midpoint plant no slower than 1.5 times the start-row one.
//!
//! Then one control period of the physics plant at the states the bundled
//! physics runs visit: each run's plant inputs (the person's wrench and the
//! commanded rates) replayed into a fresh plant, every period timed in order
//! (the best of 5 replays), the distribution printed, and the whole replay as a
//! criterion benchmark: Scooter, the jib with its load, an obstacle world, both
//! arms.

use cobot::plant::Physical;
use cobot::sim::{MemorySink, Metrics, MetricsConfig};
use cobot::world::{AnyScenario, Scenario};

mod common;
#[path = "common/timing.rs"]
mod timing;
use criterion::measurement::WallTime;
use criterion::BenchmarkGroup;
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{SVector, Vector3};
use std::hint::black_box;

fn scooter(set: &[(&str, &str)]) -> cobot::world::Scenario<cobot::cobot::Scooter, 3, 3> {
    match common::bundled("scooter_push", set) {
        AnyScenario::Scooter(s) => s,
        _ => unreachable!(),
    }
}

fn bench(c: &mut Criterion) {
    let s = scooter(&[]);
    let mut plant = s.make_plant().unwrap();
    let wrench = Vector3::new(5.0, 2.0, 0.1);
    let rates = Vector3::new(0.1, 0.1, 0.1);
    c.bench_function("physics_step/scooter", |b| {
        b.iter(|| {
            plant
                .step(black_box(&wrench), black_box(&rates), 1e-3)
                .unwrap()
        })
    });

    let run = scooter(&[("sim.duration", "20.0")]);
    let mut g = c.benchmark_group("physics_run");
    g.sample_size(10);
    g.bench_function("scooter_20s_1khz", |b| {
        b.iter(|| {
            let mut m = Metrics::new(MetricsConfig::default());
            run.run(&run.settings, &mut m, None).unwrap();
            black_box(m.steps)
        })
    });
    let mut start_rows = run.clone();
    if let cobot::plant::PlantSetup::Physics { spec, .. } = &mut start_rows.setup {
        spec.rows = cobot::plant::physics::RowPose::Start;
    }
    g.bench_function("scooter_20s_1khz_start_rows", |b| {
        b.iter(|| {
            let mut m = Metrics::new(MetricsConfig::default());
            start_rows.run(&start_rows.settings, &mut m, None).unwrap();
            black_box(m.steps)
        })
    });
    // The same run saving every step to an .rrd (target: at most 1.3 times the plain run).
    let path = std::env::temp_dir().join("cobot-bench.rrd");
    let planned = run.follower.path.polyline(0.01, (0.0, 20.0));
    g.bench_function("scooter_20s_1khz_save_rrd", |b| {
        b.iter(|| {
            let sinks = cobot::record::Sinks {
                save: Some(path.clone()),
                ..Default::default()
            };
            let features = cobot::record::Features {
                columns: run.coordinates(),
                fixtures: false,
                faults: false,
                joints: 0,
            };
            let rec = sinks
                .open("bench", cobot::record::blueprint(&features))
                .unwrap();
            let r = cobot::record::RerunSink::<3, 3>::new(
                rec,
                run.plant.arch(),
                &features,
                &planned,
                "world",
                "settings",
            )
            .unwrap();
            // As `cobot run --save` records: on a thread of its own.
            let mut r = cobot::sim::Background::new(r).unwrap();
            let mut m = Metrics::new(MetricsConfig::default());
            {
                let mut fan = cobot::sim::Fanout(vec![&mut m, &mut r]);
                run.run(&run.settings, &mut fan, None).unwrap();
            }
            r.into_inner().unwrap().finish().unwrap();
            black_box(m.steps)
        })
    });
    g.finish();
}

/// A run's plant inputs, period by period: the wrench of the step that row
/// `k + 1` reports and the rates row `k` sent.
type Inputs<const N: usize, const C: usize> = Vec<(SVector<f64, N>, SVector<f64, C>)>;

fn inputs<A: Physical<N, C>, const N: usize, const C: usize>(
    s: &Scenario<A, N, C>,
) -> Inputs<N, C> {
    let mut sink = MemorySink::default();
    s.run(&s.settings, &mut sink, None).unwrap();
    sink.rows
        .windows(2)
        .map(|w| (w[1].plant.wrench, w[0].steering_rate))
        .collect()
}

/// Replays `inputs` into a fresh plant; returns each period's time (s, less the
/// clock's own cost) and the final configuration.
fn replay<A: Physical<N, C>, const N: usize, const C: usize>(
    s: &Scenario<A, N, C>,
    inputs: &Inputs<N, C>,
    clock: f64,
) -> (Vec<f64>, SVector<f64, N>) {
    let mut plant = s.make_plant().unwrap();
    let dt = s.settings.dt;
    let times = inputs
        .iter()
        .map(|(wrench, rates)| {
            let start = std::time::Instant::now();
            plant.step(black_box(wrench), black_box(rates), dt).unwrap();
            start.elapsed().as_secs_f64() - clock
        })
        .collect();
    (times, plant.sensors(0.0).config)
}

fn over_run<A: Physical<N, C>, const N: usize, const C: usize>(
    g: &mut BenchmarkGroup<WallTime>,
    name: &str,
    s: &Scenario<A, N, C>,
) {
    let inputs = inputs(s);
    let clock = timing::clock_cost();
    let mut best = vec![f64::INFINITY; inputs.len()];
    let mut end = None;
    for _ in 0..5 {
        let (times, config) = replay(s, &inputs, clock);
        for (b, t) in best.iter_mut().zip(times) {
            *b = b.min(t);
        }
        end = Some(config);
    }
    // The replay is the run's plant: it ends where the run did.
    let mut sink = MemorySink::default();
    s.run(&s.settings, &mut sink, None).unwrap();
    let want = sink.rows.last().unwrap().config;
    let off = (end.unwrap() - want).amax();
    let mut ns: Vec<f64> = best.iter().map(|t| t * 1e9).collect();
    timing::distribution(name, "periods in order", &mut ns);
    println!(
        "{name}: mean {:.0} ns a period; the replay ends {off:.1e} from the run",
        ns.iter().sum::<f64>() / ns.len() as f64
    );
    g.bench_function(format!("{name}_periods_in_order"), |b| {
        b.iter(|| black_box(replay(s, &inputs, 0.0).1))
    });
}

fn periods(c: &mut Criterion) {
    let mut g = c.benchmark_group("physics_period");
    g.sample_size(10);
    let physics = [("sim.plant", "physics")];
    for name in [
        "scooter_push",
        "jib_load",
        "scooter_obstacle",
        "arm3_line",
        "arm4_paper",
    ] {
        cobot::each_scenario!(common::bundled(name, &physics), s => over_run(&mut g, name, &s));
    }
    g.finish();
}

criterion_group!(benches, bench, periods);
criterion_main!(benches);
