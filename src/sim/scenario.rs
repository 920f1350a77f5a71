//! A scenario: one run's blocks as plain data (the controller's model and path
//! follower, the true cobot at its initial state, the plant setup, sensors,
//! supervisor, faults, fixtures), and how it runs: it wires them into a
//! [`System`](super::System) and hands that to [`simulate`](super::simulate).

use super::{
    KinematicLoop, Machine, Metrics, MetricsConfig, RunError, SampledLoop, SimSettings, Simulation,
    Sink, Summary, System,
};
use crate::cobot::{Jib, Scooter, SerialArm, Unicycle};
use crate::control::fixtures::FixtureSet;
use crate::control::{Controller, FollowerState, PathControl, PathFollower, Supervisor};
use crate::faults::FaultSchedule;
use crate::plant::{KinematicPlant, Physical, PlantSetup};
use crate::sensors::{SensorModel, SensorSpec};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// Everything one run needs, for one architecture.
#[derive(Clone, Debug)]
pub struct Scenario<A: Physical<N, C>, const N: usize, const C: usize> {
    /// The controller: its model of the cobot (nominal parameters), path and gains.
    pub follower: PathFollower<A, N, C>,
    /// The true cobot at the initial state (the kinematic plant's state, and the
    /// initial state of a physics plant).
    pub plant: KinematicPlant<A, N, C>,
    /// Which plant, and the operator that drives it.
    pub setup: PlantSetup<A, N, C>,
    pub state: FollowerState<N>,
    pub settings: SimSettings,
    pub metrics: MetricsConfig,
    /// What the controller's sensors make of the plant.
    pub sensors: SensorSpec<C>,
    /// Standard deviation of the human's force wavering (physics), N.
    pub operator_noise: f64,
    pub faults: FaultSchedule,
    pub supervisor: Supervisor<N, C>,
    /// The virtual fixtures, when the world has them: then they steer, not the follower.
    pub fixtures: Option<FixtureSet<A, N, C>>,
    /// When the fixture set is switched off or on, `(at, on)` in time order.
    pub switches: Vec<(f64, bool)>,
}

/// A scenario of any architecture (built once per run: its size does not matter).
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
pub enum AnyScenario {
    Jib(Scenario<Jib, 2, 1>),
    Scooter(Scenario<Scooter, 3, 3>),
    Unicycle(Scenario<Unicycle, 2, 1>),
    /// A serial arm of 2 joints (x, y), 3 (x, y, theta) or 4 (x, y, z, theta).
    Serial2(Scenario<SerialArm<2, 1>, 2, 1>),
    Serial3(Scenario<SerialArm<3, 2>, 3, 2>),
    Serial4(Scenario<SerialArm<4, 3>, 4, 3>),
}

/// `$body` with `$s` bound to the scenario inside `$any`, whatever its
/// architecture: the one place that lists them.
#[macro_export]
macro_rules! each_scenario {
    ($any:expr, $s:ident => $body:expr) => {
        match $any {
            $crate::sim::AnyScenario::Jib($s) => $body,
            $crate::sim::AnyScenario::Scooter($s) => $body,
            $crate::sim::AnyScenario::Unicycle($s) => $body,
            $crate::sim::AnyScenario::Serial2($s) => $body,
            $crate::sim::AnyScenario::Serial3($s) => $body,
            $crate::sim::AnyScenario::Serial4($s) => $body,
        }
    };
}

impl AnyScenario {
    /// [`Scenario::planned`] in the 3D task view's coordinates (the third task
    /// coordinate up, 0 for the planar cobots).
    pub fn planned_points(&self) -> Vec<[f32; 3]> {
        fn points<const N: usize>(p: &[nalgebra::SVector<f64, N>]) -> Vec<[f32; 3]> {
            p.iter()
                .map(|p| {
                    [
                        p[0] as f32,
                        p[1] as f32,
                        if N >= 3 { p[2] as f32 } else { 0.0 },
                    ]
                })
                .collect()
        }
        crate::each_scenario!(self, s => points(&s.planned()))
    }

    /// [`Scenario::scenery`].
    pub fn scenery(&self) -> crate::figures::Scenery {
        crate::each_scenario!(self, s => s.scenery())
    }

    /// The scenario of architecture `A`, if it is one (`None` for another cobot).
    pub fn into_typed<A: Physical<N, C>, const N: usize, const C: usize>(
        self,
    ) -> Option<Scenario<A, N, C>> {
        crate::each_scenario!(self, s => {
            let any: Box<dyn std::any::Any> = Box::new(s);
            any.downcast::<Scenario<A, N, C>>().ok().map(|s| *s)
        })
    }

    /// Runs with only the metrics recorded; the summary holds what was reached even
    /// when the run fails.
    pub fn run_with_metrics(&self, stop: Option<&AtomicBool>) -> (Result<(), RunError>, Summary) {
        fn go<A: Physical<N, C>, const N: usize, const C: usize>(
            s: &Scenario<A, N, C>,
            stop: Option<&AtomicBool>,
        ) -> (Result<(), RunError>, Summary) {
            let start = std::time::Instant::now();
            let mut m = Metrics::new(s.metrics);
            let r = s.run(&s.settings, &mut m, stop);
            (r, m.summary(start.elapsed().as_secs_f64()))
        }
        crate::each_scenario!(self, s => go(s, stop))
    }
}

impl<A: Physical<N, C>, const N: usize, const C: usize> Scenario<A, N, C> {
    pub fn is_physics(&self) -> bool {
        self.setup.is_physics()
    }

