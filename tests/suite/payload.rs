//! Payloads the controller does not know, solved with the cobot's constrained
//! motion: a load on a rope from the jib's cart swings at the exact
//! frequencies of docs/theory.md section 14; a box on Scooter's deck rides with it or
//! slides at the exact accelerations of a friction-limited contact.

use crate::common;

use cobot::actuators::ServoSpec;
use cobot::cobot::{Architecture, Jib, JointSpace, Kinematics, Scooter};
use cobot::plant::physics::{JibPhysics, JibPhysicsSpec, PayloadSpec, RowPose, ScooterPhysics};
use cobot::plant::SampledPlant;
use nalgebra::{SVector, Vector2, Vector3};

const G: f64 = 9.81;

fn ideal_servo() -> ServoSpec {
    ServoSpec {
        rate_limit: 1e9,
        accel_limit: 1e12,
        bandwidth: 1e9,
    }
}

/// The jib's description with a rigid CVT (no creep, no skid), an ideal servo,
/// the boom's and the cart's masses, a payload and obstacles.
fn rigid_jib(
    masses: (f64, f64),
    payload: PayloadSpec,
    obstacles: Vec<cobot::plant::physics::Obstacle>,
) -> JibPhysicsSpec {
    JibPhysicsSpec {
        boom_mass: masses.0,
        boom_length: 3.0,
        cart_mass: masses.1,
        cvt_mu: 100.0,
        cvt_preload: 1e6,
        cvt_creep: 0.0,
        servo: ideal_servo(),
        substeps: 1,
        payload: Some(payload),
        gravity: G,
        obstacles,
    }
}

/// The jib at `(1.5, 0)` with its CVT held at `phi`, rigid (no creep, no skid), a
/// load of `load` kg on a 1 m rope tilted by 0.02 rad toward `toward` (a task
/// direction: `Some(true)` the allowed one, `Some(false)` across it).
fn jib_with_load(
    phi: f64,
    masses: (f64, f64),
    load: f64,
    along: bool,
) -> (JibPhysics, Vector2<f64>, f64) {
    jib_hanging(phi, masses, (load, 1.0, 0.02), along)
}

/// [`jib_with_load`] with the load `(mass, rope, tilt)`: kg, m and rad.
fn jib_hanging(
    phi: f64,
    masses: (f64, f64),
    load: (f64, f64, f64),
    along: bool,
) -> (JibPhysics, Vector2<f64>, f64) {
    let (load, rope, tilt) = load;
    let arch = Jib {
        rho: 0.8,
        pivot: Vector2::zeros(),
    };
    let r0 = Vector2::new(1.5, 0.0);
    let u = arch.transmission(0).try_inverse().unwrap() * arch.cvts()[0].tangent(phi);
    let dir = (arch.joint_jacobian(&r0).try_inverse().unwrap() * u).normalize();
    let swing_dir = if along {
        dir
    } else {
        Vector2::new(-dir.y, dir.x)
    };
    let load = PayloadSpec::Suspended {
        mass: load,
        rope,
        swing: [swing_dir.x * tilt, swing_dir.y * tilt],
    };
    let spec = rigid_jib(masses, load, Vec::new());
    let p = JibPhysics::new(arch, spec, r0, SVector::<f64, 1>::new(phi), dir).unwrap();
    let m_eff = dir.dot(&(p.task_inertia() * dir));
    (p, swing_dir, m_eff)
}

/// Angular frequency of the load's horizontal offset from the cart along `e`, from
/// its upward zero crossings over `seconds` (linear interpolation between steps).
/// Returns the frequency and how many periods it spans.
fn swing_frequency(p: &mut JibPhysics, e: Vector2<f64>, seconds: f64) -> (f64, usize) {
    let s = swing(p, e, seconds, 1e-3);
    (s.omega, s.periods)
}

/// The swing of a load from its cart, measured over a run.
struct Swing {
    /// Angular frequency, rad/s, over `periods` whole periods.
    omega: f64,
    periods: usize,
    /// The largest offset from the cart in the first period and in the last, m.
    first: f64,
    last: f64,
}

/// [`swing_frequency`] at a step `dt`, with the swing's amplitude per period.
fn swing(p: &mut JibPhysics, e: Vector2<f64>, seconds: f64, dt: f64) -> Swing {
    let offset = |p: &JibPhysics| {
        let l = p.payload_position().unwrap();
        let c = p.config();
        (l[0] - c.x) * e.x + (l[1] - c.y) * e.y
    };
    let mut crossings = Vec::new();
    let mut amplitude = vec![0.0f64];
    let mut prev = offset(p);
    let steps = (seconds / dt) as usize;
    for k in 0..steps {
        p.step(&Vector2::zeros(), &SVector::<f64, 1>::zeros(), dt)
            .unwrap();
        let now = offset(p);
        if prev < 0.0 && now >= 0.0 {
            crossings.push((k as f64 + prev / (prev - now)) * dt);
            amplitude.push(0.0);
        }
        let a = amplitude.last_mut().unwrap();
        *a = a.max(now.abs());
        prev = now;
    }
    let periods = crossings.len() - 1;
    let period = (crossings[periods] - crossings[0]) / periods as f64;
    // Whole periods only: between the first crossing and the next, and the
    // last two.
    Swing {
        omega: 2.0 * std::f64::consts::PI / period,
        periods,
        first: amplitude[1],
        last: amplitude[periods],
    }
}

#[test]
fn a_load_under_a_cart_held_fixed_swings_at_sqrt_g_over_l() {
    // A cobot a million times heavier than its load: the cart does not move.
    let (mut p, e, m_eff) = jib_with_load(0.9, (1e7, 1e7), 2.0, true);
    assert!(m_eff > 1e6, "effective mass {m_eff}");
    let (w, periods) = swing_frequency(&mut p, e, 12.0);
    let exact = G.sqrt();
    let err = (w - exact).abs() / exact;
    eprintln!("cart held: {w:.5} rad/s over {periods} periods vs sqrt(g/L) = {exact:.5} ({err:.2e} relative)");
    assert!(periods >= 5, "{periods} periods");
    assert!(err < 0.005, "swing frequency off by {err:.3e}");
}

