//! Random and mutated TOML thrown at the parser, the validator and the builder:
//! every input gives a world or a list of problems, never a panic. Each test
//! counts what it accepted and refused, and asserts both and what an accepted
//! world does.

use crate::common;

use cobot::world::World;
use proptest::prelude::*;
use proptest::test_runner::{TestCaseError, TestRunner};
use std::cell::Cell;

fn mutate(base: &str, ops: &[(usize, u8, String)]) -> String {
    let mut s = base.as_bytes().to_vec();
    for (pos, kind, text) in ops {
        if s.is_empty() {
            break;
        }
        let p = pos % s.len();
        match kind % 4 {
            0 => {
                let end = (p + text.len().max(1)).min(s.len());
                s.drain(p..end);
            }
            1 => {
                s.splice(p..p, text.bytes());
            }
            2 => {
                // Replace a number-ish run with the text.
                let end = s[p..]
                    .iter()
                    .position(|b| !(b.is_ascii_digit() || *b == b'.' || *b == b'-'))
                    .map_or(s.len(), |e| p + e);
                s.splice(p..end, text.bytes());
            }
            _ => {
                let line_start = s[..p]
                    .iter()
                    .rposition(|&b| b == b'\n')
                    .map_or(0, |i| i + 1);
                let line_end = s[p..]
                    .iter()
                    .position(|&b| b == b'\n')
                    .map_or(s.len(), |e| p + e);
                s.drain(line_start..line_end);
            }
        }
    }
    String::from_utf8_lossy(&s).into_owned()
}

fn token() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("0".to_string()),
        Just("-0.0".to_string()),
        Just("1e308".to_string()),
        Just("-1e-320".to_string()),
        Just("[]".to_string()),
        Just("[1.0]".to_string()),
        Just("[[0.0, 1.0], [0.0, 2.0]]".to_string()),
        Just("{}".to_string()),
        Just("\"x\"".to_string()),
        Just("[[plant.wheels]]\n".to_string()),
        Just("\n[path]\n".to_string()),
        "[ -~]{0,12}",
        (-1e6..1e6f64).prop_map(|v| v.to_string()),
    ]
}

/// What a fuzz test saw: worlds accepted (and what they did) and refused.
#[derive(Default, Debug)]
struct Tally {
    accepted: Cell<usize>,
    refused: Cell<usize>,
    ran: Cell<usize>,
    /// Accepted worlds whose few steps failed with a reason.
    failed: Cell<usize>,
}

impl Tally {
    fn bump(c: &Cell<usize>) {
        c.set(c.get() + 1);
    }
}

/// A runner that replays the regressions file's seeds first, as `proptest!` does,
/// then draws from a fixed seed: every run of the suite tries the same worlds.
fn runner(cases: u32) -> TestRunner {
    let mut config = ProptestConfig::with_cases(cases);
    config.source_file = Some(file!());
    let rng = proptest::test_runner::TestRng::deterministic_rng(config.rng_algorithm);
    TestRunner::new_with_rng(config, rng)
}

/// A text through the parser, the validator and the builder. Refused: a problem
/// list naming the file, each problem with a message. Accepted: a world that
/// builds also takes 20 steps, and what it logs is finite.
fn try_world(tally: &Tally, text: &str, set: &[(String, String)]) -> Result<(), TestCaseError> {
    let refused = |e: cobot::world::WorldError| {
        prop_assert!(!e.problems.is_empty());
        prop_assert!(e.problems.iter().all(|p| !p.message.is_empty()));
        prop_assert!(e.to_string().contains("fuzz.toml"), "{e}");
        Tally::bump(&tally.refused);
        Ok(())
    };
    let w = match World::from_text("fuzz.toml", text, set) {
        Ok(w) => w,
        Err(e) => return refused(e),
    };
    let s = match w.build() {
        Ok(s) => s,
        Err(e) => return refused(e),
    };
    Tally::bump(&tally.accepted);
    let steps = |settings: &cobot::sim::SimSettings| {
        let mut short = *settings;
        short.duration = short.dt * 20.0;
        short
    };
    let (finite, failure) = cobot::each_scenario!(s, s => few_steps(&s, &steps(&s.settings)));
    prop_assert!(finite, "an accepted world logged a NaN");
    if let Some(e) = failure {
        // A run may fail (a singular pose the drawn values lead to), saying why.
        prop_assert!(!e.is_empty(), "a run failed without a reason");
        Tally::bump(&tally.failed);
    }
    Tally::bump(&tally.ran);
    Ok(())
}

