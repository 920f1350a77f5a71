//! Real obstacles on the physics plant: rapier contacts stop the chassis against a
//! fixed box with the contact force balancing the push; a virtual wall around the
//! box keeps it off; mistakes in `[[obstacles]]` are named.

use crate::common;

use cobot::control::Mode;
use cobot::sim::Event;
use cobot::world::{AnyScenario, World};

use common::PUSH_INTO_BOX;

fn scooter(
    text: &str,
    set: &[(&str, &str)],
) -> cobot::world::Scenario<cobot::cobot::Scooter, 3, 3> {
    let set: Vec<(String, String)> = set
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    match World::from_text("obstacle.toml", text, &set)
        .unwrap_or_else(|e| panic!("{e}"))
        .build()
    {
        Ok(AnyScenario::Scooter(s)) => s,
        Ok(_) => panic!("not a Scooter world"),
        Err(e) => panic!("{e}"),
    }
}

/// What a run pushed into an obstacle with `push` N shows once it has rested 1 s
/// against it: the first contact time, the mean contact force and its worst
/// departure from the push, the deepest penetration, the fastest speed at rest.
struct Resting {
    first: f64,
    rows: usize,
    mean: f64,
    worst: f64,
    deepest: f64,
    speed: f64,
}

/// When the cobot first touched an obstacle (its first `contact` event).
fn first_contact<const N: usize, const C: usize>(sink: &cobot::sim::MemorySink<N, C>) -> f64 {
    sink.events
        .iter()
        .find_map(|e| match e {
            Event::Contact { time, .. } => Some(*time),
            _ => None,
        })
        .expect("the cobot reaches the obstacle")
}

fn resting<const N: usize, const C: usize>(
    sink: &cobot::sim::MemorySink<N, C>,
    push: f64,
) -> Resting {
    let first = first_contact(sink);
    let resting: Vec<_> = sink.rows.iter().filter(|r| r.time >= first + 1.0).collect();
    let n = resting.len().max(1) as f64;
    Resting {
        first,
        rows: resting.len(),
        mean: resting.iter().map(|r| r.plant.contact_force).sum::<f64>() / n,
        worst: resting
            .iter()
            .map(|r| (r.plant.contact_force - push).abs())
            .fold(0.0, f64::max),
        // How far the cobot is inside the obstacle (parry's contact depth).
        deepest: sink
            .rows
            .iter()
            .map(|r| r.plant.contact_depth)
            .fold(0.0, f64::max),
        speed: resting.iter().map(|r| r.speed.abs()).fold(0.0, f64::max),
    }
}

