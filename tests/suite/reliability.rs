//! What a new user broke, each with a small world of their own: every
//! case here failed before its fix.

use crate::common;

use common::cli::{cobot, text, tmp};

/// A stopping speed profile ends at rest: no reversal is logged and the cobot does
/// not roll back (it rolled back at 0.3 mm/s when the last knot's deceleration
/// ran a step past it, and the plant's velocity extrapolated past the stop).
#[test]
fn a_push_that_stops_leaves_the_cobot_at_rest_without_a_reversal() {
    let mut compared = 0;
    for (stop, duration) in [("3.0", "4"), ("2.5", "3.5"), ("3.2505", "4")] {
        let profile = format!("[[0.0, 0.2], [2.0, 0.8], [{stop}, 0.0]]");
        let s = common::scooter(
            "fault_force_spike",
            &[
                ("faults", "[]"),
                ("operator.profile", &profile),
                ("sim.duration", duration),
            ],
        );
        let sink = common::run(&s).unwrap_or_else(|(e, _)| panic!("{e}"));
        let reversals = sink
            .events
            .iter()
            .filter(|e| matches!(e, cobot::sim::Event::Reversal { .. }))
            .count();
        assert_eq!(reversals, 0, "stop at {stop}: {:?}", sink.events);
        let t_stop: f64 = stop.parse().unwrap();
        let after: Vec<f64> = sink
            .rows
            .iter()
            .filter(|r| r.time > t_stop + 0.0015)
            .map(|r| r.speed)
            .collect();
        assert!(after.len() > 500);
        let back = after.iter().cloned().fold(0.0, f64::min);
        let fwd = after.iter().cloned().fold(0.0, f64::max);
        eprintln!("stop at {stop}: speed after it in [{back:.3e}, {fwd:.3e}] m/s");
        assert!(
            back > -1e-6 && fwd < 1e-6,
            "stop at {stop}: rolls at {back:e}..{fwd:e} m/s"
        );
        compared += after.len();
    }
    assert!(compared > 2000);
}

fn run_world(name: &str, text_of_world: &str, args: &[&str]) -> std::process::Output {
    let path = tmp(name);
    std::fs::write(&path, text_of_world).unwrap();
    let mut a = vec!["run", path.to_str().unwrap()];
    a.extend(args);
    cobot(&a)
}

/// Nonsense in a world is refused with the key, the value and the rule.
#[test]
fn worlds_that_make_no_sense_are_refused_naming_key_and_rule() {
    let helix = common::bundled("scooter_helix");
    let spike = common::bundled("fault_force_spike");
    let stuck = common::bundled("fault_servo_stuck");
    let jib = common::bundled("jib_line");
    let unicycle = common::bundled("unicycle_waypoints");
    let wall = common::bundled("scooter_wall");
    let mut refused = 0;
    for (base, set, needles) in [
        (
            helix,
            vec!["sim.dt=2", "sim.duration=1"],
            vec!["sim.dt", "longer than sim.duration", "no step"],
        ),
        (
            helix,
            vec!["sim.duration=1e300"],
            vec!["sim.duration", "1.000e303 steps", "at most 1e9"],
        ),
        (
            unicycle,
            vec!["operator.speed=1e12"],
            vec!["operator.speed", "1e12", "faster than a person pushes"],
        ),
        (
            unicycle,
            vec!["path.points=[[1, 0.5], [2, 0.5], [1, 0.5]]"],
            vec!["path.points.", "turns back on itself", "cusp"],
        ),
        (
            unicycle,
            vec!["path.points=[[1, 0.5], [2, 0.5], [1, 0.5000001], [2, 0.5]]"],
            vec!["path.points.", "turns back on itself"],
        ),
        (
            helix,
            vec!["operator.profile=[[0.0, 0.5], [1.0, -400.0]]"],
            vec!["operator.profile", "4e2", "faster than a person pushes"],
        ),
        (
            spike,
            vec!["faults.0.start=50"],
            vec!["faults.0.start", "after the run ends"],
        ),
        (
            stuck,
            vec!["faults.0.magnitude=2"],
            vec![
                "faults.0.magnitude",
                "does not apply to a servo_stuck fault",
            ],
        ),
        (
            spike,
            vec!["faults.0.cvt=1"],
            vec!["faults.0.cvt", "does not apply to a force_spike fault"],
        ),
        // A figure of eight: no area, told by its crossing, not as a zero size.
        (
            wall,
            vec!["fixtures.walls.0.vertices=[[1.0, -1.0], [2.0, 1.0], [2.0, -1.0], [1.0, 1.0]]"],
            vec![
                "fixtures.walls.0.vertices",
                "crosses or touches itself: edge 0 (from vertex 0) meets edge 2",
            ],
        ),
    ] {
        let mut args = vec![];
        for s in &set {
            args.push("--set");
            args.push(s);
        }
        let o = run_world("nonsense.toml", base, &args);
        assert_eq!(o.status.code(), Some(2), "{set:?}: {}", text(&o));
        let msg = text(&o);
        for n in &needles {
            assert!(msg.contains(n), "{set:?}: `{n}` not in {msg}");
        }
        assert!(
            msg.len() < 2000,
            "{set:?}: a message of {} bytes",
            msg.len()
        );
        refused += 1;
    }
    // A torque on the jib's force spike: its task (x, y) has no rotation.
    let jib_spike = format!(
        "{jib}\n[[faults]]\nkind = \"force_spike\"\nstart = 1.0\nduration = 0.1\nforce = [10.0, 0.0, 2.0]\n"
    );
    let o = run_world(
        "jib_spike.toml",
        &jib_spike,
        &["--set", "sim.plant=\"physics\""],
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("faults.0.force") && text(&o).contains("no torque"),
        "{}",
        text(&o)
    );
    refused += 1;
    assert_eq!(refused, 11);
}

