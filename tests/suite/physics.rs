//! The rapier-backed Scooter against exact references (docs/theory.md section 10).

use crate::common;

use cobot::actuators::ServoSpec;
use cobot::cobot::{Kinematics, Scooter};
use cobot::plant::physics::{RowPose, ScooterPhysics, WheelPhysics};
use cobot::plant::SampledPlant;
use nalgebra::Vector3;

/// The chassis turning about a centre of rotation fixed in the chassis (0, -1):
/// the steering keeps every wheel perpendicular to its radius from it, and the
/// human pushes with a constant generalised force `f T`. The reduced model is
/// exact: `v_dot = f / (T^T M T)`, `s = f t^2 / (2 m_app)`, and the pose is the
/// start rotated by `theta = T_theta s` about the centre of rotation.
#[test]
fn scooter_matches_the_exact_reduced_model_about_a_fixed_centre_of_rotation() {
    let arch = Scooter::default();
    let r0 = Vector3::new(0.0, 0.0, 0.0);
    let t_body = Vector3::new(1.0, 0.0, -1.0).normalize();
    let phi0 = arch.steering_for(&r0, &t_body, &Vector3::zeros());
    let mut p = ScooterPhysics::new(
        arch.clone(),
        common::rigid_scooter(RowPose::Midpoint),
        r0,
        phi0,
        t_body,
    )
    .unwrap();
    let com = p.center_of_mass();
    assert!(
        com.norm() < 1e-12,
        "the default wheel triangle has its centroid at the reference point"
    );
    let m_app = t_body.dot(&(Vector3::new(20.0, 20.0, p.inertia()).component_mul(&t_body)));
    let (dt, steps, f) = (1e-3, 10_000, 2.0);
    let mut work = 0.0;
    for k in 0..steps {
        let s = p.sensors(k as f64 * dt);
        let (sn, c) = s.config.z.sin_cos();
        let dir = Vector3::new(
            c * t_body.x - sn * t_body.y,
            sn * t_body.x + c * t_body.y,
            t_body.z,
        );
        let want = arch.steering_for(&s.config, &dir, &s.steering);
        // The servos turn during the coming step: steer to where the headings must be
        // now, plus the chassis rotation over the step (the wheels keep their angle in
        // the chassis frame about the fixed centre of rotation).
        let rates = (want - s.steering) / dt + Vector3::repeat(s.velocity.z);
        let wrench = dir * f;
        let v0 = s.velocity;
        p.step(&wrench, &rates, dt).unwrap();
        let v1 = p.sensors(0.0).velocity;
        work += wrench.dot(&(0.5 * (v0 + v1))) * dt;
    }
    let t_end = steps as f64 * dt;
    let s_exact = f * t_end * t_end / (2.0 * m_app);
    let ke_exact = 0.5 * m_app * (f * t_end / m_app).powi(2);
    let ke = p.kinetic_energy();
    // Pose: rotation by theta = T_theta s about the centre of rotation, the world
    // point (0, -1) (v_o = w z x (o - c) with v_o along +x and w < 0).
    let theta = t_body.z * s_exact;
    let (sn, c) = theta.sin_cos();
    let pose_exact = Vector3::new(-sn, -1.0 + c, theta);
    let got = p.sensors(t_end).config;
    let pos_err = ((got.x - pose_exact.x).powi(2) + (got.y - pose_exact.y).powi(2)).sqrt();
    let ke_err = (ke - ke_exact).abs() / ke_exact;
    let energy_residual = (ke - work).abs() / ke_exact;
    eprintln!("after 10 s at 1 kHz: kinetic energy {ke:.6} J vs exact {ke_exact:.6} J (rel. error {ke_err:.2e}); position error {pos_err:.2e} m; theta error {:.2e} rad; energy balance residual {energy_residual:.2e}", (got.z - pose_exact.z).abs());
    // Measured: 1.51e-6, 1.67e-7 m and 1.46e-6; held to about ten times that.
    assert!(ke_err < 2e-5, "kinetic energy off by {ke_err:.3e}");
    assert!(pos_err < 2e-6, "final position off by {pos_err:.3e} m");
    assert!(
        energy_residual < 2e-5,
        "KE - work residual {energy_residual:.3e}"
    );
}

