//! The jib on rapier: the boom a body turning about the fixed vertical pivot axis,
//! the cart a body sliding along the boom, and the tetrahedral CVT's coupling of
//! `r_dot / rho` and `theta_dot` a friction-limited velocity constraint in joint
//! space, imposed every substep. The joint coordinates `(r, theta)` are the state:
//! the step is the leapfrog of SPEC section 13 in them (velocities at half steps,
//! the CVT's row at the steering of the step's midpoint), and the boom and cart
//! are kinematic rapier bodies placed at the coordinates, so that rapier solves a
//! payload's rope against the cart's true motion (the cart stays on the boom
//! exactly: integrating its world position along a chord would drift outward by
//! `r theta_dot^2 h^2 / 2` a step).

use super::payload::{Payload, PayloadSpec};
use super::{constrained_step, Contact};
use crate::actuators::{Servo, ServoSpec};
use crate::cobot::{Architecture, Jib, JointSpace, Kinematics};
use crate::control::Sensors;
use crate::math::perp;
use crate::operator::OperatorView;
use crate::plant::{KinematicPlant, Physical, PlantReport, SampledPlant};
use nalgebra::{Matrix2, SMatrix, SVector, Vector2};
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
}

pub struct JibPhysics {
    pub arch: Jib,
    spec: JibPhysicsSpec,
    world: PhysicsWorld,
    boom: RigidBodyHandle,
    cart: RigidBodyHandle,
    /// Boom inertia about the pivot plus cart inertia about its centre, kg m^2.
    inertia: f64,
    contact: [Contact; 1],
    pub servo: Servo,
    /// Joint coordinates `(r, theta)`, theta unwrapped.
    q: Vector2<f64>,
    /// Joint rates over the last step, `q_dot_{k-1/2}`, and the second-order
    /// estimate at the step's end, `(3 q_dot_{k-1/2} - q_dot_{k-3/2}) / 2`.
    step_velocity: Vector2<f64>,
    node_velocity: Vector2<f64>,
    stepped: bool,
    payload: Option<Payload>,
    direction: Vector2<f64>,
    /// Work done on the cobot and energy its constraints took since the start, J.
    ledger: (f64, f64),
    report: PlantReport<2, 1>,
}

/// Rapier pose of a body at `at` turned by `theta` about z.
fn planar_pose(at: Vector2<f64>, theta: f64) -> Pose {
    Pose::new(Vector::new(at.x, at.y, 0.0), Vector::new(0.0, 0.0, theta))
}

impl JibPhysics {
    pub fn new(
        arch: Jib,
        spec: JibPhysicsSpec,
        config: Vector2<f64>,
        steering: f64,
        direction: Vector2<f64>,
    ) -> Result<Self, String> {
        let q = arch.joints(&config);
        let (r, theta) = (q[0], q[1]);
        if r >= spec.boom_length {
            return Err(format!(
                "the cart starts at r = {r:.3} m, beyond the boom's length {} m",
                spec.boom_length
            ));
        }
        let kinematic = |at: Vector2<f64>| {
            RigidBodyBuilder::kinematic_position_based()
                .pose(planar_pose(at, theta))
                .can_sleep(false)
        };
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::ZERO;
        let (boom, _) = world.insert(
            kinematic(arch.pivot),
            ColliderBuilder::cuboid(spec.boom_length / 2.0, 0.03, 0.03)
                .translation(Vector::new(spec.boom_length / 2.0, 0.0, 0.0))
                .mass(spec.boom_mass),
        );
        let (cart, _) = world.insert(
            kinematic(config),
            ColliderBuilder::cuboid(0.1, 0.08, 0.05).mass(spec.cart_mass),
        );
        let inertia_of = |h: RigidBodyHandle, about_origin: bool| {
            let mp = world.bodies[h].mass_properties().local_mprops;
            let i = mp.reconstruct_inertia_matrix().z_axis.z;
            if about_origin {
                i + mp.mass() * (mp.local_com.x * mp.local_com.x + mp.local_com.y * mp.local_com.y)
            } else {
                i
            }
        };
        let inertia = inertia_of(boom, true) + inertia_of(cart, false);
        let payload = match &spec.payload {
            Some(p) => Some(Payload::build(
                &mut world,
                cart,
                p,
                spec.gravity,
                0.0,
                None,
            )?),
            None => None,
        };
        let contact = [Contact {
            mu: spec.cvt_mu,
            normal: spec.cvt_preload,
            creep: spec.cvt_creep,
        }];
        let servo = Servo::new(spec.servo, steering);
        let mut plant = JibPhysics {
            arch,
            spec,
            world,
            boom,
            cart,
            inertia,
            contact,
            servo,
            q,
            step_velocity: Vector2::zeros(),
            node_velocity: Vector2::zeros(),
            stepped: false,
            payload,
            direction,
            ledger: (0.0, 0.0),
            report: PlantReport::default(),
        };
        plant.direction = plant.signed_direction();
        if let Some(p) = &plant.payload {
            plant.report.payload_swing = p.swing(&plant.world);
            plant.report.payload_position = Some(p.position(&plant.world));
        }
        Ok(plant)
    }

