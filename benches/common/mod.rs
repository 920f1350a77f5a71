//! What the benchmarks share: a bundled world built with `--set` overrides.

use cobot::world::{AnyScenario, World};

pub fn bundled(name: &str, set: &[(&str, &str)]) -> AnyScenario {
    let text = cobot::world::bundled::WORLDS
        .iter()
        .find(|(n, _)| *n == name)
        .unwrap()
        .1;
    let set: Vec<(String, String)> = set
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    World::from_text(name, text, &set).unwrap().build().unwrap()
}