#[test]
fn a_shove_above_the_friction_limit_skids_and_the_wheels_grip_again() {
    let arch = Scooter::default();
    let mut spec = common::rigid_scooter(RowPose::Midpoint);
    spec.wheels = [WheelPhysics {
        mu: 0.5,
        creep: 0.0,
    }; 3];
    let r0 = Vector3::zeros();
    let t = Vector3::new(1.0, 0.0, 0.0);
    let phi = arch.steering_for(&r0, &t, &Vector3::zeros());
    let mut p = ScooterPhysics::new(arch, spec, r0, phi, t).unwrap();
    let dt = 1e-3;
    let mut skidded = false;
    let mut slipped: f64 = 0.0;
    for k in 0..3000 {
        let time = k as f64 * dt;
        // Push along x; from 1.0 to 1.2 s shove sideways with 150 N > mu m g = 98 N.
        let side = if (1.0..1.2).contains(&time) {
            150.0
        } else {
            0.0
        };
        p.step(&Vector3::new(10.0, side, 0.0), &Vector3::zeros(), dt)
            .unwrap();
        let r = p.report();
        assert!(r.slip.iter().chain(r.force.iter()).all(|v| v.is_finite()));
        if (1.0..1.2).contains(&time) {
            skidded |= r.skid.amax() > 0.0;
            slipped = slipped.max(r.slip.amax());
        }
        // Once the shove ends, friction stops the sideways slide within
        // v_lat / (mu g) (here under 0.1 s), and the wheels grip from then on.
        if time > 1.5 {
            assert!(r.skid.amax() == 0.0, "still skidding at t = {time}");
            assert!(
                r.slip.amax() < 1e-9,
                "slip {} after the shove at t = {time}",
                r.slip.amax()
            );
        }
    }
    assert!(
        skidded && slipped > 0.01,
        "the shove did not skid: peak slip {slipped}"
    );
    let after = p.sensors(3.0);
    assert!(
        after.config.y > 0.005,
        "the skid should have moved the chassis sideways: {}",
        after.config
    );
    assert!(
        after.velocity.y.abs() < 1e-9,
        "rolling along x again: {}",
        after.velocity
    );
}

#[test]
fn the_physics_plant_follows_the_kinematic_plant_on_the_scooter_helix() {
    // Stiff wheels and a fast servo, pushed by the speed operator.
    let stiff = [
        ("plant.servo.bandwidth", "1000"),
        ("plant.wheels.0.mu", "3"),
        ("plant.wheels.1.mu", "3"),
        ("plant.wheels.2.mu", "3"),
    ];
    let mut phys = vec![("sim.plant", "\"physics\"")];
    phys.extend(stiff);
    let (k, p) = match (
        common::scenario("scooter_helix", &[]),
        common::scenario("scooter_helix", &phys),
    ) {
        (cobot::world::AnyScenario::Scooter(k), cobot::world::AnyScenario::Scooter(p)) => (k, p),
        _ => unreachable!(),
    };
    assert!(p.is_physics() && !k.is_physics());
    let mut ks = cobot::sim::MemorySink::default();
    k.run(&k.settings, &mut ks, None).unwrap();
    let mut ps = cobot::sim::MemorySink::default();
    p.run(&p.settings, &mut ps, None).unwrap();
    let mut worst: f64 = 0.0;
    let mut compared = 0;
    for r in &ps.rows {
        if let Some(c) = common::config_at(&ks.rows, r.s) {
            worst = worst.max((c - r.config).norm());
            compared += 1;
        }
    }
    let slip_rms = (ps
        .rows
        .iter()
        .map(|r| r.plant.slip.norm_squared())
        .sum::<f64>()
        / (3 * ps.rows.len()) as f64)
        .sqrt();
    eprintln!("physics vs kinematic on scooter_helix: largest distance at equal pathlength {worst:.3e} over {compared} points; lateral slip rms {slip_rms:.2e} m/s");
    assert!(compared > 5000);
    assert!(
        worst < 0.01,
        "the traced curves differ by {worst:.4} at equal pathlength"
    );
}

#[test]
fn a_nominal_physics_run_rolls_without_skidding_and_slips_under_1e_4_m_per_s() {
    let s = match common::scenario("scooter_helix", &[("sim.plant", "\"physics\"")]) {
        cobot::world::AnyScenario::Scooter(s) => s,
        _ => unreachable!(),
    };
    let mut sink = cobot::sim::MemorySink::default();
    s.run(&s.settings, &mut sink, None).unwrap();
    let n = (3 * sink.rows.len()) as f64;
    let rms = (sink
        .rows
        .iter()
        .map(|r| r.plant.slip.norm_squared())
        .sum::<f64>()
        / n)
        .sqrt();
    let skid = sink.rows.iter().any(|r| r.plant.skid.amax() > 0.0);
    eprintln!(
        "nominal scooter_helix on the physics plant: lateral slip rms {rms:.2e} m/s, peak {:.2e}",
        sink.rows
            .iter()
            .map(|r| r.plant.slip.amax())
            .fold(0.0, f64::max)
    );
    assert!(!skid, "a wheel skidded in the nominal run");
    assert!(rms < 1e-4, "lateral slip rms {rms:.3e} m/s");
}