/// Every output is checked before the first step; an output that is an input or
/// another output is refused; a refused run leaves no file behind.
#[test]
fn outputs_are_checked_before_the_run_and_nothing_is_left_on_exit_2() {
    let world = tmp("out_world.toml");
    std::fs::write(&world, common::bundled("scooter_helix")).unwrap();
    let w = world.to_str().unwrap();
    let csv = tmp("out_a.csv");
    let c = csv.to_str().unwrap();
    let partial = tmp("out_a.csv.partial");
    let mut refused = 0;
    for (args, needle) in [
        (vec!["--csv", w], "is the world file"),
        (vec!["--csv", c, "--save", c], "also given to --csv"),
        (
            vec!["--save", "/nonexistent/dir/x.rrd", "--csv", c],
            "/nonexistent/dir/x",
        ),
        (vec!["--csv", c, "--connect", "not a url"], "not a url"),
    ] {
        let mut a = vec!["run", w, "--quiet"];
        a.extend(args.iter());
        let o = cobot(&a);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(text(&o).contains(needle), "{args:?}: {}", text(&o));
        assert!(
            !csv.exists() && !partial.exists(),
            "{args:?} left {}",
            partial.display()
        );
        assert_eq!(
            std::fs::read_to_string(&world).unwrap(),
            common::bundled("scooter_helix"),
            "{args:?} touched the world file"
        );
        refused += 1;
    }
    assert_eq!(refused, 4);
}

/// The jib on a 3 cm circle at 1 m/s: `T . T_p` goes from -0.12 to 0.02 between
/// two steps. That is the singularity, crossed: the run stops there with it,
/// instead of running on with s_p at 1e9 until the steering command is NaN.
#[test]
fn a_crossing_of_the_singularity_between_two_steps_stops_the_run_with_it() {
    let s = common::jib(
        "jib_circle",
        &[
            ("sim.plant", "\"physics\""),
            ("path.center", "[1.40, -0.03]"),
            ("path.radius", "0.03"),
            ("operator.profile", "[[0.0, 1.0]]"),
            ("initial.direction", "[1.0, 0.0]"),
            ("sim.duration", "2"),
        ],
    );
    let (e, sink) = match common::run(&s) {
        Ok(_) => panic!("the run crossed the singularity and went on"),
        Err(x) => x,
    };
    assert_eq!(e.kind(), "singular", "{e}");
    assert!(e.to_string().contains("crossed perpendicular"), "{e}");
    assert!(sink.rows.len() > 50, "{} rows", sink.rows.len());
    let mut checked = 0;
    for r in &sink.rows {
        assert!(
            r.sp.abs() < 1.0 && r.dsp.abs() < 100.0,
            "t {}: sp {} dsp {}",
            r.time,
            r.sp,
            r.dsp
        );
        assert!(
            r.steering_rate.iter().all(|v| v.is_finite()),
            "t {}",
            r.time
        );
        checked += 1;
    }
    // Every row before the stop kept the sign of the first one.
    let sign = sink.rows[0].alignment.signum();
    assert!(sink.rows.iter().all(|r| r.alignment.signum() == sign));
    assert_eq!(checked, sink.rows.len());
    assert!(
        sink.events
            .iter()
            .any(|ev| matches!(ev, cobot::sim::Event::Singularity { .. })),
        "{:?}",
        sink.events
    );
}