/// Runs a scenario for a few steps: whether every logged configuration is
/// finite, and the run's failure in words, if it failed.
fn few_steps<A: cobot::plant::Physical<N, C>, const N: usize, const C: usize>(
    s: &cobot::world::Scenario<A, N, C>,
    settings: &cobot::sim::SimSettings,
) -> (bool, Option<String>) {
    let mut sink = cobot::sim::MemorySink::default();
    let failure = s
        .run(settings, &mut sink, None)
        .err()
        .map(|e| e.to_string());
    let finite = sink.rows.iter().all(|r| {
        r.config
            .iter()
            .chain(r.steering_rate.iter())
            .all(|v| v.is_finite())
    });
    (finite, failure)
}

#[test]
fn mutated_bundled_worlds_are_accepted_or_refused_never_a_panic() {
    let tally = Tally::default();
    let strategy = (
        0usize..64,
        prop::collection::vec((0usize..5000, 0u8..4, token()), 1..6),
    );
    runner(400)
        .run(&strategy, |(which, ops)| {
            let base = cobot::world::bundled::WORLDS[which % cobot::world::bundled::WORLDS.len()].1;
            try_world(&tally, &mutate(base, &ops), &[])
        })
        .unwrap();
    eprintln!("mutated worlds: {tally:?}");
    // Most mutations break a world; a good share (whitespace, comments, values
    // still in range) leave it valid, and those run.
    assert!(tally.refused.get() >= 100, "{tally:?}");
    assert!(tally.accepted.get() >= 15, "{tally:?}");
    assert_eq!(tally.ran.get(), tally.accepted.get());
}

#[test]
fn random_text_is_refused_with_its_problems_never_a_panic() {
    let tally = Tally::default();
    runner(400)
        .run(&"[ -~\n]{0,400}", |text| try_world(&tally, &text, &[]))
        .unwrap();
    eprintln!("random text: {tally:?}");
    // Random text is not a world (no `cobot` key, among others).
    assert!(tally.refused.get() >= 400, "{tally:?}");
    assert_eq!(tally.accepted.get(), 0, "{tally:?}");
}

#[test]
fn random_overrides_are_accepted_or_refused_never_a_panic() {
    let tally = Tally::default();
    // Keys the worlds have (on some of them), and random ones.
    let known = prop::sample::select(vec![
        "controller.lambda",
        "controller.heading_gain",
        "controller.min_alignment",
        "sim.dt",
        "sim.duration",
        "sim.seed",
        "sim.delay",
        "operator.speed",
        "operator.gain",
        "plant.rho",
        "plant.mass",
        "plant.wheels.0.mu",
        "plant.wheels.1.steering_offset",
        "model.rho",
        "model.wheels.2.x",
        "initial.sp",
        "metrics.settle_tolerance",
        "noise.config",
        "payload.mass",
        "obstacles.0.mu",
        "fixtures.walls.0.radius",
    ])
    .prop_map(str::to_string);
    let random = "(plant|model|path|controller|operator|sim|initial|metrics|fixtures|fixtures\\.walls\\.0|fixtures\\.guides\\.0|payload|obstacles\\.0)(\\.[a-z_0-9]{1,8}){0,3}";
    let value = prop_oneof![token(), (0.001..10.0f64).prop_map(|v| v.to_string())];
    let strategy = (
        0usize..64,
        prop_oneof![known, random.prop_map(|k| k)],
        value,
    );
    runner(400)
        .run(&strategy, |(which, key, value)| {
            let base = cobot::world::bundled::WORLDS[which % cobot::world::bundled::WORLDS.len()].1;
            try_world(&tally, base, &[(key, value)])
        })
        .unwrap();
    eprintln!("random overrides: {tally:?}");
    // A random key is unknown (refused); a known key with a value in its range
    // on a world that has it is accepted.
    assert!(tally.refused.get() >= 200, "{tally:?}");
    assert!(tally.accepted.get() >= 30, "{tally:?}");
    assert_eq!(tally.ran.get(), tally.accepted.get());
}