#[test]
fn the_jib_physics_plant_follows_the_kinematic_plant() {
    for name in ["jib_line", "jib_circle"] {
        let (k, p) = match (
            common::scenario(name, &[]),
            common::scenario(
                name,
                &[
                    ("sim.plant", "\"physics\""),
                    ("plant.servo.bandwidth", "1000"),
                ],
            ),
        ) {
            (cobot::world::AnyScenario::Jib(k), cobot::world::AnyScenario::Jib(p)) => (k, p),
            _ => unreachable!(),
        };
        let mut ks = cobot::sim::MemorySink::default();
        k.run(&k.settings, &mut ks, None).unwrap();
        let mut ps = cobot::sim::MemorySink::default();
        p.run(&p.settings, &mut ps, None).unwrap();
        let mut worst: f64 = 0.0;
        let mut compared = 0;
        for r in &ps.rows {
            if let Some(c) = common::config_at(&ks.rows, r.s) {
                worst = worst.max((c - r.config).norm());
                compared += 1;
            }
        }
        eprintln!(
            "{name}: physics vs kinematic, largest distance at equal pathlength {worst:.3e} m over {compared} points"
        );
        // The 8 s runs at 1 kHz: nearly every physics step has a kinematic match.
        assert!(compared > 7000, "{name}: only {compared} points compared");
        assert!(
            worst < 0.01,
            "{name}: the traced curves differ by {worst:.4} m"
        );
    }
}