/// A per-wheel `--set` on a Scooter world that lists no wheels changes that field
/// of the default wheel; the others keep the default geometry.
#[test]
fn per_wheel_overrides_fall_back_to_the_default_wheels() {
    let w = common::world(
        "scooter_goal",
        &[
            ("plant.wheels.0.steering_offset", "0.002"),
            ("plant.wheels.2.mu", "0.5"),
            ("model.wheels.1.x", "-0.13"),
        ],
    );
    let plant = w.spec.plant.wheels.as_ref().expect("the default wheels");
    let default = cobot::cobot::Scooter::default();
    assert_eq!(plant.len(), 3);
    for (i, wheel) in plant.iter().enumerate() {
        assert_eq!(
            [wheel.x, wheel.y],
            [default.wheels[i].x, default.wheels[i].y]
        );
    }
    assert_eq!(plant[0].steering_offset, 0.002);
    assert_eq!((plant[1].steering_offset, plant[1].mu), (0.0, 0.8));
    assert_eq!(plant[2].mu, 0.5);
    let model = w.spec.model.wheels.as_ref().unwrap();
    assert_eq!(model[1].x, Some(-0.13));
    assert!(model[0].x.is_none() && model[2].y.is_none());
    match w.build().unwrap() {
        cobot::world::AnyScenario::Scooter(s) => {
            assert_eq!(s.plant.arch().wheels, default.wheels);
        }
        _ => unreachable!(),
    }
    // A missing field caused by a --set says so.
    let o = cobot(&["check", "scooter_helix", "--set", "plant.wheels.3.mu=0.5"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("plant.wheels.3.x") && t.contains("(from --set plant.wheels.3.mu)"),
        "{t}"
    );
    assert!(
        t.contains("scooter_helix>: error"),
        "a line of the file for a table --set made: {t}"
    );
    // A wall a --set made without its shape: the problem says where it came from.
    let o = cobot(&[
        "check",
        "scooter_helix",
        "--set",
        "sim.plant=\"physics\"",
        "--set",
        "fixtures.walls.0.radius=1",
    ]);
    let t = text(&o);
    assert!(
        t.contains("fixtures.walls.0.shape") && t.contains("(from --set fixtures.walls.0.radius)"),
        "{t}"
    );
    // A problem the file alone does not have is put down to the override
    // without which it goes away, with the file's line where the file has
    // the key: the plant for the fixtures (not the field set inside them), an
    // obstacle moved onto the cobot, a box made a ball.
    for (world, sets, line, words, from) in [
        (
            "scooter_wall",
            vec!["sim.plant=\"kinematic\"", "fixtures.free.mass=10"],
            14,
            "fixtures: virtual fixtures",
            "sim.plant",
        ),
        (
            "study_free",
            vec!["obstacles.0.center=[0.0, 0.0]"],
            19,
            "obstacles.0: the cobot starts inside obstacle 0",
            "obstacles.0.center",
        ),
        (
            "scooter_obstacle",
            vec!["obstacles.0.mass=1", "obstacles.0.shape=\"ball\""],
            11,
            "obstacles.0.radius: a ball obstacle needs `radius`",
            "obstacles.0.shape",
        ),
    ] {
        let mut args = vec!["check", world];
        for set in &sets {
            args.extend(["--set", set]);
        }
        let o = cobot(&args);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{t}");
        let want = format!("{world}>:{line}: error: {words}");
        let row = t.lines().find(|l| l.contains(&want));
        let by = if from == "sim.plant" {
            "--plant or --set sim.plant".to_string()
        } else {
            format!("--set {from}")
        };
        assert!(
            row.is_some_and(|r| r.ends_with(&format!("(from {by})"))),
            "{t}"
        );
    }
    // `--plant` is an override of sim.plant: named as either.
    let o = cobot(&["run", "scooter_wall", "--plant", "kinematic"]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(
        t.lines()
            .find(|l| l.contains(">:14: error: fixtures: "))
            .is_some_and(|l| l.ends_with("(from --plant or --set sim.plant)")),
        "{t}"
    );
    // The file's own problem names no override, whatever is set beside it.
    let file = tmp("negative_mass.toml");
    let negative = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/worlds/scooter_payload.toml"
    ))
    .unwrap()
    .replacen("mass = 20.0", "mass = -20.0", 1);
    std::fs::write(&file, negative).unwrap();
    let o = cobot(&[
        "check",
        file.to_str().unwrap(),
        "--set",
        "plant.thickness=0.1",
    ]);
    let t = text(&o);
    assert!(
        t.contains(":5: error: plant.mass: must be positive (got -20)") && !t.contains("--set"),
        "{t}"
    );
}

/// `--log-every` thins what is written, never what is measured: the summary of a
/// run logged every step and of one logged once are the same numbers.
#[test]
fn metrics_come_from_every_step_whatever_is_logged() {
    let mut compared = 0;
    for (world, set) in [
        ("scooter_push", vec![("sim.duration", "6")]),
        ("scooter_shove", vec![]),
        ("jib_line", vec![]),
    ] {
        let s = match common::scenario(world, &set) {
            cobot::world::AnyScenario::Scooter(s) => summaries(&s),
            cobot::world::AnyScenario::Jib(s) => summaries(&s),
            _ => unreachable!(),
        };
        let (every, once) = s;
        assert_eq!(every, once, "{world}: the summaries differ");
        assert!(every.contains("\"steps\""), "{every}");
        compared += 1;
    }
    assert_eq!(compared, 3);
}

/// The summary as JSON without its wall-clock fields, logged every step and once.
fn summaries<A: cobot::plant::Physical<N, C>, const N: usize, const C: usize>(
    s: &cobot::world::Scenario<A, N, C>,
) -> (String, String) {
    let json = |log_every: u64| {
        let mut settings = s.settings;
        settings.log_every = log_every;
        let mut m = cobot::sim::Metrics::new(s.metrics);
        s.run(&settings, &mut m, None).unwrap();
        let mut v = serde_json::to_value(m.summary(1.0)).unwrap();
        let o = v.as_object_mut().unwrap();
        o.remove("wall_time");
        o.remove("real_time_factor");
        v.to_string()
    };
    (json(1), json(100_000_000))
}

/// Events of one kind aggregate in the summary: 100,000 skid and grip events
/// (a long run's chatter) give one entry per kind with its count, first and last
/// times, and a JSON of a few hundred bytes.
#[test]
fn the_summary_counts_events_by_kind() {
    use cobot::sim::{Event, Sink};
    let s = common::scooter("scooter_push", &[]);
    let mut m = cobot::sim::Metrics::new(s.metrics);
    let mut given = 0;
    for k in 0..50_000 {
        let time = k as f64 * 1e-3;
        Sink::<3, 3>::event(&mut m, &Event::Skid { time, cvt: k % 3 }).unwrap();
        Sink::<3, 3>::event(
            &mut m,
            &Event::Grip {
                time: time + 5e-4,
                cvt: k % 3,
            },
        )
        .unwrap();
        given += 2;
    }
    Sink::<3, 3>::event(&mut m, &Event::Reversal { time: 7.0, s: 1.0 }).unwrap();
    let summary = m.summary(1.0);
    assert_eq!(given, 100_000);
    assert_eq!(summary.skids, 50_000);
    assert_eq!(summary.reversals, 1);
    let kinds: Vec<(&str, usize, f64, f64)> = summary
        .events
        .iter()
        .map(|e| (e.kind, e.count, e.first, e.last))
        .collect();
    assert_eq!(
        kinds,
        vec![
            ("skid", 50_000, 0.0, 49.999),
            ("grip", 50_000, 5e-4, 49.999 + 5e-4),
            ("reversal", 1, 7.0, 7.0)
        ]
    );
    assert!(summary.events[0].first_event.contains("CVT 0 skids"));
    let json = serde_json::to_string(&summary.events).unwrap();
    assert!(json.len() < 500, "{} bytes: {json}", json.len());
}