    /// Joint coordinates `(r, theta)` and the joint rates at the last step's end.
    pub fn joints(&self) -> (Vector2<f64>, Vector2<f64>) {
        (self.q, self.node_velocity)
    }

    /// Generalised mass matrix in `(r, theta)`: `diag(m_c, I + m_c r^2)`.
    fn joint_mass(&self, r: f64) -> Matrix2<f64> {
        Matrix2::new(
            self.spec.cart_mass,
            0.0,
            0.0,
            self.inertia + self.spec.cart_mass * r * r,
        )
    }

    fn config_at(&self, q: &Vector2<f64>) -> Vector2<f64> {
        self.arch.pivot + Vector2::new(q[1].cos(), q[1].sin()) * q[0]
    }

    pub fn config(&self) -> Vector2<f64> {
        self.config_at(&self.q)
    }

    /// The cart's twist `(x_dot, y_dot, theta_dot)` per joint rate: `B q_dot`.
    fn cart_twist(q: &Vector2<f64>) -> SMatrix<f64, 3, 2> {
        let (s, c) = q[1].sin_cos();
        SMatrix::<f64, 3, 2>::new(c, -q[0] * s, s, q[0] * c, 0.0, 1.0)
    }

    pub fn velocity(&self) -> Vector2<f64> {
        let (q, qd) = self.joints();
        let (s, c) = q[1].sin_cos();
        Vector2::new(qd[0] * c - q[0] * qd[1] * s, qd[0] * s + q[0] * qd[1] * c)
    }

    fn signed_direction(&self) -> Vector2<f64> {
        let d = self
            .arch
            .forward(&self.config(), &SVector::<f64, 1>::new(self.servo.angle))
            .direction;
        crate::math::continuing(&d, &self.direction)
    }

    pub fn kinetic_energy(&self) -> f64 {
        let (q, qd) = self.joints();
        0.5 * qd.dot(&(self.joint_mass(q[0]) * qd))
    }

    /// Joint-space inertia `I + m_c r^2` and the cart mass, for the reduced model.
    pub fn inertia(&self) -> f64 {
        self.inertia
    }

    /// The payload's angle from the vertical (rad) and its kinetic plus potential
    /// energy (J, potential from the height `start`), if there is one.
    pub fn payload_state(&self, start: f64) -> Option<(f64, f64)> {
        self.payload
            .as_ref()
            .map(|p| (p.swing(&self.world), p.energy(&self.world, start)))
    }

    /// Where the payload is (world frame, m), if there is one.
    pub fn payload_position(&self) -> Option<[f64; 3]> {
        self.payload.as_ref().map(|p| p.position(&self.world))
    }
}

impl SampledPlant<2, 1> for JibPhysics {
    fn sensors(&self, time: f64) -> Sensors<2, 1> {
        Sensors {
            time,
            config: self.config(),
            velocity: self.velocity(),
            steering: SVector::<f64, 1>::new(self.servo.angle),
            force: self.report.wrench,
        }
    }

    fn view(&self, time: f64) -> OperatorView<2> {
        let r = self.config();
        let m_task = self.task_inertia();
        let t = self.direction;
        OperatorView {
            time,
            config: r,
            velocity: self.velocity(),
            direction: t,
            apparent_mass: t.dot(&(m_task * t)),
            handle: [r.x, r.y],
            frame: <Jib as Architecture<2, 1>>::FRAME,
        }
    }

