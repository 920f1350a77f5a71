//! Plants: what the controller drives. Every plant is a [`SampledPlant`]: the
//! sampled loop reads it (sensors, the operator's view), then steps it one
//! control period under the human's force and the commanded steering rates.
//!
//! - [`kinematic`]: the paper's ideal plant (the steering angles are its state, the
//!   person sets the speed along the one allowed direction);
//! - [`physics`]: rigid bodies on rapier, the CVTs friction-limited constraints.
//!
//! A plant holds the *true* cobot: the same architecture type as the controller's
//! model, another value of it.

pub mod kinematic;
pub mod physics;

pub use kinematic::{IdealPlant, KinematicPlant};

use crate::actuators::ServoFault;
use crate::cobot::Architecture;
use crate::control::Sensors;
use crate::operator::{ForceOperator, OperatorView};
use nalgebra::SVector;

/// A plant stepped at the control rate: what the sampled loop drives.
pub trait SampledPlant<const N: usize, const C: usize> {
    /// The true state, as ideal sensors would read it at `time`.
    fn sensors(&self, time: f64) -> Sensors<N, C>;
    /// What the simulated person feels and sees.
    fn view(&self, time: f64) -> OperatorView<N>;
    /// One control period under the human's generalised force and the commanded
    /// steering rates. An error says why the mechanism cannot take the step (a
    /// singular mass matrix or Jacobian), never a silent fallback.
    fn step(
        &mut self,
        wrench: &SVector<f64, N>,
        rates: &SVector<f64, C>,
        dt: f64,
    ) -> Result<(), StepError>;
    fn report(&self) -> &PlantReport<N, C>;
    /// Injects (or clears) a fault of CVT `i`'s servo.
    fn set_servo_fault(&mut self, i: usize, fault: Option<ServoFault>);
    /// The mass matrix in task coordinates at the current state (the inertia the
    /// person would feel with every CVT free).
    fn task_inertia(&self) -> nalgebra::SMatrix<f64, N, N>;
    /// The lateral force the CVTs grip with, N (friction times normal load,
    /// summed), on a plant whose CVTs can skid; `None` where they cannot.
    fn grip(&self) -> Option<f64> {
        None
    }
    /// For the next step, the person's speed along the allowed direction in place
    /// of their profile's (`None`: the profile's). Returns whether the plant is
    /// moved by a speed at all: the ideal plant is; a plant under force is not,
    /// and ignores it.
    fn set_speed(&mut self, _speed: Option<f64>) -> bool {
        false
    }
}

/// A plant a simulation owns (and may move to another thread).
pub type BoxedPlant<const N: usize, const C: usize> = Box<dyn SampledPlant<N, C> + Send>;

/// What a plant reports besides the sensors.
#[derive(Clone, Copy, Debug)]
pub struct PlantReport<const N: usize, const C: usize> {
    /// Lateral slip speed at each CVT, m/s.
    pub slip: SVector<f64, C>,
    /// Constraint force at each CVT, N.
    pub force: SVector<f64, C>,
    /// 1 where the CVT skidded (friction limit reached) in the last step.
    pub skid: SVector<f64, C>,
    /// The generalised force the human applied.
    pub wrench: SVector<f64, N>,
    pub kinetic_energy: f64,
    /// The true CVTs' disagreement on one allowed motion.
    pub disagreement: f64,
    /// The servos' steering rates at the end of the step, rad/s.
    pub steering_rate: SVector<f64, C>,
    /// Obstacles in contact with the cobot, their total normal force on it (N),
    /// and the least clearance between the cobot's shapes and any obstacle (m;
    /// infinite without obstacles).
    pub contacts: f64,
    pub contact_force: f64,
    pub clearance: f64,
    /// How deep the cobot is inside an obstacle, m (0 outside).
    pub contact_depth: f64,
    /// The force the mechanism's end stops and joint limits carry, N (0 off them).
    pub stop_force: f64,
    /// Where the strongest contact with an obstacle pushes (floor plane, m).
    pub contact_point: Option<[f64; 2]>,
    /// Each obstacle that moves: its index and the rigid motion `(x, y, angle)`
    /// from where it started to where it is (rotation about the origin, then
    /// translation).
    pub moved: Moved,
    /// A suspended payload's angle from the vertical, rad (0 without one).
    pub payload_swing: f64,
    /// How far a payload box has slid on the deck from where it started, m.
    pub payload_slide: f64,
    /// Whether a payload box has slid off the deck (its centre past the
    /// carrier's footprint): it goes on, on the floor.
    pub payload_off: bool,
    /// Where the payload's centre is (world frame, m), if there is one.
    pub payload_position: Option<[f64; 3]>,
    /// The energy ledger since the start, J: the work of the human's force (and of
    /// a hanging load's pull on the cobot; less what a box takes with it when it
    /// slides off the deck), and what creep, skids, contacts and a box's grip
    /// took; and the kinetic energy the step's own velocity carries at its end,
    /// a box's on the deck with it (the scheme's energy, which the work less the
    /// losses must equal).
    pub work: f64,
    pub dissipated: f64,
    pub ledger_energy: f64,
    /// The energy the cobot and its payload hold, J: kinetic (the cobot's as the
    /// ledger measures it), and a payload's height under gravity (obstacles that
    /// move are not counted). What the person's work is weighed against for
    /// passivity.
    pub stored_energy: f64,
    /// The kinetic energy of a payload (a hanging load, a box), J: part of
    /// `stored_energy` that, unlike a height, has no arbitrary zero.
    pub payload_kinetic_energy: f64,
    /// The person's work since the start, J: the held force times each step's
    /// mean velocity, as the step applies it.
    pub human_work: f64,
}

