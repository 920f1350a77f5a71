//! Whole runs, in process (no start-up, no terminal): the paper's kinematic
//! worlds at their bundled length, and a physics run plain against the same run
//! writing its per-step CSV to a file, in one criterion run so the ratio is
//! measured on one machine state.
//!
//! Target: the CSV run at most 1.5 times the plain run. The kinematic runs'
//! speed-ups are measured against the code before a change by timing the two
//! builds' `cobot run` in turns (docs/performance.md, "Whole kinematic runs").
//!
//! `cargo bench --bench runs`

use cobot::sim::{Background, CsvSink, Fanout, Metrics};
use cobot::world::AnyScenario;

mod common;
use common::bundled as scenario;
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

/// Where a run's rows go besides the metrics.
#[derive(Clone, Copy)]
enum Csv<'a> {
    None,
    /// A CSV file as `cobot run --csv` writes it: flushed, synced to the disk and
    /// renamed at the end.
    File(&'a std::path::Path),
    /// The same bytes into a file that is not synced: the cost of the rows alone.
    Unsynced(&'a std::path::Path),
}

/// One run into the metrics alone, or also into a CSV file.
fn run(s: &AnyScenario, csv: Csv) -> u64 {
    fn go<A: cobot::plant::Physical<N, C>, const N: usize, const C: usize>(
        s: &cobot::world::Scenario<A, N, C>,
        csv: Csv,
    ) -> u64 {
        let mut m = Metrics::new(s.metrics);
        let path = match csv {
            Csv::None => {
                s.run(&s.settings, &mut m, None).unwrap();
                return m.steps;
            }
            Csv::File(p) | Csv::Unsynced(p) => p,
        };
        let (file, w) = cobot::sim::PartialFile::create(path).unwrap();
        // As `cobot run --csv` writes it: formatted on a thread of its own.
        let mut sink = Background::new(CsvSink::new(w, &s.coordinates()).unwrap()).unwrap();
        {
            let mut fan = Fanout(vec![&mut m, &mut sink]);
            s.run(&s.settings, &mut fan, None).unwrap();
        }
        let mut w = sink.into_inner().unwrap().into_inner();
        match csv {
            Csv::File(_) => file.commit(w).unwrap(),
            _ => std::io::Write::flush(&mut w).unwrap(),
        }
        m.steps
    }
    cobot::each_scenario!(s, s => go(s, csv))
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("kinematic_run");
    g.sample_size(20);
    for name in ["scooter_helix", "jib_line", "unicycle_waypoints"] {
        let s = scenario(name, &[]);
        g.bench_function(name, |b| b.iter(|| black_box(run(&s, Csv::None))));
    }
    g.finish();

    // A 20 s physics run at 1 kHz, plain and with every step in the CSV.
    let s = scenario("scooter_push", &[("sim.duration", "20.0")]);
    let path = std::env::temp_dir().join("cobot-bench.csv");
    let mut g = c.benchmark_group("csv");
    g.sample_size(10);
    for (name, csv) in [
        ("scooter_push_20s_plain", Csv::None),
        ("scooter_push_20s_csv", Csv::File(&path)),
        ("scooter_push_20s_csv_unsynced", Csv::Unsynced(&path)),
    ] {
        g.bench_function(name, |b| b.iter(|| black_box(run(&s, csv))));
    }
    g.finish();
    let _ = std::fs::remove_file(&path);
}

criterion_group!(benches, bench);
criterion_main!(benches);
