//! Timing per call, for the benchmarks that print a distribution over the
//! states runs visit.

/// The clock's own cost (s): the least of many empty readings, taken off each
/// timed call.
pub fn clock_cost() -> f64 {
    (0..10_000)
        .map(|_| {
            let start = std::time::Instant::now();
            std::hint::black_box(start.elapsed().as_secs_f64())
        })
        .fold(f64::INFINITY, f64::min)
}

/// Prints the distribution of per-state times (ns).
pub fn distribution(name: &str, what: &str, ns: &mut [f64]) {
    ns.sort_by(f64::total_cmp);
    let at = |q: f64| ns[((ns.len() - 1) as f64 * q).round() as usize];
    println!(
        "{name}: {} {what}: median {:.0} ns, 90th percentile {:.0} ns, largest {:.0} ns, least {:.0} ns",
        ns.len(),
        at(0.5),
        at(0.9),
        at(1.0),
        at(0.0)
    );
}
