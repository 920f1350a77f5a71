//! The closed loop on the ideal kinematic plant: exactly `y'' = -K_p y - K_d y'`
//! in pathlength (docs/theory.md section 6), independent of the operator's speed profile,
//! through reversals, and with a clear error at the singularity.

use crate::common;

use cobot::control::ControlError;
use cobot::sim::{Event, RunError};
use cobot::world::{AnyScenario, Scenario, World};
use common::*;

/// The analytic double-pole response `(y0 + (y0' + lambda y0) s) e^{-lambda s}`.
fn analytic(y0: f64, dy0: f64, lambda: f64, s: f64) -> f64 {
    (y0 + (dy0 + lambda * y0) * s) * (-lambda * s).exp()
}

fn check_second_order<A: cobot::plant::Physical<N, C>, const N: usize, const C: usize>(
    s: &Scenario<A, N, C>,
    lambda: f64,
) -> f64 {
    let sink = run(s).unwrap_or_else(|(e, _)| panic!("{e}"));
    let first = sink.rows[0];
    // dR'(0) = T(0) - s_p'(0) T_p(s_p(0)).
    let tp = s.follower.path.eval(s.state.sp).tangent;
    let dy0 = s.state.tc - tp * s.state.dsp;
    let mut worst: f64 = 0.0;
    let mut compared = 0;
    for r in &sink.rows {
        for j in 0..N {
            let want = analytic(first.error[j], dy0[j], lambda, r.s);
            worst = worst.max((r.error[j] - want).abs());

            compared += 1;
        }
    }
    // Every step of the run, each component.
    assert!(compared >= 1000 * N, "only {compared} samples compared");
    assert_eq!(compared, sink.rows.len() * N);
    worst
}

fn second_order_for(name: &str) -> f64 {
    let lambda = 2.0;
    cobot::each_scenario!(scenario(name, &[("controller.lambda", "2.0")]), s => check_second_order(&s, lambda))
}

#[test]
fn jib_line_error_follows_the_analytic_second_order_response() {
    let worst = second_order_for("jib_line");
    eprintln!("largest deviation from the analytic response: {worst:.3e}");
    assert!(
        worst < 1e-6,
        "largest deviation from the analytic response: {worst:.3e}"
    );
}

#[test]
fn jib_circle_error_follows_the_analytic_second_order_response() {
    let worst = second_order_for("jib_circle");
    eprintln!("largest deviation from the analytic response: {worst:.3e}");
    assert!(
        worst < 1e-6,
        "largest deviation from the analytic response: {worst:.3e}"
    );
}

/// The serial arms: the paper's controller through the joint-space route
/// (Newton's `q = L(R)`, `F^-1` and the hyper-dual second derivative), each
/// world with its own gain.
#[test]
fn arm_errors_follow_the_analytic_second_order_response() {
    for (name, lambda) in [("arm3_line", 20.0), ("arm4_paper", 10.0)] {
        let worst = cobot::each_scenario!(
            scenario(name, &[("controller.lambda", &lambda.to_string())]),
            s => check_second_order(&s, lambda)
        );
        eprintln!("{name}: largest deviation from the analytic response: {worst:.3e}");
        assert!(worst < 1e-6, "{name}: {worst:.3e}");
    }
}

#[test]
fn scooter_helix_error_follows_the_analytic_second_order_response() {
    let worst = second_order_for("scooter_helix");
    eprintln!("largest deviation from the analytic response: {worst:.3e}");
    assert!(
        worst < 1e-6,
        "largest deviation from the analytic response: {worst:.3e}"
    );
}

#[test]
fn unicycle_error_follows_the_analytic_second_order_response() {
    let worst = second_order_for("unicycle_waypoints");
    eprintln!("largest deviation from the analytic response: {worst:.3e}");
    assert!(
        worst < 1e-6,
        "largest deviation from the analytic response: {worst:.3e}"
    );
}

