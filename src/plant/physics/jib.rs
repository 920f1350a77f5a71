//! The jib on rapier: the boom a rigid body on a revolute joint about the fixed
//! vertical pivot axis, the cart a rigid body on a prismatic joint along the boom,
//! and the tetrahedral CVT's coupling of `r_dot / rho` and `theta_dot` a
//! friction-limited velocity constraint in joint space, imposed every substep.

use super::{constrained_step, Contact};
use crate::actuators::{Servo, ServoSpec};
use crate::cobot::{Architecture, Jib, JointSpace, Kinematics};
use crate::control::Sensors;
use crate::math::{perp, wrap_pi, yaw};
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
    theta: f64,
    /// Joint rates `(r_dot, theta_dot)`: the state the dynamics evolve. Rapier's body
    /// velocities are world-frame vectors of the frame at the start of the step, so
    /// reading `r_dot` back from them after the frame has turned would count the
    /// centrifugal term a second time.
    qd: Vector2<f64>,
    direction: Vector2<f64>,
    report: PlantReport<2, 1>,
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
        let p = Vector::new(arch.pivot.x, arch.pivot.y, 0.0);
        let planar = |b: RigidBodyBuilder| {
            b.enabled_translations(true, true, false)
                .enabled_rotations(false, false, true)
                .can_sleep(false)
        };
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::ZERO;
        let ground = world.insert_body(RigidBodyBuilder::fixed().translation(p));
        let (boom, _) = world.insert(
            planar(
                RigidBodyBuilder::dynamic()
                    .translation(p)
                    .rotation(Vector::new(0.0, 0.0, theta)),
            ),
            ColliderBuilder::cuboid(spec.boom_length / 2.0, 0.03, 0.03)
                .translation(Vector::new(spec.boom_length / 2.0, 0.0, 0.0))
                .mass(spec.boom_mass),
        );
        let (s, c) = theta.sin_cos();
        let (cart, _) = world.insert(
            planar(
                RigidBodyBuilder::dynamic()
                    .translation(p + Vector::new(r * c, r * s, 0.0))
                    .rotation(Vector::new(0.0, 0.0, theta)),
            ),
            ColliderBuilder::cuboid(0.1, 0.08, 0.05).mass(spec.cart_mass),
        );
        world.insert_impulse_joint(
            ground,
            boom,
            RevoluteJointBuilder::new(Vector::Z).contacts_enabled(false),
        );
        world.insert_impulse_joint(
            boom,
            cart,
            PrismaticJointBuilder::new(Vector::X).contacts_enabled(false),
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
            theta,
            qd: Vector2::zeros(),
            direction,
            report: PlantReport::default(),
        };
        plant.direction = plant.signed_direction();
        Ok(plant)
    }

    /// Joint coordinates `(r, theta)` from the bodies, and the joint rates.
    pub fn joints(&self) -> (Vector2<f64>, Vector2<f64>) {
        let c = self.world.bodies[self.cart].translation();
        let r = Vector2::new(c.x - self.arch.pivot.x, c.y - self.arch.pivot.y).norm();
        (Vector2::new(r, self.theta), self.qd)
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

    pub fn config(&self) -> Vector2<f64> {
        let (q, _) = self.joints();
        self.arch.pivot + Vector2::new(q[1].cos(), q[1].sin()) * q[0]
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
            let (q, mut qd) = self.joints();
            let r = q[0];
            let config = self.config();
            // Generalised force of the cart force (q_dot = J R_dot, so Q = J^-T F) and the
            // Coriolis terms of diag(m_c, I + m_c r^2) (SPEC section 10).
            let jac = self.arch.joint_jacobian(&config);
            let applied = jac
                .try_inverse()
                .map(|ji| ji.transpose() * wrench)
                .ok_or_else(|| {
                    format!("the cart reached the pivot (r = {r:.2e} m): the jib is singular there")
                })?;
            let mc = self.spec.cart_mass;
            let coriolis = Vector2::new(-mc * r * qd[1] * qd[1], 2.0 * mc * r * qd[0] * qd[1]);
            let t = self.arch.cvts()[0].tangent(self.servo.angle);
            let row: SMatrix<f64, 1, 2> = perp(&t).transpose() * self.arch.transmission(0);
            let m_end = self.joint_mass(r + h * qd[0]);
            let p = constrained_step(
                &row,
                &self.joint_mass(r),
                &m_end,
                &mut qd,
                &(applied - coriolis),
                &applied,
                h,
                h,
                &self.contact,
                &[],
                &mut [0.0; super::MAX_STOPS],
            )?;
            self.qd = qd;
            report.force[0] = p.impulse[0] / h;
            report.slip[0] = p.slip[0];
            if p.skid[0] {
                report.skid[0] = 1.0;
            }
            let (s, c) = self.theta.sin_cos();
            let e_r = Vector::new(c, s, 0.0);
            let e_t = Vector::new(-s, c, 0.0);
            // Both bodies get the velocities of the constrained motion, the boom's centre
            // of mass included, so that the joints have nothing left to correct.
            let boom = &mut self.world.bodies[self.boom];
            let com = boom.center_of_mass();
            boom.set_linvel(
                Vector::new(
                    -qd[1] * (com.y - self.arch.pivot.y),
                    qd[1] * (com.x - self.arch.pivot.x),
                    0.0,
                ),
                true,
            );
            boom.set_angvel(Vector::new(0.0, 0.0, qd[1]), true);
            let cart = &mut self.world.bodies[self.cart];
            cart.set_linvel(e_r * qd[0] + e_t * (r * qd[1]), true);
            cart.set_angvel(Vector::new(0.0, 0.0, qd[1]), true);
            self.world.step();
            self.theta += wrap_pi(yaw(self.world.bodies[self.boom].rotation()) - self.theta);
            self.servo.step(rates[0], h);
        }
        self.direction = self.signed_direction();
        report.kinetic_energy = self.kinetic_energy();
        report.steering_rate = SVector::<f64, 1>::new(self.servo.rate);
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
