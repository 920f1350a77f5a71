//! A fixture of your own, in Rust: a funnel that draws the jib onto its line.
//!
//! Far from the line the funnel is wide: it leans the direction of motion back
//! gently. Along the path it narrows and leans harder. It is a [`Law`]: each
//! step it reads the observation (the sensed state and the path reference) and
//! gives a direction of motion, which the framework's transformations turn into
//! steering. The world's person pushes as in `cobot run jib_line`.
//!
//! It runs once beside the testbed's own path follower, then over a sweep of
//! the controller's model of the jib (its `rho` off by up to 10 %), as
//! `cobot sweep` would, with the funnel steering every case.
//!
//! `cargo run --release --example funnel`

use cobot::control::Direction;
use cobot::sim::{Command, Law, MemorySink, Observation, Simulation};
use cobot::sweep::{parse_vary, Design, Sampling, Shard, Sweep};
use nalgebra::Vector2;
use std::sync::Arc;

/// The funnel: its lean (1/m) grows from `mouth` to `throat` over `length` m of
/// the path.
struct Funnel {
    mouth: f64,
    throat: f64,
    length: f64,
}

impl Law<2, 1> for Funnel {
    fn command(&mut self, o: &Observation<2, 1>) -> Command<2, 1> {
        let (Some(sensed), Some(r)) = (o.sensed.sensors, o.sensed.reference) else {
            return Command::NONE;
        };
        let tangent = r.point.tangent;
        let error = sensed.config - r.point.point;
        let across = error - tangent * error.dot(&tangent);
        let along = (r.sp / self.length).clamp(0.0, 1.0);
        let lean = self.mouth + (self.throat - self.mouth) * along;
        Command::along(Direction {
            tangent: (tangent - across * lean).normalize(),
            curvature: Vector2::zeros(),
        })
    }
}

fn funnel() -> Funnel {
    Funnel {
        mouth: 1.0,
        throat: 6.0,
        length: 4.0,
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let set = vec![("sim.plant".to_string(), "\"physics\"".to_string())];
    let world = cobot::world::load("jib_line", &set)?;
    let Some(scenario) = world.build()?.into_typed::<cobot::cobot::Jib, 2, 1>() else {
        return Err("jib_line is a jib world".into());
    };
    let scenario = Arc::new(scenario);

    // One run each: the funnel, and the testbed's own follower.
    let mut own = MemorySink::default();
    Simulation::new(scenario.clone()).run(&mut own, None)?;
    let mut ours = MemorySink::default();
    Simulation::new(scenario.clone()).run_with(&mut funnel(), &mut ours, None)?;
    println!("distance to the line, m:");
    println!("  t (s)   follower   funnel");
    for t in [0.0, 1.0, 2.0, 4.0, 8.0] {
        let at = |rows: &[cobot::sim::StepRow<2, 1>]| {
            rows.iter()
                .find(|r| r.time >= t - 1e-9)
                .or(rows.last())
                .map_or(f64::NAN, |r| r.distance)
        };
        println!("  {t:5.1}  {:9.2e}  {:7.2e}", at(&own.rows), at(&ours.rows));
    }

    // The funnel over a sweep of the model's rho (model mismatch).
    let design = Design::new(
        vec![parse_vary("model.rho=0.9:1.1:5")?],
        None,
        0,
        Sampling::Random,
    )?;
    let sweep = Sweep::new("jib_line", set, design)?;
    println!("distance to the line at the end, over the model's rho, m:");
    let make = || -> Box<dyn Law<2, 1>> { Box::new(funnel()) };
    let mut report = |_: u64, values: &[f64], o: cobot::sweep::Outcome| {
        let end = o.summary.map_or(f64::NAN, |s| s.final_distance);
        println!("  rho = {:.2}: {end:.3e} ({:?})", values[0], o.status);
        Ok(())
    };
    sweep.run_law::<cobot::cobot::Jib, 2, 1>(Shard::ALL, 2, &make, &mut report, &|| {})?;
    Ok(())
}