/// The runs themselves on overridden worlds: extreme gains, speeds, steps and
/// starts either are refused with their key, or run: to the end, or to an error
/// that names a time within the run; nothing logged is NaN, and a completed run
/// logs its last step.
#[test]
fn short_runs_of_overridden_worlds_complete_or_stop_with_an_error() {
    let overrides = [
        ("controller.lambda", "50"),
        ("controller.heading_gain", "1e6"),
        ("operator.speed", "1e3"),
        ("sim.dt", "0.5"),
        ("initial.sp", "1e9"),
    ];
    let (mut refused, mut completed, mut failed) = (0, 0, 0);
    for (name, _) in cobot::world::bundled::WORLDS {
        for (k, v) in overrides {
            let mut set = vec![
                (k.to_string(), v.to_string()),
                ("sim.duration".to_string(), "1.0".to_string()),
            ];
            if k == "operator.speed" {
                set.push(("operator.profile".into(), "[[0.0, 1e3]]".into()));
            }
            let built = World::from_text(name, common::bundled(name), &set).and_then(|w| w.build());
            let Ok(s) = built else {
                refused += 1;
                continue;
            };
            let ended = cobot::each_scenario!(s, s => check(common::run(&s), 1.0));
            if ended {
                completed += 1;
            } else {
                failed += 1;
            }
        }
    }
    eprintln!("overridden runs: {refused} refused, {completed} completed, {failed} failed");
    let worlds = cobot::world::bundled::WORLDS.len();
    assert_eq!(refused + completed + failed, 5 * worlds);
    // 1e3 m/s pushes are refused everywhere they apply; a lambda of 50 and a
    // heading gain of 1e6 run on most worlds.
    assert!(refused >= worlds, "{refused} refused");
    assert!(completed >= worlds, "{completed} completed");
}

/// Whether a run completed (else it stopped with an error within the run); what it
/// logged is finite either way.
fn check<const N: usize, const C: usize>(
    r: Result<cobot::sim::MemorySink<N, C>, (cobot::sim::RunError, cobot::sim::MemorySink<N, C>)>,
    duration: f64,
) -> bool {
    let (sink, completed) = match r {
        Ok(s) => (s, true),
        Err((e, s)) => {
            let msg = e.to_string();
            assert!(
                msg.starts_with("at t = ") || msg.starts_with("building"),
                "{msg}"
            );
            (s, false)
        }
    };
    for row in &sink.rows {
        assert!(
            row.config
                .iter()
                .chain(row.steering_rate.iter())
                .all(|v| v.is_finite()),
            "a NaN was logged at t = {}",
            row.time
        );
    }
    if completed {
        let last = sink
            .rows
            .last()
            .expect("a completed run logs its last step");
        assert!(
            (last.time - duration).abs() < 1e-9 || last.time <= duration,
            "{}",
            last.time
        );
    }
    completed
}