#[test]
fn along_the_allowed_direction_cart_and_load_swing_together() {
    let mut compared = 0;
    // A radial motion (the CVT lets only r change) and a turning one.
    for phi in [0.0, 0.9] {
        let (mut p, e, m_eff) = jib_with_load(phi, (15.0, 10.0), 5.0, true);
        let (w, periods) = swing_frequency(&mut p, e, 12.0);
        let exact = (G * (1.0 + 5.0 / m_eff)).sqrt();
        let err = (w - exact).abs() / exact;
        eprintln!("along the allowed direction, phi {phi}: M = {m_eff:.3} kg, {w:.5} rad/s over {periods} periods vs sqrt((g/L)(1 + m/M)) = {exact:.5} ({err:.2e} relative; the held cart's is {:.5})", G.sqrt());
        assert!(periods >= 5, "{periods} periods");
        assert!(err < 0.005, "coupled swing frequency off by {err:.3e}");
        // The coupling is visible: the free cart's frequency is not the held one's.
        assert!((w - G.sqrt()).abs() / G.sqrt() > 0.05);
        compared += 1;
    }
    assert_eq!(compared, 2);
}

#[test]
fn across_the_allowed_direction_the_cvt_holds_the_cart() {
    let (mut p, e, _) = jib_with_load(0.9, (15.0, 10.0), 5.0, false);
    let start = p.config();
    let (w, periods) = swing_frequency(&mut p, e, 12.0);
    let exact = G.sqrt();
    let err = (w - exact).abs() / exact;
    let moved = (p.config() - start).norm();
    eprintln!("across the allowed direction: {w:.5} rad/s over {periods} periods vs sqrt(g/L) = {exact:.5} ({err:.2e} relative); the cart moved {moved:.2e} m");
    assert!(err < 0.005, "swing frequency off by {err:.3e}");
    // Across it the load's pull has no component along the allowed motion to first
    // order: the cart stays within a small fraction of the 2 cm swing.
    assert!(moved < 2e-3, "the cart moved {moved:.3e} m");
}

/// A point load on ropes from 0.2 m to 2 m swings at `sqrt(g/L)` under a cart
/// held fixed (a cobot ten million times heavier) and at `sqrt((g/L)(1 + m/M))`
/// with a cart free along its allowed direction (`M` the cobot's mass along it).
/// The load is a point: no ball's inertia lengthens a short rope's period.
#[test]
fn a_hanging_load_swings_at_the_exact_frequencies_for_ropes_from_0_2_to_2_m() {
    let mut worst = (0.0f64, 0.0f64);
    for rope in [0.2, 0.5, 1.0, 2.0] {
        let seconds = 8.5 * std::f64::consts::TAU * (rope / G).sqrt();
        let (mut held, e, m_held) = jib_hanging(0.9, (1e7, 1e7), (2.0, rope, 0.02), true);
        let w_held = swing_frequency(&mut held, e, seconds).0;
        // A pendulum's frequency at amplitude theta: sqrt(g/L) (1 - theta^2 / 16).
        let exact_held = (G / rope * (1.0 + 2.0 / m_held)).sqrt() * (1.0 - 0.02f64.powi(2) / 16.0);
        let (mut free, e, m_eff) = jib_hanging(0.9, (15.0, 10.0), (5.0, rope, 0.02), true);
        let w_free = swing_frequency(&mut free, e, seconds).0;
        let exact_free = (G / rope * (1.0 + 5.0 / m_eff)).sqrt();
        let errs = (
            (w_held / exact_held - 1.0).abs(),
            (w_free / exact_free - 1.0).abs(),
        );
        eprintln!("rope {rope} m: held {w_held:.6} against {exact_held:.6} rad/s ({:.2e}); free along M = {m_eff:.3} kg: {w_free:.6} against {exact_free:.6} ({:.2e})", errs.0, errs.1);
        worst = (worst.0.max(errs.0), worst.1.max(errs.1));
    }
    assert!(worst.0 < 1e-4 && worst.1 < 7e-4, "{worst:?}");
}

/// From a load a thousandth of the cart's mass to a million times it, the load
/// and its cart swing at `sqrt((g/L)(1 + m/M))` and keep their amplitude: the
/// rope is solved with the CVT in one direct step, whatever the ratio. Each
/// ratio runs at a step its frequency allows (`omega dt = 0.02`; a heavy load
/// on a light cart swings fast), with a tilt that keeps the swing linear.
#[test]
fn the_load_and_its_cart_swing_true_from_a_thousandth_to_a_million_times_its_mass() {
    let m_eff = jib_hanging(0.9, (15.0, 10.0), (1.0, 1.0, 0.02), true).2;
    let mut checked = 0;
    for ratio in [1e-3, 1.0, 1e3, 1e6] {
        let load = ratio * m_eff;
        // The linear swing: the cart's speed well below sqrt(g L), so that the
        // rope's tension stays the load's weight (at 0.02 rad a light cart under
        // a heavy load would swing at 2 m/s).
        let tilt = 0.02 / (1.0 + ratio).sqrt();
        let (mut p, e, m) = jib_hanging(0.9, (15.0, 10.0), (load, 1.0, tilt), true);
        let exact = (G * (1.0 + load / m)).sqrt();
        let dt = 0.02 / exact;
        let s = swing(&mut p, e, 10.5 * std::f64::consts::TAU / exact, dt);
        let err = (s.omega / exact - 1.0).abs();
        let drift = (s.last / s.first - 1.0).abs() / (s.periods - 1) as f64;
        eprintln!("load {ratio:.0e} times the cart's {m:.3} kg: {:.6} against {exact:.6} rad/s ({err:.2e}) over {} periods at dt = {dt:.2e} s; amplitude {:.4e} then {:.4e} m ({drift:.2e} a period)", s.omega, s.periods, s.first, s.last);
        assert!(err < 5e-4, "ratio {ratio}: frequency off by {err:.3e}");
        assert!(
            drift < 5e-5,
            "ratio {ratio}: amplitude changes {drift:.3e} a period"
        );
        checked += 1;
    }
    assert_eq!(checked, 4);
}