#[test]
fn pushed_into_a_fixed_box_the_chassis_stops_and_the_contact_balances_the_push() {
    let s = scooter(PUSH_INTO_BOX, &[]);
    let sink = common::run(&s).unwrap_or_else(|(e, _)| panic!("{e}"));
    // Through the impact and at rest against the box, the steering does not chatter.
    common::chatter::assert_none("the push into a fixed box", &sink.rows);
    let r = resting(&sink, 10.0);
    let (first, rows, mean, worst) = (r.first, r.rows, r.mean, r.worst);
    let (deepest, speed) = (r.deepest, r.speed);
    // The chassis's top corners are 0.2165 m above its reference point.
    assert!((1.0..1.5).contains(&first), "first contact at {first} s");
    assert!(rows > 2000, "{rows} resting rows");
    let resting: Vec<_> = sink.rows.iter().filter(|r| r.time >= first + 1.0).collect();
    // The impact at a corner of the chassis twists it past the wheels' grip.
    let turned = resting.last().unwrap().config.z;
    let skids = sink
        .events
        .iter()
        .filter(|e| matches!(e, Event::Skid { .. }))
        .count();
    eprintln!(
        "at rest against the box: contact force {mean:.4} N (push 10 N; worst {worst:.2e} N off), deepest {deepest:.2e} m, fastest {speed:.2e} m/s, first contact at {first:.3} s, turned {turned:.4} rad by the impact ({skids} skid events)"
    );
    // Touching: the contact's rows hold the chassis at the surface (to 3e-11 m
    // measured), where a single deepest point let it sink to zero clearance.
    for r in &resting {
        assert!(
            r.plant.contacts == 1.0 && r.plant.clearance < 1e-9,
            "t = {}: {} touching, clearance {}",
            r.time,
            r.plant.contacts,
            r.plant.clearance
        );
    }
    assert!(
        (mean - 10.0).abs() <= 0.2,
        "contact force {mean} N against a 10 N push"
    );
    assert!(
        worst <= 0.2,
        "the contact force strayed {worst} N from the push"
    );
    // Rapier lets contacts sink by its allowed linear error (1 mm here) before it
    // pushes them apart.
    let allowed = rapier3d_f64::prelude::IntegrationParameters::default().allowed_linear_error();
    assert!(deepest <= allowed, "{deepest} m deep (allowed {allowed})");
    assert!(speed < 1e-3, "still moving at {speed} m/s");
    let summary = summary(&s);
    assert_eq!(summary.contacts, 1);
    assert_eq!(summary.min_clearance, Some(0.0));
    // The impact itself (0.5 m/s stopped in one step) is the largest force.
    assert!(
        summary.max_contact_force > 10.0,
        "impact {} N",
        summary.max_contact_force
    );
    // The energy ledger holds through the impact: the box and the skids took what
    // the push put in beyond the kinetic energy (the push works on while at rest).
    let residual = summary.energy_residual.unwrap();
    eprintln!(
        "push into the box: work {:.4} J, dissipated {:.4} J, residual {residual:.2e}",
        summary.energy_work, summary.energy_dissipated
    );
    assert!(summary.energy_dissipated > 0.5 * summary.energy_work);
    // Measured 1.2e-14: Scooter's mass matrix is constant, so the kinetic energy
    // changes by the impulses' work on the mean velocity to rounding.
    assert!(residual.abs() < 1e-12, "energy residual {residual:.3e}");
}

fn summary(s: &cobot::world::Scenario<cobot::cobot::Scooter, 3, 3>) -> cobot::sim::Summary {
    let mut m = cobot::sim::Metrics::new(s.metrics);
    s.run(&s.settings, &mut m, None)
        .unwrap_or_else(|e| panic!("{e}"));
    m.summary(0.0)
}

/// `scooter_obstacle`: the same kind of box with a wall 2 cm around it, pushed at
/// 30 degrees to its face: the wall takes the chassis outline along the box, which
/// it never touches. While on the wall the rows report its reference, the
/// closest point of the boundary the wall keeps the reference point outside
/// (the box swept by the chassis's hull, 2 cm out): so the error from it is the
/// chassis's clearance to the box, measured by the contact queries, less the
/// wall's 2 cm. Measured: equal to 1.6e-16 m on all 2650 rows on the wall.
#[test]
fn a_wall_around_the_box_keeps_the_chassis_off_it() {
    let s = common::scooter("scooter_obstacle", &[]);
    let sink = common::run(&s).unwrap_or_else(|(e, _)| panic!("{e}"));
    let closest = sink
        .rows
        .iter()
        .map(|r| r.plant.clearance)
        .fold(f64::INFINITY, f64::min);
    let on_wall = sink
        .rows
        .iter()
        .filter(|r| matches!(r.mode, Mode::Wall(_)))
        .count();
    let slid = sink.rows.last().unwrap().config.x;
    eprintln!("scooter_obstacle: closest to the box {closest:.4} m, {on_wall} steps on the wall, slid to x = {slid:.2} m");
    assert!(closest >= 0.015, "came within {closest} m of the box");
    for r in sink.rows.iter().filter(|r| matches!(r.mode, Mode::Wall(_))) {
        let gap = r.plant.clearance - 0.02;
        assert!(
            r.sp > 0.0 && (r.error.norm() - gap).abs() < 1e-9,
            "at {} s: s_p {}, |dR| {} m from the wall's reference, {gap} m from the wall",
            r.time,
            r.sp,
            r.error.norm()
        );
    }
    assert!(
        on_wall > 1000 && slid > 3.0,
        "{on_wall} steps on the wall, x = {slid}"
    );
    assert!(sink
        .rows
        .iter()
        .all(|r| r.plant.contacts == 0.0 && r.plant.skid.amax() == 0.0));
    let summary = summary(&s);
    assert_eq!((summary.contacts, summary.skids), (0, 0));
    assert_eq!(summary.min_clearance, Some(closest));
}

