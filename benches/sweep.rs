//! Sweeps: throughput on one and two worker threads (one run, so the ratio is
//! measured on the same machine state), and peak memory against the case count.
//!
//! Targets: two threads at least 1.9 times one; the peak resident memory of a
//! 1,000,000-case sweep within a few MB of a 10,000-case one (rows stream to the
//! CSV through a bounded reorder buffer; nothing is held per case).
//!
//! `cargo bench --bench sweep` (the memory part first, since the peak only grows;
//! `COBOT_BENCH_CASES=N` changes the large sweep's count).

use cobot::sweep::{parse_vary, table, Design, Sampling, Shard, Sweep};
use criterion::{criterion_group, Criterion};
use std::io::Write;

fn sweep(world: &str, set: &[(&str, &str)], vary: &str) -> Sweep {
    let set = set
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    let design = Design::new(vec![parse_vary(vary).unwrap()], None, 0, Sampling::Random).unwrap();
    Sweep::new(world, set, design).unwrap()
}

/// Runs every case, writing the rows as `cobot sweep --csv` does, to a sink.
fn run(s: &Sweep, threads: usize) -> u64 {
    let mut out = std::io::BufWriter::new(std::io::sink());
    let mut rows = 0u64;
    let identity = table::identity(s, None);
    s.run(
        Shard::ALL,
        threads,
        None,
        &mut |i, v, o| {
            rows += 1;
            writeln!(out, "{}", table::row(&identity, i, v, &o).join(","))
        },
        &|| {},
    )
    .unwrap();
    rows
}

fn peak_kb() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .unwrap_or(0)
}

/// The cheapest real case: the jib's line, kinematic, 10 steps.
fn memory() {
    let large: u64 = std::env::var("COBOT_BENCH_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1_000_000);
    let cheap = [("sim.plant", "\"kinematic\""), ("sim.duration", "0.01")];
    for n in [10_000, large] {
        let s = sweep("jib_line", &cheap, &format!("controller.lambda=1:2:{n}"));
        let start = std::time::Instant::now();
        let rows = run(&s, 2);
        assert_eq!(rows, n);
        println!(
            "sweep memory: {n} cases of jib_line (10 kinematic steps) on 2 threads in {:.1} s, peak resident {} kB",
            start.elapsed().as_secs_f64(),
            peak_kb()
        );
    }
}

/// Physics cases as a robustness study runs them: Scooter pushed for 2 s at 1 kHz.
fn throughput(c: &mut Criterion) {
    // 64 cases, so the last case a thread takes is a small share of its work.
    let s = sweep(
        "scooter_push",
        &[("sim.duration", "2")],
        "plant.wheels.0.mu=0.6:1.0:64",
    );
    let mut g = c.benchmark_group("sweep_64_physics_cases");
    g.sample_size(10);
    for threads in [1, 2] {
        g.bench_function(format!("{threads}_threads"), |b| {
            b.iter(|| run(&s, threads))
        });
    }
    g.finish();
}

criterion_group!(benches, throughput);

fn main() {
    memory();
    benches();
    Criterion::default().configure_from_args().final_summary();
}