/// With no creep and nothing pushing, a cart and its load swinging 0.3 rad
/// exchange energy and keep the sum: its largest departure shrinks as the
/// square of the step, the rope's tension taking none of it.
#[test]
fn a_swinging_load_and_its_cart_keep_their_energy_to_second_order() {
    let drift = |dt: f64| {
        let (mut p, _, _) = jib_hanging(0.9, (15.0, 10.0), (5.0, 1.0, 0.3), true);
        let e0 = p.report().stored_energy;
        let mut worst = 0.0f64;
        for _ in 0..(4.0 / dt) as usize {
            p.step(&Vector2::zeros(), &SVector::<f64, 1>::zeros(), dt)
                .unwrap();
            worst = worst.max((p.report().stored_energy - e0).abs());
        }
        // The swing's energy: the height the tilt lifted the load by.
        (worst, 5.0 * G * (1.0 - 0.3f64.cos()))
    };
    let runs: Vec<(f64, f64)> = [2e-3, 1e-3, 5e-4].iter().map(|&dt| drift(dt)).collect();
    eprintln!(
        "energy drift of a 0.3 rad swing: {:?} J at 2, 1, 0.5 ms (of {:.4} J)",
        runs.iter().map(|r| r.0).collect::<Vec<_>>(),
        runs[0].1
    );
    assert!(runs[1].0 < 2e-4, "{runs:?}");
    for w in runs.windows(2) {
        assert!(w[0].0 / w[1].0 > 3.5, "not second order: {runs:?}");
    }
}

/// `jib_load`, the bundled world: the person's work covers what the cobot and
/// its load gain at every step (the passivity margin) at 2, 1 and 0.5 ms, and
/// the cobot's ledger closes to second order in the step.
#[test]
fn jib_load_stays_passive_with_its_load_in_the_solve() {
    let text = common::bundled("jib_load");
    let mut out = Vec::new();
    for dt in ["0.002", "0.001", "0.0005"] {
        let s = jib_world(text, &[("sim.dt", dt)]);
        let m = metrics(&s);
        out.push((m.min_passivity_margin, m.energy_residual.unwrap()));
    }
    eprintln!("jib_load: (worst margin J, residual) at 2, 1, 0.5 ms: {out:?}");
    // At every step the margin stays at zero or above, to rounding.
    assert!(out.iter().all(|o| o.0 >= -1e-9), "{out:?}");
    for w in out.windows(2) {
        assert!(
            w[0].1 / w[1].1 > 3.5,
            "the residual is not second order: {out:?}"
        );
    }
}

/// Scooter rolling straight along x (every wheel steered along x), pushed along x,
/// with a box of 15 kg (10 cm cube) on its deck held by friction `mu`.
fn scooter_with_box(mu: f64) -> ScooterPhysics {
    scooter_with_box_of(15.0, mu)
}

/// The same with a box of `mass` kg.
fn scooter_with_box_of(mass: f64, mu: f64) -> ScooterPhysics {
    scooter_with_box_along(mass, mu, 0.0)
}

/// The same rolling at `angle` (rad) from x.
fn scooter_with_box_along(mass: f64, mu: f64, angle: f64) -> ScooterPhysics {
    let arch = Scooter::default();
    let mut spec = common::rigid_scooter(RowPose::Midpoint);
    spec.payload = Some(PayloadSpec::Box {
        mass,
        half_extents: [0.05, 0.05, 0.05],
        offset: [0.0, 0.0],
        mu,
    });
    let t = Vector3::new(angle.cos(), angle.sin(), 0.0);
    let phi = arch.steering_for(&Vector3::zeros(), &t, &Vector3::zeros());
    ScooterPhysics::new(arch, spec, Vector3::zeros(), phi, t).unwrap()
}

/// Pushes with `force` along x for `seconds`; returns the chassis's speed and the
/// box's, from the chassis's and the box's positions over the last second.
fn push(p: &mut ScooterPhysics, force: f64, seconds: f64) -> (f64, f64, f64) {
    let dt = 1e-3;
    let steps = (seconds / dt) as usize;
    for _ in 0..steps {
        p.step(&Vector3::new(force, 0.0, 0.0), &Vector3::zeros(), dt)
            .unwrap();
    }
    let (slide, at) = (p.payload_slide().unwrap(), p.payload_position().unwrap());
    (p.velocity().x, slide, at[0])
}

#[test]
fn a_box_that_grips_the_deck_rides_as_part_of_the_chassis() {
    let mut p = scooter_with_box(0.8);
    let (f, t) = (35.0, 2.0);
    let (v, slide, box_x) = push(&mut p, f, t);
    // The pair moves as one body of 35 kg: a = F / (m_c + m_b) = 1 m/s^2.
    let exact = f / 35.0 * t;
    let err = (v - exact).abs() / exact;
    let x = p.config().x;
    eprintln!("box gripping: speed {v:.6} m/s vs {exact:.6} ({err:.2e} relative); slid {slide:.2e} m; box at x = {box_x:.6}, chassis at {x:.6}");
    assert!(err < 1e-3, "speed off by {err:.3e}");
    assert!(slide < 1e-3, "the box slid {slide:.3e} m");
    // Without the box the chassis would be at 35 / 20 m/s^2 after 2 s.
    assert!((v - f / 20.0 * t).abs() > 1.0);
}

#[test]
fn a_box_on_a_slippery_deck_slides_back_under_kinetic_friction() {
    let mu = 0.05;
    let mut p = scooter_with_box(mu);
    // 0.3 s: the box slides 5 cm back, and stays on the deck (its edge is 12.5 cm
    // behind the reference point).
    let (f, t) = (40.0, 0.3);
    let (v, slide, _) = push(&mut p, f, t);
    // The box slides from the start (a common 40/35 m/s^2 would need mu > 0.117):
    // the chassis feels F - mu m_b g, the box is pulled at mu g.
    let a_chassis = (f - mu * 15.0 * G) / 20.0;
    let exact = a_chassis * t;
    let err = (v - exact).abs() / exact;
    let slid_exact = 0.5 * (a_chassis - mu * G) * t * t;
    let slide_err = (slide - slid_exact).abs() / slid_exact;
    eprintln!("box sliding: chassis speed {v:.6} m/s vs {exact:.6} ({err:.2e} relative); slid {slide:.5} m vs {slid_exact:.5} ({slide_err:.2e})");
    assert!(err < 1e-12, "chassis speed off by {err:.3e}");
    assert!(slide_err < 1e-12, "slide off by {slide_err:.3e}");
}