/// Random walls (polygons of 3 to 6 random vertices, or circles, forbidding
/// inside or outside) and a random push that turns once, on Scooter (guarding its
/// outline) and the jib: a world is refused with its reasons, or runs to the end
/// without a panic, a NaN or a control failure; and where no wheel skidded, no
/// guarded point is ever pushed through a wall (2 cm). The 5 mm precision of a
/// wall holds where its `max_accel` suffices (tests/suite/fixtures.rs); random pushes
/// can ask for more: the deepest found without a skid, in thousands of cases,
/// is 5.9 mm, circling a 0.31 m obstacle at 1.2 m/s (4.6 m/s^2 against 3).
#[test]
fn random_fixtures_and_pushes_run_and_hold_within_the_grip() {
    let tally = Tally::default();
    let strategy = (
        any::<bool>(),
        prop::collection::vec((-1.5..1.5f64, -1.5..1.5f64), 3..7),
        (any::<bool>(), 0.01..1.0f64, 0.01..0.3f64, any::<bool>()),
        (-20.0..20.0f64, -20.0..20.0f64, -1.0..1.0f64),
        (-20.0..20.0f64, -20.0..20.0f64),
    );
    runner(160)
        .run(
            &strategy,
            |(jib, verts, (circle, radius, corner, outside), push, turn)| {
                let name = if jib { "jib_wall" } else { "scooter_wall" };
                let shape = if circle {
                    format!(
                        "shape = \"circle\"\ncenter = [{}, {}]\nradius = {radius}",
                        verts[0].0, verts[0].1
                    )
                } else {
                    let v: Vec<String> = verts.iter().map(|(x, y)| format!("[{x}, {y}]")).collect();
                    format!(
                        "shape = \"polygon\"\nvertices = [{}]\ncorner_radius = {corner}",
                        v.join(", ")
                    )
                };
                let keys = if jib {
                    format!(
                        "[[0.0, {}, {}], [1.0, {}, {}], [2.0, {}, {}]]",
                        push.0, push.1, turn.0, turn.1, push.0, push.1
                    )
                } else {
                    format!(
                        "[[0.0, {}, {}, {}], [1.0, {}, {}, 0.0], [2.0, {}, {}, 0.0]]",
                        push.0, push.1, push.2, turn.0, turn.1, push.0, push.1
                    )
                };
                let base = common::bundled(name);
                let start = base.find("[[fixtures.walls]]").unwrap();
                let end = base[start..].find("[operator]").unwrap() + start;
                let text = format!(
                    "{}[[fixtures.walls]]\n{shape}\nforbid = \"{}\"\n{}\n{}",
                    &base[..start],
                    if outside { "outside" } else { "inside" },
                    if jib { "" } else { "outline = true" },
                    &base[end..]
                );
                let set = vec![
                    ("operator.keys".to_string(), keys),
                    ("sim.duration".to_string(), "3.0".to_string()),
                ];
                // A wall the start is inside of (or a degenerate polygon) is refused.
                match World::from_text(name, &text, &set).and_then(|w| w.build()) {
                    Ok(cobot::world::AnyScenario::Jib(s)) => hold_within_grip(common::run(&s)),
                    Ok(cobot::world::AnyScenario::Scooter(s)) => hold_within_grip(common::run(&s)),
                    Ok(_) => unreachable!("a jib or Scooter world"),
                    Err(e) => {
                        assert!(!e.problems.is_empty());
                        Tally::bump(&tally.refused);
                        return Ok(());
                    }
                }
                Tally::bump(&tally.accepted);
                Ok(())
            },
        )
        .unwrap();
    eprintln!("random fixtures: {tally:?}");
    assert!(
        tally.accepted.get() >= 16 && tally.refused.get() >= 4,
        "{tally:?}"
    );
}

fn hold_within_grip<const N: usize, const C: usize>(
    r: Result<cobot::sim::MemorySink<N, C>, (cobot::sim::RunError, cobot::sim::MemorySink<N, C>)>,
) {
    let sink = match r {
        Ok(s) => s,
        Err((e, _)) => panic!("a fixture run failed: {e}"),
    };
    assert!(
        sink.rows.iter().all(|r| r
            .config
            .iter()
            .chain(r.steering_rate.iter())
            .all(|v| v.is_finite())),
        "a NaN was logged"
    );
    // A wall holds within the grip: until the wheels first skid, nothing goes
    // more than 1 cm into it (the worst seen, 5.9 mm, circles a small obstacle
    // faster than the wall's max_accel turns).
    let first_skid = sink
        .events
        .iter()
        .filter_map(|e| match e {
            cobot::sim::Event::Skid { time, .. } => Some(*time),
            _ => None,
        })
        .fold(f64::INFINITY, f64::min);
    let deepest = sink
        .rows
        .iter()
        .filter(|r| r.time < first_skid)
        .map(|r| r.penetration)
        .fold(0.0, f64::max);
    assert!(
        deepest < 1e-2,
        "{deepest} m into a wall before any skid (first at {first_skid} s)"
    );
    // No chatter on random walls either (the bundled worlds' invariant).
    common::chatter::assert_none("a random wall", &sink.rows);
}