/// The jib with its CVT held at one angle: the coupling tangent is constant, so
/// joint space moves along the fixed direction `u = D^-1 t`, and the reduced
/// dynamics `(u^T M u) w_dot = u^T (Q - c)` (docs/theory.md section 10) integrated by a
/// fine RK4 here is the exact reference.
#[test]
fn jib_matches_the_exact_reduced_model_with_the_cvt_held() {
    use cobot::cobot::{Architecture, Jib, JointSpace};
    use cobot::plant::physics::{JibPhysics, JibPhysicsSpec};
    use cobot::plant::SampledPlant;
    use nalgebra::{Matrix2, Vector2};
    let arch = Jib {
        rho: 0.8,
        pivot: Vector2::zeros(),
    };
    let spec = JibPhysicsSpec {
        boom_mass: 15.0,
        boom_length: 20.0,
        cart_mass: 10.0,
        cvt_mu: 100.0,
        cvt_preload: 1e4,
        cvt_creep: 0.0,
        servo: ServoSpec {
            rate_limit: 1e9,
            accel_limit: 1e12,
            bandwidth: 1e9,
        },
        substeps: 1,
        payload: None,
        gravity: 9.81,
        obstacles: Vec::new(),
    };
    let phi = 0.9;
    let t = arch.cvts()[0].tangent(phi);
    let d = arch.transmission(0);
    let u = d.try_inverse().unwrap() * t;
    let r0 = Vector2::new(1.5, 0.0);
    let jac0 = arch.joint_jacobian(&r0);
    let dir0 = (jac0.try_inverse().unwrap() * u).normalize();
    let inertia = JibPhysics::new(
        arch.clone(),
        spec.clone(),
        r0,
        nalgebra::SVector::<f64, 1>::new(phi),
        dir0,
    )
    .unwrap()
    .inertia();
    let force = Vector2::new(3.0, 4.0);
    let mc = spec.cart_mass;
    // Reference: state (r, theta, w), q_dot = u w.
    let deriv = |x: [f64; 3]| -> [f64; 3] {
        let (r, th, w) = (x[0], x[1], x[2]);
        let cfg = Vector2::new(r * th.cos(), r * th.sin());
        let q_force = arch.joint_jacobian(&cfg).try_inverse().unwrap().transpose() * force;
        let qd = u * w;
        let c = Vector2::new(-mc * r * qd[1] * qd[1], 2.0 * mc * r * qd[0] * qd[1]);
        let m = Matrix2::new(mc, 0.0, 0.0, inertia + mc * r * r);
        let wd = u.dot(&(q_force - c)) / u.dot(&(m * u));
        [u[0] * w, u[1] * w, wd]
    };
    let mut x = [1.5, 0.0, 0.0];
    let h = 1e-5;
    for _ in 0..1_000_000 {
        let k1 = deriv(x);
        let a = |k: &[f64; 3], s: f64| [x[0] + k[0] * s, x[1] + k[1] * s, x[2] + k[2] * s];
        let k2 = deriv(a(&k1, h / 2.0));
        let k3 = deriv(a(&k2, h / 2.0));
        let k4 = deriv(a(&k3, h));
        for i in 0..3 {
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    let m_end = Matrix2::new(mc, 0.0, 0.0, inertia + mc * x[0] * x[0]);
    let ke_exact = 0.5 * x[2] * x[2] * u.dot(&(m_end * u));
    let pose_exact = Vector2::new(x[0] * x[1].cos(), x[0] * x[1].sin());
    let mut errors = Vec::new();
    for dt in [1e-3_f64, 5e-4] {
        let mut p = JibPhysics::new(
            arch.clone(),
            spec.clone(),
            r0,
            nalgebra::SVector::<f64, 1>::new(phi),
            dir0,
        )
        .unwrap();
        for _ in 0..(10.0 / dt).round() as usize {
            p.step(&force, &nalgebra::SVector::<f64, 1>::zeros(), dt)
                .unwrap();
        }
        let ke = p.kinetic_energy();
        let pose = p.sensors(10.0).config;
        let ke_err = (ke - ke_exact).abs() / ke_exact;
        let pos_err = (pose - pose_exact).norm();
        eprintln!("jib after 10 s at dt {dt:e}: kinetic energy {ke:.6} J vs exact {ke_exact:.6} J (rel. error {ke_err:.2e}); cart position error {pos_err:.2e} m (moved {:.3} m)", (pose_exact - r0).norm());
        assert!(ke_err < 1e-6, "kinetic energy off by {ke_err:.3e}");
        assert!(pos_err < 1e-6, "final position off by {pos_err:.3e} m");
        errors.push(pos_err);
    }
    // The leapfrog in joint coordinates is second order: halving dt quarters the error.
    let order = errors[0] / errors[1];
    eprintln!("jib position error ratio for dt halved: {order:.2}");
    assert!(order > 3.5, "error ratio {order:.2}: not second order");
}

/// The cart stops at the boom's outer end as at the pivot: `jib_line` on the
/// physics plant is pushed out along its line far past its 3 m boom. It comes
/// onto the stop once, logs it, and is held there to the end, the stop carrying
/// the push.
#[test]
fn the_jib_cart_stops_at_the_boom_end_and_is_held_there() {
    let s = common::jib("jib_line", &[("sim.plant", "\"physics\"")]);
    let sink = common::run(&s).unwrap_or_else(|(e, _)| panic!("{e}"));
    let cobot::plant::PlantSetup::Physics { spec, .. } = &s.setup else {
        unreachable!("jib_line with sim.plant = \"physics\"")
    };
    let outer = cobot::plant::physics::outer_stop(spec.boom_length);
    let radius = |r: &cobot::sim::StepRow<2, 1>| r.config.norm();
    let furthest = sink.rows.iter().map(radius).fold(0.0, f64::max);
    assert!(
        furthest <= outer + 1e-6 && furthest > outer - 1e-6,
        "furthest {furthest} against the stop at {outer}"
    );
    let stops: Vec<f64> = sink
        .events
        .iter()
        .filter_map(|e| match e {
            cobot::sim::Event::Stop { time, .. } => Some(*time),
            _ => None,
        })
        .collect();
    assert_eq!(stops.len(), 1, "{:?}", sink.events);
    let (before, after): (Vec<&cobot::sim::StepRow<2, 1>>, Vec<_>) =
        sink.rows.iter().partition(|r| r.time < stops[0]);
    assert!(before
        .iter()
        .all(|r| r.plant.stop_force == 0.0 && radius(r) < outer));
    assert!(
        after.iter().all(|r| r.plant.stop_force > 0.0),
        "held to the end"
    );
    assert!(after.last().unwrap().time > 7.99);
    // The summary's largest stop force is the rows' (the impact's 9.1 kN).
    let o = crate::common::cli::cobot(&["run", "jib_line", "--plant", "physics", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("a JSON summary");
    let largest = sink
        .rows
        .iter()
        .map(|r| r.plant.stop_force)
        .fold(0.0, f64::max);
    assert!(largest > 5e3, "{largest}");
    assert_eq!(v["max_stop_force"].as_f64(), Some(largest), "{v}");
}
