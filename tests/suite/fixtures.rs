//! Virtual fixtures on the physics plant: walls hold within the grip, slide and
//! release; free mode is a free body of the apparent mass; guides hold or let go;
//! every switch is logged and never jumps the commanded steering rate.

use crate::common;

use cobot::control::Mode;
use cobot::sim::{Event, MemorySink, StepRow};
use cobot::world::{AnyScenario, Scenario};
use common::fixtures::{assert_rates_continuous, run, switches};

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
    // The release event carries that delay, as the summary reports it.
    let delays: Vec<f64> = sink
        .events
        .iter()
        .filter_map(|e| match e {
            Event::Switch { release_delay, .. } => *release_delay,
            _ => None,
        })
        .collect();
    assert_eq!(delays.len(), 1, "{name}: {delays:?}");
    assert!(
        (delays[0] - (t_off - t_in)).abs() < 1.5e-3,
        "{name}: the event says {} s, the rows {} s",
        delays[0],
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
    assert!(big
        .rows
        .iter()
        .all(|r| r.time < 0.001 || matches!(r.mode, Mode::Guide(_))));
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
        let mode = match w.2.strip_prefix("wall ") {
            Some(i) => Mode::Wall(i.parse().unwrap()),
            None => Mode::Free,
        };
        assert_eq!(after.mode, mode, "at {}", w.0);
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

/// A push steep at a wall, turned along it while still some way off: the
/// boundary's follower takes over nearly parallel, and its pole is kept so that
/// the offset left (its curvature starts at `pole^2 d`) asks no more than the
/// wall's `max_accel`. Tried as a new user would: 10 N at 18 to 20 degrees off
/// the normal of a long wall 1 m from the start skidded all three wheels at the
/// handover, the steering rate at the servos' 20 rad/s; other angles did not.
#[test]
fn a_steep_push_turned_along_a_wall_far_off_takes_it_within_the_grip() {
    for degrees in [15.0f64, 17.0, 18.0, 19.0, 20.0, 21.0, 30.0] {
        let (fx, fy) = (
            10.0 * degrees.to_radians().sin(),
            10.0 * degrees.to_radians().cos(),
        );
        let keys = format!("[[0.0, {fx}, {fy}, 0.0], [4.0, {fx}, {fy}, 0.0]]");
        let s = common::scooter(
            "scooter_wall",
            &[
                ("operator.keys", &keys),
                (
                    "fixtures.walls.0.vertices",
                    "[[-6.0, 1.0], [12.0, 1.0], [12.0, 3.0], [-6.0, 3.0]]",
                ),
                ("path.point", "[0.0, 1.0, 0.0]"),
            ],
        );
        let sink = run(&s);
        let deepest = sink.rows.iter().map(|r| r.penetration).fold(0.0, f64::max);
        let skidded = skid_time(&s, &sink.rows);
        let fastest = sink
            .rows
            .iter()
            .flat_map(|r| r.steering_rate.iter().map(|w| w.abs()))
            .fold(0.0, f64::max);
        eprintln!("{degrees} degrees: deepest {deepest:.2e} m, skidding {skidded:.3} s, fastest steering {fastest:.2} rad/s");
        assert_eq!(skidded, 0.0, "{degrees} degrees: skidded {skidded} s");
        assert!(deepest < 1e-5, "{degrees} degrees: {deepest} m in");
        assert!(
            fastest < 19.0,
            "{degrees} degrees: steering at {fastest} rad/s"
        );
        assert_eq!(switches(&sink).len(), 1, "{degrees} degrees");
    }
}

/// A pull that slides the chassis's lower edge onto the wall's corner round
/// the box (recorded live): the wall guards the outline's edges as well as its
/// corners, so the chassis never reaches the box, 5 cm inside the wall.
#[test]
fn a_wall_guards_the_chassis_edges_not_only_its_corners() {
    let text = common::bundled("study_walls");
    let keys: Vec<String> = include_str!("../data/edge_push.csv")
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with('t'))
        .map(|l| format!("[{l}, 0.0]"))
        .collect();
    let set = [
        (
            "operator".to_string(),
            format!("{{kind = \"script\", keys = [{}]}}", keys.join(", ")),
        ),
        ("sim.duration".to_string(), "4.5".to_string()),
    ];
    let world = cobot::world::World::from_text("study_walls", text, &set).unwrap();
    let AnyScenario::Scooter(s) = world.build().unwrap() else {
        unreachable!()
    };
    let sink = run(&s);
    let touched = sink
        .rows
        .iter()
        .map(|r| r.plant.contacts)
        .fold(0.0, f64::max);
    let inside = sink.rows.iter().map(|r| r.penetration).fold(0.0, f64::max);
    let on_wall = sink
        .rows
        .iter()
        .filter(|r| matches!(r.mode, Mode::Wall(_)))
        .count();
    let nearest = sink
        .rows
        .iter()
        .map(|r| r.plant.clearance)
        .fold(f64::INFINITY, f64::min);
    println!(
        "edges: {on_wall} rows on the wall, deepest guarded point {:.3} mm inside, the chassis at least {:.1} mm from the box",
        inside * 1e3,
        nearest * 1e3
    );
    assert!(on_wall > 50, "{on_wall}");
    assert_eq!(touched, 0.0, "the chassis touched the box");
    assert!(inside <= 1e-3, "{inside}");
    assert!(nearest > 0.02, "{nearest} m from the box");
}

