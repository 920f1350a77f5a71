//! Scooter on rapier: the chassis a dynamic rigid body of its triangular shape,
//! moving in the floor plane (z translation and x, y rotations locked), each
//! steered wheel a friction-limited no-slip constraint at its contact point.

use super::{constrained_step, Contact, PayloadSpec};
use crate::actuators::{Servo, ServoSpec};
use crate::cobot::{Kinematics, Scooter};
use crate::control::Sensors;
use crate::math::{wrap_pi, yaw};
use crate::operator::OperatorView;
use crate::plant::{KinematicPlant, Physical, PlantReport, SampledPlant};
use nalgebra::{Matrix3, Vector2, Vector3};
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
    /// The step's midpoint (second order, SPEC section 13).
    #[default]
    Midpoint,
}

/// The Scooter plant: true geometry, rapier world, servos.
pub struct ScooterPhysics {
    pub arch: Scooter,
    spec: ScooterPhysicsSpec,
    world: PhysicsWorld,
    body: RigidBodyHandle,
    /// Centre of mass in the chassis frame.
    com: Vector2<f64>,
    /// Mass matrix about the chassis reference point, and its inverse.
    mass_matrix: Matrix3<f64>,
    contacts: [Contact; 3],
    pub servos: [Servo; 3],
    /// Pose with theta unwrapped (rapier's rotation is only known modulo 2 pi).
    theta: f64,
    direction: Vector3<f64>,
    /// The velocity over the last step, `v_{k-1/2}` (the step's own, constant over
    /// it), and the estimate at the step's end, `v_k = (3 v_{k-1/2} - v_{k-3/2}) / 2`,
    /// second order: what the sensors read and the report's slip uses.
    last_step_velocity: Vector3<f64>,
    node_velocity: Vector3<f64>,
    /// Whether a step was taken (the first starts from the built state).
    stepped: bool,
    scene: super::Scene,
    payload: Option<super::Payload>,
    /// The contact rows of the step under way and their impulses (N s).
    stops: [super::Stop<3>; super::MAX_STOPS],
    stop_impulse: [f64; super::MAX_STOPS],
    /// Work done on the cobot and energy its constraints took since the start, J.
    ledger: (f64, f64),
    report: PlantReport<3, 3>,
}

impl ScooterPhysics {
    /// Builds the chassis at `config` with the wheels at `steering`. Errors name
    /// what is physically impossible.
    pub fn new(
        arch: Scooter,
        spec: ScooterPhysicsSpec,
        config: Vector3<f64>,
        steering: Vector3<f64>,
        direction: Vector3<f64>,
    ) -> Result<Self, String> {
        let half = spec.thickness / 2.0;
        let mut pts = Vec::with_capacity(6);
        for w in &arch.wheels {
            pts.push(Vector::new(w.x, w.y, -half));
            pts.push(Vector::new(w.x, w.y, half));
        }
        let collider = ColliderBuilder::convex_hull(&pts)
            .ok_or("the chassis shape (the wheel triangle) is degenerate")?
            .mass(spec.mass);
        // Kinematic in rapier: the chassis moves as the constrained solve below says,
        // and a payload's contacts are solved against that motion.
        let body = RigidBodyBuilder::kinematic_velocity_based()
            .translation(Vector::new(config.x, config.y, 0.0))
            .rotation(Vector::new(0.0, 0.0, config.z))
            .enabled_translations(true, true, false)
            .enabled_rotations(false, false, true)
            .can_sleep(false);
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::ZERO;
        world.integration_parameters.dt = 1e-3;
        let (body, chassis) = world.insert(body, collider);
        let scene = super::Scene::build(&mut world, &spec.obstacles, vec![chassis])?;
        let payload = match &spec.payload {
            Some(p) => Some(super::Payload::build(
                &mut world,
                body,
                p,
                spec.gravity,
                half,
                Some(chassis),
            )?),
            None => None,
        };
        let mp = world.bodies[body].mass_properties().local_mprops;
        let com = Vector2::new(mp.local_com.x, mp.local_com.y);
        let inertia = mp.reconstruct_inertia_matrix();
        let i_com = inertia.z_axis.z;
        let normals = normal_loads(&arch, &com, spec.mass * spec.gravity)?;
        let contacts = std::array::from_fn(|i| Contact {
            mu: spec.wheels[i].mu,
            normal: normals[i],
            creep: spec.wheels[i].creep,
        });
        let servos = std::array::from_fn(|i| Servo::new(spec.servo, steering[i]));
        let mut p = ScooterPhysics {
            arch,
            spec,
            world,
            body,
            com,
            mass_matrix: Matrix3::zeros(),
            contacts,
            servos,
            theta: config.z,
            direction,
            last_step_velocity: Vector3::zeros(),
            node_velocity: Vector3::zeros(),
            stepped: false,
            scene,
            payload,
            stops: [super::Stop {
                row: Vector3::zeros(),
                rhs: 0.0,
            }; super::MAX_STOPS],
            stop_impulse: [0.0; super::MAX_STOPS],
            ledger: (0.0, 0.0),
            report: PlantReport::default(),
        };
        p.mass_matrix = p.mass_about_reference(i_com);
        p.direction = p.signed_direction();
        p.report.kinetic_energy = 0.0;
        p.report.payload_position = p.payload.as_ref().map(|l| l.position(&p.world));
        Ok(p)
    }

