//! Free mode, the virtual caster, on the physics plant: a free body of the
//! apparent inertia under the sensed force, from rest, under turning forces and
//! torques, through reversals and a noisy force sensor.

use crate::common;

use cobot::control::Mode;
use cobot::sim::{Event, StepRow};
use common::fixtures::{assert_rates_bounded, assert_rates_continuous, run, switches};

/// The free body's velocity under the force the plant felt: `integral F dt / m`
/// (trapezoid over the rows), beside the cobot's velocity (central differences).
fn free_body_velocities<const N: usize, const C: usize>(
    rows: &[StepRow<N, C>],
    mass: f64,
) -> Vec<(f64, [f64; 2], [f64; 2])> {
    let mut impulse = [0.0; 2];
    let mut out = Vec::new();
    for k in 1..rows.len() - 1 {
        let dt = rows[k].time - rows[k - 1].time;
        for (i, p) in impulse.iter_mut().enumerate() {
            *p += 0.5 * (rows[k].plant.wrench[i] + rows[k - 1].plant.wrench[i]) * dt;
        }
        let h = rows[k + 1].time - rows[k - 1].time;
        let v = [
            (rows[k + 1].config[0] - rows[k - 1].config[0]) / h,
            (rows[k + 1].config[1] - rows[k - 1].config[1]) / h,
        ];
        out.push((rows[k].time, v, [impulse[0] / mass, impulse[1] / mass]));
    }
    out
}

#[test]
fn free_mode_from_rest_turns_to_a_constant_force_and_moves_as_the_free_body() {
    let s = common::scooter("scooter_free", &[]);
    let sink = run(&s);
    assert!(switches(&sink).is_empty() && sink.rows.iter().all(|r| r.mode == Mode::Free));
    // It starts moving along x; the force is at 45 degrees.
    let v = free_body_velocities(&sink.rows, 20.0);
    let k = sink
        .rows
        .iter()
        .position(|r| r.config.xy().norm() >= 0.5)
        .unwrap();
    let (t, vel, free) = v[k - 1];
    let heading_error = (vel[1].atan2(vel[0]) - std::f64::consts::FRAC_PI_4)
        .abs()
        .to_degrees();
    let speed = (vel[0] * vel[0] + vel[1] * vel[1]).sqrt();
    let free_speed = (free[0] * free[0] + free[1] * free[1]).sqrt();
    let speed_error = (speed / free_speed - 1.0).abs();
    assert!(
        heading_error < 1.0,
        "heading error {heading_error} degrees after 0.5 m"
    );
    assert!(
        speed_error < 0.05,
        "speed {speed} vs the free body's {free_speed} ({:.2}%)",
        100.0 * speed_error
    );
    eprintln!("scooter_free: after 0.5 m (t = {t:.3} s) heading error {heading_error:.3} degrees, speed {speed:.4} vs impulse/mass {free_speed:.4} ({:.2}% low)", 100.0 * speed_error);
    assert_rates_continuous("scooter_free", &s, &sink.rows);
}

#[test]
fn free_mode_under_a_rotating_force_traces_the_free_bodys_velocity() {
    let s = common::scooter("scooter_free_rotating", &[]);
    let sink = run(&s);
    let v = free_body_velocities(&sink.rows, 20.0);
    let peak = v
        .iter()
        .map(|(_, _, f)| f[0].hypot(f[1]))
        .fold(0.0, f64::max);
    let worst = v
        .iter()
        .map(|(_, c, f)| (c[0] - f[0]).hypot(c[1] - f[1]))
        .fold(0.0, f64::max);
    // The chassis does not turn: the force is applied at the reference point.
    let turned = sink
        .rows
        .iter()
        .map(|r| r.config[2].abs())
        .fold(0.0, f64::max);
    assert!(
        worst < 0.01 * peak,
        "velocity off the free body's by {worst} m/s (peak {peak})"
    );
    assert!(turned < 1e-9, "the chassis turned by {turned} rad");
    eprintln!("scooter_free_rotating: 10 s, velocity within {worst:.2e} m/s of the free body's (peak {peak:.3} m/s, {:.2}%)", 100.0 * worst / peak);
}

