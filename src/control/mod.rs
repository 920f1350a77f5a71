//! The controller block of Fig. 7: from sensed configuration, velocity and
//! steering angles to steering commands, through the task-space law and the
//! tangent, curvature and steering transformations.

mod controller;
pub mod fixtures;
mod follower;
mod gains;
pub mod supervisor;

pub use controller::{
    ControlEvent, ControlEvents, ControlOutput, Controller, Mode, PathControl, Reference, Why,
};
pub use follower::{
    align, continuing, runs_against, steer_along, steer_with, FollowerState, LawOutput,
    PathFollower,
};
pub use gains::Gains;
pub use supervisor::{Reason, Supervisor, Verdict};

use nalgebra::SVector;
use std::fmt;

/// What the controller sees. It never sees which plant produced it.
#[derive(Clone, Copy, Debug)]
pub struct Sensors<const N: usize, const C: usize> {
    pub time: f64,
    /// Configuration `R`.
    pub config: SVector<f64, N>,
    /// Velocity `R_dot`.
    pub velocity: SVector<f64, N>,
    /// Measured steering angles (the servos' outputs, not their commands).
    pub steering: SVector<f64, C>,
    /// Generalised handle force in task coordinates (force, and torque for Scooter).
    pub force: SVector<f64, N>,
}

/// A direction of motion in task space and its rate per unit pathlength: what a
/// fixture chooses (a fixture is a choice of direction), which the tangent and
/// curvature transformations of docs/theory.md sections 3 and 4 turn into
/// steering angles and rates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Direction<const N: usize> {
    /// The direction `T` (unit).
    pub tangent: SVector<f64, N>,
    /// Its rate along the path, `T' = dT/ds` (the curvature vector `kN`).
    pub curvature: SVector<f64, N>,
}

/// What the controller sends to the steering servos.
#[derive(Clone, Copy, Debug)]
pub struct SteeringCommand<const C: usize> {
    /// Commanded steering rates, rad/s (feed-forward plus the heading loop).
    pub rate: SVector<f64, C>,
    /// The angles the heading loop steers toward.
    pub angle: SVector<f64, C>,
}

impl<const C: usize> SteeringCommand<C> {
    /// Hold the steering where it is: the passive response.
    pub fn hold(steering: &SVector<f64, C>) -> Self {
        SteeringCommand {
            rate: SVector::zeros(),
            angle: *steering,
        }
    }
}

/// Why the control law could not be evaluated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ControlError {
    /// `T` is (nearly) perpendicular to `T_p`: `det M = -T . T_p` vanishes.
    Perpendicular { alignment: f64, s: f64 },
    /// `T . T_p` changed sign between two steps: the motion crossed perpendicular.
    Crossed { from: f64, to: f64, s: f64 },
    /// A sensed value was not finite.
    NonFinite,
    /// The arm's `df/dq` is singular at the sensed configuration (stretched or
    /// folded; `conditioning` 0 when it is out of reach): the joint-space route
    /// (7) divides by it.
    JointSingular { conditioning: f64, s: f64 },
}

impl fmt::Display for ControlError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ControlError::Perpendicular { alignment, s } => write!(
                f,
                "the direction of motion is perpendicular to the path (T . T_p = {alignment:.2e} at s = {s:.4}): \
                 the path-following law is singular there (det M = -T . T_p)"
            ),
            ControlError::Crossed { from, to, s } => write!(
                f,
                "the direction of motion crossed perpendicular to the path between two steps (T . T_p from {from:.3e} to {to:.3e} near s = {s:.4}): \
                 the path-following law is singular there (det M = -T . T_p)"
            ),
            ControlError::NonFinite => write!(f, "a sensed value is not finite"),
            ControlError::JointSingular { conditioning, s } if *conditioning == 0.0 => write!(
                f,
                "the sensed configuration near s = {s:.4} is out of the arm's reach: it was carried past its full stretch or fold \
                 (the edge of its workspace, where df/dq is singular), or the model's links are shorter than the arm's; \
                 the joint-space route (7) is undefined there"
            ),
            ControlError::JointSingular { conditioning, s } => write!(
                f,
                "the arm is stretched or folded near s = {s:.4} (df/dq has reciprocal condition {conditioning:.2e}, under {:.0e}): \
                 the joint-space route (7) divides by it",
                crate::cobot::serial::MIN_JOINT_CONDITIONING
            ),
        }
    }
}

impl std::error::Error for ControlError {}
