//! Helpers of the fixture tests: a run that must complete, its switches, and the
//! steering-rate continuity every fixture world must keep.

use cobot::sim::{Event, MemorySink, StepRow};
use cobot::world::Scenario;

pub fn run<A: cobot::plant::Physical<N, C>, const N: usize, const C: usize>(
    s: &Scenario<A, N, C>,
) -> MemorySink<N, C> {
    let mut sink = MemorySink::default();
    s.run(&s.settings, &mut sink, None)
        .unwrap_or_else(|e| panic!("{e}"));
    sink
}

pub fn switches<const N: usize, const C: usize>(
    sink: &MemorySink<N, C>,
) -> Vec<(f64, String, String, String)> {
    sink.events
        .iter()
        .filter_map(|e| match e {
            Event::Switch {
                time,
                from,
                to,
                why,
                ..
            } => Some((*time, from.clone(), to.clone(), why.clone())),
            _ => None,
        })
        .collect()
}

/// The commanded rates never change by more than the servo's acceleration allows
/// in one step, nor exceed its rate limit, through every switch.
pub fn assert_rates_bounded<A: cobot::plant::Physical<N, C>, const N: usize, const C: usize>(
    name: &str,
    s: &Scenario<A, N, C>,
    rows: &[StepRow<N, C>],
) -> f64 {
    let step = s.supervisor.max_rate_change;
    let worst = rows
        .windows(2)
        .map(|w| (w[1].steering_rate - w[0].steering_rate).amax())
        .fold(0.0, f64::max);
    assert!(
        worst <= step * (1.0 + 1e-12),
        "{name}: the commanded rate jumped by {worst} rad/s in one step (servo allows {step})"
    );
    let fastest = rows
        .iter()
        .map(|r| r.steering_rate.amax())
        .fold(0.0, f64::max);
    assert!(
        fastest <= s.supervisor.max_rate * (1.0 + 1e-12),
        "{name}: commanded {fastest} rad/s beyond the servo's {}",
        s.supervisor.max_rate
    );
    worst
}

/// [`assert_rates_bounded`], and, what those bounds cannot see (a rate-change
/// limit saturating every step is within them), no chatter: the run holds the
/// chatter invariant ([`super::chatter`], docs/physics.md "Invariants").
pub fn assert_rates_continuous<A: cobot::plant::Physical<N, C>, const N: usize, const C: usize>(
    name: &str,
    s: &Scenario<A, N, C>,
    rows: &[StepRow<N, C>],
) -> f64 {
    let worst = assert_rates_bounded(name, s, rows);
    super::chatter::assert_none(name, rows);
    worst
}
