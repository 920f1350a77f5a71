//! Helpers shared by the integration tests.
#![allow(dead_code)]

pub mod apt;
pub mod chatter;
pub mod cli;
pub mod fixtures;
pub mod live;
pub mod python;

use cobot::sim::{MemorySink, RunError, StepRow};
use cobot::world::{AnyScenario, Scenario, World};

/// Scooter in free mode (no wall, no guide) moving sideways (+y, heading 0) into a
/// fixed box whose face is at y = 0.5, pushed along its motion with 10 N.
/// The least passivity margin every run keeps, as a share of the largest
/// kinetic energy it had so far: the step's own accuracy at 1 ms
/// (docs/physics.md, "Invariants").
pub const MARGIN_SHARE: f64 = 1e-6;

pub const PUSH_INTO_BOX: &str = r#"
cobot = "scooter"
[path]
kind = "line"
point = [0.0, 0.0, 0.0]
direction = [0.0, 1.0, 0.0]
[fixtures.free]
mass = 20.0
[[obstacles]]
shape = "box"
half_extents = [1.0, 0.25]
center = [0.0, 0.75]
[operator]
kind = "script"
frame = "world"
keys = [[0.0, 0.0, 10.0, 0.0], [5.0, 0.0, 10.0, 0.0]]
[sim]
plant = "physics"
duration = 5.0
[initial]
config = [0.0, 0.0, 0.0]
direction = [0.0, 1.0, 0.0]
"#;

/// The jib's cart (10 kg along the boom) pushed outward with 10 N into a ball of
/// 5 kg and radius 0.1 m resting on the floor at (1.9, 0): the contact's normal
/// runs through the ball's centre, so the two move off together at
/// `a = (F - mu_f m g) / (m_c + m)`, the contact carrying `m a + mu_f m g`.
pub const JIB_PUSHES_BALL: &str = r#"
cobot = "jib"
[plant]
boom_length = 5.0
[path]
kind = "line"
point = [1.5, 0.0]
direction = [1.0, 0.0]
[fixtures.free]
mass = 10.0
[[obstacles]]
shape = "ball"
radius = 0.1
center = [1.9, 0.0]
mass = 5.0
[operator]
kind = "script"
frame = "world"
keys = [[0.0, 10.0, 0.0], [3.0, 10.0, 0.0]]
[sim]
plant = "physics"
duration = 3.0
[initial]
config = [1.5, 0.0]
direction = [1.0, 0.0]
"#;

pub fn bundled(name: &str) -> &'static str {
    cobot::world::bundled::WORLDS
        .iter()
        .find(|(n, _)| *n == name)
        .unwrap_or_else(|| panic!("no bundled world {name}"))
        .1
}

pub fn world(name: &str, set: &[(&str, &str)]) -> World {
    let set: Vec<(String, String)> = set
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    World::from_text(&format!("<bundled {name}>"), bundled(name), &set)
        .unwrap_or_else(|e| panic!("{e}"))
}

pub fn scenario(name: &str, set: &[(&str, &str)]) -> AnyScenario {
    world(name, set).build().unwrap_or_else(|e| panic!("{e}"))
}

/// A bundled Scooter world's scenario.
pub fn scooter(name: &str, set: &[(&str, &str)]) -> Scenario<cobot::cobot::Scooter, 3, 3> {
    match scenario(name, set) {
        AnyScenario::Scooter(s) => s,
        _ => panic!("{name} is not a Scooter world"),
    }
}

/// A bundled jib world's scenario.
pub fn jib(name: &str, set: &[(&str, &str)]) -> Scenario<cobot::cobot::Jib, 2, 1> {
    match scenario(name, set) {
        AnyScenario::Jib(s) => s,
        _ => panic!("{name} is not a jib world"),
    }
}

pub fn run<A: cobot::plant::Physical<N, C>, const N: usize, const C: usize>(
    s: &Scenario<A, N, C>,
) -> Result<MemorySink<N, C>, (RunError, MemorySink<N, C>)> {
    let mut sink = MemorySink::default();
    // The scenario's own plant: physics when the world asks for it.
    match s.run(&s.settings, &mut sink, None) {
        Ok(_) => Ok(sink),
        Err(e) => Err((e, sink)),
    }
}

/// Configuration at pathlength `s` by four-point Lagrange interpolation in s.
pub fn config_at<const N: usize, const C: usize>(
    rows: &[StepRow<N, C>],
    s: f64,
) -> Option<nalgebra::SVector<f64, N>> {
    let i = rows.partition_point(|r| r.s < s);
    if i < 2 || i + 2 > rows.len() {
        return None;
    }
    let idx = [i - 2, i - 1, i, i + 1];
    let mut out = nalgebra::SVector::<f64, N>::zeros();
    for &a in &idx {
        let mut w = 1.0;
        for &b in &idx {
            if a != b {
                w *= (s - rows[b].s) / (rows[a].s - rows[b].s);
            }
        }
        out += rows[a].config * w;
    }
    Some(out)
}

/// Scooter's physical description with rigid wheels that never skid and an ideal
/// servo (the prescribed steering is what the wheels do): the exact references'.
pub fn rigid_scooter(
    rows: cobot::plant::physics::RowPose,
) -> cobot::plant::physics::ScooterPhysicsSpec {
    cobot::plant::physics::ScooterPhysicsSpec {
        mass: 20.0,
        thickness: 0.05,
        wheels: [cobot::plant::physics::WheelPhysics {
            mu: 100.0,
            creep: 0.0,
        }; 3],
        servo: cobot::actuators::ServoSpec {
            rate_limit: 1e9,
            accel_limit: 1e12,
            bandwidth: 1e9,
        },
        handle: [0.0, 0.0],
        gravity: 9.81,
        substeps: 1,
        rows,
        obstacles: Vec::new(),
        payload: None,
    }
}