#[test]
fn obstacle_mistakes_are_named() {
    let bad = |edit: &dyn Fn(&str) -> String, key: &str, words: &str| {
        let text = edit(PUSH_INTO_BOX);
        let err = match World::from_text("o.toml", &text, &[]) {
            Ok(w) => match w.build() {
                Ok(_) => panic!("{key}: accepted"),
                Err(e) => e.to_string(),
            },
            Err(e) => e.to_string(),
        };
        assert!(err.contains(key) && err.contains(words), "{key}: {err}");
    };
    let mut refused = 0;
    for (edit, key, words) in [
        (
            Box::new(|t: &str| {
                t.replace("half_extents = [1.0, 0.25]", "half_extents = [1.0, -0.25]")
            }) as Box<dyn Fn(&str) -> String>,
            "obstacles.0.half_extents.1",
            "positive",
        ),
        (
            Box::new(|t: &str| t.replace("half_extents = [1.0, 0.25]", "")),
            "obstacles.0.half_extents",
            "needs",
        ),
        (
            Box::new(|t: &str| {
                t.replace(
                    "shape = \"box\"",
                    "shape = \"polygon\"\nvertices = [[0, 0], [1, 0], [0.2, 0.2], [0, 1]]",
                )
            }),
            "obstacles.0.vertices",
            "not convex",
        ),
        (
            Box::new(|t: &str| t.replace("center = [0.0, 0.75]", "center = [0.0, 0.3]")),
            "obstacles.0:",
            "the cobot starts inside obstacle 0",
        ),
        (
            Box::new(|t: &str| t.replace("plant = \"physics\"", "plant = \"kinematic\"")),
            "obstacles",
            "physics plant",
        ),
        (
            Box::new(|t: &str| format!("{t}\n[[fixtures.walls]]\naround = 3\nmargin = 0.02\n")),
            "fixtures.walls.0.around",
            "no obstacle 3",
        ),
        (
            Box::new(|t: &str| format!("{t}\n[[fixtures.walls]]\naround = 0\n")),
            "fixtures.walls.0.margin",
            "positive",
        ),
        (
            // Two moving boxes, the second's corner inside the first.
            Box::new(|t: &str| {
                t.replace("center = [0.0, 0.75]", "center = [0.0, 0.75]\nmass = 5.0")
                    + "[[obstacles]]\nshape = \"box\"\nhalf_extents = [0.2, 0.2]\ncenter = [1.1, 1.1]\nmass = 5.0\n"
            }),
            "obstacles.1.center",
            "starts overlapping obstacle 0",
        ),
        (
            // More moving obstacles than the solve takes: named at the first
            // past the limit (of six, the fifth: obstacles.5), not at the cobot.
            Box::new(|t: &str| {
                t.to_string()
                    + &(0..6)
                        .map(|k| format!("[[obstacles]]\nshape = \"ball\"\nradius = 0.1\ncenter = [{}, 3.0]\nmass = 1.0\n", -3.0 - k as f64))
                        .collect::<String>()
            }),
            "obstacles.5:",
            "at most 4 obstacles may move",
        ),
    ] {
        bad(&*edit, key, words);
        refused += 1;
    }
    assert_eq!(refused, 9);
}

