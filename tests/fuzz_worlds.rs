//! Random and mutated TOML thrown at the parser, the validator and the builder:
//! every input gives a world or a list of problems, never a panic.

mod common;

use cobot::world::World;
use proptest::prelude::*;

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

fn try_world(text: &str) {
    if let Ok(w) = World::from_text("fuzz.toml", text, &[]) {
        let _ = w.build();
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn mutated_bundled_worlds_never_panic(which in 0usize..64, ops in prop::collection::vec((0usize..5000, 0u8..4, token()), 1..6)) {
        let base = cobot::world::bundled::WORLDS[which % cobot::world::bundled::WORLDS.len()].1;
        try_world(&mutate(base, &ops));
    }

    #[test]
    fn random_text_never_panics(text in "[ -~\n]{0,400}") {
        try_world(&text);
    }

    #[test]
    fn random_overrides_never_panic(which in 0usize..64, key in "(plant|model|path|controller|operator|sim|initial|metrics|fixtures|fixtures\\.walls\\.0|fixtures\\.guides\\.0|payload|obstacles\\.0)(\\.[a-z_0-9]{1,8}){0,3}", value in token()) {
        let base = cobot::world::bundled::WORLDS[which % cobot::world::bundled::WORLDS.len()].1;
        if let Ok(w) = World::from_text("fuzz.toml", base, &[(key, value)]) {
            let _ = w.build();
        }
    }
}

/// The runs themselves on mutated-but-valid worlds: a short run either completes or
/// stops with an error, and nothing it logged is NaN.
#[test]
fn short_runs_of_overridden_worlds_never_panic() {
    let overrides = [
        ("controller.lambda", "50"),
        ("controller.heading_gain", "1e6"),
        ("operator.speed", "1e3"),
        ("sim.dt", "0.5"),
        ("initial.sp", "1e9"),
    ];
    for (name, _) in cobot::world::bundled::WORLDS {
        for (k, v) in overrides {
            let mut set = vec![
                (k.to_string(), v.to_string()),
                ("sim.duration".to_string(), "1.0".to_string()),
            ];
            if k == "operator.speed" {
                set.push(("operator.profile".into(), "[[0.0, 1e3]]".into()));
            }
            let Ok(w) = World::from_text(name, common::bundled(name), &set) else {
                continue;
            };
            let Ok(s) = w.build() else { continue };
            match s {
                cobot::world::AnyScenario::Jib(s) => check(common::run(&s)),
                cobot::world::AnyScenario::Scooter(s) => check(common::run(&s)),
                cobot::world::AnyScenario::Unicycle(s) => check(common::run(&s)),
            }
        }
    }
}

fn check<const N: usize, const C: usize>(
    r: Result<cobot::sim::MemorySink<N, C>, (cobot::sim::RunError, cobot::sim::MemorySink<N, C>)>,
) {
    let sink = match r {
        Ok(s) => s,
        Err((_, s)) => s,
    };
    for row in &sink.rows {
        assert!(
            row.config.iter().all(|v| v.is_finite()),
            "a NaN was logged at t = {}",
            row.time
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Random walls (polygons of 3 to 6 random vertices, or circles, forbidding
    /// inside or outside) and a random push that turns once, on Scooter (guarding its
    /// outline) and the jib: a world is refused with its reasons, or runs to the end
    /// without a panic, a NaN or a control failure; and where no wheel skidded, no
    /// guarded point is ever pushed through a wall (2 cm). The 5 mm precision of a
    /// wall holds where its `max_accel` suffices (tests/fixtures.rs); random pushes
    /// can ask for more: the deepest found without a skid, in thousands of cases,
    /// is 5.9 mm, circling a 0.31 m obstacle at 1.2 m/s (4.6 m/s^2 against 3).
    #[test]
    fn random_fixtures_and_pushes_run_and_hold_within_the_grip(
        jib in any::<bool>(),
        verts in prop::collection::vec((-1.5..1.5f64, -1.5..1.5f64), 3..7),
        circle in any::<bool>(),
        radius in 0.01..1.0f64,
        corner in 0.01..0.3f64,
        outside in any::<bool>(),
        push in (-20.0..20.0f64, -20.0..20.0f64, -1.0..1.0f64),
        turn in (-20.0..20.0f64, -20.0..20.0f64),
    ) {
        let name = if jib { "jib_wall" } else { "scooter_wall" };
        let shape = if circle {
            format!("shape = \"circle\"\ncenter = [{}, {}]\nradius = {radius}", verts[0].0, verts[0].1)
        } else {
            let v: Vec<String> = verts.iter().map(|(x, y)| format!("[{x}, {y}]")).collect();
            format!("shape = \"polygon\"\nvertices = [{}]\ncorner_radius = {corner}", v.join(", "))
        };
        let keys = if jib {
            format!("[[0.0, {}, {}], [1.0, {}, {}], [2.0, {}, {}]]", push.0, push.1, turn.0, turn.1, push.0, push.1)
        } else {
            format!("[[0.0, {}, {}, {}], [1.0, {}, {}, 0.0], [2.0, {}, {}, 0.0]]", push.0, push.1, push.2, turn.0, turn.1, push.0, push.1)
        };
        let base = common::bundled(name);
        let start = base.find("[[fixtures.walls]]").unwrap();
        let end = base[start..].find("[operator]").unwrap() + start;
        let text = format!("{}[[fixtures.walls]]\n{shape}\nforbid = \"{}\"\n{}\n{}", &base[..start], if outside { "outside" } else { "inside" }, if jib { "" } else { "outline = true" }, &base[end..]);
        let set = vec![("operator.keys".to_string(), keys), ("sim.duration".to_string(), "3.0".to_string())];
        if let Ok(w) = World::from_text(name, &text, &set) {
            match w.build() {
                Ok(cobot::world::AnyScenario::Jib(s)) => hold_within_grip(common::run(&s)),
                Ok(cobot::world::AnyScenario::Scooter(s)) => hold_within_grip(common::run(&s)),
                _ => {}
            }
        }
    }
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
    let skidded = sink
        .events
        .iter()
        .any(|e| matches!(e, cobot::sim::Event::Skid { .. }));
    let deepest = sink.rows.iter().map(|r| r.penetration).fold(0.0, f64::max);
    assert!(
        skidded || deepest < 2e-2,
        "{deepest} m into a wall without a skid"
    );
}