    fn step(
        &mut self,
        wrench: &SVector<f64, 2>,
        rates: &SVector<f64, 1>,
        dt: f64,
    ) -> Result<(), String> {
        let n = self.spec.substeps.max(1);
        let h = dt / n as f64;
        self.world.integration_parameters.dt = h;
        let mut report = PlantReport::<2, 1> {
            wrench: *wrench,
            ..Default::default()
        };
        for _ in 0..n {
            let q = self.q;
            let r = q[0];
            let config = self.config();
            // Generalised force of the cart force (q_dot = J R_dot, so Q = J^-T F), the
            // payload's pull of the last step on the cart, and the Coriolis terms of
            // diag(m_c, I + m_c r^2) at the rates estimated at this node (SPEC section 10).
            let jac = self.arch.joint_jacobian(&config);
            let mut applied = jac
                .try_inverse()
                .map(|ji| ji.transpose() * wrench)
                .ok_or_else(|| {
                    format!("the cart reached the pivot (r = {r:.2e} m): the jib is singular there")
                })?;
            let b = Self::cart_twist(&q);
            if let Some(p) = &self.payload {
                applied += p.generalised(&b);
            }
            let qd = self.node_velocity;
            let mc = self.spec.cart_mass;
            let coriolis = Vector2::new(-mc * r * qd[1] * qd[1], 2.0 * mc * r * qd[0] * qd[1]);
            // The row at the step's midpoint steering (the jib's row does not depend
            // on the pose); from rest the first step kicks for half a step.
            let phi_start = self.servo.angle;
            self.servo.step(rates[0], h);
            let phi_mid = 0.5 * (phi_start + self.servo.angle);
            let t = self.arch.cvts()[0].tangent(phi_mid);
            let row: SMatrix<f64, 1, 2> = perp(&t).transpose() * self.arch.transmission(0);
            let first = !self.stepped;
            self.stepped = true;
            let kick = if first { 0.5 * h } else { h };
            let mut v = self.step_velocity;
            // The energies before and after are measured at the midpoints of their
            // steps: `r_{k-1/2}` exactly, `r_{k+1/2}` with the coming step's rate
            // extrapolated, `2 q_dot_k - q_dot_{k-1/2}` (the last step's rate there
            // would leave an O(h^2) mismatch a step, first order over a run).
            let before = r - 0.5 * h * v[0];
            let after = r + 0.5 * h * (2.0 * qd[0] - v[0]);
            let p = constrained_step(
                &row,
                &self.joint_mass(r),
                (&self.joint_mass(before), &self.joint_mass(after)),
                &mut v,
                &(applied - coriolis),
                &applied,
                h,
                kick,
                &self.contact,
                &[],
                &mut [0.0; super::MAX_STOPS],
            )?;
            self.ledger.0 += p.work;
            self.ledger.1 += p.dissipated;
            report.ledger_energy = 0.5 * v.dot(&(self.joint_mass(after) * v));
            report.force[0] = p.impulse[0] / h;
            if p.skid[0] {
                report.skid[0] = 1.0;
            }
            let q_next = q + v * h;
            let at = self.config_at(&q_next);
            self.world.bodies[self.boom]
                .set_next_kinematic_position(planar_pose(self.arch.pivot, q_next[1]));
            self.world.bodies[self.cart].set_next_kinematic_position(planar_pose(at, q_next[1]));
            if let Some(p) = &mut self.payload {
                p.before_step(&self.world, config, nalgebra::Vector3::zeros());
            }
            self.world.step();
            if let Some(p) = &mut self.payload {
                p.after_step(&self.world, h);
            }
            self.q = q_next;
            if first {
                // The velocity half a step before the start, `2 q_dot_0 - q_dot_{1/2}`.
                self.step_velocity = 2.0 * self.step_velocity - v;
            }
            self.node_velocity = 1.5 * v - 0.5 * self.step_velocity;
            self.step_velocity = v;
        }
        let t = self.arch.cvts()[0].tangent(self.servo.angle);
        let row: SMatrix<f64, 1, 2> = perp(&t).transpose() * self.arch.transmission(0);
        report.slip[0] = (row * self.node_velocity)[0];
        self.direction = self.signed_direction();
        report.kinetic_energy = self.kinetic_energy();
        (report.work, report.dissipated) = self.ledger;
        report.steering_rate = SVector::<f64, 1>::new(self.servo.rate);
        if let Some(p) = &self.payload {
            report.payload_swing = p.swing(&self.world);
            report.payload_position = Some(p.position(&self.world));
        }
        self.report = report;
        Ok(())
    }

    fn report(&self) -> &PlantReport<2, 1> {
        &self.report
    }
    fn set_servo_fault(&mut self, i: usize, fault: Option<crate::actuators::ServoFault>) {
        if i == 0 {
            self.servo.fault = fault;
        }
    }

    fn task_inertia(&self) -> Matrix2<f64> {
        let jac = self.arch.joint_jacobian(&self.config());
        jac.transpose() * self.joint_mass(self.joints().0[0]) * jac
    }
}

impl Physical<2, 1> for Jib {
    type Spec = JibPhysicsSpec;
    fn payload(spec: &JibPhysicsSpec) -> Option<&PayloadSpec> {
        spec.payload.as_ref()
    }
    fn physics_plant(
        &self,
        spec: &JibPhysicsSpec,
        initial: &KinematicPlant<Jib, 2, 1>,
    ) -> Result<Box<dyn SampledPlant<2, 1>>, String> {
        let p = JibPhysics::new(
            self.clone(),
            spec.clone(),
            initial.config,
            initial.steering[0],
            initial.direction,
        )?;
        Ok(Box::new(p))
    }
}
