//! The jib as a mechanism: two links, the boom turning about the fixed vertical
//! pivot axis and the cart riding on it at the task point, with the tetrahedral
//! CVT's coupling of `r_dot / rho` and `theta_dot` a friction-limited velocity
//! constraint. Their poses and Jacobians come from the jib's joint map
//! `(r, theta)(R)` and its Hessians (46); the generic plant does the rest.

use super::mechanism::{LinkMass, Mechanism, MechanismPlant, Settings};
use super::{Contact, PayloadSpec, Stop};
use crate::actuators::ServoSpec;
use crate::cobot::{Jib, JointSpace};
use crate::plant::{KinematicPlant, Physical};
use nalgebra::{SMatrix, SVector, Vector3};
use rapier3d_f64::prelude::*;

#[derive(Clone, Debug, PartialEq)]
pub struct JibPhysicsSpec {
    /// Boom: a bar of this mass (kg) and length (m) from the pivot outward.
    pub boom_mass: f64,
    pub boom_length: f64,
    /// Cart mass, kg.
    pub cart_mass: f64,
    /// The CVT's friction coefficient and roller preload (N): it holds at most
    /// `mu * preload` in its coupling space.
    pub cvt_mu: f64,
    pub cvt_preload: f64,
    pub cvt_creep: f64,
    pub servo: ServoSpec,
    pub substeps: u32,
    /// A load hanging from the cart, which the controller does not know.
    pub payload: Option<PayloadSpec>,
    /// Gravity on the payload, m/s^2.
    pub gravity: f64,
    /// Real obstacles the boom and the cart can hit.
    pub obstacles: Vec<super::Obstacle>,
}

/// The jib plant: the generic rigid-body plant of its two-link mechanism.
pub type JibPhysics = MechanismPlant<Jib, 2, 1>;

/// How near the pivot the cart can come, m: its half-length, where it meets the
/// pivot's post (an end stop; at the pivot itself the jib is singular).
pub const PIVOT_STOP: f64 = 0.1;

/// How high the boom runs above the cart's plane, m: overhead, as a jib's boom
/// is, so that it passes over obstacles under 1.94 m tall (centred on the floor
/// plane) and the cart, riding under it, meets them. The height moves no mass
/// about the vertical axis: the boom's inertia about the pivot is as in the plane.
pub const BOOM_HEIGHT: f64 = 1.0;

/// How far out the cart can go on a boom of `boom_length`, m: its half-length
/// short of the boom's end (the outer end stop).
pub fn outer_stop(boom_length: f64) -> f64 {
    boom_length - PIVOT_STOP
}

/// The links: the boom, then the cart.
const BOOM: usize = 0;
const CART: usize = 1;

impl Mechanism<2, 1> for Jib {
    type Spec = JibPhysicsSpec;

    fn links(
        &self,
        spec: &JibPhysicsSpec,
    ) -> Result<Vec<ColliderBuilder>, crate::plant::PlantError> {
        Ok(vec![
            ColliderBuilder::cuboid(spec.boom_length / 2.0, 0.03, 0.03)
                .translation(Vector::new(spec.boom_length / 2.0, 0.0, BOOM_HEIGHT))
                .mass(spec.boom_mass),
            ColliderBuilder::cuboid(0.1, 0.08, 0.05).mass(spec.cart_mass),
        ])
    }

    fn link_pose(&self, i: usize, r: &SVector<f64, 2>) -> [f64; 3] {
        let theta = self.joints(r)[1];
        match i {
            BOOM => [self.pivot.x, self.pivot.y, theta],
            _ => [r[0], r[1], theta],
        }
    }

    fn link_jacobian(&self, i: usize, r: &SVector<f64, 2>) -> SMatrix<f64, 3, 2> {
        let j = self.joint_jacobian(r);
        let (linear, turn) = (if i == CART { 1.0 } else { 0.0 }, j.row(1));
        SMatrix::<f64, 3, 2>::new(linear, 0.0, 0.0, linear, turn[0], turn[1])
    }