#[test]
fn full_gain_matrices_give_each_component_its_own_poles() {
    // K_p = p1 p2, K_d = -(p1 + p2) per component: poles (-1, -3) on x, (-2, -2) on y.
    let s = common::jib(
        "jib_line",
        &[
            ("controller.kp", "[3.0, 4.0]"),
            ("controller.kd", "[4.0, 4.0]"),
        ],
    );
    let sink = run(&s).unwrap();
    let tp = s.follower.path.eval(s.state.sp).tangent;
    let dy0 = s.state.tc - tp * s.state.dsp;
    let y0 = sink.rows[0].error;
    let mut worst: f64 = 0.0;
    let mut compared = 0;
    for r in &sink.rows {
        compared += 1;
        // x: poles -1, -3: y = a e^{-s} + b e^{-3 s}, a + b = y0, -a - 3b = y0'.
        let b = -(dy0[0] + y0[0]) / 2.0;
        let a = y0[0] - b;
        let want_x = a * (-r.s).exp() + b * (-3.0 * r.s).exp();
        worst = worst.max((r.error[0] - want_x).abs());
        worst = worst.max((r.error[1] - analytic(y0[1], dy0[1], 2.0, r.s)).abs());
    }
    assert!(compared >= 1000, "only {compared} steps compared");
    assert!(worst < 1e-6, "largest deviation: {worst:.3e}");
}

fn traced_paths_agree(name: &str, other_profile: &str) -> f64 {
    let (a, b) = match (
        scenario(name, &[]),
        scenario(name, &[("operator.profile", other_profile)]),
    ) {
        (AnyScenario::Jib(a), AnyScenario::Jib(b)) => (
            run(&a)
                .unwrap()
                .rows
                .iter()
                .map(|r| (r.s, r.config.as_slice().to_vec()))
                .collect::<Vec<_>>(),
            run(&b).unwrap(),
        ),
        _ => unreachable!(),
    };
    let mut worst: f64 = 0.0;
    let mut compared = 0;
    for (s, cfg) in &a {
        if let Some(c) = config_at(&b.rows, *s) {
            worst = worst.max((c - nalgebra::Vector2::new(cfg[0], cfg[1])).norm());
            compared += 1;
        }
    }
    assert!(compared > 1000, "only {compared} points compared");
    worst
}

#[test]
fn path_traced_does_not_depend_on_the_speed_profile() {
    // The same worlds, pushed at a constant 1.5 instead of the 0.5 -> 2.5 -> 0.5 ramp.
    for name in ["jib_line", "jib_circle"] {
        let worst = traced_paths_agree(name, "[[0.0, 1.5], [8.0, 1.5]]");
        assert!(
            worst < 1e-6,
            "{name}: traced curves differ by {worst:.3e} at equal pathlength"
        );
    }
}

#[test]
fn scooter_path_does_not_depend_on_the_speed_profile() {
    let (a, b) = match (
        scenario("scooter_helix", &[]),
        scenario(
            "scooter_helix",
            &[("operator.profile", "[[0.0, 0.9], [10.0, 0.9]]")],
        ),
    ) {
        (AnyScenario::Scooter(a), AnyScenario::Scooter(b)) => (run(&a).unwrap(), run(&b).unwrap()),
        _ => unreachable!(),
    };
    let mut worst: f64 = 0.0;
    let mut compared = 0;
    for r in &a.rows {
        if let Some(c) = config_at(&b.rows, r.s) {
            worst = worst.max((c - r.config).norm());
            compared += 1;
        }
    }
    assert!(compared > 1000, "only {compared} points compared");
    assert!(
        worst < 1e-6,
        "traced (x, y, theta) curves differ by {worst:.3e} at equal pathlength"
    );
}

