//! The physics-backed plant: rapier rigid bodies pushed by the simulated human,
//! with each CVT's no-slip constraint imposed on the task velocity every substep.
//!
//! Why a velocity projection rather than a one-axis lock joint re-anchored at
//! each contact point every step: the constraint is nonholonomic, so a positional
//! joint must be rebuilt every step, and its positional error correction acts on
//! an error that should not exist; the projection imposes `A(R, phi) v = 0`
//! exactly at the velocity level as the Lagrange-d'Alembert impulse (the smallest
//! change of kinetic energy that satisfies the constraints), and the friction
//! limit becomes a bound on each row's impulse. What it achieves is measured in
//! tests/physics.rs: kinetic energy within 1e-6 of the exact reduced models after
//! 10 s at 1 kHz, and 5e-6 m/s rms lateral slip in a nominal run (the lock-joint
//! alternative has not been built to compare). Rapier integrates the poses and
//! holds the bodies, joints, shapes and mass properties.

mod jib;
mod obstacles;
mod payload;
mod projection;
mod scooter;

pub use jib::{JibPhysics, JibPhysicsSpec};
pub use obstacles::{ContactReport, Obstacle, ObstacleShape, Scene};
pub use payload::{Payload, PayloadSpec};
pub use projection::{
    constrained_step, project, project_with_stops, Contact, Projection, Stop, MAX_STOPS,
};
pub use scooter::{RowPose, ScooterPhysics, ScooterPhysicsSpec, WheelPhysics};

use crate::cobot::Unicycle;
use crate::plant::{KinematicPlant, Physical, SampledPlant};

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
    ) -> Result<Box<dyn SampledPlant<2, 1>>, String> {
        match *spec {}
    }
}