/// The jib in free mode, its cart at (1.5, 0) pushed outward along the boom with
/// 10 N into a fixed box whose face is at x = 1.8 (the cart's front is at 1.6):
/// the cart stops at the face, and the contact holds the push (a contact off the
/// cart's centre line also turns the boom, which the CVT, holding the motion
/// radial, takes).
#[test]
fn the_jib_cart_pushed_into_a_box_stops_against_it() {
    // The world of the ball push below, with a fixed box in the ball's place.
    let ball = "shape = \"ball\"\nradius = 0.1\ncenter = [1.9, 0.0]\nmass = 5.0";
    assert!(JIB_PUSHES_BALL.contains(ball));
    let text = JIB_PUSHES_BALL.replace(
        ball,
        "shape = \"box\"\nhalf_extents = [0.2, 0.3]\ncenter = [2.0, 0.0]",
    );
    let s = jib(&text, &[]);
    let sink = common::run(&s).unwrap_or_else(|(e, _)| panic!("{e}"));
    let r = resting(&sink, 10.0);
    let (first, rows, mean, worst) = (r.first, r.rows, r.mean, r.worst);
    let (deepest, speed) = (r.deepest, r.speed);
    assert!(rows > 1000, "{rows} resting rows");
    let last = sink.rows.last().unwrap();
    eprintln!(
        "jib into the box: first contact at {first:.3} s, contact force {mean:.4} N (worst {worst:.2e} N off), deepest {deepest:.2e} m, at rest to {speed:.2e} m/s, cart at {:.6?}",
        last.config.as_slice()
    );
    // 0.2 m from rest under 10 N on 10 kg: 0.63 s.
    assert!((0.55..0.75).contains(&first), "first contact at {first} s");
    assert!((mean - 10.0).abs() <= 0.2, "contact force {mean} N");
    assert!(worst <= 0.2, "the contact force strayed {worst} N");
    let allowed = rapier3d_f64::prelude::IntegrationParameters::default().allowed_linear_error();
    assert!(deepest <= allowed, "{deepest} m deep");
    assert!(speed < 1e-3, "still moving at {speed} m/s");
    assert!((last.config[0] - 1.7).abs() <= allowed && last.config[1].abs() < 1e-6);
}

/// The same push with friction between the box and the chassis (mu 0.5): at rest
/// the contact still holds the push, the corner's impact now also drags along the
/// face, and the energy ledger still closes with friction's share counted.
#[test]
fn friction_against_the_box_holds_at_rest_and_its_work_is_counted() {
    let mut turns = Vec::new();
    for mu in ["0.0", "0.5"] {
        let s = scooter(PUSH_INTO_BOX, &[("obstacles.0.mu", mu)]);
        let sink = common::run(&s).unwrap_or_else(|(e, _)| panic!("{e}"));
        let r = resting(&sink, 10.0);
        let turned = sink.rows.last().unwrap().config.z;
        let summary = summary(&s);
        let residual = summary.energy_residual.unwrap();
        eprintln!(
            "mu {mu}: contact force {:.4} N at rest (worst {:.2e} off), turned {turned:.4} rad, {} skids, energy residual {residual:.2e}",
            r.mean, r.worst, summary.skids
        );
        assert!(r.worst <= 0.2, "the contact force strayed {} N", r.worst);
        // Measured: 1.2e-14 and 3.4e-14.
        assert!(r.speed < 1e-3 && residual.abs() < 1e-12, "{residual:.3e}");
        turns.push(turned.abs());
    }
    // Friction at the struck corner resists the twist the impact gives the chassis.
    assert_eq!(turns.len(), 2);
    assert!(turns[1] < 0.5 * turns[0], "turned {turns:?}");
}

use common::JIB_PUSHES_BALL;

fn jib(text: &str, set: &[(&str, &str)]) -> cobot::world::Scenario<cobot::cobot::Jib, 2, 1> {
    let set: Vec<(String, String)> = set
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    match World::from_text("jib_ball.toml", text, &set)
        .and_then(|w| w.build())
        .unwrap_or_else(|e| panic!("{e}"))
    {
        AnyScenario::Jib(s) => s,
        _ => panic!("not a jib world"),
    }
}