/// The deck's grip is solved with the CVTs, the box eliminated while it
/// sticks: a box from a thousandth to a million times the chassis's 20 kg
/// rides as one body with it, pushed at `(20 + m) * 1 N` for 1 s (1 m/s^2,
/// below the grip's mu g = 7.8 m/s^2), its speed 1 m/s and its place on the
/// deck kept.
#[test]
fn a_gripping_box_rides_true_from_a_thousandth_to_a_million_times_the_chassis_mass() {
    for ratio in [1e-3, 1.0, 1e3, 1e6] {
        let mass = 20.0 * ratio;
        let mut p = scooter_with_box_of(mass, 0.8);
        let (v, slide, _) = push(&mut p, 20.0 + mass, 1.0);
        let err = (v - 1.0).abs();
        eprintln!("a box {ratio:e} times the chassis: speed {v:.12} m/s ({err:.1e} off 1), slid {slide:.1e} m");
        assert!(err < 1e-12, "speed off by {err:.3e} at {ratio:e}");
        assert!(slide < 1e-12, "slid {slide:.3e} m at {ratio:e}");
    }
}

/// A box on the deck rests on the wheels: its weight adds to their normal
/// loads, shared out as a three-legged table's (by where it stands in the
/// wheel triangle), so their grip is the whole weight's, `mu (m_c + m_b) g`,
/// and a box off centre loads the wheels nearer it more.
#[test]
fn a_box_on_the_deck_adds_its_weight_to_the_wheels_grip() {
    let bare = {
        let arch = Scooter::default();
        let spec = common::rigid_scooter(RowPose::Midpoint);
        let t = Vector3::new(1.0, 0.0, 0.0);
        let phi = arch.steering_for(&Vector3::zeros(), &t, &Vector3::zeros());
        ScooterPhysics::new(arch, spec, Vector3::zeros(), phi, t).unwrap()
    };
    let loaded = scooter_with_box(0.8);
    let (g0, g1) = (bare.grip().unwrap(), loaded.grip().unwrap());
    // rigid_scooter's wheels grip at mu = 100.
    let want = 100.0 * (20.0 + 15.0) * G;
    eprintln!("grip: bare {g0:.3} N, with the 15 kg box {g1:.3} N (mu (m_c + m_b) g = {want:.3})");
    assert!((g0 - 100.0 * 20.0 * G).abs() < 1e-9 * g0);
    assert!((g1 - want).abs() < 1e-9 * want, "grip {g1} N");
    // The inertia the grip carries is the whole load's too, so the sideways
    // acceleration the grip allows (what free mode's turns keep within) is
    // still mu g.
    let carried = loaded.task_inertia()[(0, 0)];
    assert!((carried - 35.0).abs() < 1e-9, "inertia {carried} kg");
    // `cobot info` says so: a 1000 kg box on the bundled world's 20 kg chassis
    // (mu 0.8) grips at 0.8 * 1020 * 9.81 = 8005.0 N, not the chassis's 157 N.
    let o = common::cli::cobot(&[
        "info",
        "worlds/scooter_payload.toml",
        "--set",
        "payload.mass=1000",
    ]);
    let text = common::cli::text(&o);
    let grip = text
        .lines()
        .find(|l| l.trim_start().starts_with("grip"))
        .unwrap_or("");
    assert!(grip.contains("8005.0 N"), "{text}");
    // Each wheel's share, against the areas of the triangles the box's centre
    // cuts the wheel triangle into (a three-legged table's statics): the wheel
    // opposite the larger cut carries more.
    let arch = Scooter::default();
    let w = arch.wheels;
    let area = |a: Vector2<f64>, b: Vector2<f64>, c: Vector2<f64>| {
        0.5 * ((b - a).x * (c - a).y - (b - a).y * (c - a).x)
    };
    let whole = area(w[0], w[1], w[2]);
    for at in [[0.0, 0.0], [0.1, 0.05], [-0.1, -0.15], [0.2, 0.0]] {
        let p = Vector2::new(at[0], at[1]);
        let want = [
            area(p, w[1], w[2]) / whole,
            area(w[0], p, w[2]) / whole,
            area(w[0], w[1], p) / whole,
        ];
        let shares =
            <Scooter as cobot::plant::physics::Mechanism<3, 3>>::carried_loads(&arch, at, 100.0);
        eprintln!(
            "a 100 N weight at {at:?}: {shares:.6?} N against {:.6?}",
            want.map(|x| 100.0 * x)
        );
        for i in 0..3 {
            assert!(
                (shares[i] - 100.0 * want[i]).abs() < 1e-12,
                "{at:?}: {shares:?}"
            );
        }
    }
}

/// Sliding on the deck is a loss of the cobot's own: a box pulled along by
/// kinetic friction takes `mu m g` times how far it slid on the deck, counted
/// as dissipated. The step's loss is
/// taken at its mean velocity and its positions move at the step's own, half
/// a step ahead: over the run the slide it counts is the measured one less
/// `h / 2` times the sliding speed at the end, `(a_chassis - mu g) t`.
#[test]
fn a_box_sliding_on_the_deck_loses_mu_m_g_times_its_slide() {
    let (mu, f, t, h) = (0.05, 40.0, 0.3, 1e-3);
    let mut p = scooter_with_box(mu);
    let (_, slide, _) = push(&mut p, f, t);
    let r = p.report();
    let sliding = ((f - mu * 15.0 * G) / 20.0 - mu * G) * t;
    let loss = mu * 15.0 * G * (slide - 0.5 * h * sliding);
    eprintln!(
        "box sliding {slide:.5} m: dissipated {:.6} J against mu m g slide {loss:.6} J; work {:.9} J, the person's {:.9} J",
        r.dissipated, r.work, r.human_work
    );
    assert!(
        (r.dissipated - loss).abs() < 1e-4 * loss,
        "dissipated {} J, the slide's loss {loss} J",
        r.dissipated
    );
}

