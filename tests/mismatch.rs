//! The controller's model against the true plant on the kinematic plant: with
//! the model exact the error vanishes; with a mismatch it settles to an offset
//! that grows with the mismatch.

mod common;

use cobot::world::AnyScenario;
use common::*;

/// Largest distance to the planned path over the last `window` seconds.
fn steady_distance(name: &str, set: &[(&str, &str)], window: f64) -> f64 {
    let s = scenario(name, set);
    let rows_max = |rows: Vec<(f64, f64)>| {
        let end = rows.last().unwrap().0;
        rows.iter().filter(|(t, _)| *t >= end - window).map(|(_, d)| *d).fold(0.0, f64::max)
    };
    match s {
        AnyScenario::Jib(s) => rows_max(run(&s).unwrap().rows.iter().map(|r| (r.time, r.distance)).collect()),
        AnyScenario::Scooter(s) => rows_max(run(&s).unwrap().rows.iter().map(|r| (r.time, r.distance)).collect()),
        AnyScenario::Unicycle(s) => rows_max(run(&s).unwrap().rows.iter().map(|r| (r.time, r.distance)).collect()),
    }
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
        assert!(w[1].1 > w[0].1 * 1.2, "{what}: error does not grow: {values:?}");
    }
}

#[test]
fn scooter_error_grows_with_the_wheel_position_error() {
    let exact = steady_distance("scooter_helix", &[], 2.0);
    let mut v = Vec::new();
    for x in ["0.255", "0.26", "0.27", "0.28", "0.30"] {
        v.push((x.parse::<f64>().unwrap() - 0.25, steady_distance("scooter_helix", &[("model.wheels.0.x", x)], 2.0)));
    }
    assert!(v[0].1 > 10.0 * exact, "a 5 mm wheel error: {:.3e} vs exact {exact:.3e}", v[0].1);
    assert_increasing("scooter wheel 0 x", &v);
}

#[test]
fn jib_error_grows_with_the_cable_ratio_error() {
    // A line that misses the pivot: the CVT ratio then depends on rho.
    let offset = [("path.point", "[0.0, -1.0]")];
    let exact = steady_distance("jib_line", &offset, 2.0);
    let mut v = Vec::new();
    for rho in ["1.01", "1.02", "1.05", "1.1", "1.2"] {
        v.push((rho.parse::<f64>().unwrap(), steady_distance("jib_line", &[offset[0], ("model.rho", rho)], 2.0)));
    }
    assert!(exact < 1e-4 && v[0].1 > 10.0 * exact, "rho 1.01: {:.3e} vs exact {exact:.3e}", v[0].1);
    assert_increasing("jib rho", &v);
}

#[test]
fn cable_ratio_does_not_matter_on_radial_lines_and_circles_about_the_pivot() {
    // On the paper's two jib paths one of r_dot and theta_dot vanishes at steady
    // state, so the CVT's ratio there (0 or infinite) is the same for every rho:
    // a wrong rho changes the transient, not where the cart ends up.
    for name in ["jib_line", "jib_circle"] {
        let d = steady_distance(name, &[("model.rho", "1.2")], 2.0);
        assert!(d < 1e-4, "{name} with rho 20% off: steady-state distance {d:.3e}");
    }
}