#[test]
fn a_ball_with_a_mass_is_pushed_along_at_the_pair_s_acceleration() {
    let mut compared = 0;
    for floor_mu in [0.0, 0.05] {
        let fm = format!("{floor_mu}");
        let s = jib(JIB_PUSHES_BALL, &[("obstacles.0.floor_mu", &fm)]);
        let sink = common::run(&s).unwrap_or_else(|(e, _)| panic!("{e}"));
        let r = resting(&sink, 0.0);
        let a = (10.0 - floor_mu * 5.0 * 9.81) / 15.0;
        let want = 5.0 * a + floor_mu * 5.0 * 9.81;
        let pushing: Vec<_> = sink
            .rows
            .iter()
            .filter(|row| row.time >= r.first + 0.5)
            .collect();
        let force = pushing
            .iter()
            .map(|row| row.plant.contact_force)
            .sum::<f64>()
            / pushing.len() as f64;
        let worst = pushing
            .iter()
            .map(|row| (row.plant.contact_force - want).abs())
            .fold(0.0, f64::max);
        let (first, last) = (pushing[0], pushing[pushing.len() - 1]);
        let accel = (last.speed - first.speed) / (last.time - first.time);
        let moved = last.plant.moved[0].expect("the ball moves").1;
        let gap = moved[0] + 1.8 - (last.config[0] + 0.1);
        let mut m = cobot::sim::Metrics::new(s.metrics);
        s.run(&s.settings, &mut m, None).unwrap();
        let residual = m.summary(0.0).energy_residual.unwrap();
        eprintln!(
            "ball pushed, floor mu {floor_mu}: first contact {:.3} s; contact force {force:.4} N (exact {want:.4}, worst {worst:.2e} off); acceleration {accel:.4} m/s^2 (exact {a:.4}); ball moved {:.4} m, {gap:.2e} m from the cart; energy residual {:.2e}",
            r.first, moved[0], residual
        );
        assert!((force - want).abs() < 0.02 * want, "contact force {force}");
        assert!(worst < 0.05 * want, "contact force strayed {worst} N");
        assert!((accel - a).abs() < 0.02 * a, "acceleration {accel}");
        assert!(
            gap.abs() < 2e-3 && moved[1].abs() < 1e-9,
            "gap {gap}, {moved:?}"
        );
        // Measured: 7.4e-14 and 5.6e-14.
        assert!(residual.abs() < 1e-12, "{residual:.3e}");
        compared += 1;
    }
    assert_eq!(compared, 2);
}

/// The same ball (floor friction 0.05, below the push) pushed into a fixed wall
/// whose face is 0.3 m beyond it: both stop, and the cart's contact holds the
/// 10 N push. With the default floor friction (0.3: 14.7 N of grip) the ball
/// stops short of the wall once the impact's speed is spent.
#[test]
fn a_ball_pushed_into_a_wall_stops_against_it() {
    let text = format!(
        "{JIB_PUSHES_BALL}\n[[obstacles]]\nshape = \"box\"\nhalf_extents = [0.1, 1.0]\ncenter = [2.4, 0.0]\n"
    );
    let s = jib(&text, &[("obstacles.0.floor_mu", "0.05")]);
    let sink = common::run(&s).unwrap_or_else(|(e, _)| panic!("{e}"));
    let last = sink.rows.last().unwrap();
    let moved = last.plant.moved[0].expect("the ball moves").1;
    let r = resting(&sink, 10.0);
    let resting: Vec<_> = sink.rows.iter().filter(|row| row.time >= 2.5).collect();
    let force = resting
        .iter()
        .map(|row| row.plant.contact_force)
        .sum::<f64>()
        / resting.len() as f64;
    let speed = resting
        .iter()
        .map(|row| row.speed.abs())
        .fold(0.0, f64::max);
    eprintln!(
        "ball into the wall: moved {:.4} m, contact force on the cart {force:.4} N, fastest {speed:.2e} m/s at rest, deepest {:.2e} m",
        moved[0], r.deepest
    );
    // The ball's far side at x = 2.0 meets the wall's face at x = 2.3.
    assert!(
        (moved[0] - 0.3).abs() < 5e-3,
        "the ball moved {} m",
        moved[0]
    );
    assert!(
        (force - 10.0).abs() < 0.2 && speed < 1e-3,
        "{force} N, {speed} m/s"
    );
    let stuck = jib(&text, &[]);
    let sink = common::run(&stuck).unwrap_or_else(|(e, _)| panic!("{e}"));
    let short = sink.rows.last().unwrap().plant.moved[0].unwrap().1[0];
    eprintln!("with the default floor friction the ball stops after {short:.4} m");
    assert!(short < 0.29, "the ball moved {short} m");
}