    /// The mass matrix in task coordinates (x, y, theta) about the reference point.
    pub fn task_mass_matrix(&self) -> Matrix3<f64> {
        self.mass_matrix
    }

    /// Inertia about the centre of mass, about z.
    pub fn inertia(&self) -> f64 {
        self.world.bodies[self.body]
            .mass_properties()
            .local_mprops
            .reconstruct_inertia_matrix()
            .z_axis
            .z
    }

    pub fn mass(&self) -> f64 {
        self.spec.mass
    }

    /// Centre of mass in the chassis frame.
    pub fn center_of_mass(&self) -> Vector2<f64> {
        self.com
    }

    fn com_offset_world(&self) -> Vector2<f64> {
        let (s, c) = self.theta.sin_cos();
        Vector2::new(
            c * self.com.x - s * self.com.y,
            s * self.com.x + c * self.com.y,
        )
    }

    /// The mass matrix in task coordinates, R at the reference point.
    fn mass_about_reference(&self, i_com: f64) -> Matrix3<f64> {
        super::planar_mass_matrix(self.spec.mass, i_com, self.com_offset_world())
    }

    pub fn config(&self) -> Vector3<f64> {
        let t = self.world.bodies[self.body].translation();
        Vector3::new(t.x, t.y, self.theta)
    }

    /// Task velocity of the reference point, `(x_dot, y_dot, theta_dot)`, at the end
    /// of the last step (the second-order estimate from the steps' velocities).
    pub fn velocity(&self) -> Vector3<f64> {
        self.node_velocity
    }

    /// The velocity of the last step (the one the next continues from).
    fn step_velocity(&self) -> Vector3<f64> {
        self.last_step_velocity
    }

    fn steering(&self) -> Vector3<f64> {
        Vector3::new(
            self.servos[0].angle,
            self.servos[1].angle,
            self.servos[2].angle,
        )
    }

    fn signed_direction(&self) -> Vector3<f64> {
        let d = self
            .arch
            .forward(&self.config(), &self.steering())
            .direction;
        crate::math::continuing(&d, &self.direction)
    }

    /// The chassis's kinetic energy (a payload's is [`ScooterPhysics::payload_energy`]).
    pub fn kinetic_energy(&self) -> f64 {
        let v = self.velocity();
        0.5 * v.dot(&(self.mass_matrix * v))
    }

    /// The payload's kinetic plus potential energy (J, potential from the height
    /// `start`), its slide on the deck (m), and its position, if there is one.
    pub fn payload_state(&self, start: f64) -> Option<(f64, f64, [f64; 3])> {
        self.payload.as_ref().map(|p| {
            (
                p.energy(&self.world, start),
                p.slide(&self.world),
                p.position(&self.world),
            )
        })
    }
}