/// `fixtures.switches`: off from the start, a push at 30 degrees goes through
/// the wall (free motion), each switch an event; switched on again, the wall
/// takes the cobot, which is inside it, back out. Switches out of time order
/// are refused with their key.
#[test]
fn a_world_s_switches_turn_its_fixtures_off_and_on() {
    let on_at = 1.5;
    let switches = format!("[{{at = 0.0, on = false}}, {{at = {on_at}, on = true}}]");
    let s = common::scooter("scooter_wall", &[("fixtures.switches", &switches)]);
    let sink = run(&s);
    let fixtures: Vec<(f64, bool)> = sink
        .events
        .iter()
        .filter_map(|e| match e {
            Event::Fixtures { time, on } => Some((*time, *on)),
            _ => None,
        })
        .collect();
    assert_eq!(fixtures, vec![(0.0, false), (on_at, true)]);
    let off: Vec<&StepRow<3, 3>> = sink.rows.iter().filter(|r| r.time < on_at).collect();
    assert!(
        off.iter().all(|r| r.mode == Mode::Free),
        "a wall acted while off"
    );
    let deepest = off.iter().map(|r| r.penetration).fold(0.0, f64::max);
    assert!(
        deepest > 0.01,
        "off, the push stayed out of the wall: {deepest}"
    );
    let on_wall = sink
        .rows
        .iter()
        .filter(|r| r.time >= on_at && matches!(r.mode, Mode::Wall(_)))
        .count();
    assert!(on_wall > 0, "the wall never took over once on");
    // Out of order: refused, the key named.
    let set = [(
        "fixtures.switches".to_string(),
        "[{at = 1.0, on = false}, {at = 0.5, on = true}]".to_string(),
    )];
    let bad = cobot::world::World::from_text("scooter_wall", common::bundled("scooter_wall"), &set);
    let err = bad.expect_err("switches out of order").to_string();
    assert!(err.contains("fixtures.switches.1.at"), "{err}");
}