/// The deck's friction opposes the slip whichever way the axes point: the
/// same slippery box pushed the same way at 0, 30 and 45 degrees from x slides
/// as far, along the push (the sliding rows are solved together over the
/// friction's disc; one at a time, the first takes the whole bound).
#[test]
fn a_box_slides_the_same_whichever_way_it_is_pushed() {
    let (mu, f, t) = (0.05, 40.0, 0.3);
    let mut slides = Vec::new();
    for degrees in [0.0f64, 30.0, 45.0] {
        let a = degrees.to_radians();
        let mut p = scooter_with_box_along(15.0, mu, a);
        for _ in 0..(t / 1e-3) as usize {
            p.step(
                &Vector3::new(f * a.cos(), f * a.sin(), 0.0),
                &Vector3::zeros(),
                1e-3,
            )
            .unwrap();
        }
        let (box_at, chassis) = (p.payload_position().unwrap(), p.config());
        // Where the box is against the chassis (it started at its centre):
        // straight back along the push.
        let back = Vector2::new(box_at[0] - chassis.x, box_at[1] - chassis.y);
        let along = -(back.x * a.cos() + back.y * a.sin());
        let across = -back.x * a.sin() + back.y * a.cos();
        eprintln!("pushed at {degrees} degrees: slid {along:.9} m back, {across:.1e} m across; chassis turned {:.1e}", chassis.z);
        assert!(
            across.abs() < 1e-12,
            "{degrees} degrees: {across:e} m across"
        );
        slides.push(along);
    }
    for s in &slides[1..] {
        assert!((s - slides[0]).abs() < 1e-12, "{slides:?}");
    }
}

/// A box gripping a deck that turns stays where it was put, and its grip does
/// no work: Scooter round the helix (its heading turning with the circle, up to
/// 1.5 m/s on 1 m, so the box needs about v^2 / r = 2.3 m/s^2, half the grip's
/// mu g = 4.9), with 15 kg 11 cm off its centre, at 2, 1 and 0.5 ms. It slides
/// less than a micrometre, the energy balance closes to rounding, the margin
/// never falls below zero, and what the run dissipates (the wheels' creep) is
/// the same at each step within 2 % (1.1 % apart): the grip's impulse acts along the mean of two
/// steps' rows, as the CVTs' do. (Along one step's rows the grip did work of
/// first order: 0.80, 1.47 and 1.80 mJ dissipated, and a margin of -0.2 mJ at
/// 2 ms.)
#[test]
fn a_box_gripping_a_turning_deck_stays_where_it_was_put_and_does_no_work() {
    let mut dissipated = Vec::new();
    for dt in ["0.002", "0.001", "0.0005"] {
        let s = common::scooter(
            "scooter_helix",
            &[
                ("sim.plant", "physics"),
                ("sim.dt", dt),
                ("payload.kind", "box"),
                ("payload.mass", "15"),
                ("payload.offset", "[0.1, 0.05]"),
                ("payload.half_extents", "[0.1, 0.1, 0.08]"),
                ("payload.mu", "0.5"),
            ],
        );
        let m = metrics(&s);
        let (residual, margin) = (m.energy_residual.unwrap(), m.min_passivity_margin);
        eprintln!(
            "helix with a box at {dt} s: slid {:.2e} m, final error {:.2e}, residual {residual:.2e}, least margin {margin:.2e} J, dissipated {:.6e} J",
            m.max_payload_slide, m.final_error, m.energy_dissipated
        );
        assert!(m.max_payload_slide < 1e-6, "slid {}", m.max_payload_slide);
        assert!(m.final_error < 1e-3 && m.skids == 0);
        assert!(residual.abs() < 3e-12, "residual {residual:.3e}");
        assert!(margin >= 0.0, "margin {margin:.3e}");
        dissipated.push(m.energy_dissipated);
    }
    let spread = (dissipated[0] - dissipated[2]).abs() / dissipated[2];
    assert!(spread < 0.02, "dissipated {dissipated:?}");
}

fn metrics<A: cobot::plant::Physical<N, C>, const N: usize, const C: usize>(
    s: &cobot::world::Scenario<A, N, C>,
) -> cobot::sim::Summary {
    let mut m = cobot::sim::Metrics::new(s.metrics);
    s.run(&s.settings, &mut m, None)
        .unwrap_or_else(|e| panic!("{e}"));
    m.summary(0.0)
}

fn jib_world(text: &str, set: &[(&str, &str)]) -> cobot::world::Scenario<Jib, 2, 1> {
    let set: Vec<(String, String)> = set
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    match cobot::world::World::from_text("jib_load.toml", text, &set)
        .and_then(|w| w.build())
        .unwrap_or_else(|e| panic!("{e}"))
    {
        cobot::world::AnyScenario::Jib(s) => s,
        _ => panic!("not a jib world"),
    }
}

/// `jib_load`: the line `y = x - 1` with a 20 kg load on a 1 m rope, and the same
/// world without it. The CVT holds the path whatever pulls the cart: the path error
/// is the creep's in both; the load shows in the swing and in the speed.
#[test]
fn the_jib_holds_its_line_with_a_swinging_load_it_does_not_know() {
    let text = common::bundled("jib_load");
    let start = text.find("[payload]").unwrap();
    let end = start + text[start..].find("[path]").unwrap();
    let bare = format!("{}{}", &text[..start], &text[end..]);
    let loaded = jib_world(text, &[]);
    let with = metrics(&loaded);
    let without = metrics(&jib_world(&bare, &[]));
    eprintln!(
        "jib_load: rms distance to the path {:.3e} m with the 20 kg load, {:.3e} m without; largest |dR| {:.3e} / {:.3e} m; largest swing {:.4} rad; constraint force {:.2} / {:.2} N",
        with.rms_distance_after_settling.unwrap(), without.rms_distance_after_settling.unwrap(), with.max_error_after_settling.unwrap(), without.max_error_after_settling.unwrap(),
        with.max_payload_swing, with.max_constraint_force, without.max_constraint_force
    );
    assert!(
        with.max_payload_swing > 0.05,
        "swing {}",
        with.max_payload_swing
    );
    assert_eq!(without.max_payload_swing, 0.0);
    for s in [&with, &without] {
        assert!(
            s.rms_distance_after_settling.unwrap() < 1e-4
                && s.max_error_after_settling.unwrap() < 1e-3,
            "{s:?}"
        );
        assert_eq!(s.skids, 0);
    }
    // The load is felt: its pull changes what the CVT carries.
    assert!((with.max_constraint_force - without.max_constraint_force).abs() > 1.0);
    // The CSV has the swing column and it matches the summary's largest.
    let sink = common::run(&loaded).unwrap_or_else(|(e, _)| panic!("{e}"));
    let largest = sink
        .rows
        .iter()
        .map(|r| r.plant.payload_swing)
        .fold(0.0, f64::max);
    assert_eq!(largest, with.max_payload_swing);
    assert_eq!(
        loaded.coordinates().payload,
        Some(cobot::sim::PayloadColumn::Swing)
    );
    assert!(loaded
        .coordinates()
        .names()
        .iter()
        .any(|n| n == "payload_swing"));
    // A sweep can vary the payload: a lighter load swings the same way, pulls less.
    let light = metrics(&jib_world(text, &[("payload.mass", "2.0")]));
    assert!(light.max_payload_swing > 0.05);
}