/// Static normal loads of three wheels carrying `weight` at the centre of mass.
fn normal_loads(arch: &Scooter, com: &Vector2<f64>, weight: f64) -> Result<[f64; 3], String> {
    let w = &arch.wheels;
    let a = Matrix3::new(
        1.0, 1.0, 1.0, w[0].x, w[1].x, w[2].x, w[0].y, w[1].y, w[2].y,
    );
    let n = a.try_inverse().ok_or("the wheels stand on one line")?
        * Vector3::new(weight, weight * com.x, weight * com.y);
    if n.iter().any(|v| *v <= 0.0) {
        return Err("the centre of mass is outside the wheel triangle: a wheel would lift".into());
    }
    Ok([n[0], n[1], n[2]])
}

impl SampledPlant<3, 3> for ScooterPhysics {
    fn sensors(&self, time: f64) -> Sensors<3, 3> {
        Sensors {
            time,
            config: self.config(),
            velocity: self.velocity(),
            steering: self.steering(),
            force: self.report.wrench,
        }
    }

    fn view(&self, time: f64) -> OperatorView<3> {
        let r = self.config();
        let (s, c) = r.z.sin_cos();
        let h = self.spec.handle;
        let t = self.direction;
        OperatorView {
            time,
            config: r,
            velocity: self.velocity(),
            direction: t,
            apparent_mass: t.dot(&(self.mass_matrix * t)),
            handle: [r.x + c * h[0] - s * h[1], r.y + s * h[0] + c * h[1]],
            frame: <Scooter as crate::cobot::Architecture<3, 3>>::FRAME,
        }
    }

    fn report(&self) -> &PlantReport<3, 3> {
        &self.report
    }