/// A switch to a wall names where it happened against what engaged it: at speed
/// the wall takes over as far out as a stop within `max_accel` needs,
/// `v^2 / max_accel` for a point approaching at `v` along its normal (plus a
/// step's travel and the steering's lag). The study's person, 0.05 s slow,
/// reaches the wall at 1.178 m/s: it engages 480.9 mm out, inside its 481.5 mm.
#[test]
fn a_wall_switch_names_its_distance_within_the_stopping_distance_it_needs() {
    for delay in ["0.0", "0.05"] {
        let s = common::scooter("study_walls", &[("operator.delay", delay)]);
        let sink = common::fixtures::run(&s);
        let (time, _, to, why) = common::fixtures::switches(&sink)
            .into_iter()
            .find(|(_, _, to, _)| to.starts_with("wall"))
            .expect("the person reaches the wall");
        // "reached the wall (D mm from it, within the R mm a stop from V m/s ...)"
        let numbers: Vec<f64> = why
            .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-'))
            .filter_map(|w| w.parse().ok())
            .collect();
        let [distance, reach, speed] = numbers[..] else {
            panic!("{why}");
        };
        let max_accel = s.fixtures.as_ref().unwrap().walls[0].law().max_accel;
        let stop = speed * speed / max_accel * 1e3;
        eprintln!("delay {delay}: t = {time:.3} s -> {to}: {why} (v^2 / max_accel = {stop:.1} mm)");
        assert!(why.starts_with("reached the wall"), "{why}");
        assert!(distance <= reach, "{why}");
        assert!(
            reach >= stop && reach - stop < 50.0,
            "{why}: v^2/a is {stop:.1} mm"
        );
        assert!(speed > 0.5, "{why}");
    }
}

/// Free mode within the grip: Scooter (20 kg, mu 0.8: 157 N of grip) rolled to
/// 1 m/s, then pushed sideways at 400 N (reached over 0.1 s, held 0.3 s). The
/// free-body law turns the motion at `F / (m_a v)`; with an apparent mass
/// `m_a` lighter than the chassis's that turn is faster than the push alone
/// gives the real body, and the wheels must push the difference sideways (at
/// 5 kg, 1200 N). The turn is slowed to what the grip's share gives
/// (`control::fixtures::GRIP_SHARE`): nothing skids, and the wheels' largest
/// force stays within their grip (the free law unbounded by the grip skids at
/// 10, 5 and 2 kg).
#[test]
fn free_mode_turns_within_the_wheels_grip() {
    let keys = "[[0.0, 20.0, 0.0, 0.0], [1.0, 20.0, 0.0, 0.0], [1.001, 0.0, 0.0, 0.0], \
                [1.1, 0.0, 400.0, 0.0], [1.4, 0.0, 400.0, 0.0], [1.401, 0.0, 0.0, 0.0], \
                [1.6, 0.0, 0.0, 0.0]]";
    let grip = 0.8 * 20.0 * 9.81;
    let mut checked = 0;
    for mass in ["20.0", "10.0", "5.0", "2.0"] {
        let s = common::scooter(
            "scooter_free",
            &[
                ("operator.keys", keys),
                ("operator.interpolation", "\"linear\""),
                ("fixtures.free.mass", mass),
                ("sim.duration", "1.6"),
            ],
        );
        let sink = common::run(&s).unwrap_or_else(|(e, _)| panic!("{e}"));
        let mut m = cobot::sim::Metrics::new(s.metrics);
        s.run(&s.settings, &mut m, None).unwrap();
        let m = m.summary(0.0);
        let rows = &sink.rows[sink.rows.len() - 2..];
        let d = rows[1].config - rows[0].config;
        let turned = d[1].atan2(d[0]);
        eprintln!(
            "free mode at {mass} kg: {} skids ({} steps), largest CVT force {:.1} N (grip {grip:.0} N in all), the motion turned {turned:.3} rad",
            m.skids, m.skid_steps, m.max_constraint_force
        );
        assert_eq!((m.skids, m.skid_steps), (0, 0), "{mass} kg");
        assert!(
            m.max_constraint_force < grip / 3.0,
            "{mass} kg: {}",
            m.max_constraint_force
        );
        // The push turned the motion toward it.
        assert!(turned > 0.5, "{mass} kg: turned {turned}");
        checked += 1;
    }
    assert_eq!(checked, 4);
}