/// The ball of [`JIB_PUSHES_BALL`] pushing a second ball of 5 kg 5 cm beyond it,
/// no floor friction: once both have been struck the three move as one, at
/// `F / (m_c + 2 m)`, the cart's contact carrying `F 2 m / (m_c + 2 m)`.
#[test]
fn a_pushed_ball_pushes_another() {
    let text = format!(
        "{JIB_PUSHES_BALL}\n[[obstacles]]\nshape = \"ball\"\nradius = 0.1\ncenter = [2.15, 0.0]\nmass = 5.0\nfloor_mu = 0.0\n"
    );
    let s = jib(&text, &[("obstacles.0.floor_mu", "0.0")]);
    let sink = common::run(&s).unwrap_or_else(|(e, _)| panic!("{e}"));
    let late: Vec<_> = sink.rows.iter().filter(|row| row.time >= 2.0).collect();
    let force = late.iter().map(|row| row.plant.contact_force).sum::<f64>() / late.len() as f64;
    let (first, last) = (late[0], late[late.len() - 1]);
    let accel = (last.speed - first.speed) / (last.time - first.time);
    let moved = |k: usize| last.plant.moved[k].expect("moves").1[0];
    // The balls' gap closed: centres 0.2 m apart, less the allowed penetration.
    let spacing = 2.15 + moved(1) - (1.9 + moved(0));
    eprintln!(
        "two balls: cart's contact force {force:.4} N (exact 5), acceleration {accel:.4} m/s^2 (exact 0.5), the balls' centres {spacing:.5} m apart"
    );
    assert!((force - 5.0).abs() < 0.05 && (accel - 0.5).abs() < 0.005);
    let allowed = rapier3d_f64::prelude::IntegrationParameters::default().allowed_linear_error();
    assert!(
        spacing > 0.2 - allowed && spacing < 0.2 + 1e-3,
        "spacing {spacing}"
    );
}

/// The jib's cart pushed inward along the boom in free mode meets its end stop at
/// the pivot (`r = 0.1 m`, where it meets the pivot's post) and rests there: the
/// run goes on, never nearer the singular pivot itself.
#[test]
fn the_cart_pushed_into_the_pivot_rests_at_its_end_stop() {
    let ball = "[[obstacles]]\nshape = \"ball\"\nradius = 0.1\ncenter = [1.9, 0.0]\nmass = 5.0\n";
    assert!(JIB_PUSHES_BALL.contains(ball));
    let text = JIB_PUSHES_BALL.replace(ball, "").replace(
        "[[0.0, 10.0, 0.0], [3.0, 10.0, 0.0]]",
        "[[0.0, -10.0, 0.0], [3.0, -10.0, 0.0]]",
    );
    let s = jib(&text, &[("initial.direction", "[-1.0, 0.0]")]);
    let sink = common::run(&s).unwrap_or_else(|(e, _)| panic!("{e}"));
    let nearest = sink
        .rows
        .iter()
        .map(|r| r.config.norm())
        .fold(f64::INFINITY, f64::min);
    let last = sink.rows.last().unwrap();
    let speed = sink
        .rows
        .iter()
        .filter(|r| r.time >= 2.5)
        .map(|r| r.speed.abs())
        .fold(0.0, f64::max);
    eprintln!(
        "cart into the pivot: nearest r = {nearest:.6} m, at t = {:.1} s r = {:.6} m, fastest {speed:.2e} m/s at rest",
        last.time,
        last.config.norm()
    );
    assert!(
        (last.time - 3.0).abs() < 2e-3,
        "the run ended at {} s",
        last.time
    );
    assert!(nearest > 0.1 - 1e-3 && (last.config.norm() - 0.1).abs() < 1e-3);
    assert!(speed < 1e-3, "still moving at {speed} m/s");
}

