//! The simulated person who reacts (docs/theory.md section 12): the handle
//! against the linear impedance model's exact response, the fixture study's
//! ordering, the reaction delay's effect, passivity over every bundled physics
//! world, and the person's columns and summary.

use crate::common;

use cobot::sim::{Metrics, MetricsConfig, Summary};
use cobot::world::{AnyScenario, World};
use common::cli::{cobot, cobot_ok, text, tmp};

/// Scooter in free mode pulled by a person along x: one minimum-jerk reach of
/// `L` m in `D` s, no delay, heading held.
fn reach_world(stiffness: f64, damping: f64, hand_mass: f64) -> String {
    format!(
        r#"
cobot = "scooter"
[plant]
mass = 20.0
[path]
kind = "line"
point = [0.0, 0.0, 0.0]
direction = [1.0, 0.0, 0.0]
[fixtures.free]
mass = 20.0
[operator]
kind = "human"
stiffness = {stiffness}
damping = {damping}
hand_mass = {hand_mass}
max_force = 1000.0
[[operator.targets]]
to = [{L}, 0.0]
duration = {D}
[sim]
plant = "physics"
duration = 5.0
[initial]
config = [0.0, 0.0, 0.0]
direction = [1.0, 0.0, 0.0]
"#
    )
}

const L: f64 = 1.0;
const D: f64 = 2.0;

fn scooter(text: &str) -> cobot::world::Scenario<cobot::cobot::Scooter, 3, 3> {
    match World::from_text("<test>", text, &[])
        .unwrap()
        .build()
        .unwrap()
    {
        AnyScenario::Scooter(s) => s,
        _ => unreachable!(),
    }
}

/// The exact response of `m x'' = K (x_d - x) + B (x_d' - x')` from rest to the
/// minimum-jerk `x_d = L s(t / D)`, underdamped: the error `e = x_d - x` obeys
/// `m e'' + B e' + K e = m x_d''`, a cubic in t during the reach (a polynomial
/// particular solution plus the free response that starts e at rest), and the
/// free response after it.
fn exact(m: f64, k: f64, b: f64, t: f64) -> f64 {
    // x_d'' = (L / D^2) (60 tau - 180 tau^2 + 120 tau^3), in powers of t.
    let f = [
        0.0,
        m * L * 60.0 / D.powi(3),
        -m * L * 180.0 / D.powi(4),
        m * L * 120.0 / D.powi(5),
    ];
    let p3 = f[3] / k;
    let p2 = (f[2] - 3.0 * b * p3) / k;
    let p1 = (f[1] - 2.0 * b * p2 - 6.0 * m * p3) / k;
    let p0 = (f[0] - b * p1 - 2.0 * m * p2) / k;
    let sigma = -b / (2.0 * m);
    let omega = (k / m - sigma * sigma).sqrt();
    assert!(omega.is_finite(), "the reference is the underdamped case");
    let free = |a: f64, c: f64, t: f64| -> (f64, f64) {
        let (s, co) = (omega * t).sin_cos();
        let g = (sigma * t).exp();
        (
            g * (a * co + c * s),
            g * (sigma * (a * co + c * s) + omega * (-a * s + c * co)),
        )
    };
    let a = -p0;
    let c = (-p1 - sigma * a) / omega;
    let during = |t: f64| -> (f64, f64) {
        let (h, dh) = free(a, c, t);
        (
            p0 + p1 * t + p2 * t * t + p3 * t * t * t + h,
            p1 + 2.0 * p2 * t + 3.0 * p3 * t * t + dh,
        )
    };
    let intent = |t: f64| {
        let tau = (t / D).clamp(0.0, 1.0);
        L * tau.powi(3) * (10.0 - 15.0 * tau + 6.0 * tau * tau)
    };
    let e = if t <= D {
        during(t).0
    } else {
        let (e_d, de_d) = during(D);
        free(e_d, (de_d - sigma * e_d) / omega, t - D).0
    };
    intent(t) - e
}