/// Random people on the fixture study: stiffness, damping, growth, hand, force
/// cap, delay and targets, some outside their rules. A refused person names
/// `operator`; an accepted one runs 2 s to the end or to an error that names a
/// time, logs nothing non-finite, never gives more than its `max_force`, and is
/// never pushed by the cobot (the passivity margin stays at or above zero, to
/// rounding).
#[test]
fn random_people_are_refused_by_key_or_run_passively() {
    let tally = Tally::default();
    let strategy = (
        (
            -100.0..5000.0f64,
            -10.0..200.0f64,
            -1.0..50.0f64,
            -1.0..10.0f64,
        ),
        (-10.0..1000.0f64, -0.05..0.3f64, 0usize..3),
        (
            (-3.0..3.0f64, -3.0..3.0f64),
            (-0.5..4.0f64, -2.0..1.0f64),
            any::<bool>(),
        ),
    );
    let (ended, failed) = (Cell::new(0usize), Cell::new(0usize));
    let worst = Cell::new(0.0f64);
    runner(120)
        .run(
            &strategy,
            |((k, b, growth, hand), (max_force, delay, world), (to, (time, after), speed))| {
                let name = ["study_free", "study_guide", "study_walls"][world];
                let timing = if speed { "speed" } else { "duration" };
                let set: Vec<(String, String)> = [
                    ("operator.stiffness", k.to_string()),
                    ("operator.damping", b.to_string()),
                    ("operator.stiffness_growth", growth.to_string()),
                    ("operator.hand_mass", hand.to_string()),
                    ("operator.max_force", max_force.to_string()),
                    ("operator.delay", delay.to_string()),
                    ("operator.targets.1.to", format!("[{}, {}]", to.0, to.1)),
                    ("operator.targets.1.after", after.to_string()),
                    ("sim.duration", "2.0".to_string()),
                ]
                .into_iter()
                .map(|(k, v)| (k.to_string(), v))
                .chain(std::iter::once((
                    format!("operator.targets.0.{timing}"),
                    time.to_string(),
                )))
                .collect();
                // A speed replaces the duration: drop the file's.
                let text = if speed {
                    common::bundled(name).replacen("duration = 3.0\n", "", 1)
                } else {
                    common::bundled(name).to_string()
                };
                let s = match World::from_text(name, &text, &set).and_then(|w| w.build()) {
                    Ok(cobot::world::AnyScenario::Scooter(s)) => s,
                    Ok(_) => unreachable!("the study is Scooter's"),
                    Err(e) => {
                        prop_assert!(!e.problems.is_empty());
                        prop_assert!(
                            e.problems.iter().all(|p| p.key.starts_with("operator")),
                            "{e}"
                        );
                        Tally::bump(&tally.refused);
                        return Ok(());
                    }
                };
                Tally::bump(&tally.accepted);
                let run = common::run(&s);
                let rows = match &run {
                    Ok(sink) => {
                        Tally::bump(&ended);
                        &sink.rows
                    }
                    Err((e, sink)) => {
                        prop_assert!(e.to_string().starts_with("at t = "), "{e}");
                        Tally::bump(&failed);
                        &sink.rows
                    }
                };
                // Passive within the step's accuracy (docs/physics.md,
                // "Invariants": 1e-6 of the largest kinetic energy so far, nothing
                // rescales the energy), plus what a stop costs the bookkeeping: where
                // the motion stops and turns back within a step (a reversal), the
                // step's work at its mean velocity can miss by up to the kinetic
                // energy one step of the pull gives the chassis, (F dt)^2 / (2 m).
                let events = match &run {
                    Ok(sink) => &sink.events,
                    Err((_, sink)) => &sink.events,
                };
                let stops = events
                    .iter()
                    .filter(|e| matches!(e, cobot::sim::Event::Reversal { .. }))
                    .count();
                let pull = rows
                    .iter()
                    .map(|r| r.hand.force[0].hypot(r.hand.force[1]))
                    .fold(0.0, f64::max);
                let reversals = stops as f64 * (pull * 1e-3).powi(2) / (2.0 * 20.0);
                let mut largest = 0.0f64;
                for r in rows {
                    largest = largest.max(r.plant.kinetic_energy);
                    let bound = 1e-9 + common::MARGIN_SHARE * largest + reversals;
                    let f = r.hand.force[0].hypot(r.hand.force[1]);
                    prop_assert!(r.config.iter().all(|v| v.is_finite()) && f.is_finite());
                    prop_assert!(f <= max_force * (1.0 + 1e-12), "{f} N over {max_force}");
                    prop_assert!(
                        r.passivity_margin >= -bound,
                        "margin {} J at t = {} with {stops} stops under {pull} N",
                        r.passivity_margin,
                        r.time
                    );
                    if r.passivity_margin < 0.0 {
                        worst.set(worst.get().max(-r.passivity_margin / bound));
                    }
                }
                Ok(())
            },
        )
        .unwrap();
    eprintln!(
        "random people: {tally:?}; {} ran to the end, {} stopped with an error; the worst margin below zero is {:.1e} of its bound",
        ended.get(),
        failed.get(),
        worst.get()
    );
    assert!(
        tally.accepted.get() >= 20 && tally.refused.get() >= 20,
        "{tally:?}"
    );
    assert_eq!(ended.get() + failed.get(), tally.accepted.get());
}