/// `scooter_payload`: a 15 kg box the controller does not know rides round the
/// circle without sliding, and the chassis still follows the path.
#[test]
fn scooter_carries_a_box_round_its_circle() {
    let s = common::scooter("scooter_payload", &[]);
    let with = metrics(&s);
    let without = metrics(&common::scooter("scooter_push", &[]));
    eprintln!(
        "scooter_payload: slid {:.2e} m; rms distance {:.3e} m (without the box {:.3e}); final error {:.3e} / {:.3e}; constraint force {:.2} / {:.2} N",
        with.max_payload_slide, with.rms_distance_after_settling.unwrap(), without.rms_distance_after_settling.unwrap(), with.final_error,
        without.final_error, with.max_constraint_force, without.max_constraint_force
    );
    assert!(
        with.max_payload_slide < 1e-3,
        "slid {}",
        with.max_payload_slide
    );
    assert!(with.rms_distance_after_settling.unwrap() < 1e-3 && with.skids == 0);
    assert!(with.max_constraint_force > without.max_constraint_force);
}

#[test]
fn payload_mistakes_are_named() {
    let jib = common::bundled("jib_load");
    let scooter = common::bundled("scooter_payload");
    let mut refused = 0;
    for (text, from, to, key, words) in [
        (
            jib,
            "mass = 20.0            # kg\nrope",
            "mass = -1.0\nrope",
            "payload.mass",
            "positive",
        ),
        (
            jib,
            "rope = 1.0             # m, from the cart",
            "",
            "payload.rope",
            "rope's length",
        ),
        (
            jib,
            "kind = \"suspended\"",
            "kind = \"box\"",
            "payload.kind",
            "Scooter's deck",
        ),
        (
            jib,
            "rope = 1.0 ",
            "swing = [2.0, 0.0]\nrope = 1.0 ",
            "payload.swing",
            "under pi/2",
        ),
        (
            jib,
            "plant = \"physics\"",
            "plant = \"kinematic\"",
            "payload",
            "physics plant",
        ),
        (
            scooter,
            "kind = \"box\"",
            "kind = \"suspended\"",
            "payload.kind",
            "jib's cart",
        ),
        (scooter, "mu = 0.5 ", "mu = -0.5 ", "payload.mu", "friction"),
        (
            scooter,
            "mu = 0.5 ",
            "rope = 1.0\nmu = 0.5 ",
            "payload.rope",
            "no rope",
        ),
        (
            scooter,
            "half_extents = [0.1, 0.1, 0.08]",
            "half_extents = [0.1, 0.0, 0.08]",
            "payload.half_extents.1",
            "positive",
        ),
        (
            scooter,
            "offset = [0.05, 0.0] ",
            "offset = [3.0, 0.0] ",
            "payload.offset",
            "off the deck",
        ),
        // On the deck's edge (the front wheel): it would leave at the first
        // rounding (tried as a new user would: it dropped off at 5.5 s).
        (
            scooter,
            "offset = [0.05, 0.0] ",
            "offset = [0.25, 0.0] ",
            "payload.offset",
            "on its edge",
        ),
    ] {
        assert!(text.contains(from), "{key}: {from}");
        let edited = text.replacen(from, to, 1);
        let err = match cobot::world::World::from_text("p.toml", &edited, &[]) {
            Ok(w) => match w.build() {
                Ok(_) => panic!("{key}: accepted"),
                Err(e) => e.to_string(),
            },
            Err(e) => e.to_string(),
        };
        assert!(err.contains(key) && err.contains(words), "{key}: {err}");
        refused += 1;
    }
    assert_eq!(refused, 11);
}

/// A load swinging across the boom into a wall beside the cart: its contact rows
/// stop it at the wall, and the wall's impulse is the wall's: the CVT, which holds
/// the cart across its allowed motion, feels only the rope (51 N at most, 20 N
/// without the wall), not the load's lost momentum (5 kg at 0.89 m/s stopped in
/// a step: 4400 N).
#[test]
fn a_swinging_load_strikes_a_wall_and_the_cart_feels_only_its_rope() {
    use cobot::plant::physics::{Obstacle, ObstacleShape};
    let arch = Jib {
        rho: 0.8,
        pivot: Vector2::zeros(),
    };
    let r0 = Vector2::new(1.5, 0.0);
    let phi = 0.9;
    let u = arch.transmission(0).try_inverse().unwrap() * arch.cvts()[0].tangent(phi);
    let dir = (arch.joint_jacobian(&r0).try_inverse().unwrap() * u).normalize();
    let wall = Obstacle {
        shape: ObstacleShape::Box {
            half_extents: [0.3, 0.1],
        },
        center: [1.5, -0.25],
        angle: 0.0,
        height: 3.0,
        mass: None,
        mu: 0.0,
        floor_mu: 0.3,
    };
    // Tilted 0.3 rad toward +y: it swings through the bottom toward the wall.
    let load = PayloadSpec::Suspended {
        mass: 5.0,
        rope: 1.0,
        swing: [0.0, 0.3],
    };
    let spec = rigid_jib((15.0, 10.0), load, vec![wall]);
    let mut p = JibPhysics::new(arch, spec, r0, SVector::<f64, 1>::new(phi), dir).unwrap();
    let (mut largest, mut nearest, mut steps) = (0.0f64, f64::INFINITY, 0);
    for _ in 0..2000 {
        p.step(&Vector2::zeros(), &SVector::<f64, 1>::zeros(), 1e-3)
            .unwrap();
        largest = largest.max(p.report().force[0].abs());
        // The load's surface against the wall's face at y = -0.15.
        nearest = nearest.min(p.payload_position().unwrap()[1] - 0.05 + 0.15);
        steps += 1;
    }
    let at = p.payload_position().unwrap();
    eprintln!("load against the wall: largest CVT force {largest:.2} N over {steps} steps; the load came within {nearest:.2e} m of the face and rests at y = {:.4} m", at[1]);
    assert_eq!(steps, 2000);
    // Taken for the cart's, the wall's impulse would reach the CVT whole: the load's
    // momentum at the strike (it falls 0.04 m from 0.3 to 0.1 rad: 0.89 m/s) in one
    // step. The rope's pull is two orders below that.
    let strike = 5.0 * (2.0 * G * ((0.1f64).cos() - (0.3f64).cos())).sqrt() / 1e-3;
    assert!(
        largest < 0.02 * strike,
        "the CVT took {largest} N (strike {strike:.0} N)"
    );
    let allowed = rapier3d_f64::prelude::IntegrationParameters::default().allowed_linear_error();
    assert!(
        nearest > -allowed,
        "the load went {nearest} m into the wall"
    );
    // It reached the wall: the wall stopped it where the rope alone would not.
    assert!(nearest < 1e-3, "never reached the wall ({nearest} m)");
}