    /// One control period: servos follow the commanded rates, then `substeps`
    /// physics steps under the human's generalised force `wrench`.
    fn step(&mut self, wrench: &Vector3<f64>, rates: &Vector3<f64>, dt: f64) -> Result<(), String> {
        let n = self.spec.substeps.max(1);
        let h = dt / n as f64;
        self.world.integration_parameters.dt = h;
        let i_com = self.inertia();
        let mut report = PlantReport::<3, 3> {
            wrench: *wrench,
            ..Default::default()
        };
        for _ in 0..n {
            self.mass_matrix = self.mass_about_reference(i_com);
            let r = self.config();
            let o = Vector2::new(r.x, r.y);
            let v_before = self.step_velocity();
            // Centripetal term of a reference point off the centre of mass.
            let d = self.com_offset_world();
            let w = v_before.z;
            let mut bias = Vector3::new(
                self.spec.mass * w * w * d.x,
                self.spec.mass * w * w * d.y,
                0.0,
            );
            // A box on the deck rides with the chassis in the solve; what it took
            // beyond that over the last step comes back as its pull.
            let (mut mass, mut applied) = (self.mass_matrix, *wrench);
            let (mut rigid_mass, mut rigid_bias) = (Matrix3::zeros(), Vector3::zeros());
            if let Some(p) = &self.payload {
                rigid_mass = p.rigid_inertia(&self.world, o);
                rigid_bias = p.rigid_bias(&self.world, o, w);
                mass += rigid_mass;
                bias += rigid_bias;
                applied += p.pull();
            }
            // The rows at the step's midpoint (SPEC section 13; McLachlan and
            // Perlmutter 2006): the steering halfway through the servos' step, and the
            // pose halfway along the step's velocity, predicted with the last step's
            // (within O(h) of this one's, so the midpoint is within O(h^2): the scheme
            // stays second order; tests/turning.rs measures it). Rows of the step's
            // start leave a lateral velocity of about h v w at its end: first order.
            let phi_start = self.steering();
            for (i, s) in self.servos.iter_mut().enumerate() {
                s.step(rates[i], h);
            }
            let midpoint = self.spec.rows == RowPose::Midpoint;
            // From rest (the built state, a node) the forces act for half a step: the
            // steps' velocities are those of their midpoints.
            let first = !self.stepped && midpoint;
            let kick = if first { 0.5 * h } else { h };
            self.stepped = true;
            let rows = if midpoint {
                let phi_mid = 0.5 * (phi_start + self.steering());
                self.arch
                    .constraint_rows(&(r + v_before * (0.5 * h)), &phi_mid)
            } else {
                self.arch.constraint_rows(&r, &phi_start)
            };
            // The obstacles' contacts at the step's start (parry's contact query),
            // solved with the CVTs' rows.
            let n_stops = if self.scene.is_empty() {
                0
            } else {
                self.scene
                    .stops(&self.world, [r.x, r.y], h, &mut self.stops)
            };
            let mut v = v_before;
            let p = constrained_step(
                &rows,
                &mass,
                (&mass, &mass),
                &mut v,
                &(applied + bias),
                &applied,
                h,
                kick,
                &self.contacts,
                &self.stops[..n_stops],
                &mut self.stop_impulse,
            )?;
            self.ledger.0 += p.work;
            self.ledger.1 += p.dissipated;
            report.ledger_energy = 0.5 * v.dot(&(mass * v));
            for i in 0..3 {
                report.force[i] = p.impulse[i] / h;
                if p.skid[i] {
                    report.skid[i] = 1.0;
                }
            }
            // Rapier integrates the pose under the constrained velocity (its solver is
            // told to leave the chassis's contacts to the projection above).
            let b = &mut self.world.bodies[self.body];
            b.set_linvel(Vector::new(v.x - v.z * d.y, v.y + v.z * d.x, 0.0), true);
            b.set_angvel(Vector::new(0.0, 0.0, v.z), true);
            if let Some(p) = &mut self.payload {
                p.before_step(
                    &self.world,
                    o,
                    rigid_mass * (v - v_before) - rigid_bias * kick,
                );
            }
            self.world.step();
            if let Some(p) = &mut self.payload {
                p.after_step(&self.world, h);
            }
            self.theta += wrap_pi(yaw(self.world.bodies[self.body].rotation()) - self.theta);
            if first {
                // The velocity half a step before the start, `2 v_0 - v_{1/2}`.
                self.last_step_velocity = 2.0 * v_before - v;
            }
            self.node_velocity = if midpoint {
                1.5 * v - 0.5 * self.last_step_velocity
            } else {
                v
            };
            self.last_step_velocity = v;
        }
        let contact = self.scene.measure(&self.world, h, &self.stop_impulse);
        report.contacts = contact.touching as f64;
        report.contact_force = contact.force;
        report.clearance = contact.clearance;
        report.contact_depth = contact.depth;
        // Slip at the pose the row reports, with the velocity there; one forward
        // transformation for the allowed direction and the disagreement.
        let (config, steering) = (self.config(), self.steering());
        report.slip = self.arch.constraint_rows(&config, &steering) * self.node_velocity;
        let fwd = self.arch.forward(&config, &steering);
        self.direction = crate::math::continuing(&fwd.direction, &self.direction);
        report.disagreement = fwd.disagreement;
        report.kinetic_energy = self.kinetic_energy();
        (report.work, report.dissipated) = self.ledger;
        if let Some(p) = &self.payload {
            report.payload_slide = p.slide(&self.world);
            report.payload_position = Some(p.position(&self.world));
        }
        report.steering_rate = Vector3::new(
            self.servos[0].rate,
            self.servos[1].rate,
            self.servos[2].rate,
        );
        self.report = report;
        Ok(())
    }

    fn set_servo_fault(&mut self, i: usize, fault: Option<crate::actuators::ServoFault>) {
        if let Some(s) = self.servos.get_mut(i) {
            s.fault = fault;
        }
    }

    fn task_inertia(&self) -> Matrix3<f64> {
        self.mass_matrix
    }
}

impl Physical<3, 3> for Scooter {
    type Spec = ScooterPhysicsSpec;
    fn physics_plant(
        &self,
        spec: &ScooterPhysicsSpec,
        initial: &KinematicPlant<Scooter, 3, 3>,
    ) -> Result<Box<dyn SampledPlant<3, 3>>, String> {
        let p = ScooterPhysics::new(
            self.clone(),
            spec.clone(),
            initial.config,
            initial.steering,
            initial.direction,
        )?;
        Ok(Box::new(p))
    }
    fn obstacles(spec: &ScooterPhysicsSpec) -> &[super::Obstacle] {
        &spec.obstacles
    }
    fn payload(spec: &ScooterPhysicsSpec) -> Option<&PayloadSpec> {
        spec.payload.as_ref()
    }
}