/// How long any wheel skidded over a run, s.
fn skid_time<A: cobot::plant::Physical<N, C>, const N: usize, const C: usize>(
    s: &Scenario<A, N, C>,
    rows: &[StepRow<N, C>],
) -> f64 {
    rows.iter()
        .filter(|r| r.plant.skid.iter().any(|k| *k != 0.0))
        .count() as f64
        * s.settings.dt
}

/// How near the reference point came to `corner`, m.
fn nearest_to<const N: usize, const C: usize>(rows: &[StepRow<N, C>], corner: [f64; 2]) -> f64 {
    rows.iter()
        .map(|r| (r.config[0] - corner[0]).hypot(r.config[1] - corner[1]))
        .fold(f64::INFINITY, f64::min)
}

/// Pushed at 45 degrees into a corner where two edges both bound the motion
/// (an obstacle's reflex corner, a room's corner), a wall guarding one point
/// rounds the corner to the radius its speed can turn within `max_accel`
/// (`Wall::boundary_path`): a cobot cannot slow down, and the drawn 5 cm
/// corner asks 13 m/s^2 at 0.8 m/s. Each case's bounds: how deep (about ten
/// times the measured depth, or at most 0.1 mm where it is none), how
/// long the wheels may skid, and how near the corner the point must come
/// (it went in, not round it far off). Measured: 3.9e-7 m deep in the
/// notch at max_accel 3, nothing past the wall otherwise, no skid.
/// Following the drawn corner the four went 0.128, 0.259, 0.117 and
/// 0.096 m in, skidding in each.
#[test]
fn a_push_into_an_inner_corner_rounds_it_within_the_grip() {
    let notch =
        "[[1.95, -1.05], [2.45, -1.05], [2.45, 1.05], [0.75, 1.05], [0.75, 0.55], [1.95, 0.55]]";
    let room = "[[-0.5, -0.5], [3.0, -0.5], [3.0, 1.6], [-0.5, 1.6]]";
    // (name, vertices, forbid, start, max_accel, corner, deepest, skid time, nearest)
    let cases = [
        (
            "notch",
            notch,
            "\"inside\"",
            "[1.2, -0.5, 0.0]",
            "3.0",
            [1.95, 0.55],
            4e-6,
            0.0,
            0.25,
        ),
        (
            "notch",
            notch,
            "\"inside\"",
            "[1.2, -0.5, 0.0]",
            "1.0",
            [1.95, 0.55],
            1e-5,
            0.0,
            0.45,
        ),
        // Met nearly head-on at 0.98 m/s.
        (
            "room",
            room,
            "\"outside\"",
            "[1.8, 0.4, 0.0]",
            "3.0",
            [3.0, 1.6],
            1e-5,
            0.0,
            0.45,
        ),
        (
            "room",
            room,
            "\"outside\"",
            "[1.8, 0.4, 0.0]",
            "1.0",
            [3.0, 1.6],
            1e-4,
            0.0,
            0.75,
        ),
    ];
    for (name, vertices, forbid, start, accel, corner, bound, skidding, near) in cases {
        let s = common::scooter(
            "scooter_wall",
            &[
                ("fixtures.walls.0.vertices", vertices),
                ("fixtures.walls.0.forbid", forbid),
                ("fixtures.walls.0.max_accel", accel),
                (
                    "operator.keys",
                    "[[0.0, 6.0, 6.0, 0.0], [6.0, 6.0, 6.0, 0.0]]",
                ),
                ("sim.duration", "6.0"),
                ("initial.config", start),
            ],
        );
        let sink = run(&s);
        let name = format!("{name} at max_accel {accel}");
        let deepest = sink.rows.iter().map(|r| r.penetration).fold(0.0, f64::max);
        let (skid, nearest) = (skid_time(&s, &sink.rows), nearest_to(&sink.rows, corner));
        eprintln!("{name}: deepest {deepest:.2e} m, skidding {skid:.3} s, came {nearest:.3} m from the corner");
        assert!(deepest < bound, "{name}: {deepest} m into the wall");
        assert!(skid <= skidding, "{name}: skidding {skid} s");
        assert!(nearest < near, "{name}: came {nearest} m from the corner");
        if skidding == 0.0 {
            assert_rates_continuous(&name, &s, &sink.rows);
        }
    }
}