#[test]
fn a_reversal_keeps_the_cobot_on_the_path() {
    // Converge going forward, then the operator pulls back: speed 1 -> -1 over t = 10..11 s.
    let s = common::jib(
        "jib_circle",
        &[
            (
                "operator.profile",
                "[[0.0, 1.0], [10.0, 1.0], [11.0, -1.0], [16.0, -1.0]]",
            ),
            ("sim.duration", "16.0"),
        ],
    );
    let sink = run(&s).unwrap_or_else(|(e, _)| panic!("{e}"));
    let reversals: Vec<_> = sink
        .events
        .iter()
        .filter(|e| matches!(e, Event::Reversal { .. }))
        .collect();
    assert_eq!(reversals.len(), 1, "events: {:?}", sink.events);
    let before = sink
        .rows
        .iter()
        .filter(|r| r.time > 9.0 && r.time < 10.5)
        .map(|r| r.error.norm())
        .fold(0.0, f64::max);
    let after = sink
        .rows
        .iter()
        .filter(|r| r.time > 10.5)
        .map(|r| r.error.norm())
        .fold(0.0, f64::max);
    let dist_after = sink
        .rows
        .iter()
        .filter(|r| r.time > 10.5)
        .map(|r| r.distance)
        .fold(0.0, f64::max);
    assert!(
        before < 1e-4,
        "not converged before the reversal: {before:.3e}"
    );
    assert!(
        after < 1e-4,
        "left the path after the reversal: |dR| up to {after:.3e}"
    );
    assert!(
        dist_after < 1e-4,
        "distance to the path after the reversal up to {dist_after:.3e}"
    );
    // It really went back: the reference pathlength decreases at the end.
    let last = sink.rows.last().unwrap();
    let at_rev = sink.rows.iter().find(|r| r.time >= 10.5).unwrap();
    assert!(
        last.sp < at_rev.sp - 3.0,
        "s_p went from {} to {}",
        at_rev.sp,
        last.sp
    );
    assert!(last.config.iter().all(|v| v.is_finite()));
}

#[test]
fn a_start_perpendicular_to_the_path_is_rejected_by_name() {
    // Jib at (1.5, 0) moving along +y; the line y = 0 runs along x: T . T_p = 0.
    let err = World::from_text(
        "perp.toml",
        bundled("jib_line"),
        &[("path.direction".into(), "[1.0, 0.0]".into())],
    )
    .unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("initial.direction") && msg.contains("perpendicular"),
        "{msg}"
    );
}

#[test]
fn a_perpendicular_configuration_stops_with_a_clear_error_and_no_nan() {
    // Moving along +y at (1.5, 0) onto a path that runs along x: T . T_p = 0 exactly.
    // The law must refuse rather than divide by T . T_p.
    let mut s = common::jib("jib_line", &[]);
    let line = cobot::path::Line::new(
        nalgebra::Vector2::new(0.0, 0.0),
        nalgebra::Vector2::new(1.0, 0.0),
    )
    .unwrap();
    s.follower.path = std::sync::Arc::new(line);
    s.state.sp = 1.5;
    match run(&s) {
        Err((
            RunError::Control {
                error: e @ ControlError::Perpendicular { alignment, .. },
                time,
            },
            sink,
        )) => {
            assert!(alignment.abs() < 1e-12 && time == 0.0);
            assert!(e.to_string().contains("perpendicular"), "{e}");
            assert!(sink
                .rows
                .iter()
                .all(|r| r.error.iter().all(|v| v.is_finite())));
            assert!(
                sink.events
                    .iter()
                    .any(|e| matches!(e, Event::Singularity { .. })),
                "no singularity event: {:?}",
                sink.events
            );
        }
        other => panic!(
            "expected a singularity error, got {:?}",
            other.map(|s| s.rows.len()).map_err(|e| e.0.to_string())
        ),
    }
}

