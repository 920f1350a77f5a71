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
mod projection;
mod scooter;

pub use jib::{JibPhysics, JibPhysicsSpec};
pub use projection::{constrained_step, project, Contact, Projection};
pub use scooter::{ScooterPhysics, ScooterPhysicsSpec, WheelPhysics};

use crate::control::Sensors;
use crate::operator::OperatorView;
use nalgebra::SVector;

/// A plant stepped at the control rate: what the sampled loop drives.
pub trait PhysicsPlant<const N: usize, const C: usize> {
    fn sensors(&self, time: f64) -> Sensors<N, C>;
    fn view(&self, time: f64) -> OperatorView<N>;
    /// One control period under the human's generalised force and the commanded
    /// steering rates.
    fn step(&mut self, wrench: &SVector<f64, N>, rates: &SVector<f64, C>, dt: f64);
    fn report(&self) -> &PlantReport<N, C>;
    /// Injects (or clears) a fault of CVT `i`'s servo.
    fn set_servo_fault(&mut self, i: usize, fault: Option<crate::actuators::ServoFault>);
}

/// What a physics plant reports besides the sensors.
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
}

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
        }
    }
}
