//! Scooter in a turn against its exact reduced model, and the order of the step
//! (docs/theory.md section 13): the chassis turns about a centre of rotation 1.5 m from its
//! reference point, fixed in the chassis, under a constant 5 N push along the
//! motion at the reference point, for 10 s (reaching about 2.5 m/s and 1.65 rad/s).
//! About the fixed centre C the motion is a rotation with `I_C w_dot = 5 N x 1.5 m`,
//! `I_C = I_com + m |C - com|^2`: exact.

use crate::common;

use cobot::cobot::{Kinematics, Scooter};
use cobot::plant::physics::{RowPose, ScooterPhysics};
use cobot::plant::SampledPlant;
use nalgebra::{Vector2, Vector3};

const RADIUS: f64 = 1.5;
const PUSH: f64 = 5.0;
const DURATION: f64 = 10.0;

struct Outcome {
    /// rms lateral velocity of the wheels at the reported poses, m/s (the plant's
    /// own report, and recomputed here from the sensed pose, steering, velocity).
    slip_reported: f64,
    slip_recomputed: f64,
    position_error: f64,
    energy_error: f64,
    energy_residual: f64,
    samples: usize,
}

fn turn(rows: RowPose, dt: f64) -> Outcome {
    let arch = Scooter::default();
    let r0 = Vector3::zeros();
    // Centre of rotation at (0, 1.5) in the chassis (and the world at the start):
    // the reference point moves along +x, turning counter-clockwise.
    let t_body = Vector3::new(1.0, 0.0, 1.0 / RADIUS).normalize();
    let phi0 = arch.steering_for(&r0, &t_body, &Vector3::zeros());
    let mut p =
        ScooterPhysics::new(arch.clone(), common::rigid_scooter(rows), r0, phi0, t_body).unwrap();
    assert!(p.center_of_mass().norm() < 1e-12);
    let i_c = p.inertia() + 20.0 * RADIUS * RADIUS;
    let steps = (DURATION / dt).round() as usize;
    let (mut work, mut slip2, mut slip2_own, mut samples) = (0.0, 0.0, 0.0, 0);
    let mut v_prev = Vector3::zeros();
    for k in 0..steps {
        let s = p.sensors(k as f64 * dt);
        let (sn, c) = s.config.z.sin_cos();
        // The push along the motion of the reference point: body +x.
        let wrench = Vector3::new(PUSH * c, PUSH * sn, 0.0);
        // The wheels keep their angle in the chassis: they turn with it (and any
        // lag of the servo is steered out over the next step).
        let dir = Vector3::new(
            c * t_body.x - sn * t_body.y,
            sn * t_body.x + c * t_body.y,
            t_body.z,
        );
        let want = arch.steering_for(&s.config, &dir, &s.steering);
        let rates = (want - s.steering) / dt + Vector3::repeat(s.velocity.z);
        p.step(&wrench, &rates, dt).unwrap();
        let after = p.sensors(0.0);
        work += wrench.dot(&(0.5 * (v_prev + after.velocity))) * dt;
        v_prev = after.velocity;
        let rows = arch.constraint_rows(&after.config, &after.steering);
        let lateral = rows * after.velocity;
        slip2 += lateral.norm_squared();
        slip2_own += p.report().slip.norm_squared();
        samples += 3;
    }
    let omega = PUSH * RADIUS / i_c * DURATION;
    let theta = 0.5 * PUSH * RADIUS / i_c * DURATION * DURATION;
    // The reference point rotated by theta about C = (0, R).
    let exact = Vector2::new(RADIUS * theta.sin(), RADIUS - RADIUS * theta.cos());
    let got = p.sensors(DURATION).config;
    let ke_exact = 0.5 * i_c * omega * omega;
    let ke = p.kinetic_energy();
    Outcome {
        slip_reported: (slip2_own / samples as f64).sqrt(),
        slip_recomputed: (slip2 / samples as f64).sqrt(),
        position_error: (Vector2::new(got.x, got.y) - exact).norm(),
        energy_error: (ke - ke_exact).abs() / ke_exact,
        energy_residual: (ke - work).abs() / ke_exact,
        samples,
    }
}

fn report(rows: RowPose, dt: f64, o: &Outcome) {
    eprintln!(
        "{rows:?} rows, dt {dt:e}: slip at the reported pose rms {:.2e} m/s (reported {:.2e}); position {:.2e} m; kinetic energy {:.2e} rel.; energy balance residual {:.2e}",
        o.slip_recomputed, o.slip_reported, o.position_error, o.energy_error, o.energy_residual
    );
}

#[test]
fn a_turn_matches_its_exact_reduced_model_to_second_order() {
    let coarse = turn(RowPose::Midpoint, 1e-3);
    let fine = turn(RowPose::Midpoint, 5e-4);
    report(RowPose::Midpoint, 1e-3, &coarse);
    report(RowPose::Midpoint, 5e-4, &fine);
    assert_eq!((coarse.samples, fine.samples), (30_000, 60_000));
    assert!(
        coarse.slip_recomputed <= 2e-4,
        "slip {:.3e}",
        coarse.slip_recomputed
    );
    assert!(
        (coarse.slip_reported - coarse.slip_recomputed).abs() <= 0.05 * coarse.slip_recomputed,
        "the plant reports the slip at the row's pose: {:.3e} vs {:.3e}",
        coarse.slip_reported,
        coarse.slip_recomputed
    );
    assert!(
        coarse.position_error <= 5e-4,
        "position {:.3e}",
        coarse.position_error
    );
    assert!(
        coarse.energy_error <= 1e-4,
        "kinetic energy {:.3e}",
        coarse.energy_error
    );
    assert!(
        coarse.energy_residual <= 1e-5,
        "energy residual {:.3e}",
        coarse.energy_residual
    );
    let order = coarse.position_error / fine.position_error;
    assert!(
        order >= 3.5,
        "halving dt cut the position error {order:.2} times"
    );
    let slip_order = coarse.slip_recomputed / fine.slip_recomputed;
    assert!(
        slip_order >= 3.5,
        "halving dt cut the slip {slip_order:.2} times"
    );
}

/// Rows at the step's start, the scheme the midpoint replaced: the lateral velocity
/// at the reported pose is about `h v omega`, and it and the position error halve
/// with the step (first order).
#[test]
fn rows_at_the_step_start_are_first_order() {
    let coarse = turn(RowPose::Start, 1e-3);
    let fine = turn(RowPose::Start, 5e-4);
    report(RowPose::Start, 1e-3, &coarse);
    report(RowPose::Start, 5e-4, &fine);
    // At the end: v = 2.48 m/s, w = 1.65 rad/s; h v w = 4.1e-3 m/s.
    assert!(
        coarse.slip_recomputed > 1e-3,
        "slip {:.3e}",
        coarse.slip_recomputed
    );
    for (what, c, f) in [
        ("slip", coarse.slip_recomputed, fine.slip_recomputed),
        ("position", coarse.position_error, fine.position_error),
    ] {
        let order = c / f;
        assert!(
            (1.7..2.3).contains(&order),
            "{what}: halving dt cut it {order:.2} times"
        );
    }
}