/// A load that swings with its cart faster than the step follows (`omega dt`
/// from 0.5) builds and runs with a warning naming the rope and the figure;
/// from 1 it is refused.
#[test]
fn a_load_that_swings_faster_than_the_step_follows_is_warned_about_or_refused() {
    let world = |mass: &str, dt: &str| {
        cobot::world::World::from_text(
            "jib_load.toml",
            common::bundled("jib_load"),
            &[
                ("payload.mass".to_string(), mass.to_string()),
                ("sim.dt".to_string(), dt.to_string()),
            ],
        )
    };
    let warned = |mass: &str, dt: &str| world(mass, dt).unwrap().warnings_display();
    // 1e6 kg on the 10 kg cart and a 1 m rope: sqrt(9.81 (1 + 1e5)) = 990.5 rad/s,
    // 0.99 of a radian a step at 1 ms.
    let heavy = warned("1e6", "0.001").expect("a warning");
    assert!(
        heavy.contains("jib_load.toml:14: warning: payload.rope:") && heavy.contains("990.5 rad/s"),
        "{heavy}"
    );
    // 1e5 kg: 313 rad/s, 0.31 of a radian a step at 1 ms, 0.63 at 2 ms.
    assert!(warned("1e5", "0.001").is_none());
    assert!(warned("1e5", "0.002").is_some());
    assert!(warned("20.0", "0.001").is_none());
    // 1e6 kg at 2 ms: 1.98 of a radian a step.
    let Err(refused) = world("1e6", "0.002") else {
        panic!("1e6 kg at 2 ms was not refused");
    };
    let refused = refused.to_string();
    assert!(
        refused.contains("payload.rope:")
            && refused.contains("cannot follow")
            && refused.contains("sim.dt at most"),
        "{refused}"
    );
}

/// A box that slides off the deck logs it once and the run goes on, the box
/// then on the floor (level with the chassis's bottom face): Scooter's box with
/// almost no friction on the deck (`payload.mu = 0.02`).
#[test]
fn a_box_that_slides_off_the_deck_says_so_and_lands_on_the_floor() {
    let s = common::scooter(
        "scooter_payload",
        &[("payload.mu", "0.02"), ("sim.duration", "3.0")],
    );
    let sink = common::run(&s).unwrap_or_else(|(e, _)| panic!("{e}"));
    let off: Vec<(f64, f64)> = sink
        .events
        .iter()
        .filter_map(|e| match e {
            cobot::sim::Event::OffDeck { time, slide } => Some((*time, *slide)),
            _ => None,
        })
        .collect();
    let last = sink.rows.last().unwrap();
    eprintln!("off the deck: {off:?}");
    assert_eq!(off.len(), 1, "{off:?}");
    assert!(off[0].1 > 0.0 && last.time > 2.999);
    assert!(last.plant.payload_off);
    // The cobot's ledger hands the box's kinetic energy over when it leaves its
    // solve (before it did, the residual was 0.14 over 8 s).
    let mut m = cobot::sim::Metrics::new(s.metrics);
    s.run(&s.settings, &mut m, None).unwrap();
    let residual = m.summary(0.0).energy_residual.unwrap();
    eprintln!("energy residual {residual:.3e}");
    assert!(residual.abs() < 3e-12, "residual {residual:.3e}");
    // On the deck it never says so: the bundled world keeps its box.
    let kept = common::run(&common::scooter("scooter_payload", &[])).unwrap();
    assert!(!kept
        .events
        .iter()
        .any(|e| matches!(e, cobot::sim::Event::OffDeck { .. })));
}

/// Off the deck the box is an obstacle that moves: Scooter pushed along x
/// leaves its slippery box (`mu = 0.02`) behind on the floor, then pushed back
/// runs into it, and the box is shoved back with it, the chassis's contact
/// passing it momentum: afterwards the two move back together.
#[test]
fn a_box_on_the_floor_is_shoved_by_the_chassis_it_fell_from() {
    let mut p = scooter_with_box(0.02);
    let dt = 1e-3;
    let mut steps = 0;
    while !p.report().payload_off {
        p.step(&Vector3::new(40.0, 0.0, 0.0), &Vector3::zeros(), dt)
            .unwrap();
        steps += 1;
        assert!(steps < 3000, "the box never left the deck");
    }
    let left = p.payload_position().unwrap();
    let (mut touched, mut most) = (None, 0.0f64);
    for k in 0..3000 {
        p.step(&Vector3::new(-60.0, 0.0, 0.0), &Vector3::zeros(), dt)
            .unwrap();
        let r = p.report();
        most = most.max(r.contact_force);
        if touched.is_none() && r.contact_force > 0.0 {
            touched = Some(k);
        }
    }
    let at = p.payload_position().unwrap();
    let (v_chassis, e_box) = (p.velocity().x, p.report().payload_kinetic_energy);
    eprintln!(
        "box off the deck at {:.3} s, x = {:.4} m; chassis met it {:?} ms later (most {most:.1} N); box then at x = {:.4} m, chassis speed {v_chassis:.3} m/s, box energy {e_box:.3} J",
        steps as f64 * dt, left[0], touched, at[0]
    );
    assert!(touched.is_some(), "the chassis never met the box");
    assert!(
        at[0] < left[0] - 0.05,
        "the box was not shoved: {} to {}",
        left[0],
        at[0]
    );
    // Shoved ahead of the chassis at its speed: the box's energy is its
    // 15 kg at about that speed.
    let shoved = 0.5 * 15.0 * v_chassis * v_chassis;
    assert!(
        v_chassis < 0.0 && (e_box - shoved).abs() < 1e-2 * shoved,
        "{e_box} J against {shoved} J"
    );
}