/// A serial arm's own keys, overridden at random on the two bundled arms (and on
/// the physics plant): each world is refused with its problems or builds, and
/// its short run logs nothing that is not finite.
#[test]
fn random_arm_overrides_are_accepted_or_refused_never_a_panic() {
    let tally = Tally::default();
    // Each key with values near its range (and the tokens that break anything).
    let number = |a: f64, b: f64| (a..b).prop_map(|v| v.to_string()).boxed();
    let pair = |a: f64, b: f64| {
        (a..b, a..b)
            .prop_map(|(x, y)| format!("[{x}, {y}]"))
            .boxed()
    };
    let joints = (0usize..5, 0usize..5)
        .prop_map(|(j, k)| format!("[{j}, {k}]"))
        .boxed();
    let keyed = prop_oneof![
        number(0.1, 0.8).prop_map(|v| ("joints.0.length".to_string(), v)),
        number(-3.0, 3.0).prop_map(|v| ("joints.1.start".to_string(), v)),
        number(-1.0, 1.0).prop_map(|v| ("joints.3.start".to_string(), v)),
        number(0.1, 5.0).prop_map(|v| ("joints.0.mass".to_string(), v)),
        number(0.3, 0.5).prop_map(|v| ("model.joints.1.length".to_string(), v)),
        pair(-3.0, 3.0).prop_map(|v| ("cvts.1.advantage".to_string(), v)),
        pair(0.5, 2.0).prop_map(|v| ("model.cvts.0.advantage".to_string(), v)),
        joints
            .clone()
            .prop_map(|v| ("cvts.0.joints".to_string(), v)),
        joints.prop_map(|v| ("cvts.2.joints".to_string(), v)),
        prop::sample::select(vec!["\"planar\"", "\"planar_pose\"", "\"scara\""])
            .prop_map(|v| ("task".to_string(), v.to_string())),
        prop::sample::select(vec!["\"revolute\"", "\"prismatic\""])
            .prop_map(|v| ("joints.2.kind".to_string(), v.to_string())),
        prop::sample::select(vec![
            "[0.0, 0.0, 1.0]",
            "[0.0, 0.0, -1.0]",
            "[1.0, 0.0, 0.0]",
            "[0.6, 0.0, -0.8]"
        ])
        .prop_map(|v| ("joints.2.axis".to_string(), v.to_string())),
        (-0.2..0.2f64, -0.2..0.2f64)
            .prop_map(|(x, y)| ("plant.base".to_string(), format!("[{x}, {y}, 0.0]"))),
    ];
    let broken = (
        prop::sample::select(vec![
            "task",
            "joints.0.length",
            "joints.1.link",
            "joints.2.axis",
            "cvts.0.joints",
            "cvts.1.advantage",
            "initial.config",
            "path.theta",
        ])
        .prop_map(str::to_string),
        token(),
    );
    let set = prop_oneof![3 => keyed, 1 => broken];
    let strategy = (any::<bool>(), any::<bool>(), set);
    runner(300)
        .run(&strategy, |(four, physics, (key, value))| {
            let base = common::bundled(if four { "arm4_paper" } else { "arm3_line" });
            let mut set = vec![(key, value)];
            if physics {
                set.push(("sim.plant".into(), "physics".into()));
            }
            try_world(&tally, base, &set)
        })
        .unwrap();
    eprintln!("random arm overrides: {tally:?}");
    assert!(
        tally.accepted.get() + tally.refused.get() >= 300,
        "{tally:?}"
    );
    assert!(tally.refused.get() >= 60, "{tally:?}");
    assert!(tally.accepted.get() >= 60, "{tally:?}");
    assert_eq!(tally.ran.get(), tally.accepted.get());
}