/// Scooter pushed head-on (straight up) into the underside of a 2 m box, the
/// person's force then also pulling along it (`pull` N in x).
fn head_on(pull: f64, at: f64) -> String {
    format!(
        r#"cobot = "scooter"
[plant]
mass = 20.0
[path]
kind = "line"
point = [0.0, 0.0, 0.0]
direction = [0.0, 1.0, 0.0]
[fixtures.free]
mass = 20.0
[[fixtures.walls]]
shape = "polygon"
vertices = [[-1.0, 0.6], [1.0, 0.6], [1.0, 1.4], [-1.0, 1.4]]
corner_radius = 0.05
forbid = "inside"
[operator]
kind = "script"
frame = "world"
interpolation = "step"
keys = [[0.0, 0.0, 10.0, 0.0], [{at}, {pull}, 10.0, 0.0]]
[sim]
plant = "physics"
duration = 4.0
[initial]
config = [0.0, 0.0, 0.0]
direction = [0.0, 1.0, 0.0]
"#
    )
}

/// A head-on approach turns the way the person pulls along the wall (it followed
/// the motion's lean of 1e-17 and went right against a pull to the left), and a
/// corner is never taken faster than the grip allows: at 1.1 m/s the 5 cm corner
/// would ask 23 m/s^2 (the wheels skidded at 0.65 m/s of slip); the cobot goes on
/// straight past it instead.
#[test]
fn a_head_on_push_turns_the_way_the_person_pulls_and_no_corner_is_taken_past_the_grip() {
    let mut compared = 0;
    // The pull comes as the wall engages (t = 1.33 s), when the motion is head-on.
    for (pull, side) in [(-6.0, -1.0), (6.0, 1.0), (-3.0, -1.0), (3.0, 1.0)] {
        let text = head_on(pull, 1.331);
        let w = cobot::world::World::from_text("head_on.toml", &text, &[]).unwrap();
        let s = match w.build().unwrap() {
            cobot::world::AnyScenario::Scooter(s) => s,
            _ => unreachable!(),
        };
        let sink = common::run(&s).unwrap_or_else(|(e, _)| panic!("{e}"));
        let end = sink.rows.last().unwrap();
        let slip = sink
            .rows
            .iter()
            .flat_map(|r| r.plant.slip.iter().map(|v| v.abs()))
            .fold(0.0, f64::max);
        let deepest = sink.rows.iter().map(|r| r.penetration).fold(0.0, f64::max);
        let corners = sink
            .events
            .iter()
            .filter(
                |e| matches!(e, cobot::sim::Event::Switch { why, .. } if why.contains("corner")),
            )
            .count();
        eprintln!(
            "pull {pull} N: ends at x = {:.3} m; slip peak {slip:.2e} m/s; {:.2} mm into the wall; {corners} corner release(s)",
            end.config.x,
            deepest * 1e3
        );
        assert!(
            end.config.x * side > 1.0,
            "pull {pull}: ends at x = {}",
            end.config.x
        );
        assert!(slip < 1e-3, "pull {pull}: slips at {slip} m/s");
        assert!(deepest < 1e-3, "pull {pull}: {deepest} m into the wall");
        assert_eq!(corners, 1, "pull {pull}: {:?}", sink.events);
        assert!(sink
            .rows
            .iter()
            .all(|r| r.plant.skid.iter().all(|k| *k == 0.0)));
        compared += 1;
    }
    assert_eq!(compared, 4);
}

/// Past the end of an open path the reference goes on along the end tangent, and
/// the run says when it passed the end, once.
#[test]
fn passing_the_end_of_a_path_is_an_event() {
    let s = match common::scenario("unicycle_waypoints", &[("sim.duration", "30")]) {
        cobot::world::AnyScenario::Unicycle(s) => s,
        _ => unreachable!(),
    };
    let end = s.follower.path.span().unwrap().1;
    let sink = common::run(&s).unwrap_or_else(|(e, _)| panic!("{e}"));
    let ends: Vec<(f64, f64)> = sink
        .events
        .iter()
        .filter_map(|e| match e {
            cobot::sim::Event::PathEnd { time, sp } => Some((*time, *sp)),
            _ => None,
        })
        .collect();
    assert_eq!(ends.len(), 1, "{:?}", sink.events);
    assert_eq!(ends[0].1, end);
    // The row at that time is the first with s_p at or past the end.
    let k = sink.rows.iter().position(|r| r.sp >= end).unwrap();
    assert_eq!(sink.rows[k].time, ends[0].0);
    assert!(sink.rows[k - 1].sp < end);
    // The run goes on past the end.
    let last = sink.rows.last().unwrap();
    assert!(last.sp > end + 1.0, "{}", last.sp);
    // A run that ends before the path does has no such event.
    let short = match common::scenario("unicycle_waypoints", &[("sim.duration", "5")]) {
        cobot::world::AnyScenario::Unicycle(s) => {
            common::run(&s).unwrap_or_else(|(e, _)| panic!("{e}"))
        }
        _ => unreachable!(),
    };
    assert!(!short
        .events
        .iter()
        .any(|e| matches!(e, cobot::sim::Event::PathEnd { .. })));
}

