//! The physics-backed plant: one generic rigid-body plant ([`MechanismPlant`]) for
//! every cobot whose mechanism is described as data ([`Mechanism`]: links with
//! shapes and masses, their poses and Jacobians), pushed by the simulated human,
//! with each CVT's no-slip constraint imposed on the task velocity every substep.
//! `scooter.rs`, `jib.rs` and `serial.rs` are the descriptions.
//!
//! Why a velocity projection rather than a rapier joint motor re-anchored at each
//! contact point every step: the constraint is nonholonomic, so a positional
//! joint must be rebuilt every step, and its positional error correction acts on
//! an error that should not exist; the projection imposes `A(R, phi) v = 0`
//! exactly at the velocity level as the Lagrange-d'Alembert impulse (the smallest
//! change of kinetic energy that satisfies the constraints), and the friction
//! limit becomes a bound on each row's impulse. Measured against the motor
//! (docs/performance.md, "The physics plant against exact references"): 2.6e-7
//! against 1.7e-3 m/s of slip in the turning case,
//! second order against first. Rapier holds the links (kinematic bodies placed at
//! the coordinates), gives their mass properties and, through parry, the
//! contacts; every body in it is kinematic, moved by the plant's own solve.

mod jib;
mod mechanism;
mod obstacles;
mod payload;
mod projection;
mod scooter;
mod serial;

pub use jib::{outer_stop, JibPhysics, JibPhysicsSpec, PIVOT_STOP};
pub use mechanism::{LinkMass, Mechanism, MechanismPlant, Settings, MAX_LINKS};
pub use obstacles::{overlapping, ContactReport, Obstacle, ObstacleShape, Scene, MAX_MOVERS};
pub use payload::{Payload, PayloadSpec};
pub use projection::{
    constrained_step, project, project_with_stops, Contact, CvtRows, Deck, Mover, Projection,
    RopeRow, Side, StepInputs, Stop, MAX_STOPS,
};
pub use scooter::{RowPose, ScooterPhysics, ScooterPhysicsSpec, WheelPhysics};
pub use serial::{ArmLink, ArmPhysicsSpec};

use crate::cobot::Unicycle;
use crate::plant::{KinematicPlant, Physical};

/// The mass matrix in planar twist coordinates `(x, y, theta)` taken at a point o,
/// of a body of mass `m` and inertia `i_com` about its centre of mass at o + d:
/// kinetic energy `m |v_o + w x d|^2 / 2 + i_com w^2 / 2`.
pub(crate) fn planar_mass_matrix(
    m: f64,
    i_com: f64,
    d: nalgebra::Vector2<f64>,
) -> nalgebra::Matrix3<f64> {
    nalgebra::Matrix3::new(
        m,
        0.0,
        -m * d.y,
        0.0,
        m,
        m * d.x,
        -m * d.y,
        m * d.x,
        i_com + m * d.norm_squared(),
    )
}

/// The description of a cobot that has no rigid-body model yet: no value exists,
/// so no world can ask for one (the world check says so first).
#[derive(Clone, Copy, Debug)]
pub enum NoPhysics {}

impl Physical<2, 1> for Unicycle {
    type Spec = NoPhysics;
    fn physics_plant(
        &self,
        spec: &NoPhysics,
        _initial: &KinematicPlant<Unicycle, 2, 1>,
    ) -> Result<crate::plant::BoxedPlant<2, 1>, crate::plant::PlantError> {
        match *spec {}
    }
}