/// A closed waypoint loop: three laps on the unicycle, the error following the
/// analytic double-pole response throughout (the wrap included), and no end of
/// path to pass.
#[test]
fn a_closed_waypoint_loop_is_followed_lap_after_lap() {
    let set = [
        (
            "path.points",
            "[[0.0, 0.0], [1.5, -0.5], [3.0, 0.0], [3.5, 1.0], [3.0, 2.0], [1.5, 2.5], [0.0, 2.0], [-0.5, 1.0]]",
        ),
        ("path.closed", "true"),
        ("initial.config", "[0.0, -0.05]"),
        ("sim.duration", "60"),
        ("controller.lambda", "2.0"),
    ];
    let s = match scenario("unicycle_waypoints", &set) {
        AnyScenario::Unicycle(s) => s,
        _ => unreachable!(),
    };
    assert!(s.follower.path.span().is_none(), "a loop has no ends");
    let worst = check_second_order(&s, 2.0);
    eprintln!("closed loop: largest deviation from the analytic response {worst:.3e}");
    assert!(worst < 1e-6, "largest deviation: {worst:.3e}");
    let sink = run(&s).unwrap_or_else(|(e, _)| panic!("{e}"));
    // The loop is about 9.6 m: 30 m of travel is three laps and more.
    let last = sink.rows.last().unwrap();
    let lap = 9.0;
    assert!(last.sp > 3.0 * lap, "s_p = {}", last.sp);
    assert!(!sink
        .events
        .iter()
        .any(|e| matches!(e, cobot::sim::Event::PathEnd { .. })));
}

/// The kinematic loop shares one forward transformation per state between the
/// plant and the controller only where they are the same cobot read truly; there
/// the run is the same, bit for bit, as one that computes both.
#[test]
fn sharing_the_forward_transformation_changes_no_bit() {
    use cobot::plant::PlantSetup;
    use cobot::sim::{simulate, KinematicLoop, MemorySink};
    /// The paper's continuous loop of a kinematic world's scenario.
    fn kinematic_loop<A: cobot::plant::Physical<N, C>, const N: usize, const C: usize>(
        s: &Scenario<A, N, C>,
    ) -> KinematicLoop<A, N, C> {
        let PlantSetup::Kinematic { operator } = &s.setup else {
            panic!("a kinematic world")
        };
        KinematicLoop::new(
            s.follower.clone(),
            s.sensors.clone(),
            s.plant.clone(),
            operator.clone(),
            s.state,
        )
    }
    fn rows<A: cobot::plant::Physical<N, C>, const N: usize, const C: usize>(
        s: &Scenario<A, N, C>,
        shared: bool,
    ) -> (bool, Vec<cobot::sim::StepRow<N, C>>) {
        let system = kinematic_loop(s);
        let shares = system.shares_forward();
        let mut system = if shared {
            system
        } else {
            system.without_shared_forward()
        };
        let mut sink = MemorySink::default();
        simulate(
            &mut system,
            &*s.follower.path,
            Some(s.state.sp),
            &s.settings,
            &mut sink,
            None,
        )
        .unwrap();
        (shares, sink.rows)
    }
    /// The run shared and not: whether it shares, and each run's state bits.
    fn both<A: cobot::plant::Physical<N, C>, const N: usize, const C: usize>(
        s: &Scenario<A, N, C>,
    ) -> (bool, Vec<u64>, Vec<u64>) {
        let bits = |r: Vec<cobot::sim::StepRow<N, C>>| -> Vec<u64> {
            r.iter()
                .flat_map(|r| {
                    r.config
                        .iter()
                        .chain(r.steering_rate.iter())
                        .chain([r.sp, r.dsp, r.s].iter())
                        .map(|v| v.to_bits())
                        .collect::<Vec<_>>()
                })
                .collect()
        };
        let ((shares, a), (_, b)) = (rows(s, true), rows(s, false));
        (shares, bits(a), bits(b))
    }
    let mut compared = 0;
    for name in ["scooter_helix", "jib_line", "unicycle_waypoints"] {
        let (shares, a, b) = cobot::each_scenario!(scenario(name, &[]), s => both(&s));
        assert!(shares, "{name}: the model is the plant's cobot");
        assert!(a.len() > 10_000, "{name}: {} values", a.len());
        assert_eq!(a, b, "{name}");
        compared += a.len();
    }
    assert!(compared > 100_000, "{compared}");
    // A model that differs, or a steering offset, is not shared.
    for set in [
        ("model.wheels.0.x", "0.26"),
        ("plant.wheels.0.steering_offset", "0.001"),
    ] {
        let AnyScenario::Scooter(s) = scenario("scooter_helix", &[set]) else {
            unreachable!()
        };
        assert!(!kinematic_loop(&s).shares_forward(), "{set:?}");
    }
}