/// Pulled out of the wall near an inner corner, the point is let go once,
/// when the pull is told against the boundary it follows (its corner eased):
/// while the motion still runs into that boundary, or on the eased arc
/// where the pull is less than the turn needs, it is held. The notch at
/// max_accel 1, pulled at (-7, -7) N from several times along the way in.
/// Measured: one release each, 0.02 to 1.08 s after the pull begins, nothing
/// past the wall. Told against the drawn edges, a pull during the turn in
/// was let go and taken again every step, and the point went 0.149 m into
/// the wall.
#[test]
fn a_pull_out_near_an_inner_corner_lets_go_once_and_keeps_out() {
    let notch =
        "[[1.95, -1.05], [2.45, -1.05], [2.45, 1.05], [0.75, 1.05], [0.75, 0.55], [1.95, 0.55]]";
    for pull in [1.9, 2.1, 2.3, 2.5, 3.0] {
        let keys = format!(
            "[[0.0, 6.0, 6.0, 0.0], [{pull}, 6.0, 6.0, 0.0], [{}, -7.0, -7.0, 0.0], [6.0, -7.0, -7.0, 0.0]]",
            pull + 0.01
        );
        let s = common::scooter(
            "scooter_wall",
            &[
                ("fixtures.walls.0.vertices", notch),
                ("fixtures.walls.0.forbid", "\"inside\""),
                ("fixtures.walls.0.max_accel", "1.0"),
                ("operator.keys", &keys),
                ("sim.duration", "4.0"),
                ("initial.config", "[1.2, -0.5, 0.0]"),
            ],
        );
        let sink = run(&s);
        let after: Vec<_> = sink.rows.iter().filter(|r| r.time >= pull).collect();
        assert!(
            matches!(after[0].mode, Mode::Wall(_)),
            "pulled at {pull} s: not on the wall"
        );
        let changes: Vec<(f64, Mode)> = after
            .windows(2)
            .filter(|w| w[0].mode != w[1].mode)
            .map(|w| (w[1].time, w[1].mode))
            .collect();
        let deepest = sink.rows.iter().map(|r| r.penetration).fold(0.0, f64::max);
        eprintln!("pulled at {pull} s: {changes:?}, deepest {deepest:.2e} m");
        assert_eq!(changes.len(), 1, "pulled at {pull} s: {changes:?}");
        assert_eq!(changes[0].1, Mode::Free, "pulled at {pull} s: {changes:?}");
        assert!(
            deepest < 1e-5,
            "pulled at {pull} s: {deepest} m into the wall"
        );
    }
}

/// Pushed into a notch the chassis fits (0.6 m wide, the outline guarded),
/// free mode engages by the swept boundary the wall then follows, not by a
/// guarded point that sees the notch's mouth otherwise: it does not take the
/// wall and let it go for the corner the next step. Measured: 5 and 3
/// switches, none within 10 ms of another; by the points one by one the
/// wall was taken and let go every step, 238 and 105 switches. Both meet
/// the notch's end faster than its width lets them turn, and go 27 and 32
/// mm into it, skidding: what the wall cannot keep out is told by the
/// skids, not hidden by a switch every step.
#[test]
fn a_push_into_a_notch_the_body_fits_does_not_switch_every_step() {
    let notch = "[[-2, 0.5], [0.7, 0.5], [0.7, 1.3], [1.3, 1.3], [1.3, 0.5], [4, 0.5], [4, 2.5], [-2, 2.5]]";
    for (start, keys, accel) in [
        (
            "[0.692, -0.6, 0.0]",
            "[[0.0, 2.736161, 7.517541, 0.0], [4.0, 2.736161, 7.517541, 0.0]]",
            "1.0",
        ),
        (
            "[1.0, -0.6, 0.0]",
            "[[0.0, 0.0, 8.0, 0.0], [4.0, 0.0, 8.0, 0.0]]",
            "3.0",
        ),
    ] {
        let s = common::scooter(
            "scooter_wall",
            &[
                ("fixtures.walls.0.vertices", notch),
                ("fixtures.walls.0.forbid", "\"inside\""),
                ("fixtures.walls.0.outline", "true"),
                ("fixtures.walls.0.max_accel", accel),
                ("operator.keys", keys),
                ("sim.duration", "4.0"),
                ("initial.config", start),
            ],
        );
        let sink = run(&s);
        let times: Vec<f64> = switches(&sink).iter().map(|s| s.0).collect();
        let closest = times
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(f64::INFINITY, f64::min);
        eprintln!(
            "from {start} at max_accel {accel}: {} switches, closest {closest:.3} s apart",
            times.len()
        );
        assert!(times.len() <= 8, "{} switches: {times:?}", times.len());
        assert!(closest > 0.01, "switches {closest} s apart: {times:?}");
    }
}

