//! The physics-backed plant: one control period of the rapier Scooter (servos,
//! velocity projection, rapier step), and a whole 20 s Scooter run at 1 kHz
//! through the sampled loop, with the rows at the step's midpoint (the plant's
//! scheme) and at its start (the first-order scheme it replaced), in one run.
//! Targets: the run at least 100 times faster than real time on one core; the
//! midpoint plant no slower than 1.5 times the start-row one.

use cobot::sim::{Metrics, MetricsConfig};
use cobot::world::AnyScenario;

mod common;
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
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
                &run.plant.arch,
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

criterion_group!(benches, bench);
criterion_main!(benches);