/// A box pushed centred and face on by Scooter's front face moves straight: the
/// contact is the pair's manifold (both ends of the face, in one solve), not one
/// deepest point, so the impulses are equal and neither body turns. Over 1 m
/// of the box's travel its heading changes by less than 1e-6 rad.
#[test]
fn a_box_pushed_centred_and_face_on_moves_straight() {
    let s = scooter(
        PUSH_INTO_BOX,
        &[
            ("obstacles.0.mass", "5.0"),
            ("obstacles.0.floor_mu", "0.05"),
            ("sim.duration", "4.0"),
            // The chassis's front edge flat against the box's face, centred.
            ("initial.config", "[0.0, 0.0, 0.5235987755982988]"),
        ],
    );
    let sink = common::run(&s).unwrap_or_else(|(e, _)| panic!("{e}"));
    let last = sink.rows.last().unwrap();
    let (_, pose) = last.plant.moved[0].expect("the box moves");
    let travel = pose[1] - 0.75;
    let turned = (last.config[2] - std::f64::consts::FRAC_PI_6).abs();
    eprintln!("box at {pose:?} (travel {travel:.4} m), chassis turned {turned:.3e} rad");
    // Measured: 1.2e-24 rad, 8.5e-9 m aside, the chassis 1.2e-8 rad, over 1.77 m.
    assert!(travel > 1.0, "the box travelled {travel} m");
    assert!(pose[2].abs() < 1e-6, "the box turned {} rad", pose[2]);
    assert!(pose[0].abs() < 1e-6, "the box went {} m aside", pose[0]);
    assert!(turned < 1e-6, "the chassis turned {turned} rad");
}

/// A box pushed off its centre line turns the way and by the amount the reduced
/// model of a point push gives: the chassis's corner at `x = -0.125` strikes a
/// free box (no floor friction, a frictionless contact) centred at `x = 0`, so
/// the push `F` along the face's normal `+y` at lever `d = -0.125` m gives the
/// box's centre `dv = F dt / m` and its turn `domega = d F dt / I`: in its first
/// motion `omega / v = m d / I = 3 d / (a^2 + b^2)` for half extents `(a, b)`
/// (`I = m (a^2 + b^2) / 3`), clockwise. Measured over the first 10 ms of the
/// push: -2.205882 against -2.205882, 1.8e-13 relative (later the contact point
/// slides along the face as the box turns: 0.6 % off over 5 to 30 ms).
#[test]
fn a_box_pushed_off_centre_turns_as_a_point_push_gives() {
    let (a, b) = (0.4, 0.1);
    let s = scooter(
        PUSH_INTO_BOX,
        &[
            ("obstacles.0.half_extents", &format!("[{a}, {b}]")),
            ("obstacles.0.center", "[0.0, 0.5]"),
            ("obstacles.0.mass", "5.0"),
            ("obstacles.0.floor_mu", "0.0"),
            ("sim.duration", "2.0"),
        ],
    );
    let sink = common::run(&s).unwrap_or_else(|(e, _)| panic!("{e}"));
    let first = first_contact(&sink);
    // The box's centre and heading at `t` (`moved` is the rigid motion from its
    // start: a turn about the world origin, then a translation).
    let centre = |t: f64| {
        let r = sink.rows.iter().find(|r| r.time >= t).unwrap();
        let [x, y, turn] = r.plant.moved[0].map_or([0.0; 3], |(_, p)| p);
        let (sn, c) = turn.sin_cos();
        [x - 0.5 * sn, y + 0.5 * c, turn]
    };
    let (p0, p1) = (centre(first + 0.002), centre(first + 0.012));
    let dt = 0.01;
    let (v, omega) = ((p1[1] - p0[1]) / dt, (p1[2] - p0[2]) / dt);
    let want = 3.0 * -0.125 / (a * a + b * b);
    let ratio = omega / v;
    eprintln!("box pushed off centre: v {v:.4} m/s, omega {omega:.4} rad/s, omega / v {ratio:.6} (reduced model {want:.6}, {:.1e} relative)", (ratio - want) / want);
    assert!(v > 1e-3, "the box moves at {v} m/s");
    assert!(
        ((ratio - want) / want).abs() < 1e-9,
        "omega / v {ratio} against {want}"
    );
    // Sideways the centre hardly moves: the push is along the face's normal.
    assert!(((p1[0] - p0[0]) / dt).abs() < 0.05 * v);
}