#[test]
fn free_mode_reverses_with_the_push_and_fixture_runs_are_deterministic() {
    let keys = ("operator.keys", "[[0.0, 7.0710678, 7.0710678, 0.0], [1.5, -7.0710678, -7.0710678, 0.0], [5.0, -7.0710678, -7.0710678, 0.0]]");
    let s = common::scooter("scooter_free", &[keys, ("sim.duration", "5.0")]);
    let sink = run(&s);
    // The free body stops at t = 3 s and comes back along the same line.
    let reversals = sink
        .events
        .iter()
        .filter(|e| matches!(e, Event::Reversal { .. }))
        .count();
    assert_eq!(reversals, 1, "{:?}", sink.events);
    let far = sink
        .rows
        .iter()
        .map(|r| r.config.xy().norm())
        .fold(0.0, f64::max);
    let end = sink.rows.last().unwrap();
    assert!(
        (far - 1.1).abs() < 0.03 && end.config.xy().norm() < 0.15 && end.distance < 0.02,
        "turned at {far} m, ended {:?} ({} off the line)",
        end.config,
        end.distance
    );
    // The same world twice gives the same CSV, byte for byte.
    let out = |i: usize| {
        let csv = crate::common::cli::tmp(&format!("fixture-{i}.csv"));
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_cobot"))
            .args([
                "run",
                "scooter_room",
                "--csv",
                csv.to_str().unwrap(),
                "--quiet",
            ])
            .output()
            .unwrap();
        assert!(o.status.success());
        std::fs::read(&csv).unwrap()
    };
    assert!(out(0) == out(1), "two runs of scooter_room differ");
}

#[test]
fn free_mode_under_a_torque_spins_scooter_as_a_body_of_its_inertia() {
    let s = common::scooter(
        "scooter_free",
        &[(
            "operator.keys",
            "[[0.0, 0.0, 0.0, 1.0], [3.0, 0.0, 0.0, 1.0]]",
        )],
    );
    assert!(s.is_physics());
    // Free mode's apparent inertia defaults to the chassis's own, about the reference point.
    let inertia = s.make_plant().unwrap().task_inertia()[(2, 2)];
    let sink = run(&s);
    // From rest the allowed direction turns from a translation to a spin about the
    // reference point; then the spin accelerates at torque / inertia.
    let at = |t: f64| sink.rows.iter().find(|r| r.time >= t - 1e-9).unwrap();
    let (a, b) = (at(1.0), at(3.0));
    let accel = (b.speed - a.speed) / 2.0;
    let expected = 1.0 / inertia;
    let rel = (accel / expected - 1.0).abs();
    assert!(
        rel < 0.02,
        "angular acceleration {accel} vs torque/inertia {expected}"
    );
    // The turn from rest left a little translation; a free body keeps its momentum,
    // so the reference point drifts at a constant velocity.
    let mid = at(2.0);
    let (v1, v2) = (
        (mid.config.xy() - a.config.xy()).norm(),
        (b.config.xy() - mid.config.xy()).norm(),
    );
    let drift = v1 + v2;
    assert!(
        (v2 / v1 - 1.0).abs() < 0.05,
        "drift speed {v1} then {v2} m/s: not a free body's"
    );
    let skids = sink
        .events
        .iter()
        .filter(|e| matches!(e, Event::Skid { .. }))
        .count();
    let last_skid = sink
        .events
        .iter()
        .filter_map(|e| {
            if let Event::Skid { time, .. } = e {
                Some(*time)
            } else {
                None
            }
        })
        .fold(0.0, f64::max);
    eprintln!("torque 1 N m: spin acceleration {accel:.4} vs 1/I = {expected:.4} rad/s^2 ({:.2}%), drift {drift:.3} m over 2 s; {skids} skid events, the last at {last_skid:.3} s", 100.0 * rel);
}

#[test]
fn a_noisy_force_sensor_is_ridden_through_with_the_force_filter() {
    // 1 N of noise on each force component (and 1 N m on the torque) against a 10 N
    // push: with a 0.1 s filter free mode neither holds nor skids and stays on course.
    let s = common::scooter(
        "scooter_free",
        &[("noise.force", "1.0"), ("fixtures.force_filter", "0.1")],
    );
    let sink = run(&s);
    assert!(
        !sink
            .events
            .iter()
            .any(|e| matches!(e, Event::Skid { .. } | Event::Hold { .. })),
        "{:?}",
        sink.events
    );
    let k = sink
        .rows
        .iter()
        .position(|r| r.config.xy().norm() >= 0.5)
        .unwrap();
    let v = free_body_velocities(&sink.rows, 20.0)[k - 1].1;
    let heading_error = (v[1].atan2(v[0]) - std::f64::consts::FRAC_PI_4)
        .abs()
        .to_degrees();
    // The noise-free run is 0.5 degrees off. Here the torque's noise dominates: over
    // the chassis's 0.31 kg m^2 even the filtered 0.07 N m tilts the allowed
    // direction at rest toward turning; the bound says the course is kept, not exact.
    assert!(
        heading_error < 5.0,
        "heading error {heading_error} degrees after 0.5 m"
    );
    // Bounded, but not held to the chatter measure: white sensor noise makes
    // successive changes alternate by nature (0.65 of them here, the 95th
    // percentile 0.078 rad/s a step through the 0.1 s filter), not a cycle.
    assert_rates_bounded("noisy free", &s, &sink.rows);
    eprintln!("noisy force (1 N), 0.1 s filter: heading error {heading_error:.3} degrees after 0.5 m, no hold, no skid");
}
