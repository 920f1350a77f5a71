//! Virtual fixtures on the physics plant: walls hold within the grip, slide and
//! release; free mode is a free body of the apparent mass; guides hold or let go;
//! every switch is logged and never jumps the commanded steering rate.

mod common;

use cobot::sim::{Event, MemorySink, StepRow};
use cobot::world::{AnyScenario, Scenario};

fn run<A: cobot::plant::Physical<N, C>, const N: usize, const C: usize>(
    s: &Scenario<A, N, C>,
) -> MemorySink<N, C> {
    let mut sink = MemorySink::default();
    s.run(&s.settings, &mut sink, None)
        .unwrap_or_else(|e| panic!("{e}"));
    sink
}

fn switches<const N: usize, const C: usize>(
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
            } => Some((*time, from.clone(), to.clone(), why.clone())),
            _ => None,
        })
        .collect()
}

/// The commanded rates never change by more than the servo's acceleration allows
/// in one step, nor exceed its rate limit, through every switch.
fn assert_rates_continuous<A: cobot::plant::Physical<N, C>, const N: usize, const C: usize>(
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

/// A push into the wall y = 0.25 (Scooter) or y = 0.3 (jib) at 30 degrees.
fn wall_push<A: cobot::plant::Physical<N, C>, const N: usize, const C: usize>(
    name: &str,
    s: &Scenario<A, N, C>,
    wall_y: f64,
) {
    let sink = run(s);
    let rows = &sink.rows;
    let sw = switches(&sink);
    assert_eq!(
        sw.iter()
            .map(|w| (w.1.as_str(), w.2.as_str()))
            .collect::<Vec<_>>(),
        [("free", "wall 0"), ("wall 0", "free")],
        "{name}: {sw:?}"
    );
    assert!(
        !sink
            .events
            .iter()
            .any(|e| matches!(e, Event::Skid { .. } | Event::Hold { .. })),
        "{name}: {:?}",
        sink.events
    );
    let deepest = rows.iter().map(|r| r.penetration).fold(0.0, f64::max);
    let beyond = rows
        .iter()
        .map(|r| r.config[1] - wall_y)
        .fold(f64::MIN, f64::max);
    assert!(
        deepest < 5e-3 && beyond < 5e-3,
        "{name}: {deepest} m into the wall ({beyond} past its line)"
    );
    // It slides: on the wall it moves along it, within a millimetre of it once settled.
    let (t_on, t_off) = (sw[0].0, sw[1].0);
    let on: Vec<&StepRow<N, C>> = rows
        .iter()
        .filter(|r| r.time > t_on + 0.5 && r.time < t_off)
        .collect();
    let slid = on.last().unwrap().config[0] - on[0].config[0];
    let off_wall = on
        .iter()
        .map(|r| (r.config[1] - wall_y).abs())
        .fold(0.0, f64::max);
    assert!(
        slid > 0.3 && off_wall < 1e-3,
        "{name}: slid {slid} m, {off_wall} m from the wall while on it"
    );
    // The force turns back into the allowed side (fy < 0) at t_in; within 0.1 s the
    // wall has let go and the cobot moves away from it.
    let t_in = rows
        .iter()
        .find(|r| r.time > t_on && r.plant.wrench[1] < 0.0)
        .unwrap()
        .time;
    assert!(
        t_off >= t_in && t_off - t_in <= 0.1,
        "{name}: released {:.3} s after the force turned",
        t_off - t_in
    );
    let at = |t: f64| rows.iter().find(|r| r.time >= t - 1e-9).unwrap();
    let (gap0, gap1) = (
        wall_y - at(t_off).config[1],
        wall_y - at(t_in + 0.1).config[1],
    );
    assert!(
        gap1 > gap0 + 5e-4,
        "{name}: 0.1 s after the force turned it is {:.2} mm from the wall (was {:.2} mm)",
        gap1 * 1e3,
        gap0 * 1e3
    );
    let worst = assert_rates_continuous(name, s, rows);
    eprintln!("{name}: deepest {deepest:.2e} m, slid {slid:.3} m at {off_wall:.1e} m from the wall, released {:.3} s after the force turned, {:.2} mm away 0.1 s after; rate change <= {worst:.2} rad/s per step", t_off - t_in, gap1 * 1e3);
}

#[test]
fn a_push_into_a_wall_at_30_degrees_stays_out_slides_and_releases() {
    match common::scenario("scooter_wall", &[]) {
        AnyScenario::Scooter(s) => wall_push("scooter_wall", &s, 0.25),
        _ => unreachable!(),
    }
    match common::scenario("jib_wall", &[]) {
        AnyScenario::Jib(s) => wall_push("jib_wall", &s, 0.3),
        _ => unreachable!(),
    }
}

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
    assert!(switches(&sink).is_empty() && sink.rows.iter().all(|r| r.mode == 2.0));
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

fn guide_run(
    shove: &str,
) -> (
    Scenario<cobot::cobot::Scooter, 3, 3>,
    MemorySink<3, 3>,
    cobot::sim::Summary,
) {
    let s = common::scooter("scooter_guide", &[("operator.keys.1.2", shove)]);
    let sink = run(&s);
    let (_, summary) = AnyScenario::Scooter(s.clone()).run_with_metrics(None);
    (s, sink, summary)
}

#[test]
fn a_two_sided_guide_holds_through_a_shove_below_the_grip_and_skids_above_it() {
    let (s, sink, summary) = guide_run("60.0");
    let sw = switches(&sink);
    assert_eq!(sw.len(), 1, "{sw:?}");
    assert_eq!((sw[0].1.as_str(), sw[0].2.as_str()), ("free", "guide 0"));
    let during = sink
        .rows
        .iter()
        .filter(|r| r.time >= 1.0)
        .map(|r| r.planar_distance)
        .fold(0.0, f64::max);
    assert!(
        during < 5e-3,
        "off the guide by {during} m through the 60 N shove"
    );
    assert_eq!(summary.skids, 0);
    assert_rates_continuous("scooter_guide", &s, &sink.rows);
    let (_, big, big_summary) = guide_run("150.0");
    assert!(big_summary.skids > 0, "150 N across a 98 N grip must skid");
    assert!(big.events.iter().any(|e| matches!(e, Event::Skid { .. })));
    // Two-sided: it is still on the guide after the skid.
    assert!(big.rows.iter().all(|r| r.time < 0.001 || r.mode == 4.0));
    let pushed = big
        .rows
        .iter()
        .map(|r| r.planar_distance)
        .fold(0.0, f64::max);
    eprintln!("scooter_guide: 60 N shove, largest distance after capture {during:.2e} m, no skid; 150 N: {} skid(s), pushed {pushed:.3} m off, still guided", big_summary.skids);
}

#[test]
fn a_one_sided_guide_captures_and_lets_go_above_its_threshold() {
    let s = common::jib("jib_guide", &[]);
    let sink = run(&s);
    let sw = switches(&sink);
    assert_eq!(
        sw.iter()
            .map(|w| (w.1.as_str(), w.2.as_str()))
            .collect::<Vec<_>>(),
        [("free", "guide 0"), ("guide 0", "free")],
        "{sw:?}"
    );
    // The shove starts at 1.5 s; the force filter (10 ms) passes the 20 N threshold
    // of a 31.6 N step after about one time constant.
    let tau = s.fixtures.as_ref().unwrap().force_filter;
    assert!(
        sw[1].0 >= 1.5 && sw[1].0 - 1.5 <= 2.0 * tau + 1e-3,
        "broke away at {} (filter {tau} s)",
        sw[1].0
    );
    let before = sink
        .rows
        .iter()
        .filter(|r| r.time < 1.5)
        .map(|r| r.distance)
        .fold(0.0, f64::max);
    let after = sink.rows.last().unwrap().distance;
    assert!(
        before < 1e-3 && after > 0.05,
        "on the guide within {before} m, {after} m off at the end"
    );
    assert_rates_continuous("jib_guide", &s, &sink.rows);
}

#[test]
fn several_fixtures_switch_by_the_rule_and_every_switch_is_counted() {
    let s = common::scooter("scooter_room", &[]);
    let sink = run(&s);
    let sw = switches(&sink);
    assert!(sw.len() >= 2 && sw[0].2 == "wall 0", "{sw:?}");
    let (_, summary) = AnyScenario::Scooter(s.clone()).run_with_metrics(None);
    assert_eq!(summary.switches, sw.len());
    // The rows' mode follows the events.
    for w in &sw {
        let after = sink.rows.iter().find(|r| r.time >= w.0 - 1e-12).unwrap();
        let code = if w.2 == "free" { 2.0 } else { 3.0 };
        assert_eq!(after.mode, code, "at {}", w.0);
    }
    assert!(
        summary.max_penetration < 5e-3,
        "{}",
        summary.max_penetration
    );
    assert_rates_continuous("scooter_room", &s, &sink.rows);
}

#[test]
fn fixture_mistakes_are_named() {
    let cases: &[(&str, &str, &str)] = &[
        (
            "scooter_wall",
            "fixtures.walls.0.corner_radius=5.0",
            "fixtures.walls.0.corner_radius",
        ),
        (
            "scooter_wall",
            "fixtures.walls.0.corner_radius=0.0",
            "fixtures.walls.0.corner_radius",
        ),
        (
            "scooter_wall",
            "fixtures.walls.0.shape=\"circle\"",
            "fixtures.walls.0.radius",
        ),
        (
            "scooter_wall",
            "fixtures.free.mass=-1",
            "fixtures.free.mass",
        ),
        (
            "scooter_wall",
            "fixtures.free.max_turn_rate=50",
            "fixtures.free.max_turn_rate",
        ),
        ("scooter_wall", "sim.plant=\"kinematic\"", "fixtures"),
        (
            "scooter_guide",
            "fixtures.guides.0.capture_angle=95",
            "fixtures.guides.0.capture_angle",
        ),
        (
            "scooter_guide",
            "fixtures.guides.0.path.direction=[0.0, 0.0, 0.0]",
            "fixtures.guides.0.path.direction",
        ),
        (
            "jib_wall",
            "fixtures.walls.0.point=[0.1, 0.0]",
            "fixtures.walls.0.point",
        ),
        (
            "jib_wall",
            "fixtures.free.inertia=2.0",
            "fixtures.free.inertia",
        ),
    ];
    for (name, set, key) in cases {
        let (k, v) = set.split_once('=').unwrap();
        let set = vec![(k.to_string(), v.to_string())];
        let problems = match cobot::world::World::from_text(name, common::bundled(name), &set) {
            Ok(w) => w.build().err().map(|e| e.to_string()).unwrap_or_default(),
            Err(e) => e.to_string(),
        };
        assert!(
            problems.contains(key),
            "{name} with {k} = {v}: expected a problem at {key}, got: {problems}"
        );
    }
}

#[test]
fn a_head_on_push_turns_along_the_wall_within_the_grip() {
    // Straight at the wall with a slight lean: the law is singular head-on, so the
    // wall first turns the motion along itself as fast as the grip allows.
    let s = common::scooter(
        "scooter_wall",
        &[(
            "operator.keys",
            "[[0.0, 0.5, 10.0, 0.0], [4.0, 0.5, 10.0, 0.0]]",
        )],
    );
    let sink = run(&s);
    let sw = switches(&sink);
    assert_eq!(sw.len(), 1, "{sw:?}");
    let deepest = sink.rows.iter().map(|r| r.penetration).fold(0.0, f64::max);
    let speed = sink.rows.iter().find(|r| r.time >= sw[0].0).unwrap().speed;
    assert!(
        deepest < 5e-3,
        "{deepest} m into the wall at {speed} m/s head-on"
    );
    assert!(
        !sink.events.iter().any(|e| matches!(e, Event::Skid { .. })),
        "skidded: {:?}",
        sink.events
    );
    let last = sink.rows.last().unwrap();
    assert!(
        (last.config[1] - 0.25).abs() < 1e-3 && last.config[0] > 0.5,
        "not sliding along the wall: {:?}",
        last.config
    );
    assert_rates_continuous("head-on", &s, &sink.rows);
    eprintln!("head-on at {speed:.3} m/s: deepest {deepest:.2e} m, no skid");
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
        let csv =
            std::env::temp_dir().join(format!("cobot-fixture-{}-{i}.csv", std::process::id()));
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
    assert_rates_continuous("noisy free", &s, &sink.rows);
    eprintln!("noisy force (1 N), 0.1 s filter: heading error {heading_error:.3} degrees after 0.5 m, no hold, no skid");
}
