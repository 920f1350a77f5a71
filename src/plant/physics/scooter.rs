//! Scooter as a mechanism: one link, the chassis (the wheel triangle extruded),
//! whose pose is the task configuration itself (`B = I`); each steered wheel a
//! friction-limited no-slip constraint at its contact point, loaded by its share
//! of the chassis's weight.

use super::mechanism::{LinkMass, Mechanism, MechanismPlant, Settings};
use super::{Contact, PayloadSpec};
use crate::actuators::ServoSpec;
use crate::cobot::Scooter;
use crate::plant::{KinematicPlant, Physical, PlantError};
use nalgebra::{Matrix3, SMatrix, SVector, Vector2, Vector3};
use rapier3d_f64::prelude::*;

/// Physical properties of one wheel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WheelPhysics {
    pub mu: f64,
    /// Lateral slip speed per unit lateral force, (m/s)/N.
    pub creep: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ScooterPhysicsSpec {
    /// Chassis mass, kg.
    pub mass: f64,
    /// Chassis plate thickness, m (its shape is the wheel triangle extruded).
    pub thickness: f64,
    pub wheels: [WheelPhysics; 3],
    pub servo: ServoSpec,
    /// Handle point in the chassis frame, m.
    pub handle: [f64; 2],
    /// Gravity for the wheels' normal loads, m/s^2.
    pub gravity: f64,
    /// Physics substeps per control step.
    pub substeps: u32,
    /// Where each step takes the CVTs' rows.
    pub rows: RowPose,
    /// Real obstacles the chassis can hit.
    pub obstacles: Vec<super::Obstacle>,
    /// A box on the deck, which the controller does not know.
    pub payload: Option<super::PayloadSpec>,
}

/// The pose and steering at which a step takes the constraint rows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum RowPose {
    /// The step's start (first order: the lateral velocity at the step's end is
    /// about `h v omega`). Kept to measure the midpoint scheme against.
    Start,
    /// The step's midpoint (second order, docs/theory.md section 13).
    #[default]
    Midpoint,
}

/// The Scooter plant: the generic rigid-body plant of its one-link mechanism.
pub type ScooterPhysics = MechanismPlant<Scooter, 3, 3>;

impl Mechanism<3, 3> for Scooter {
    type Spec = ScooterPhysicsSpec;

    fn links(&self, spec: &ScooterPhysicsSpec) -> Result<Vec<ColliderBuilder>, PlantError> {
        let half = spec.thickness / 2.0;
        let mut pts = Vec::with_capacity(6);
        for w in &self.wheels {
            pts.push(Vector::new(w.x, w.y, -half));
            pts.push(Vector::new(w.x, w.y, half));
        }
        let chassis = ColliderBuilder::convex_hull(&pts)
            .ok_or_else(|| {
                PlantError::cobot("the chassis shape (the wheel triangle) is degenerate")
            })?
            .mass(spec.mass);
        Ok(vec![chassis])
    }

    fn link_pose(&self, _i: usize, r: &SVector<f64, 3>) -> [f64; 3] {
        [r.x, r.y, r.z]
    }

    fn link_jacobian(&self, _i: usize, _r: &SVector<f64, 3>) -> SMatrix<f64, 3, 3> {
        Matrix3::identity()
    }

    fn link_bias(&self, _i: usize, _r: &SVector<f64, 3>, _v: &SVector<f64, 3>) -> Vector3<f64> {
        Vector3::zeros()
    }

    fn cvt_contacts(
        &self,
        spec: &ScooterPhysicsSpec,
        links: &[LinkMass],
    ) -> Result<[Contact; 3], PlantError> {
        let normals = normal_loads(self, &links[0].com, spec.mass * spec.gravity)?;
        Ok(std::array::from_fn(|i| Contact {
            mu: spec.wheels[i].mu,
            normal: normals[i],
            creep: spec.wheels[i].creep,
        }))
    }

    /// A weight on the deck at `at` shares out over the three wheels as the
    /// statics of a three-legged table give (its barycentric coordinates in the
    /// wheel triangle; none below zero, at the triangle's edge where a box
    /// leaves the deck).
    fn carried_loads(&self, at: [f64; 2], weight: f64) -> [f64; 3] {
        normal_shares(self, &Vector2::new(at[0], at[1]), weight)
            .map_or([0.0; 3], |n| n.map(|v| v.max(0.0)))
    }

    fn handle(&self, spec: &ScooterPhysicsSpec, r: &SVector<f64, 3>) -> [f64; 2] {
        let (s, c) = r.z.sin_cos();
        let h = spec.handle;
        [r.x + c * h[0] - s * h[1], r.y + s * h[0] + c * h[1]]
    }

    fn settings(spec: &ScooterPhysicsSpec) -> Settings {
        Settings {
            servo: spec.servo,
            substeps: spec.substeps,
            gravity: spec.gravity,
        }
    }
    fn rows(spec: &ScooterPhysicsSpec) -> RowPose {
        spec.rows
    }
    fn obstacles(spec: &ScooterPhysicsSpec) -> &[super::Obstacle] {
        &spec.obstacles
    }
    fn payload(spec: &ScooterPhysicsSpec) -> Option<(&PayloadSpec, usize, f64)> {
        spec.payload.as_ref().map(|p| (p, 0, spec.thickness / 2.0))
    }
}

impl ScooterPhysics {
    /// The chassis's inertia about its centre of mass, about z.
    pub fn inertia(&self) -> f64 {
        self.link_masses()[0].inertia
    }

    /// Centre of mass in the chassis frame.
    pub fn center_of_mass(&self) -> Vector2<f64> {
        self.link_masses()[0].com
    }
}

/// Static normal loads of three wheels carrying `weight` at the centre of mass.
fn normal_loads(arch: &Scooter, com: &Vector2<f64>, weight: f64) -> Result<[f64; 3], PlantError> {
    let n = normal_shares(arch, com, weight)
        .ok_or_else(|| PlantError::cobot("the wheels stand on one line"))?;
    if n.iter().any(|v| *v <= 0.0) {
        return Err(PlantError::cobot(
            "the centre of mass is outside the wheel triangle: a wheel would lift",
        ));
    }
    Ok(n)
}

/// The three wheels' shares of a `weight` at `at` (chassis frame): the forces
/// and moments of a three-legged table balanced (`None` with the wheels on one
/// line); a share below zero means the weight stands outside the triangle.
fn normal_shares(arch: &Scooter, at: &Vector2<f64>, weight: f64) -> Option<[f64; 3]> {
    let w = &arch.wheels;
    let a = Matrix3::new(
        1.0, 1.0, 1.0, w[0].x, w[1].x, w[2].x, w[0].y, w[1].y, w[2].y,
    );
    let n = a.try_inverse()? * Vector3::new(weight, weight * at.x, weight * at.y);
    Some([n[0], n[1], n[2]])
}

impl Physical<3, 3> for Scooter {
    type Spec = ScooterPhysicsSpec;
    fn physics_plant(
        &self,
        spec: &ScooterPhysicsSpec,
        initial: &KinematicPlant<Scooter, 3, 3>,
    ) -> Result<crate::plant::BoxedPlant<3, 3>, crate::plant::PlantError> {
        super::mechanism::physics_plant(self, spec, initial)
    }
    fn obstacles(spec: &ScooterPhysicsSpec) -> &[super::Obstacle] {
        <Self as Mechanism<3, 3>>::obstacles(spec)
    }
    fn payload(spec: &ScooterPhysicsSpec) -> Option<&PayloadSpec> {
        <Self as Mechanism<3, 3>>::payload(spec).map(|(p, _, _)| p)
    }
}