    /// The paper's continuous loop (plant and controller integrated together)
    /// serves the ideal plant unless something only a sampled controller has is
    /// asked for: fixtures, faults, sensor noise or delay.
    pub fn continuous(&self) -> bool {
        !self.is_physics()
            && self.fixtures.is_none()
            && self.faults.faults.is_empty()
            && self.sensors.is_static()
    }

    /// A fresh plant of the true cobot at the initial state.
    pub fn make_plant(&self) -> Result<crate::plant::BoxedPlant<N, C>, crate::plant::PlantError> {
        self.setup.make(&self.plant)
    }

    /// Runs the scenario on its plant with `settings`, under the world's own
    /// controller and person: a [`Simulation`] stepped to the end.
    pub fn run(
        &self,
        settings: &SimSettings,
        sink: &mut dyn Sink<N, C>,
        stop: Option<&AtomicBool>,
    ) -> Result<(), RunError> {
        Simulation::with_settings(Arc::new(self.clone()), *settings).run(sink, stop)
    }

    /// The scenario's blocks wired into the diagram that runs it (with `seed` in
    /// place of the world's `sim.seed`), and the pathlength hint of its closest
    /// point on the planned path.
    pub fn system(
        &self,
        seed: Option<u64>,
    ) -> Result<(Box<dyn System<N, C> + Send>, Option<f64>), RunError> {
        let mut sensors = self.sensors.clone();
        if let Some(seed) = seed {
            sensors.seed = seed;
        }
        if let (true, PlantSetup::Kinematic { operator }) = (self.continuous(), &self.setup) {
            // A copy, as the sampled loop's controller is: a model that keeps state
            // between calls (an arm's last joint solution) starts every run alike.
            let system = KinematicLoop::new(
                self.follower.clone(),
                sensors,
                self.plant.clone(),
                operator.clone(),
                self.state,
            );
            return Ok((Box::new(system), Some(self.state.sp)));
        }
        let plant = self
            .make_plant()
            .map_err(|e| RunError::Setup(e.to_string()))?;
        let machine = Machine {
            sensors: SensorModel::new(sensors),
            operator_noise: self.operator_noise,
            faults: self.faults.clone(),
            supervisor: self.supervisor.clone(),
            switches: self.switches.clone(),
        };
        let controller: Box<dyn Controller<N, C> + Send> = match &self.fixtures {
            Some(f) => {
                let mut f = f.clone();
                f.free.inherit_inertia(&plant.task_inertia());
                f.free.grip = plant.grip().map(|force| crate::control::fixtures::Grip {
                    inertia: plant.task_inertia(),
                    force,
                });
                Box::new(f)
            }
            None => Box::new(PathControl::new(self.follower.clone(), self.state)),
        };
        let hint = controller.reference().map(|r| r.sp);
        let system = SampledLoop::new(
            controller,
            self.follower.path.clone(),
            plant,
            self.setup.force_operator().cloned(),
            machine,
            self.settings.dt,
        );
        Ok((Box::new(system), hint))
    }

    /// The planned path as points 1 cm apart over the stretch a run starts on (from
    /// 1 before the initial reference to 20 past it), for drawing.
    pub fn planned(&self) -> Vec<nalgebra::SVector<f64, N>> {
        let sp = self.state.sp;
        self.follower.path.polyline(0.01, (sp - 1.0, sp + 20.0))
    }

    /// A person who reacts: the intended hand path in the plane, sampled every
    /// 10 ms of intent from where the handle starts (`None` for other operators).
    pub fn intent_trace(&self) -> Option<Vec<[f64; 2]>> {
        let op = self.setup.force_operator()?;
        let plant = self.make_plant().ok()?;
        let state = op.start(&plant.view(0.0), self.settings.dt);
        state.human.map(|h| h.intent.trace(0.01))
    }

    /// What the floor holds besides the run, for drawing: the real
    /// obstacles, the walls' boundaries, and the guides over the stretch
    /// [`Scenario::planned`] draws.
    pub fn scenery(&self) -> crate::figures::Scenery {
        let sp = self.state.sp;
        let (walls, guides) = self
            .fixtures
            .as_ref()
            .map_or((Vec::new(), Vec::new()), |f| {
                f.outlines(0.01, (sp - 1.0, sp + 20.0))
            });
        crate::figures::Scenery {
            obstacles: crate::plant::physics::Scene::outlines(self.obstacles(), 48),
            walls,
            guides,
        }
    }

    /// The real obstacles in the plant's world (none on the kinematic plant).
    pub fn obstacles(&self) -> &[crate::plant::physics::Obstacle] {
        match &self.setup {
            PlantSetup::Physics { spec, .. } => A::obstacles(spec),
            PlantSetup::Kinematic { .. } => &[],
        }
    }

    pub fn coordinates(&self) -> super::Columns {
        super::Columns {
            coordinates: A::COORDINATES.to_vec(),
            cvts: C,
            physics: self.is_physics(),
            obstacles: !self.obstacles().is_empty(),
            stops: match &self.setup {
                PlantSetup::Physics { spec, .. } => A::has_stops(spec),
                PlantSetup::Kinematic { .. } => false,
            },
            payload: match &self.setup {
                PlantSetup::Physics { spec, .. } => A::payload(spec).map(|p| match p {
                    crate::plant::physics::PayloadSpec::Suspended { .. } => {
                        super::PayloadColumn::Swing
                    }
                    crate::plant::physics::PayloadSpec::Box { .. } => super::PayloadColumn::Slide,
                }),
                PlantSetup::Kinematic { .. } => None,
            },
            human: matches!(
                self.setup.force_operator(),
                Some(crate::operator::ForceOperator::Human(_))
            ),
        }
    }
}