#[test]
fn in_free_mode_the_handle_lags_the_intent_as_the_linear_impedance_predicts() {
    let mut compared = 0;
    for (k, b, hand) in [(400.0, 20.0, 1.5), (250.0, 30.0, 0.0), (800.0, 10.0, 2.0)] {
        let s = scooter(&reach_world(k, b, hand));
        // The mass the person moves: the plant's inertia along x, and the hand.
        let m = s.make_plant().unwrap().task_inertia()[(0, 0)] + hand;
        let rows = common::run(&s).unwrap_or_else(|(e, _)| panic!("{e}")).rows;
        let (mut worst, mut lag) = (0.0f64, 0.0f64);
        for r in &rows {
            let x = exact(m, k, b, r.time);
            worst = worst.max((r.hand.point[0] - x).abs());
            lag = lag.max((r.hand.intent[0] - x).abs());
            // A straight reach: no turn, no sideways drift.
            assert!(r.hand.point[1].abs() < 1e-9 && r.config[2].abs() < 1e-9);
            compared += 1;
        }
        eprintln!(
            "K {k} N/m, B {b} N s/m, mass {m:.3} kg: largest lag {lag:.4e} m, largest departure from the exact response {worst:.3e} m ({:.3} %)",
            100.0 * worst / lag
        );
        assert!(lag > 0.02, "the reach lags: {lag}");
        assert!(
            worst < 0.01 * lag,
            "K {k}: {worst:.3e} m off the exact response, {:.3} % of the lag",
            100.0 * worst / lag
        );
    }
    assert_eq!(compared, 3 * 5001);
}

fn summary(name: &str, set: &[(&str, &str)]) -> Summary {
    let (result, summary) = common::scenario(name, set).run_with_metrics(None);
    result.unwrap_or_else(|e| panic!("{name}: {e}"));
    summary
}

#[test]
fn a_guide_lowers_the_force_across_the_path_and_the_path_error_against_free_mode() {
    let free = summary("study_free", &[]);
    let guide = summary("study_guide", &[]);
    let walls = summary("study_walls", &[]);
    let (f, g, w) = (
        free.person.clone().unwrap(),
        guide.person.clone().unwrap(),
        walls.person.clone().unwrap(),
    );
    for (name, p, s) in [
        ("free", &f, &free),
        ("guide", &g, &guide),
        ("walls", &w, &walls),
    ] {
        eprintln!(
            "{name}: task {:?} s, work {:.3} J (positive {:.3}), |F| dt {:.2} N s, peak {:.2} N, across {:.3} N, path error rms {:.4} m, least clearance {:?} m, penetration {:.2e} m",
            p.task_time, p.work, p.positive_work, p.force_integral, p.peak_force,
            p.mean_cross_force, p.rms_path_error, s.min_clearance, s.max_penetration
        );
        assert!(p.task_time.is_some(), "{name}: B never reached");
        assert_eq!(p.targets, 2);
    }
    assert!(
        g.mean_cross_force < 0.5 * f.mean_cross_force,
        "across: guide {} N, free {} N",
        g.mean_cross_force,
        f.mean_cross_force
    );
    assert!(
        g.rms_path_error < f.rms_path_error,
        "path error: guide {} m, free {} m",
        g.rms_path_error,
        f.rms_path_error
    );
    // The guide held from the start; the walls engaged and kept out of the box.
    assert!(guide.fixture_time[2] > 5.9 && guide.fixture_time[0] == 0.0);
    assert!(walls.fixture_time[1] > 0.0 && walls.max_penetration < 1e-3);
    assert_eq!((free.contacts, guide.contacts, walls.contacts), (0, 0, 0));
    // The wall keeps the chassis further from the box than the person alone does,
    // at the cost of the force they spend against it.
    assert!(walls.min_clearance.unwrap() > 2.0 * free.min_clearance.unwrap());
    assert!(w.mean_cross_force > f.mean_cross_force);
}

/// Over 0 to 0.1 s of delay the distance from the intended path (rms and
/// largest) and the lag behind the intent grow at every step.
#[test]
fn a_longer_reaction_delay_increases_the_path_error() {
    let delays = [0.0, 0.01, 0.02, 0.03, 0.04, 0.06, 0.08, 0.1];
    let people: Vec<cobot::sim::Person> = delays
        .iter()
        .map(|d| {
            let s = summary("study_free", &[("operator.delay", &d.to_string())]);
            let p = s.person.unwrap();
            eprintln!(
                "delay {d} s: path error max {:.5} m, rms {:.5} m; lag rms {:.5} m; across {:.3} N",
                p.max_path_error, p.rms_path_error, p.rms_intent_error, p.mean_cross_force
            );
            p
        })
        .collect();
    assert_eq!(people.len(), 8);
    for i in 1..people.len() {
        let (a, b) = (&people[i - 1], &people[i]);
        assert!(
            b.rms_path_error > a.rms_path_error
                && b.max_path_error > a.max_path_error
                && b.rms_intent_error > a.rms_intent_error,
            "delay {} s: path error {} m rms, {} m max, lag {} m; at {} s: {} m, {} m, {} m",
            delays[i],
            b.rms_path_error,
            b.max_path_error,
            b.rms_intent_error,
            delays[i - 1],
            a.rms_path_error,
            a.max_path_error,
            a.rms_intent_error
        );
    }
    let (first, last) = (&people[0], &people[7]);
    assert!(last.rms_path_error > 5.0 * first.rms_path_error);
}