/// The same with the chassis outline guarded, where the two edges of a corner
/// bound two different points of the chassis: the reference point follows
/// the boundary swept by the outline (`Contour::swept`), which keeps every
/// point clear of both, and free mode engages by it. An L of two boxes inside
/// a wall 5 cm outside them, pushed into at 45 degrees from two sides, and
/// rooms' corners. Measured: 1.9e-5 m past the first L's wall at max_accel
/// 3, nothing past it at 1 nor past the other walls, no contact, no skid.
/// Following one point at a time, the L went 41 and 50 mm into its wall (the
/// box struck at 2.8 kN at max_accel 1), the other L struck its box at 11.7
/// kN, the rooms went 45 mm, 467 mm and 1.13 m in, skidding.
#[test]
fn an_outline_pushed_into_an_inner_corner_keeps_every_point_clear() {
    let ell = |vertices: &str, boxes: &str, keys: &str, start: &str, accel: &str| {
        format!(
            r#"
cobot = "scooter"
[path]
kind = "line"
point = [0.0, 0.0, 0.0]
direction = [1.0, 0.0, 0.0]
{boxes}
[fixtures.free]
mass = 20.0
[[fixtures.walls]]
shape = "polygon"
vertices = {vertices}
corner_radius = 0.05
outline = true
max_accel = {accel}
[operator]
kind = "script"
frame = "world"
keys = {keys}
[sim]
plant = "physics"
duration = 6.0
[initial]
config = {start}
direction = [1.0, 0.0, 0.0]
"#
        )
    };
    let boxes = |b: [([f64; 2], [f64; 2]); 2]| {
        b.iter()
            .map(|(half, c)| {
                format!(
                    "[[obstacles]]\nshape = \"box\"\nhalf_extents = [{}, {}]\ncenter = [{}, {}]\n",
                    half[0], half[1], c[0], c[1]
                )
            })
            .collect::<String>()
    };
    let push = "[[0.0, 6.0, 6.0, 0.0], [6.0, 6.0, 6.0, 0.0]]";
    let l1 = boxes([([0.2, 1.0], [2.2, 0.0]), ([0.6, 0.2], [1.4, 0.8])]);
    let l1v =
        "[[1.95, -1.05], [2.45, -1.05], [2.45, 1.05], [0.75, 1.05], [0.75, 0.55], [1.95, 0.55]]";
    let l2 = boxes([([1.0, 0.25], [2.0, 1.25]), ([0.25, 1.0], [2.75, 0.5])]);
    let l2v =
        "[[0.95, 0.95], [2.45, 0.95], [2.45, -0.55], [3.05, -0.55], [3.05, 1.55], [0.95, 1.55]]";
    let l2push = "[[0.0, 3.5355, 3.5355, 0.0], [6.0, 3.5355, 3.5355, 0.0]]";
    let l2start = "[1.068629150101524, -0.43137084989847607, 0.0]";
    let room = common::bundled("scooter_wall");
    let room_set = |vertices: &str, start: &str, accel: &str| {
        vec![
            (
                "fixtures.walls.0.vertices".to_string(),
                vertices.to_string(),
            ),
            ("fixtures.walls.0.forbid".into(), "\"outside\"".into()),
            ("fixtures.walls.0.outline".into(), "true".into()),
            ("fixtures.walls.0.max_accel".into(), accel.into()),
            ("operator.keys".into(), push.into()),
            ("sim.duration".into(), "6.0".into()),
            ("initial.config".into(), start.into()),
        ]
    };
    let big = "[[-0.5, -0.5], [3.0, -0.5], [3.0, 1.6], [-0.5, 1.6]]";
    let square = "[[-1.5, -1.5], [1.5, -1.5], [1.5, 1.5], [-1.5, 1.5]]";
    // (name, text, overrides, corner, deepest, skid time, nearest)
    type Case = (
        &'static str,
        String,
        Vec<(String, String)>,
        [f64; 2],
        f64,
        f64,
        f64,
    );
    let cases: Vec<Case> = vec![
        (
            "L at max_accel 3",
            ell(l1v, &l1, push, "[1.2, -0.5, 0.0]", "3.0"),
            vec![],
            [1.95, 0.55],
            2e-4,
            0.0,
            0.5,
        ),
        (
            "L at max_accel 1",
            ell(l1v, &l1, push, "[1.2, -0.5, 0.0]", "1.0"),
            vec![],
            [1.95, 0.55],
            1e-6,
            0.0,
            0.75,
        ),
        (
            "the other L",
            ell(l2v, &l2, l2push, l2start, "1.0"),
            vec![],
            [2.45, 0.95],
            1e-5,
            0.0,
            0.9,
        ),
        // Met nearly head-on at 1.0 m/s.
        (
            "room at max_accel 3",
            room.to_string(),
            room_set(big, "[1.5, 0.4, 0.0]", "3.0"),
            [3.0, 1.6],
            1e-5,
            0.0,
            0.6,
        ),
        (
            "room at max_accel 1",
            room.to_string(),
            room_set(big, "[1.5, 0.4, 0.0]", "1.0"),
            [3.0, 1.6],
            1e-5,
            0.0,
            0.9,
        ),
        // Pushed from the centre at 45 degrees, the two walls nearly tied: it
        // rounds the corner's eased arc at about 1 m/s (radius 1.5 m at
        // max_accel 1), which passes 0.6 m inside the swept corner, itself
        // 0.4 m from the drawn one.
        (
            "the square room",
            room.to_string(),
            room_set(square, "[0.0, 0.0, 0.0]", "1.0"),
            [1.5, 1.5],
            1e-5,
            0.0,
            1.1,
        ),
    ];
    for (name, text, set, corner, bound, skidding, near) in cases {
        let s = match cobot::world::World::from_text(name, &text, &set)
            .and_then(|w| w.build())
            .unwrap_or_else(|e| panic!("{e}"))
        {
            AnyScenario::Scooter(s) => s,
            _ => unreachable!(),
        };
        let sink = run(&s);
        let deepest = sink.rows.iter().map(|r| r.penetration).fold(0.0, f64::max);
        let contacts = sink
            .events
            .iter()
            .filter(|e| matches!(e, Event::Contact { .. }))
            .count();
        let (skid, nearest) = (skid_time(&s, &sink.rows), nearest_to(&sink.rows, corner));
        eprintln!("{name}: deepest {deepest:.2e} m, {contacts} contacts, skidding {skid:.3} s, came {nearest:.3} m from the corner");
        assert!(deepest < bound, "{name}: {deepest} m into the wall");
        assert_eq!(contacts, 0, "{name}: {:?}", sink.events);
        assert!(skid <= skidding, "{name}: skidding {skid} s");
        assert!(nearest < near, "{name}: came {nearest} m from the corner");
        if skidding == 0.0 {
            assert_rates_continuous(name, &s, &sink.rows);
        }
    }
}
