//! The controller's model against the true plant on the kinematic plant: with
//! the model exact the error vanishes; with a mismatch it settles to an offset
//! that grows with the mismatch.

use crate::common;

use common::*;

/// Largest distance to the planned path over the last `window` seconds.
fn steady_distance(name: &str, set: &[(&str, &str)], window: f64) -> f64 {
    let s = scenario(name, set);
    let rows_max = |rows: Vec<(f64, f64)>| {
        let end = rows.last().unwrap().0;
        rows.iter()
            .filter(|(t, _)| *t >= end - window)
            .map(|(_, d)| *d)
            .fold(0.0, f64::max)
    };
    cobot::each_scenario!(s, s => rows_max(
        run(&s)
            .unwrap()
            .rows
            .iter()
            .map(|r| (r.time, r.distance))
            .collect(),
    ))
}

#[test]
fn with_the_model_equal_to_the_plant_the_steady_state_error_is_below_1e_4() {
    for name in ["jib_line", "jib_circle", "scooter_helix"] {
        let d = steady_distance(name, &[], 2.0);
        assert!(d < 1e-4, "{name}: steady-state distance {d:.3e}");
    }
}

fn assert_increasing(what: &str, values: &[(f64, f64)]) {
    for w in values.windows(2) {
        assert!(
            w[1].1 > w[0].1 * 1.2,
            "{what}: error does not grow: {values:?}"
        );
    }
}

#[test]
fn scooter_error_grows_with_the_wheel_position_error() {
    let exact = steady_distance("scooter_helix", &[], 2.0);
    let mut v = Vec::new();
    for x in ["0.255", "0.26", "0.27", "0.28", "0.30"] {
        v.push((
            x.parse::<f64>().unwrap() - 0.25,
            steady_distance("scooter_helix", &[("model.wheels.0.x", x)], 2.0),
        ));
    }
    assert!(
        v[0].1 > 10.0 * exact,
        "a 5 mm wheel error: {:.3e} vs exact {exact:.3e}",
        v[0].1
    );
    assert_increasing("scooter wheel 0 x", &v);
}

#[test]
fn jib_error_grows_with_the_cable_ratio_error() {
    // A line that misses the pivot: the CVT ratio then depends on rho.
    let offset = [("path.point", "[0.0, -1.0]")];
    let exact = steady_distance("jib_line", &offset, 2.0);
    let mut v = Vec::new();
    for rho in ["1.01", "1.02", "1.05", "1.1", "1.2"] {
        v.push((
            rho.parse::<f64>().unwrap(),
            steady_distance("jib_line", &[offset[0], ("model.rho", rho)], 2.0),
        ));
    }
    assert!(
        exact < 1e-4 && v[0].1 > 10.0 * exact,
        "rho 1.01: {:.3e} vs exact {exact:.3e}",
        v[0].1
    );
    assert_increasing("jib rho", &v);
}

#[test]
fn cable_ratio_does_not_matter_on_radial_lines_and_circles_about_the_pivot() {
    // On the paper's two jib paths one of r_dot and theta_dot vanishes at steady
    // state, so the CVT's ratio there (0 or infinite) is the same for every rho:
    // a wrong rho changes the transient, not where the cart ends up.
    for name in ["jib_line", "jib_circle"] {
        let d = steady_distance(name, &[("model.rho", "1.2")], 2.0);
        assert!(
            d < 1e-4,
            "{name} with rho 20% off: steady-state distance {d:.3e}"
        );
    }
}

#[test]
fn a_steering_calibration_error_the_controller_does_not_know_grows_the_error() {
    // The sensor of wheel 0 reads high by the offset; the controller believes 0.
    let mut v = Vec::new();
    for off in ["0.002", "0.005", "0.01", "0.02", "0.04"] {
        v.push((
            off.parse::<f64>().unwrap(),
            steady_distance(
                "scooter_helix",
                &[
                    ("plant.wheels.0.steering_offset", off),
                    ("model.wheels.0.steering_offset", "0.0"),
                ],
                2.0,
            ),
        ));
    }
    assert!(v[0].1 > 1e-4, "a 2 mrad calibration error: {:.3e}", v[0].1);
    assert_increasing("scooter wheel 0 steering offset", &v);
    // Known to the controller, the same offset costs nothing.
    let known = steady_distance(
        "scooter_helix",
        &[("plant.wheels.0.steering_offset", "0.04")],
        2.0,
    );
    assert!(known < 1e-4, "a calibrated offset: {known:.3e}");
    // The jib's CVT likewise, on a path where its ratio matters.
    let jib = |off: &str| {
        steady_distance(
            "jib_line",
            &[
                ("path.point", "[0.0, -1.0]"),
                ("plant.cvt_offset", off),
                ("model.cvt_offset", "0.0"),
            ],
            2.0,
        )
    };
    let (small, large) = (jib("0.005"), jib("0.02"));
    assert!(
        small > 1e-4 && large > 2.0 * small,
        "jib CVT offset 5 mrad: {small:.3e}, 20 mrad: {large:.3e}"
    );
}