/// The passivity check's tolerance. The margin is the person's work less the
/// energy gained, both as the plant's step measures them: a passive cobot keeps
/// it at or above zero up to rounding (1e-9 J), a swinging load included.
const PASSIVITY_TOLERANCE: f64 = 1e-9;

/// The least margin of a run and the most work the person had put in by then.
fn margins<A: cobot::plant::Physical<N, C>, const N: usize, const C: usize>(
    s: &cobot::world::Scenario<A, N, C>,
    name: &str,
) -> (f64, f64, u64) {
    let rows = common::run(s)
        .unwrap_or_else(|(e, _)| panic!("{name}: {e}"))
        .rows;
    let (mut least, mut relative, mut most) = (f64::INFINITY, f64::INFINITY, 0.0f64);
    for r in &rows {
        assert!(r.passivity_margin.is_finite(), "{name} at {}", r.time);
        most = most.max(r.energy_in);
        least = least.min(r.passivity_margin);
        if most > 0.0 {
            relative = relative.min(r.passivity_margin / most);
        }
    }
    (least, relative, rows.len() as u64)
}

#[test]
fn no_bundled_physics_world_pushes_its_person() {
    let (mut compared, mut skipped, mut steps) = (0, 0, 0u64);
    let mut worst: (f64, &str) = (f64::INFINITY, "");
    for (name, _) in cobot::world::bundled::WORLDS {
        let s = common::scenario(name, &[]);
        if !cobot::each_scenario!(&s, s => s.is_physics()) {
            skipped += 1;
            continue;
        }
        let (least, relative, n) = cobot::each_scenario!(&s, s => margins(s, name));
        eprintln!("{name}: least margin {least:.3e} J ({relative:.2e} of the most work put in)");
        assert!(
            least >= -PASSIVITY_TOLERANCE,
            "{name}: the cobot gave back {:.3e} J more than the person put in",
            -least
        );
        if least < worst.0 {
            worst = (least, name);
        }
        steps += n;
        compared += 1;
    }
    eprintln!(
        "{compared} physics worlds ({steps} rows), {skipped} kinematic; least margin {:.3e} J ({})",
        worst.0, worst.1
    );
    assert!(compared >= 23 && skipped >= 3, "{compared} / {skipped}");
}

#[test]
fn the_margin_is_the_work_less_the_energy_gained_at_every_step() {
    // jib_load: the load swings, so the energy the person put in is partly in the
    // pendulum (its height as well as its motion).
    let s = common::jib("jib_load", &[]);
    let rows = common::run(&s).unwrap_or_else(|(e, _)| panic!("{e}")).rows;
    let mut m = Metrics::new(MetricsConfig::default());
    let mut least = f64::INFINITY;
    for r in &rows {
        use cobot::sim::Sink;
        m.step(r).unwrap();
        least = least.min(r.passivity_margin);
        assert_eq!(
            r.passivity_margin,
            r.energy_in - (r.plant.stored_energy - rows[0].plant.stored_energy)
        );
    }
    let last = rows.last().unwrap();
    assert!(last.energy_in > 0.1, "{}", last.energy_in);
    // What the person put in went into the cobot and the load: the load's share
    // (its motion and height) is several joules at the fastest.
    let load = rows
        .iter()
        .map(|r| r.plant.stored_energy - rows[0].plant.stored_energy - r.plant.kinetic_energy)
        .fold(0.0, f64::max);
    assert!(load > 1.0, "the load held at most {load} J");
    assert_eq!(m.summary(0.0).min_passivity_margin, least.min(0.0));
}