    /// Both links turn with theta: `theta_ddot` has the Hessian term `v^T H_theta v`.
    fn link_bias(&self, _i: usize, r: &SVector<f64, 2>, v: &SVector<f64, 2>) -> Vector3<f64> {
        Vector3::new(0.0, 0.0, self.joint_quadratic(r, v)[1])
    }

    fn cvt_contacts(
        &self,
        spec: &JibPhysicsSpec,
        _links: &[LinkMass],
    ) -> Result<[Contact; 1], crate::plant::PlantError> {
        Ok([Contact {
            mu: spec.cvt_mu,
            normal: spec.cvt_preload,
            creep: spec.cvt_creep,
        }])
    }

    fn handle(&self, _spec: &JibPhysicsSpec, r: &SVector<f64, 2>) -> [f64; 2] {
        [r[0], r[1]]
    }

    /// The cart's end stops, at the pivot (`r >= PIVOT_STOP`) and at the boom's
    /// outer end (`r <= outer_stop`), along `grad r` and against it.
    fn limits(
        &self,
        spec: &JibPhysicsSpec,
        r: &SVector<f64, 2>,
        h: f64,
        out: &mut [Stop<2>],
    ) -> usize {
        let (d, radius) = (r - self.pivot, self.joints(r)[0]);
        if !(radius > 0.0) {
            return 0;
        }
        let mut n = 0;
        for (gap, sign) in [
            (radius - PIVOT_STOP, 1.0),
            (outer_stop(spec.boom_length) - radius, -1.0),
        ] {
            if gap > 0.05 || n >= out.len() {
                continue;
            }
            out[n] = Stop::limit(d * (sign / radius), gap, h);
            n += 1;
        }
        n
    }

    fn check(
        &self,
        spec: &JibPhysicsSpec,
        r: &SVector<f64, 2>,
        at_start: bool,
    ) -> Result<(), crate::plant::StepError> {
        use crate::plant::StepError;
        let radius = self.joints(r)[0];
        if at_start && radius < PIVOT_STOP {
            return Err(StepError::CartInsideStop {
                radius,
                stop: PIVOT_STOP,
            });
        }
        if at_start && radius > outer_stop(spec.boom_length) {
            return Err(StepError::CartBeyondStop {
                radius,
                stop: outer_stop(spec.boom_length),
                boom_length: spec.boom_length,
            });
        }
        if !(radius > 1e-9) {
            return Err(StepError::CartAtPivot { radius });
        }
        Ok(())
    }

    fn settings(spec: &JibPhysicsSpec) -> Settings {
        Settings {
            servo: spec.servo,
            substeps: spec.substeps,
            gravity: spec.gravity,
        }
    }
    fn obstacles(spec: &JibPhysicsSpec) -> &[super::Obstacle] {
        &spec.obstacles
    }
    fn payload(spec: &JibPhysicsSpec) -> Option<(&PayloadSpec, usize, f64)> {
        spec.payload.as_ref().map(|p| (p, CART, 0.0))
    }
}

impl JibPhysics {
    /// The boom's inertia about the pivot plus the cart's about its centre, kg m^2:
    /// the reduced model's `I` in `diag(m_c, I + m_c r^2)`.
    pub fn inertia(&self) -> f64 {
        let m = self.link_masses();
        m[BOOM].about_origin(0.0)[(2, 2)] + m[CART].inertia
    }
}

impl Physical<2, 1> for Jib {
    type Spec = JibPhysicsSpec;
    fn physics_plant(
        &self,
        spec: &JibPhysicsSpec,
        initial: &KinematicPlant<Jib, 2, 1>,
    ) -> Result<crate::plant::BoxedPlant<2, 1>, crate::plant::PlantError> {
        super::mechanism::physics_plant(self, spec, initial)
    }
    fn has_stops(_spec: &JibPhysicsSpec) -> bool {
        true
    }
    fn obstacles(spec: &JibPhysicsSpec) -> &[super::Obstacle] {
        <Self as Mechanism<2, 1>>::obstacles(spec)
    }
    fn payload(spec: &JibPhysicsSpec) -> Option<&PayloadSpec> {
        <Self as Mechanism<2, 1>>::payload(spec).map(|(p, _, _)| p)
    }
}