/// Random obstacles (boxes and balls, fixed or moving, anywhere ahead) and a
/// random push on Scooter in free mode: a world is refused with its reasons
/// (a start inside an obstacle, moving obstacles inside each other), or runs to
/// the end with every value finite, passively within the step's accuracy
/// (docs/physics.md, "Invariants"), and without chatter.
#[test]
fn random_obstacles_and_pushes_run_passively_and_without_chatter() {
    let tally = Tally::default();
    let obstacle = (
        any::<bool>(),
        (-1.5..1.5f64, 0.2..2.0f64, -1.0..1.0f64),
        (0.05..0.5f64, 0.05..0.5f64),
        prop::option::of(0.5..50.0f64),
        0.0..0.8f64,
    );
    let strategy = (
        prop::collection::vec(obstacle, 1..4),
        (-20.0..20.0f64, 0.0..30.0f64, -2.0..2.0f64),
    );
    runner(60)
        .run(&strategy, |(obstacles, push)| {
            let mut text = common::PUSH_INTO_BOX.replace(
                "[[obstacles]]\nshape = \"box\"\nhalf_extents = [1.0, 0.25]\ncenter = [0.0, 0.75]\n",
                "",
            );
            for (ball, (x, y, angle), (a, b), mass, mu) in &obstacles {
                let shape = if *ball {
                    format!("shape = \"ball\"\nradius = {a}")
                } else {
                    format!("shape = \"box\"\nhalf_extents = [{a}, {b}]\nangle = {angle}")
                };
                let mass = mass.map_or(String::new(), |m| format!("mass = {m}\nfloor_mu = 0.1\n"));
                text.push_str(&format!(
                    "\n[[obstacles]]\n{shape}\ncenter = [{x}, {y}]\nmu = {mu}\n{mass}"
                ));
            }
            let keys = format!(
                "[[0.0, {}, {}, {}], [2.0, {}, {}, {}]]",
                push.0, push.1, push.2, push.0, push.1, push.2
            );
            let set = vec![
                ("operator.keys".to_string(), keys),
                ("sim.duration".to_string(), "2.0".to_string()),
            ];
            let s = match World::from_text("obstacles.toml", &text, &set).and_then(|w| w.build()) {
                Ok(cobot::world::AnyScenario::Scooter(s)) => s,
                Ok(_) => unreachable!("a Scooter world"),
                Err(e) => {
                    prop_assert!(!e.problems.is_empty());
                    Tally::bump(&tally.refused);
                    return Ok(());
                }
            };
            Tally::bump(&tally.accepted);
            let sink = common::run(&s).map_err(|(e, _)| TestCaseError::fail(format!("{e}")))?;
            let mut largest = 0.0f64;
            for r in &sink.rows {
                prop_assert!(r.config.iter().chain(r.steering_rate.iter()).all(|v| v.is_finite()));
                largest = largest.max(r.plant.kinetic_energy);
                prop_assert!(
                    r.passivity_margin >= -(1e-9 + common::MARGIN_SHARE * largest),
                    "margin {} J at t = {} (largest kinetic energy {largest} J)",
                    r.passivity_margin,
                    r.time
                );
            }
            if let Some(w) = common::chatter::of_rows(&sink.rows) {
                // A contact that makes and breaks every few steps marks every row
                // as near an event and hides from the measure: most of a run must
                // be measurable (the least of these cases: 0.69 of its steps).
                prop_assert!(w.measured >= 0.3, "only {:.3} of the steps measurable: events every few steps", w.measured);
                prop_assert!(!w.breaks(), "chatter on CVT {}: {:.3} alternate, p95 {:.3} rad/s from t = {:.3} s", w.column, w.share, w.p95, w.from);
            }
            Ok(())
        })
        .unwrap();
    eprintln!("random obstacles: {tally:?}");
    assert!(
        tally.accepted.get() >= 20 && tally.refused.get() >= 1,
        "{tally:?}"
    );
}