#[test]
fn the_csv_has_the_persons_columns_and_is_the_same_bytes_twice() {
    let (a, b) = (tmp("human_a.csv"), tmp("human_b.csv"));
    let mut printed = Vec::new();
    for out in [&a, &b] {
        let o = cobot_ok(&[
            "run",
            "study_walls",
            "--csv",
            out.to_str().unwrap(),
            "--json",
        ]);
        printed.push(String::from_utf8(o.stdout).unwrap());
    }
    let (ta, tb) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert_eq!(ta, tb, "the same world gives the same bytes");
    let csv = String::from_utf8(ta).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| {
        header
            .iter()
            .position(|h| *h == n)
            .unwrap_or_else(|| panic!("no {n}"))
    };
    let cols = [
        "hand_x",
        "hand_y",
        "intent_x",
        "intent_y",
        "path_error",
        "human_power",
        "human_work",
        "passivity_margin",
    ];
    let at: Vec<usize> = cols.iter().map(|c| col(c)).collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 7001);
    // The handle is the chassis reference point here; the intent ends on B.
    let (x, y) = (col("x"), col("y"));
    for r in &rows {
        assert_eq!((r[at[0]], r[at[1]]), (r[x], r[y]));
        assert!(r[at[7]] >= -PASSIVITY_TOLERANCE);
    }
    let last = rows.last().unwrap();
    assert_eq!((last[at[2]], last[at[3]]), (3.0, 0.0));
    // The summary's work is the last row's.
    let summary: serde_json::Value = serde_json::from_str(&printed[0]).unwrap();
    let work = summary["person"]["work"]
        .as_f64()
        .unwrap_or_else(|| panic!("{summary}"));
    // As written (JSON's parser rounds its last digit its own way).
    let written = csv.lines().last().unwrap().split(',').nth(at[6]).unwrap();
    assert!(
        printed[0].contains(&format!("\"person\":{{\"work\":{written},")),
        "{written}: {}",
        printed[0]
    );
    // The power is the force along the handle's motion: its integral is the work,
    // to the step's rounding of the force's hold.
    let dt = 1e-3;
    let integral: f64 = rows.iter().map(|r| r[at[5]] * dt).sum();
    assert!(
        (integral - work).abs() < 0.02 * summary["person"]["positive_work"].as_f64().unwrap(),
        "{integral} against {work}"
    );
}

#[test]
fn a_bad_person_is_refused_by_key() {
    let base = common::bundled("study_free");
    let mut refused = 0;
    for (set, key) in [
        ("operator.delay=-0.1", "operator.delay"),
        ("operator.delay=5", "operator.delay"),
        ("operator.stiffness=0", "operator.stiffness"),
        ("operator.targets.1.speed=0.5", "operator.targets.1.speed"),
        ("operator.targets.1.after=-3.5", "operator.targets.1.after"),
        ("operator.targets.0.to=[1.0]", "operator.targets.0.to"),
    ] {
        let path = tmp("bad_person.toml");
        std::fs::write(&path, base).unwrap();
        let o = cobot(&["run", path.to_str().unwrap(), "--set", set]);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{set}: {t}");
        assert!(t.contains(key), "{set}: {t}");
        assert!(!t.contains("panicked"), "{t}");
        refused += 1;
    }
    assert_eq!(refused, 6);
    // A person on the kinematic plant is refused, naming the operator.
    let o = cobot(&["run", "study_free", "--set", "sim.plant=\"kinematic\""]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("operator.kind"), "{}", text(&o));
}

#[test]
fn a_stiffening_arm_lags_less_and_the_jibs_cart_is_pulled_to_its_target() {
    // Tee and Burdet's stiffness, K0 + alpha |F|: under the same reach the arm
    // is stiffer where it pulls hardest, so the handle lags less.
    let lag = |growth: f64| {
        let text = reach_world(400.0, 20.0, 1.5).replace(
            "max_force = 1000.0",
            &format!("max_force = 1000.0\nstiffness_growth = {growth}"),
        );
        let (r, s) = AnyScenario::Scooter(scooter(&text)).run_with_metrics(None);
        r.unwrap();
        s.person.unwrap().max_intent_error
    };
    let (linear, stiffening) = (lag(0.0), lag(20.0));
    eprintln!("largest lag: linear arm {linear:.4} m, alpha = 20/m {stiffening:.4} m");
    assert!(stiffening < 0.8 * linear, "{stiffening} against {linear}");
    // The jib: a person pulls the cart across the boom's sweep to a target.
    let jib = r#"
cobot = "jib"
[path]
kind = "line"
point = [1.5, 0.0]
direction = [0.0, 1.0]
[fixtures.free]
mass = 10.0
[operator]
kind = "human"
[[operator.targets]]
to = [1.2, 0.6]
duration = 2.0
[sim]
plant = "physics"
duration = 4.0
[initial]
config = [1.5, 0.0]
direction = [0.0, 1.0]
"#;
    let s = World::from_text("<jib person>", jib, &[])
        .unwrap()
        .build()
        .unwrap();
    let (r, summary) = s.run_with_metrics(None);
    r.unwrap();
    let p = summary.person.unwrap();
    eprintln!(
        "jib: target reached at {:?} s, peak force {:.2} N, least margin {:.2e} J",
        p.task_time, p.peak_force, summary.min_passivity_margin
    );
    assert!(p.task_time.is_some_and(|t| t < 3.0), "{:?}", p.task_time);
    assert!(summary.min_passivity_margin >= -PASSIVITY_TOLERANCE);
}