/// A box struck off the chassis's centre line passes the blow's moment to the
/// chassis through the deck's grip, in the step it is struck. Scooter rolls
/// along x at 0.5 m/s (every wheel steered along x: it can neither turn nor
/// move sideways), a 15 kg box gripping its deck (`mu = 1000`, so that the
/// grip holds through the blow) overhangs its front, and the box's face meets
/// a fixed, frictionless post 0.12 m off the centre line. The exact reduced
/// model, an inelastic blow on one rigid body held to translation along x:
/// the post takes `J = (m_c + m_b) v` along x through its centre's line, and
/// the wheels' sideways impulses, which alone can hold the turn, carry its
/// moment: `sum_i x_i lambda_i = -y_post J` about the chassis's centre of mass
/// (the box's, at `y = 0`, adds none), with `sum_i lambda_i = 0`.
#[test]
fn a_box_struck_off_the_centre_line_passes_the_blows_moment_to_the_chassis() {
    use cobot::plant::physics::{Obstacle, ObstacleShape};
    let arch = Scooter::default();
    let mut spec = common::rigid_scooter(RowPose::Midpoint);
    spec.payload = Some(PayloadSpec::Box {
        mass: 15.0,
        half_extents: [0.1, 0.15, 0.05],
        offset: [0.1, 0.0],
        mu: 1000.0,
    });
    // The box's front face is at x = 0.2, ahead of the chassis's edge at y =
    // 0.12 (x = 0.04) and of its tip (0.25, 0) where the post stands.
    let y_post = 0.12;
    spec.obstacles = vec![Obstacle {
        shape: ObstacleShape::Cylinder { radius: 0.05 },
        center: [0.6, y_post],
        angle: 0.0,
        height: 1.0,
        mass: None,
        mu: 0.0,
        floor_mu: 0.0,
    }];
    let t = Vector3::new(1.0, 0.0, 0.0);
    let phi = arch.steering_for(&Vector3::zeros(), &t, &Vector3::zeros());
    let mut p = ScooterPhysics::new(arch.clone(), spec, Vector3::zeros(), phi, t).unwrap();
    let (dt, m) = (1e-3, 35.0);
    // 17.5 N for 1 s: 0.5 m/s, then coasting into the post (0.25 m ahead).
    for _ in 0..1000 {
        p.step(&Vector3::new(17.5, 0.0, 0.0), &Vector3::zeros(), dt)
            .unwrap();
    }
    // The coasting speed, a step after the push (the node's velocity at the
    // push's end holds half a step's kick of it).
    p.step(&Vector3::zeros(), &Vector3::zeros(), dt).unwrap();
    let v = p.velocity().x;
    let wheels = arch.wheels;
    let (mut moment, mut sideways, mut blow, mut struck) = (0.0, 0.0, 0.0, None);
    for k in 0..1000 {
        p.step(&Vector3::zeros(), &Vector3::zeros(), dt).unwrap();
        let r = p.report();
        if r.contact_force > 0.0 && struck.is_none() {
            struck = Some(k);
        }
        blow += r.contact_force * dt;
        for (i, w) in wheels.iter().enumerate() {
            moment += w.x * r.force[i] * dt;
            sideways += r.force[i] * dt;
        }
    }
    let lost = m * (v - p.velocity().x);
    let want = -y_post * blow;
    eprintln!(
        "struck {struck:?} ms into the coast at {v:.6} m/s: the post took {blow:.9} N s, the pair lost {lost:.9} N s; the wheels' moment {moment:.9} N m s against {want:.9}, sideways {sideways:.1e} N s; the box slid {:.1e} m; the chassis turned {:.1e} rad",
        p.payload_slide().unwrap(),
        p.config().z
    );
    assert!(struck.is_some(), "the box never met the post");
    assert!(
        (blow - lost).abs() < 1e-9 * lost,
        "the post took {blow} N s of {lost}"
    );
    // Parry puts the contact 0.2 and 4 um off the post's centre line in the
    // blow's two steps: 2e-6 of the moment.
    assert!(
        (moment - want).abs() < 2e-5 * want.abs(),
        "moment {moment} against {want}"
    );
    assert!(sideways.abs() < 1e-9 * blow && p.config().z.abs() < 1e-12);
    assert!(p.payload_slide().unwrap() < 1e-9);
}

/// A load that would start inside an obstacle is refused by name, as a cobot
/// that starts inside one is: the load tilted 1.2 rad across the boom (0.93 m
/// beside the cart, 0.36 m below it), a post 1 m tall through that point, and
/// the same post moved 10 cm off (beyond the ball's 5 cm).
#[test]
fn a_load_that_starts_inside_an_obstacle_is_refused() {
    use cobot::plant::physics::{Obstacle, ObstacleShape};
    let beside = 1.2f64.sin();
    let post = |off: f64| Obstacle {
        shape: ObstacleShape::Box {
            half_extents: [0.05, 0.02],
        },
        center: [1.5, beside + off],
        angle: 0.0,
        height: 1.0,
        mass: None,
        mu: 0.0,
        floor_mu: 0.3,
    };
    let build = |off: f64| {
        let load = PayloadSpec::Suspended {
            mass: 5.0,
            rope: 1.0,
            swing: [0.0, 1.2],
        };
        JibPhysics::new(
            Jib {
                rho: 0.8,
                pivot: Vector2::zeros(),
            },
            rigid_jib((15.0, 10.0), load, vec![post(off)]),
            Vector2::new(1.5, 0.0),
            SVector::<f64, 1>::new(0.9),
            Vector2::new(1.0, 0.0),
        )
    };
    let err = build(0.0).err().expect("refused");
    assert!(
        err.part == cobot::plant::Part::Payload
            && err.message.contains("the payload starts inside obstacle 0"),
        "{err:?}"
    );
    assert!(build(0.1).is_ok());
}