/// Each message names the key, the value and the rule, once, and says where the
/// value came from.
#[test]
fn messages_name_key_value_and_rule_once() {
    let mut checked = 0;
    for (world, set, needles, errors) in [
        // A bad min_alignment does not also judge the start against it.
        (
            "scooter_helix",
            "controller.min_alignment=1",
            vec![
                "controller.min_alignment",
                "between 0 and 1",
                "(value set by --set controller.min_alignment)",
            ],
            1,
        ),
        // The model's rho defaults to the plant's: one error, at the plant.
        (
            "jib_line",
            "plant.rho=-1",
            vec!["plant.rho: must be positive (got -1)"],
            1,
        ),
        (
            "jib_line",
            "sim=5",
            vec!["sim: is a table of fields", "not integer `5`"],
            1,
        ),
        (
            "jib_line",
            "sim.plant=1",
            vec!["sim.plant: takes one of the names `kinematic` or `physics`"],
            1,
        ),
    ] {
        let o = cobot(&["check", world, "--set", set]);
        assert_eq!(o.status.code(), Some(2), "{set}: {}", text(&o));
        let t = text(&o);
        for n in &needles {
            assert!(t.contains(n), "{set}: `{n}` not in {t}");
        }
        assert_eq!(t.matches("error:").count(), errors, "{set}: {t}");
        // Set by --set: no line of the file.
        assert!(t.contains(&format!("{world}>: error")), "{set}: {t}");
        checked += 1;
    }
    assert_eq!(checked, 4);
    // An element of an array set whole was set by that --set.
    let o = cobot(&["check", "jib_free", "--set", "operator.keys=[[0, nan, 0]]"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("operator.keys.0: must be finite numbers (value set by --set operator.keys)"),
        "{t}"
    );
    // The jib's one CVT cannot disagree with itself: exactly zero, not 1e-157.
    let o = cobot(&["run", "jib_line", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["max_disagreement"].as_f64(), Some(0.0), "{v}");
}

/// Nonsense in a world, each refused with exit 2, the key it lies under and the
/// line it is on.
#[test]
fn accepted_nonsense_is_refused_under_its_own_key_and_line() {
    let bundled = |name: &str| common::bundled(name).to_string();
    let person = bundled("study_free");
    let replace = |text: &str, from: &str, to: &str| {
        assert!(text.contains(from), "{from}");
        text.replacen(from, to, 1)
    };
    // The line a key's value stands on, in the written world.
    let line_of =
        |text: &str, what: &str| 1 + text.lines().position(|l| l.starts_with(what)).unwrap();
    let mut refused = 0;
    for (name, world, set, key, words, at) in [
        (
            "box_radius",
            bundled("scooter_obstacle"),
            vec!["obstacles.0.radius=0.3"],
            "obstacles.0.radius",
            "a box obstacle takes no `radius`",
            None,
        ),
        (
            "kinematic_link_mass",
            bundled("arm3_line"),
            vec!["joints.0.mass=-1"],
            "joints.0.mass",
            "must be positive",
            None,
        ),
        (
            "heavy_link",
            bundled("arm3_line"),
            vec!["joints.0.mass=1e30", "sim.plant=\"physics\""],
            "joints.0.mass",
            "at most 1e6 kg",
            None,
        ),
        (
            "zero_link",
            bundled("arm3_line"),
            vec!["joints.1.length=0"],
            "joints:",
            "starts at a singular pose",
            None,
        ),
        (
            "jib_heading",
            bundled("jib_free"),
            vec!["operator={kind=\"human\", targets=[{to=[1.0, 1.0, 0.5], duration=2.0}]}"],
            "operator.targets.0.to",
            "no heading",
            None,
        ),
        (
            "target_type",
            replace(&person, "to = [1.5, 0.55]", "to = \"a\""),
            vec![],
            "operator.targets.0.to",
            "expected an array [...], found the string \"a\"",
            Some("to = \"a\""),
        ),
        (
            "duration_type",
            replace(&person, "duration = 3.0", "duration = \"x\""),
            vec![],
            "operator.targets.0.duration",
            "expected a number, found the string",
            Some("duration = \"x\""),
        ),
        (
            "path_type",
            replace(
                &bundled("fault_force_spike"),
                "radius = 1.5",
                "radius = \"big\"",
            ),
            vec![],
            "path.radius",
            "expected a number, found the string",
            Some("radius = \"big\""),
        ),
        (
            "goal_type",
            replace(
                &bundled("scooter_goal"),
                "stiffness = 5.0",
                "stiffness = \"twenty\"",
            ),
            vec![],
            "operator.stiffness",
            "expected a number, found the string",
            Some("stiffness = \"twenty\""),
        ),
    ] {
        let path = tmp(&format!("{name}.toml"));
        std::fs::write(&path, &world).unwrap();
        let mut args = vec!["check", path.to_str().unwrap()];
        for s in &set {
            args.extend(["--set", s]);
        }
        let o = cobot(&args);
        let said = text(&o);
        assert_eq!(o.status.code(), Some(2), "{name}: {said}");
        assert!(said.contains(key) && said.contains(words), "{name}: {said}");
        if let Some(what) = at {
            let want = format!("{}:{}: error: {key}", path.display(), line_of(&world, what));
            assert!(said.contains(&want), "{name}: want `{want}` in {said}");
        }
        refused += 1;
    }
    assert_eq!(refused, 9);
}

/// A missing comma (or closing bracket) at a line's end is found by the
/// parser at the next line's first token: the message names the line that
/// lacks it, and the line the parser stopped at. On the same line, the line
/// is the parser's.
#[test]
fn a_missing_comma_is_named_at_the_line_that_lacks_it() {
    for (text, line, stopped) in [
        ("cobot = \"scooter\"\n[path]\nkind = \"line\"\npoint = [0.0, 0.0, 0.0\n\n# the next key\ndirection = [1.0, 0.0, 0.0]\n", 4, Some("line 7: `direction = [1.0, 0.0, 0.0]`")),
        ("cobot = \"scooter\"\n[initial]\nconfig = [1.0,\n  2.0\n  3.0]\n", 4, Some("line 5: `3.0]`")),
        ("cobot = \"scooter\"\n[initial]\nconfig = { a = 1\ndirection = [1.0]\n", 3, Some("line 4: `direction = [1.0]`")),
        ("cobot = \"scooter\"\n[initial]\nconfig = [\"a\" \"b\"]\n", 3, None),
    ] {
        let e = cobot::world::World::from_text("w.toml", text, &[]).unwrap_err();
        let shown = e.to_string();
        assert!(shown.starts_with(&format!("w.toml:{line}: error: TOML syntax error: missing comma")), "{shown}");
        match stopped {
            Some(s) => assert!(shown.contains(&format!("the parser stopped at {s}")), "{shown}"),
            None => assert!(!shown.contains("stopped"), "{shown}"),
        }
    }
    // A key inside an array: named at the line that lacks the `]` where the
    // array is open over lines, with the line it opened at (a bracket in a
    // string, one-line or multi-line, opens nothing); on the array's own
    // line, that line, as the parser has it.
    for (text, line, says) in [
        (
            "cobot = \"scooter\"\n[path]\nkind = \"line\"\npoint = [ # the start\n  0.0,\n  0.0, \"[\",\n  0.0,\n\ndirection = [1.0, 0.0, 0.0]\n",
            7,
            Some("the array (opened at line 4) is not closed: its `]` is missing at the end of this line (the parser stopped at line 9: `direction = [1.0, 0.0, 0.0]`)"),
        ),
        (
            "cobot = \"scooter\"\ndescription = \"\"\"a [note\nover lines\"\"\"\n[path]\nkind = \"line\"\npoint = [\n  0.0,\ndirection = [1.0]\n",
            7,
            Some("(opened at line 6)"),
        ),
        ("cobot = \"scooter\"\n[initial]\nconfig = [1.0, a = 2]\n", 3, None),
    ] {
        let shown = cobot::world::World::from_text("w.toml", text, &[])
            .unwrap_err()
            .to_string();
        let head = format!("w.toml:{line}: error: TOML syntax error: unexpected `=` in array");
        assert!(shown.starts_with(&head), "{shown}");
        match says {
            Some(s) => assert!(shown.contains(s), "{shown}"),
            None => assert!(!shown.contains("opened at"), "{shown}"),
        }
    }
}

/// A table given twice, or a key set twice in one table, is named with the
/// line of the first, and a key set twice in an inline table with the table's
/// key: the parser's own "duplicate key" names neither.
#[test]
fn a_duplicate_names_what_is_repeated_and_where_first() {
    for (text, line, says) in [
        (
            "cobot = \"scooter\"\n[sim]\nduration = 1.0\n\n[sim] # again\nseed = 2\n",
            5,
            "the table `[sim]` is given twice (first at line 2)",
        ),
        (
            "cobot = \"scooter\"\n[sim]\nduration = 1.0\nseed = 1\nduration = 2.0\n",
            5,
            "`duration` is set twice in `[sim]` (first at line 3)",
        ),
        // A key set as a value, then opened as an array of tables (tried as
        // a new user would: it was told as a bare duplicate key).
        (
            "cobot = \"scooter\"\n[plant]\nmass = 20.0\nwheels = 3\n\n[[plant.wheels]]\nx = 0.25\n",
            6,
            "`plant.wheels` is set as a value at line 4 and opened as a table here: one or the other",
        ),
        (
            "cobot = \"scooter\"\n[[obstacles]]\nshape = \"box\"\n[[obstacles]]\nshape = \"box\"\nshape = \"circle\"\n",
            6,
            "`shape` is set twice in `[[obstacles]]` (first at line 5)",
        ),
        // Rows of a multi-line array start with `[` and are no header; a
        // header's comment is not part of it.
        (
            "cobot = \"scooter\"\n[[fixtures.walls]] # the room\nmargin = 0.05\nvertices = [\n  [0.0, 0.0],\n  [1.0, 0.0],\n]\nmargin = 0.1\n",
            8,
            "`margin` is set twice in `[[fixtures.walls]]` (first at line 3)",
        ),
        (
            "cobot = \"scooter\"\n[sim] # first\nduration = 1.0\n[initial]\nconfig = [\n  [0.0],\n]\n[sim]\n",
            8,
            "the table `[sim]` is given twice (first at line 2)",
        ),
        // Windows line ends, and a character of two bytes before the key.
        (
            "cobot = \"scooter\"\r\n[sim]\r\nduration = 1.0 # 10 s, 1\u{b0}\r\ndt = 0.001\r\nduration = 2.0\r\n",
            5,
            "`duration` is set twice in `[sim]` (first at line 3)",
        ),
        // Inside an inline table, past a string holding `, a =` and an
        // array, and in a table inside one.
        (
            "cobot = \"scooter\"\n[plant]\nservo = { rate_limit = [1, 2], b = \"x, rate_limit = 3\", rate_limit = 4 }\n",
            3,
            "`rate_limit` is set twice in the inline table of `servo`: one value to a key",
        ),
        (
            "cobot = \"scooter\"\n[initial]\nsteering = { a = \"x\\\", b = }\", b = 'y\\', c = 2, c = 3 }\n",
            3,
            "`c` is set twice in the inline table of `steering`: one value to a key",
        ),
        (
            "cobot = \"scooter\"\nplant = { servo = { bandwidth = 1, \"bandwidth\" = 2 } }\n",
            2,
            "`servo.bandwidth` is set twice in the inline table of `plant`: one value to a key",
        ),
    ] {
        let shown = cobot::world::World::from_text("w.toml", text, &[])
            .unwrap_err()
            .to_string();
        let head = format!("w.toml:{line}: error: TOML syntax error: duplicate key: {says}");
        assert!(shown.starts_with(&head), "{shown}");
    }
}

/// What `w.toml` of `text`, which must be taken, warns of: `key: message`.
fn warnings(text: &str) -> Vec<String> {
    cobot::world::World::from_text("w.toml", text, &[])
        .unwrap_or_else(|e| panic!("refused: {e}"))
        .warnings
        .iter()
        .map(|w| format!("{}: {}", w.key, w.message))
        .collect()
}

/// What `w.toml` of `text` is refused with.
fn refusal(text: &str) -> String {
    cobot::world::World::from_text("w.toml", text, &[])
        .unwrap_err()
        .to_string()
}

/// A value of the wrong type is told in the world file's words, what was
/// expected and what was found, not in the parser's (`expected f64`).
#[test]
fn a_wrong_type_is_told_in_the_files_words() {
    let base = "cobot = \"scooter\"\n[operator]\nkind = \"script\"\nkeys = [[0.0, 1.0, 0.0, 0.0]]\n[sim]\n";
    for (line, says) in [
        ("duration = true", "sim.duration: wrong type: expected a number, found true"),
        ("duration = [1.0]", "sim.duration: wrong type: expected a number, found an array"),
        ("duration = { a = 1 }", "sim.duration: wrong type: expected a number, found a table"),
        ("seed = 1.5", "sim.seed: wrong type: expected a whole number, 0 or more, found the number 1.5"),
        ("seed = -3", "sim.seed: invalid value: expected a whole number, 0 or more, found the whole number -3"),
        ("seed = \"x\"", "sim.seed: wrong type: expected a whole number, 0 or more, found the string \"x\""),
        ("substeps = 2.5", "sim.substeps: wrong type: expected a whole number from 1 to 1000, found the number 2.5"),
        ("log_every = \"x\"", "sim.log_every: wrong type: expected a whole number, 1 or more, found the string \"x\""),
        ("duration = \"a, expected b\"", "sim.duration: wrong type: expected a number, found the string \"a, expected b\""),
    ] {
        let shown = refusal(&format!("{base}{line}\n"));
        assert!(shown.contains(&format!("w.toml:6: error: {says}")), "{line}: {shown}");
    }
}

/// A Scooter world whole but for its `[sim]` table, which it opens last
/// (line 13): a test appends the keys it checks.
const SCOOTER_TO_SIM: &str = "cobot = \"scooter\"\n[path]\nkind = \"line\"\npoint = [0.0, 0.0, 0.0]\ndirection = [1.0, 0.0, 0.0]\n[initial]\nconfig = [0.0, 0.0, 0.0]\ndirection = [1.0, 0.0, 0.0]\n[operator]\nkind = \"script\"\nkeys = [[0.0, 1.0, 0.0, 0.0]]\n[sim]\n";

/// A whole number with a range says the range, whether it is negative, zero
/// or too large, and is told with the file's other problems, all at once.
#[test]
fn a_whole_number_out_of_its_range_says_the_range() {
    let base = format!("{SCOOTER_TO_SIM}plant = \"physics\"\n");
    for (line, says) in [
        ("log_every = 0", "sim.log_every: must be at least 1 (got 0)"),
        (
            "log_every = -1",
            "sim.log_every: must be at least 1 (got -1)",
        ),
        (
            "substeps = 0",
            "sim.substeps: must be between 1 and 1000 (got 0)",
        ),
        (
            "substeps = -3",
            "sim.substeps: must be between 1 and 1000 (got -3)",
        ),
        (
            "substeps = 5000000000",
            "sim.substeps: must be between 1 and 1000 (got 5000000000)",
        ),
        (
            "delay = 10001",
            "sim.delay: must be between 0 and 10000 (got 10001)",
        ),
        (
            "delay = -1",
            "sim.delay: must be between 0 and 10000 (got -1)",
        ),
    ] {
        let shown = refusal(&format!("{base}{line}\n"));
        assert!(
            shown.contains(&format!("w.toml:14: error: {says}")),
            "{line}: {shown}"
        );
    }
    let shown = refusal(&format!("{base}log_every = -1\nsubsteps = 0\ndt = -1.0\n"));
    for says in [
        "w.toml:14: error: sim.log_every: must be at least 1 (got -1)",
        "w.toml:15: error: sim.substeps: must be between 1 and 1000 (got 0)",
        "w.toml:16: error: sim.dt: must be positive (got -1)",
    ] {
        assert!(shown.contains(says), "{says}: {shown}");
    }
    for ends in [
        "log_every = 1\nsubsteps = 1\ndelay = 0\n",
        "substeps = 1000\ndelay = 10000\n",
    ] {
        let fine = format!("{base}{ends}");
        if let Err(e) = cobot::world::World::from_text("w.toml", &fine, &[]) {
            panic!("the range's ends are refused: {e}");
        }
    }
    // The kinematic plant ignores the substeps, but not a count out of range.
    let kinematic = base.replace("plant = \"physics\"", "plant = \"kinematic\"");
    let shown = refusal(&format!("{kinematic}substeps = -3\n"));
    assert!(
        shown.contains("w.toml:14: error: sim.substeps: must be between 1 and 1000 (got -3)"),
        "{shown}"
    );
}

/// A duration that is not a whole number of steps is run to the nearest
/// whole number, and the check says so (a warning: the world runs), as it
/// does of a log step or a delay as long as the run; a step longer than the
/// duration says both in a form that reads (1e308, not 309 digits).
#[test]
fn a_duration_between_whole_steps_is_told() {
    let base = SCOOTER_TO_SIM;
    let said = warnings(&format!("{base}dt = 2.0\nduration = 3.0\n"));
    assert!(
        said.iter().any(|w| w.contains("sim.duration: 3 s is not a whole number of 2 s steps (sim.dt): the run takes 2 steps, 4 s")),
        "{said:?}"
    );
    let whole = warnings(&format!("{base}dt = 0.001\nduration = 8.0\n"));
    assert!(
        whole.iter().all(|w| !w.contains("whole number of")),
        "{whole:?}"
    );
    // A log step or a delay the run never reaches.
    let said = warnings(&format!(
        "{base}dt = 0.01\nduration = 1.0\nlog_every = 100\ndelay = 99\n"
    ));
    for says in [
        "sim.log_every: 100 is the run's 100 steps or more: the CSV and the recording log its first and last steps only",
        "sim.delay: a delay of 99 steps in a run of 100: the controller sees no reading taken after the start",
    ] {
        assert!(said.iter().any(|w| w == says), "{says}: {said:?}");
    }
    let long = refusal(&format!("{base}dt = 1e308\nduration = 3.0\n"));
    assert!(
        long.contains("sim.dt: is longer than sim.duration (1e308 s against 3 s)"),
        "{long}"
    );
}

/// A bare word where a value goes is told for what it is: values in an array
/// with no comma between, a second value after a key's, or a string without
/// its quotes (the parser says only "string values must be quoted").
#[test]
fn a_bare_word_is_told_for_what_it_is() {
    for (line, says) in [
        ("config = [1.5 0.0, 0.0]", "a comma is missing between `1.5` and `0.0` (values in an array are separated by commas)"),
        ("config = [0.0, 1.5 true]", "a comma is missing between `1.5` and `true`"),
        ("lambda = 2.0 extra", "`extra` follows the value `2.0`: one value to a key (a comment starts with `#`)"),
        ("lambda = big", "`big` is not a number, true or false: a string goes in quotes, \"big\""),
        ("lambda = big one", "`big one` is not a number, true or false: a string goes in quotes, \"big one\""),
        ("free = { mass = 2.0 extra }", "`extra` follows the value `2.0`: one value to a key"),
    ] {
        let shown = refusal(&format!("cobot = \"scooter\"\n[controller]\n{line}\n"));
        assert!(shown.starts_with("w.toml:3: error: TOML syntax error: string values must be quoted"), "{line}: {shown}");
        assert!(shown.contains(says), "{line}: {shown}");
    }
}

/// `[[x]]` where one table `[x]` goes is named as that, at the key, where
/// the parser's own words spoke of a number or a variant under `x.0`; a
/// problem inside an array of tables that is one stays where it is.
#[test]
fn an_array_of_tables_where_one_table_goes_is_named() {
    for (text, says) in [
        ("cobot = \"scooter\"\n[[controller]]\nlambda = 2.0\n", "w.toml:2: error: controller: is one table, `[controller]`, not an array of tables `[[controller]]`"),
        ("cobot = \"scooter\"\n[[controller]]\nlambda = \"x\"\n", "w.toml:2: error: controller: is one table"),
        ("cobot = \"scooter\"\n[[sim]]\nduration = 2.0\n", "w.toml:2: error: sim: is one table, `[sim]`"),
        ("cobot = \"scooter\"\n[[controller]]\nlambada = 2.0\n", "w.toml:2: error: controller: is one table"),
        ("cobot = \"scooter\"\n[[fixtures.free]]\nmass = 2.0\n", "w.toml:2: error: fixtures.free: is one table, `[fixtures.free]`"),
        ("cobot = \"scooter\"\n[[obstacles]]\nshape = \"box\"\nhalf_extents = \"x\"\ncenter = [0, 0]\n", "w.toml:4: error: obstacles.0.half_extents: wrong type: expected an array [...] of 2 values, found the string \"x\""),
    ] {
        let shown = refusal(text);
        assert!(shown.contains(says), "{text}: {shown}");
    }
}

/// A fixed array too long says how many values it takes (the parser says only
/// "expected fewer elements"), and a whole number past the file's range says
/// so (the parser speaks of i128 or u64).
#[test]
fn an_array_too_long_and_a_number_too_large_say_what_fits() {
    let long = refusal("cobot = \"scooter\"\n[[obstacles]]\nshape = \"box\"\nhalf_extents = [3.0, 0.5, 1.0]\ncenter = [0, 0]\n");
    assert!(
        long.contains(
            "w.toml:4: error: obstacles.0.half_extents: invalid length 3, expected 2 values"
        ),
        "{long}"
    );
    // Past i64 the parser says `as i128`; past u64's half, `u64 value`: both
    // are told alike, with the line, in the file's words.
    for number in ["99999999999999999999", "18446744073709551615"] {
        let big = refusal(&format!("cobot = \"scooter\"\n[sim]\nseed = {number}\n"));
        assert!(
            big.contains(&format!("w.toml:3: error: `seed = {number}`: the whole number is too large (whole numbers go up to 9223372036854775807")),
            "{big}"
        );
        assert!(!big.contains("i128") && !big.contains("u64"), "{big}");
    }
}