/// Each obstacle that moves: its index and its rigid motion `(x, y, angle)` since
/// the start.
pub type Moved = [Option<(usize, [f64; 3])>; physics::MAX_MOVERS];

impl<const N: usize, const C: usize> Default for PlantReport<N, C> {
    fn default() -> Self {
        PlantReport {
            slip: SVector::zeros(),
            force: SVector::zeros(),
            skid: SVector::zeros(),
            wrench: SVector::zeros(),
            kinetic_energy: 0.0,
            disagreement: 0.0,
            steering_rate: SVector::zeros(),
            contacts: 0.0,
            contact_force: 0.0,
            clearance: f64::INFINITY,
            contact_depth: 0.0,
            stop_force: 0.0,
            contact_point: None,
            moved: [None; physics::MAX_MOVERS],
            payload_swing: 0.0,
            payload_slide: 0.0,
            payload_off: false,
            payload_position: None,
            work: 0.0,
            dissipated: 0.0,
            ledger_energy: 0.0,
            stored_energy: 0.0,
            payload_kinetic_energy: 0.0,
            human_work: 0.0,
        }
    }
}

/// Why the mechanism cannot take a step (or start where it is): a pose it
/// cannot take, or a solve it cannot do. Never a silent fallback.
#[derive(Clone, Debug, PartialEq)]
pub enum StepError {
    /// An arm with no joint angles that put its end effector at `config`.
    OutOfReach { config: Vec<f64>, at_start: bool },
    /// An arm stretched or folded: `df/dq` has reciprocal condition
    /// `conditioning`, under `least`.
    Stretched {
        conditioning: f64,
        least: f64,
        at_start: bool,
    },
    /// The jib's cart at its pivot (r = `radius`, m), where the jib is singular.
    CartAtPivot { radius: f64 },
    /// The jib's cart starts at `radius` (m), nearer the pivot than its end
    /// stop at `stop`.
    CartInsideStop { radius: f64, stop: f64 },
    /// The jib's cart starts at `radius` (m), beyond its end stop at `stop`,
    /// the boom's length `boom_length` less the cart's half-length.
    CartBeyondStop {
        radius: f64,
        stop: f64,
        boom_length: f64,
    },
    /// The mass matrix (with the load's rope row, when `load`) is singular.
    SingularMass { load: bool, matrix: String },
}