/// The physics plant on the helix: rms distance to the path and the final |dR|.
fn physics_run(set: &[(&str, &str)]) -> Result<(f64, f64), String> {
    let mut all = vec![("sim.plant", "\"physics\"")];
    all.extend_from_slice(set);
    let s = common::scooter("scooter_helix", &all);
    let sink = run(&s).map_err(|(e, _)| e.to_string())?;
    let tail: Vec<f64> = sink
        .rows
        .iter()
        .filter(|r| r.time >= 8.0)
        .map(|r| r.distance)
        .collect();
    let rms = (tail.iter().map(|d| d * d).sum::<f64>() / tail.len() as f64).sqrt();
    Ok((rms, sink.rows.last().unwrap().error.norm()))
}

#[test]
fn sensor_noise_and_control_delay_grow_the_error_and_are_seeded() {
    // Configuration noise: the loop filters it (closed in pathlength), but the
    // distance to the path grows with it.
    let noisy: Vec<(f64, f64)> = ["0.002", "0.005", "0.01"]
        .iter()
        .map(|sd| {
            (
                sd.parse().unwrap(),
                physics_run(&[("noise.config", sd)]).unwrap().0,
            )
        })
        .collect();
    let base = physics_run(&[]).unwrap().0;
    assert!(
        noisy[0].1 > base,
        "noise 2 mm: rms distance {:.3e} vs none {base:.3e}",
        noisy[0].1
    );
    assert_increasing("configuration noise", &noisy);
    // A control delay: the reference lags by about the distance travelled in the delay.
    let delayed: Vec<(f64, f64)> = ["2", "5", "10"]
        .iter()
        .map(|d| {
            (
                d.parse().unwrap(),
                physics_run(&[("sim.delay", d)]).unwrap().1,
            )
        })
        .collect();
    assert!(
        delayed[0].1 > physics_run(&[]).unwrap().1,
        "2 steps of delay: {:.3e}",
        delayed[0].1
    );
    assert_increasing("control delay", &delayed);
    // 60 ms of delay destabilises the loop: the cobot leaves the path (the
    // supervisor sees the CVTs disagree and holds the steering) or the law meets its
    // singularity; either way the run ends cleanly, far off the path.
    match physics_run(&[("sim.delay", "60")]) {
        Ok((_, final_error)) => assert!(
            final_error > 0.05,
            "60 steps of delay: final error {final_error:.3e}"
        ),
        Err(e) => assert!(e.contains("perpendicular"), "{e}"),
    }
    // Seeded: the same seed repeats, another seed differs.
    let noise = [("noise.steering", "0.002"), ("noise.operator", "2.0")];
    let with_seed = |seed: &'static str| {
        let mut set = noise.to_vec();
        set.push(("sim.seed", seed));
        physics_run(&set).unwrap()
    };
    assert_eq!(with_seed("7"), with_seed("7"));
    assert_ne!(with_seed("7"), with_seed("8"));
}

#[test]
fn force_noise_on_the_kinematic_plant_is_rejected_by_name() {
    // The ideal plant is moved at the person's speed: there is no force to sense or
    // to waver.
    for (key, value) in [("noise.operator", "1.0"), ("noise.force", "0.5")] {
        let err = cobot::world::World::from_text(
            "x.toml",
            common::bundled("jib_line"),
            &[(key.into(), value.into())],
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains(key) && err.contains("physics"), "{key}: {err}");
    }
}

/// Sensor noise and a control delay on the ideal plant run the sampled loop: the
/// delay's lag grows the final error, noise leaves a small distance, and without
/// either the paper's continuous loop runs.
#[test]
fn noise_and_delay_run_on_the_ideal_plant_through_the_sampled_loop() {
    let final_error = |set: &[(&str, &str)]| {
        let s = common::jib("jib_line", set);
        let sink = run(&s).unwrap_or_else(|(e, _)| panic!("{set:?}: {e}"));
        let tail: Vec<f64> = sink
            .rows
            .iter()
            .filter(|r| r.time >= 6.0)
            .map(|r| r.distance)
            .collect();
        assert!(tail.len() > 1000, "{set:?}: {} rows compared", tail.len());
        let rms = (tail.iter().map(|d| d * d).sum::<f64>() / tail.len() as f64).sqrt();
        (s.continuous(), rms, sink.rows.last().unwrap().error.norm())
    };
    let (cont, _, ideal) = final_error(&[]);
    assert!(cont, "no noise, no delay: the continuous loop");
    let mut last = ideal;
    for delay in ["2", "5", "10"] {
        let (cont, _, e) = final_error(&[("sim.delay", delay)]);
        assert!(!cont);
        assert!(
            e > last,
            "delay {delay}: final error {e:.3e} not above {last:.3e}"
        );
        assert!(e < 0.05, "delay {delay}: final error {e:.3e}");
        last = e;
    }
    let (cont, rms, _) = final_error(&[("noise.config", "0.001")]);
    assert!(!cont);
    assert!(
        rms > 1e-6 && rms < 2e-3,
        "rms distance under 1 mm of noise: {rms:.3e}"
    );
}
