//! A run's recording, opened with the world's own drawings: the planned path,
//! obstacles, fixtures, the person's intent, the world file and the settings it
//! ran with.

use super::{RerunSink, Sinks};
use crate::plant::Physical;
use crate::sim::{Scenario, SimSettings};
use crate::world::World;

/// The run's settings, as recorded beside it.
fn settings_document(
    world: &World,
    settings: &SimSettings,
    physics: bool,
    seed: Option<u64>,
) -> String {
    let sets: Vec<String> = world
        .overrides
        .iter()
        .map(|(k, v)| format!("`{k}={v}`"))
        .collect();
    format!(
        "# cobot run\n\n- world: `{}`\n- plant: {}\n- dt: {} s, duration: {} s, log every {} steps\n- seed: {}\n- overrides: {}\n- cobot {}\n",
        world.file,
        if physics { "physics (rapier)" } else { "kinematic" },
        settings.dt,
        settings.duration,
        settings.log_every,
        seed.unwrap_or(world.spec.sim.seed),
        if sets.is_empty() { "none".to_string() } else { sets.join(", ") },
        env!("CARGO_PKG_VERSION")
    )
}

/// Opens the recording `sinks` name for a run of `s` (built from `world`) with
/// `settings` (and `seed` in place of the world's, when the run was given one),
/// and draws what stays fixed over the run.
pub fn open_run<A: Physical<N, C>, const N: usize, const C: usize>(
    s: &Scenario<A, N, C>,
    world: &World,
    settings: &SimSettings,
    seed: Option<u64>,
    sinks: &Sinks,
) -> Result<RerunSink<N, C>, String> {
    let columns = s.coordinates();
    let features = super::Features {
        columns: columns.clone(),
        fixtures: s.fixtures.is_some(),
        faults: !s.faults.faults.is_empty(),
        joints: crate::cobot::Architecture::joint_count(s.plant.arch()),
    };
    let rec = sinks.open(&world.file, super::blueprint(&features))?;
    let planned = s.planned();
    let doc = settings_document(world, settings, columns.physics, seed);
    let failed = |e: super::rerun::RecordingStreamError| format!("recording: {e}");
    let mut sink =
        RerunSink::<N, C>::new(rec, s.plant.arch(), &features, &planned, &world.text, &doc)
            .map_err(failed)?;
    let scenery = s.scenery();
    if !scenery.obstacles.is_empty() {
        sink.draw_obstacles(&scenery.obstacles).map_err(failed)?;
    }
    if s.fixtures.is_some() {
        sink.draw_fixtures(&scenery.walls, &scenery.guides)
            .map_err(failed)?;
    }
    if let Some(intent) = s.intent_trace() {
        sink.draw_person(&intent).map_err(failed)?;
    }
    Ok(sink)
}