impl std::fmt::Display for StepError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let starts = |at_start: bool| if at_start { "starts" } else { "was carried" };
        match self {
            StepError::OutOfReach { config, at_start } => write!(
                f,
                "the arm {} out of its reach (no joint angles put the end effector at {config:?})",
                starts(*at_start)
            ),
            StepError::Stretched {
                conditioning,
                least,
                at_start,
            } => write!(
                f,
                "the arm {} stretched or folded (df/dq has reciprocal condition {conditioning:.2e}, under {least:.0e}): its joint rates for a task motion are unbounded there",
                if *at_start { "starts" } else { "reached a pose" }
            ),
            StepError::CartAtPivot { radius } => write!(
                f,
                "the cart reached the pivot (r = {radius:.2e} m): the jib is singular there"
            ),
            StepError::CartInsideStop { radius, stop } => write!(
                f,
                "the cart starts at r = {radius:.3} m, nearer the pivot than its end stop at {stop} m"
            ),
            StepError::CartBeyondStop {
                radius,
                stop,
                boom_length,
            } => write!(
                f,
                "the cart starts at r = {radius:.3} m, beyond its end stop at {stop} m (the boom's length {boom_length} m less the cart's half-length)"
            ),
            StepError::SingularMass { load, matrix } => write!(
                f,
                "the mass matrix{} is singular: {matrix}",
                if *load { " with the load" } else { "" }
            ),
        }
    }
}

impl std::error::Error for StepError {}

/// A start the mechanism cannot take is an error of the cobot's own description.
impl From<StepError> for PlantError {
    fn from(e: StepError) -> Self {
        PlantError::new(Part::Cobot, e.to_string())
    }
}

/// Why a plant cannot be made, and which part of the world it is about (so
/// that a world's check names that part's key).
#[derive(Clone, Debug, PartialEq)]
pub struct PlantError {
    pub part: Part,
    pub message: String,
}

/// The part of a world a [`PlantError`] is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    /// The cobot's own description (its mechanism, CVTs, start).
    Cobot,
    /// Obstacle `i`.
    Obstacle(usize),
    /// The payload.
    Payload,
}

impl PlantError {
    pub fn new(part: Part, message: impl Into<String>) -> Self {
        PlantError {
            part,
            message: message.into(),
        }
    }

    /// An error of the cobot's own description.
    pub fn cobot(message: impl Into<String>) -> Self {
        PlantError::new(Part::Cobot, message)
    }
}

impl std::fmt::Display for PlantError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for PlantError {}

/// An architecture that has a rigid-body model: its physical description is plain
/// data (`Spec`), and the plant is made from it at the initial state.
pub trait Physical<const N: usize, const C: usize>: Architecture<N, C> {
    /// Masses, shapes, friction, servos: everything the kinematic model lacks.
    type Spec: Clone + std::fmt::Debug + Send + Sync;
    /// A fresh plant of this (true) cobot at `initial`. Errors say what is
    /// physically impossible.
    fn physics_plant(
        &self,
        spec: &Self::Spec,
        initial: &KinematicPlant<Self, N, C>,
    ) -> Result<BoxedPlant<N, C>, PlantError>;
    /// Whether the mechanism has end stops or joint limits (rows that may hold it).
    fn has_stops(_spec: &Self::Spec) -> bool {
        false
    }
    /// The real obstacles the description puts in the world.
    fn obstacles(_spec: &Self::Spec) -> &[physics::Obstacle] {
        &[]
    }
    /// The payload the description carries, if any.
    fn payload(_spec: &Self::Spec) -> Option<&physics::PayloadSpec> {
        None
    }
}

/// The plant of a run, as plain data: which plant, and the operator that drives it.
#[derive(Clone, Debug)]
pub enum PlantSetup<A: Physical<N, C>, const N: usize, const C: usize> {
    /// The paper's ideal plant: the person sets the speed along the allowed direction.
    Kinematic {
        operator: crate::operator::SpeedOperator,
    },
    /// The rigid-body plant under the human's force.
    Physics {
        spec: A::Spec,
        operator: ForceOperator<N>,
    },
}

impl<A: Physical<N, C>, const N: usize, const C: usize> PlantSetup<A, N, C> {
    pub fn is_physics(&self) -> bool {
        matches!(self, PlantSetup::Physics { .. })
    }

    /// A fresh plant at `initial`, stepped at the control rate.
    pub fn make(&self, initial: &KinematicPlant<A, N, C>) -> Result<BoxedPlant<N, C>, PlantError> {
        match self {
            PlantSetup::Kinematic { operator } => {
                Ok(Box::new(IdealPlant::new(initial.clone(), operator.clone())))
            }
            PlantSetup::Physics { spec, .. } => initial.arch().physics_plant(spec, initial),
        }
    }

    /// The force operator, on the physics plant.
    pub fn force_operator(&self) -> Option<&ForceOperator<N>> {
        match self {
            PlantSetup::Physics { operator, .. } => Some(operator),
            PlantSetup::Kinematic { .. } => None,
        }
    }
}
