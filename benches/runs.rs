//! Whole runs, in process (no start-up, no terminal): the paper's kinematic
//! worlds at their bundled length, and a physics run plain against the same run
//! writing its per-step CSV to a file, in one criterion run so the ratio is
//! measured on one machine state.
//!
//! Targets (issue 16): the CSV run at most 1.5 times the plain run. The kinematic
//! runs' speed-ups are measured against the code before the change by timing the
//! two builds' `cobot run` in turns (see the README's "Measured").
//!
//! `cargo bench --bench runs`

use cobot::sim::{CsvSink, Fanout, Metrics};
use cobot::world::AnyScenario;

mod common;
use common::bundled as scenario;
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

/// One run into the metrics alone, or also into a CSV file.
fn run(s: &AnyScenario, csv: Option<&std::path::Path>) -> u64 {
    fn go<A: cobot::plant::Physical<N, C>, const N: usize, const C: usize>(
        s: &cobot::world::Scenario<A, N, C>,
        csv: Option<&std::path::Path>,
    ) -> u64 {
        let mut m = Metrics::new(s.metrics);
        match csv {
            None => s.run(&s.settings, &mut m, None).unwrap(),
            Some(path) => {
                let (file, w) = cobot::sim::PartialFile::create(path).unwrap();
                let mut sink = CsvSink::new(w, &s.coordinates()).unwrap();
                {
                    let mut fan = Fanout(vec![&mut m, &mut sink]);
                    s.run(&s.settings, &mut fan, None).unwrap();
                }
                file.commit(sink.into_inner()).unwrap();
            }
        }
        m.steps
    }
    match s {
        AnyScenario::Jib(s) => go(s, csv),
        AnyScenario::Scooter(s) => go(s, csv),
        AnyScenario::Unicycle(s) => go(s, csv),
    }
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("kinematic_run");
    g.sample_size(20);
    for name in ["scooter_helix", "jib_line", "unicycle_waypoints"] {
        let s = scenario(name, &[]);
        g.bench_function(name, |b| b.iter(|| black_box(run(&s, None))));
    }
    g.finish();

    // A 20 s physics run at 1 kHz, plain and with every step in the CSV.
    let s = scenario("scooter_push", &[("sim.duration", "20.0")]);
    let path = std::env::temp_dir().join("cobot-bench.csv");
    let mut g = c.benchmark_group("csv");
    g.sample_size(10);
    g.bench_function("scooter_push_20s_plain", |b| {
        b.iter(|| black_box(run(&s, None)))
    });
    g.bench_function("scooter_push_20s_csv", |b| {
        b.iter(|| black_box(run(&s, Some(&path))))
    });
    g.finish();
    let _ = std::fs::remove_file(&path);
}

criterion_group!(benches, bench);
criterion_main!(benches);
