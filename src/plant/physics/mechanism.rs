//! One rigid-body plant for every cobot. A cobot's mechanism is data: its links
//! (parry shapes with masses, rapier bodies), where each link is as a function of
//! the task coordinates `R`, and its link Jacobians `B_i(R)` (the link's twist
//! `(v_x, v_y, omega)` at its origin is `B_i R_dot`). Rapier gives each link's
//! mass properties from its shape; the plant assembles the dynamics from them:
//!
//! - the mass matrix `M(R) = sum_i B_i^T M_i B_i`, with `M_i` link i's planar mass
//!   matrix about its origin;
//! - the velocity terms, `sum_i B_i^T (beta_i - M_i B_i_dot R_dot)`: the
//!   centripetal force `beta_i = m_i omega_i^2 d_i` of a link whose centre of mass
//!   is `d_i` from its origin, and the link's twist rate that the coordinates'
//!   motion alone makes;
//! - the CVTs' rows `A(R, phi)` (28) from the architecture's own Jacobians.
//!
//! No cobot writes its mass matrix or Coriolis terms by hand: Scooter is one link
//! (the chassis, `B = I`), the jib two (the boom on the pivot, the cart on the
//! boom). The exact reduced models are in the tests, as references.
//!
//! The step is the leapfrog of docs/theory.md section 13 in `R`: each step's velocity is its
//! midpoint's, the CVTs' rows are taken at the midpoint pose and steering
//! (McLachlan and Perlmutter, "Integrators for nonholonomic mechanical systems",
//! 2006) and their impulses act along the node's rows (the mean of two steps'),
//! the velocity terms at the node velocity (`(3 v_{k-1/2} - v_{k-3/2}) / 2`),
//! the kinetic energy at the steps' midpoints, and the first step from rest kicks
//! for half a step. Nothing rescales the velocity: the energy ledger is the
//! step's own. The links are kinematic bodies in rapier, placed at the new
//! coordinates each substep, where parry finds their contacts; a hanging
//! load's rope, a box's grip on the deck and obstacles' contacts enter the
//! solve as rows, a contact mapped from the touching link's twist through its
//! `B_i`.

use super::payload::{Payload, PayloadSpec};
use super::{
    constrained_step, Contact, Deck, Obstacle, RowPose, Scene, StepInputs, Stop, MAX_STOPS,
};
use crate::actuators::{Servo, ServoFault, ServoSpec};
use crate::cobot::{Architecture, Kinematics};
use crate::control::Sensors;
use crate::operator::OperatorView;
use crate::plant::{KinematicPlant, PlantReport, SampledPlant};
use nalgebra::{Matrix3, SMatrix, SVector, Vector2, Vector3};
use rapier3d_f64::prelude::*;

/// The most links a mechanism has (the per-step work keeps them in fixed arrays).
pub const MAX_LINKS: usize = 8;

/// A link's mass properties as rapier computed them from its shape.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkMass {
    pub mass: f64,
    /// About the centre of mass, about z, kg m^2.
    pub inertia: f64,
    /// Centre of mass in the link's frame, m.
    pub com: Vector2<f64>,
}

impl LinkMass {
    /// The planar mass matrix about the link's origin, the link turned by `angle`.
    pub fn about_origin(&self, angle: f64) -> Matrix3<f64> {
        super::planar_mass_matrix(self.mass, self.inertia, self.com_offset(angle))
    }

    /// The centre of mass from the link's origin in the world frame.
    pub fn com_offset(&self, angle: f64) -> Vector2<f64> {
        let (s, c) = angle.sin_cos();
        Vector2::new(
            c * self.com.x - s * self.com.y,
            s * self.com.x + c * self.com.y,
        )
    }
}

/// A link's pose `(x, y, angle)`, its Jacobian `B_i` (twist per task rate) and
/// its lift (vertical velocity per task rate) at one configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkFrame<const N: usize> {
    pub pose: [f64; 3],
    pub jacobian: SMatrix<f64, 3, N>,
    pub lift: SVector<f64, N>,
}

/// The time step of the central differences the link biases are taken with
/// at `r` moving at `v`: `r` moves by `1e-6` of its scale either side; `None`
/// at rest, where the biases are zero.
pub(super) fn bias_step<const N: usize>(r: &SVector<f64, N>, v: &SVector<f64, N>) -> Option<f64> {
    let speed = v.amax();
    (speed != 0.0).then(|| 1e-6 * (1.0 + r.amax()) / speed)
}

/// What a cobot's rigid-body description gives the generic plant.
pub trait Mechanism<const N: usize, const C: usize>:
    Architecture<N, C> + Clone + Sized + 'static
{
    /// The physical description (masses, friction, servos, obstacles, payload).
    type Spec: Clone + Send;
    /// The links' colliders (shape and mass), in order.
    fn links(&self, spec: &Self::Spec) -> Result<Vec<ColliderBuilder>, crate::plant::PlantError>;
    /// Link `i`'s pose `(x, y, angle)` at the task configuration `r`.
    fn link_pose(&self, i: usize, r: &SVector<f64, N>) -> [f64; 3];
    /// Link `i`'s twist per task rate: `B_i(r)`, 3 x N.
    fn link_jacobian(&self, i: usize, r: &SVector<f64, N>) -> SMatrix<f64, 3, N>;
    /// `B_i_dot(r, v) v`: the twist rate of link i that the motion `v` alone makes.
    /// By default a central difference of `B_i` along `v`.
    fn link_bias(&self, i: usize, r: &SVector<f64, N>, v: &SVector<f64, N>) -> Vector3<f64> {
        let Some(e) = bias_step(r, v) else {
            return Vector3::zeros();
        };
        let d = v * e;
        (self.link_jacobian(i, &(r + d)) - self.link_jacobian(i, &(r - d))) * v / (2.0 * e)
    }
    /// Link `i`'s vertical velocity per task rate (a SCARA arm's links ride its
    /// vertical slide); zero for a mechanism that stays in the floor plane.
    fn link_lift(&self, _i: usize, _r: &SVector<f64, N>) -> SVector<f64, N> {
        SVector::zeros()
    }
    /// The vertical acceleration of link `i` that the motion `v` alone makes,
    /// `d/dt (link_lift) . v`; by default a central difference along `v`.
    fn lift_bias(&self, i: usize, r: &SVector<f64, N>, v: &SVector<f64, N>) -> f64 {
        let Some(e) = bias_step(r, v) else {
            return 0.0;
        };
        let d = v * e;
        (self.link_lift(i, &(r + d)) - self.link_lift(i, &(r - d))).dot(v) / (2.0 * e)
    }
    /// Each of the first `n` links' frame at `r`, handed to `each` in order. By
    /// default link by link; a mechanism whose links share a costly evaluation
    /// at `r` (an arm's joint solve and chain walk) does it once.
    fn link_frames(
        &self,
        r: &SVector<f64, N>,
        n: usize,
        each: &mut impl FnMut(usize, &LinkFrame<N>),
    ) {
        for i in 0..n {
            let f = LinkFrame {
                pose: self.link_pose(i, r),
                jacobian: self.link_jacobian(i, r),
                lift: self.link_lift(i, r),
            };
            each(i, &f);
        }
    }
    /// [`Mechanism::link_frames`] with each link's `B_i_dot v` and, where it
    /// lifts, its lift bias ([`Mechanism::link_bias`], [`Mechanism::lift_bias`])
    /// at `r` moving at `v`.
    fn link_motions(
        &self,
        r: &SVector<f64, N>,
        v: &SVector<f64, N>,
        n: usize,
        each: &mut impl FnMut(usize, &LinkFrame<N>, Vector3<f64>, f64),
    ) {
        self.link_frames(r, n, &mut |i, f| {
            let lifts = f.lift != SVector::<f64, N>::zeros();
            let lift_bias = if lifts { self.lift_bias(i, r, v) } else { 0.0 };
            each(i, f, self.link_bias(i, r, v), lift_bias);
        });
    }
    /// Each CVT's friction, normal load and creep, from the links' mass properties.
    fn cvt_contacts(
        &self,
        spec: &Self::Spec,
        links: &[LinkMass],
    ) -> Result<[Contact; C], crate::plant::PlantError>;
    /// The share of a `weight` (N) resting on the carrier at `at` (its own
    /// frame, m) that each CVT's contact carries: a box on Scooter's deck
    /// loads its wheels (none where the CVTs do not bear the carrier's weight).
    fn carried_loads(&self, _at: [f64; 2], _weight: f64) -> [f64; C] {
        [0.0; C]
    }
    /// Where the human holds the cobot at `r` (world frame).
    fn handle(&self, spec: &Self::Spec, r: &SVector<f64, N>) -> [f64; 2];
    /// Refuses a configuration the mechanism cannot take (at the start, or reached
    /// during a run), naming why.
    fn check(
        &self,
        _spec: &Self::Spec,
        _r: &SVector<f64, N>,
        _at_start: bool,
    ) -> Result<(), crate::plant::StepError> {
        Ok(())
    }
    /// The mechanism's end stops near `r` as one-sided rows for a step `h` (a
    /// joint at its limit), written to `out`; returns how many.
    fn limits(
        &self,
        _spec: &Self::Spec,
        _r: &SVector<f64, N>,
        _h: f64,
        _out: &mut [Stop<N>],
    ) -> usize {
        0
    }
    /// The steering servos, the substeps per control period and gravity.
    fn settings(spec: &Self::Spec) -> Settings;
    /// Where each step takes the CVTs' rows.
    fn rows(_spec: &Self::Spec) -> RowPose {
        RowPose::Midpoint
    }
    fn obstacles(_spec: &Self::Spec) -> &[Obstacle] {
        &[]
    }
    /// The payload, the link that carries it, and the height of that link's top
    /// face (where a box rests), m.
    fn payload(_spec: &Self::Spec) -> Option<(&PayloadSpec, usize, f64)> {
        None
    }
}

/// What every mechanism's description sets besides its links.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    pub servo: ServoSpec,
    /// Physics substeps per control period.
    pub substeps: u32,
    /// On the wheels' normal loads and on a payload, m/s^2.
    pub gravity: f64,
}

/// The generic rigid-body plant of a [`Mechanism`].
pub struct MechanismPlant<A: Mechanism<N, C>, const N: usize, const C: usize> {
    pub arch: A,
    spec: A::Spec,
    world: PhysicsWorld,
    bodies: Vec<RigidBodyHandle>,
    masses: Vec<LinkMass>,
    contacts: [Contact; C],
    pub servos: [Servo; C],
    /// Task coordinates (angles unwrapped): the state the dynamics evolve.
    r: SVector<f64, N>,
    /// The velocity over the last step, `v_{k-1/2}`, and the second-order estimate
    /// at its end, `(3 v_{k-1/2} - v_{k-3/2}) / 2`: what the sensors read.
    step_velocity: SVector<f64, N>,
    node_velocity: SVector<f64, N>,
    /// The last step's midpoint rows (none before the first step, which starts
    /// from the built state, at rest).
    last_rows: Option<SMatrix<f64, C, N>>,
    /// A hanging load's rope rows of the last step, the cobot's and the load's.
    last_rope: Option<(SVector<f64, N>, Vector3<f64>)>,
    /// A box's deck rows of the last step, while it grips.
    last_deck: Option<SMatrix<f64, 3, N>>,
    scene: Scene,
    payload: Option<(Payload, usize)>,
    stops: [Stop<N>; MAX_STOPS],
    stop_impulse: [f64; MAX_STOPS],
    /// Where the last substep's contacts are (floor plane, m), and how many.
    stop_points: [[f64; 2]; MAX_STOPS],
    n_stops: usize,
    /// Work done on the cobot (and a box it carries) and energy its constraints
    /// took since the start, J.
    ledger: (f64, f64),
    /// The person's work since the start, J.
    human_work: f64,
    direction: SVector<f64, N>,
    report: PlantReport<N, C>,
}

/// Where one substep starts and how it is taken: the configuration `r` and the
/// last step's velocity `v_before`, its length `h` and how long its forces act
/// (`kick`), gravity, and whether rows are taken at the step's midpoint.
#[derive(Clone, Copy, Debug)]
struct Substep<const N: usize> {
    r: SVector<f64, N>,
    v_before: SVector<f64, N>,
    h: f64,
    kick: f64,
    gravity: f64,
    midpoint: bool,
}

/// Rapier pose of a link at `(x, y, angle)`.
fn planar_pose(p: [f64; 3]) -> Pose {
    Pose::new(Vector::new(p[0], p[1], 0.0), Vector::new(0.0, 0.0, p[2]))
}

impl<A: Mechanism<N, C> + Kinematics<N, C>, const N: usize, const C: usize>
    MechanismPlant<A, N, C>
{
    /// Builds the mechanism at rest at `config` with the CVTs at `steering`. Errors
    /// name what is physically impossible.
    pub fn new(
        arch: A,
        spec: A::Spec,
        config: SVector<f64, N>,
        steering: SVector<f64, C>,
        direction: SVector<f64, N>,
    ) -> Result<Self, crate::plant::PlantError> {
        arch.check(&spec, &config, true)?;
        let colliders = arch.links(&spec)?;
        if colliders.is_empty() || colliders.len() > MAX_LINKS {
            return Err(crate::plant::PlantError::cobot(format!(
                "a mechanism has 1 to {MAX_LINKS} links (this one {})",
                colliders.len()
            )));
        }
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::ZERO;
        world.integration_parameters.dt = 1e-3;
        let (mut bodies, mut parts, mut masses) = (Vec::new(), Vec::new(), Vec::new());
        for (i, collider) in colliders.into_iter().enumerate() {
            let body = RigidBodyBuilder::kinematic_position_based()
                .pose(planar_pose(arch.link_pose(i, &config)))
                .can_sleep(false);
            let (b, c) = world.insert(body, collider);
            let mp = world.bodies[b].mass_properties().local_mprops;
            let inertia = mp.reconstruct_inertia_matrix().z_axis.z;
            if !(mp.mass() > 0.0 && inertia > 0.0) {
                return Err(crate::plant::PlantError::cobot(format!(
                    "link {i} has no mass or no inertia"
                )));
            }
            masses.push(LinkMass {
                mass: mp.mass(),
                inertia,
                com: Vector2::new(mp.local_com.x, mp.local_com.y),
            });
            bodies.push(b);
            parts.push(c);
        }
        let mut scene = Scene::build(&mut world, A::obstacles(&spec), parts.clone())?;
        let mut payload = A::payload(&spec).map(|(p, carrier, deck)| {
            let gravity = A::settings(&spec).gravity;
            let at = Some(parts[carrier]);
            (
                Payload::build(&mut world, bodies[carrier], p, gravity, deck, at),
                carrier,
            )
        });
        if let Some((p, _)) = &mut payload {
            let collider = p.collider();
            if let Some(l) = &mut p.hanging {
                l.mover =
                    scene.carry(&world, collider, Vector3::repeat(1.0 / l.mass), false, 0.0)?;
            }
            if let Some(b) = &mut p.riding {
                b.mover = scene.carry(&world, collider, b.inverse_mass(), true, b.mu)?;
            }
        }
        let contacts = arch.cvt_contacts(&spec, &masses)?;
        let servo = A::settings(&spec).servo;
        let servos = std::array::from_fn(|i| Servo::new(servo, steering[i]));
        let mut p = MechanismPlant {
            arch,
            spec,
            world,
            bodies,
            masses,
            contacts,
            servos,
            r: config,
            step_velocity: SVector::zeros(),
            node_velocity: SVector::zeros(),
            last_rows: None,
            last_rope: None,
            last_deck: None,
            scene,
            payload,
            stops: [Stop::NONE; MAX_STOPS],
            stop_impulse: [0.0; MAX_STOPS],
            stop_points: [[0.0; 2]; MAX_STOPS],
            n_stops: 0,
            ledger: (0.0, 0.0),
            human_work: 0.0,
            direction,
            report: PlantReport::default(),
        };
        p.direction = p.signed_direction();
        p.report.moved = p.scene.moved();
        // Where the cobot starts among the obstacles: the first row's clearance and
        // contacts are measured, not the no-obstacle default.
        let start = p.scene.measure::<N>(&p.world, 1.0, &[], &[]);
        p.report.contacts = start.touching as f64;
        p.report.clearance = start.clearance;
        p.report.contact_depth = start.depth;
        p.report.stored_energy = p.stored_energy(0.0);
        if let Some((l, _)) = &p.payload {
            p.report.payload_swing = l.swing(&p.world);
            p.report.payload_position = Some(l.position());
        }
        Ok(p)
    }

    /// The mass matrix in task coordinates at `r`.
    pub fn mass_matrix(&self, r: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        let mut m = SMatrix::<f64, N, N>::zeros();
        self.arch.link_frames(r, self.masses.len(), &mut |i, f| {
            let link = &self.masses[i];
            let b = f.jacobian;
            m += b.transpose() * link.about_origin(f.pose[2]) * b;
            m += f.lift * f.lift.transpose() * link.mass;
        });
        m
    }

    /// The velocity terms at `r` moving at `v`, on the force side:
    /// `sum_i B_i^T (beta_i - M_i B_i_dot v)`.
    fn velocity_terms(&self, r: &SVector<f64, N>, v: &SVector<f64, N>) -> SVector<f64, N> {
        let mut q = SVector::<f64, N>::zeros();
        self.arch
            .link_motions(r, v, self.masses.len(), &mut |i, f, bias, lift_bias| {
                let link = &self.masses[i];
                let b = f.jacobian;
                let angle = f.pose[2];
                let w = (b * v)[2];
                let d = link.com_offset(angle);
                let beta = Vector3::new(link.mass * w * w * d.x, link.mass * w * w * d.y, 0.0);
                let own = link.about_origin(angle) * bias;
                q += b.transpose() * (beta - own);
                if f.lift != SVector::<f64, N>::zeros() {
                    q -= f.lift * (link.mass * lift_bias);
                }
            });
        q
    }

    pub fn config(&self) -> SVector<f64, N> {
        self.r
    }

    /// Task velocity at the end of the last step (the second-order estimate).
    pub fn velocity(&self) -> SVector<f64, N> {
        self.node_velocity
    }

    fn steering(&self) -> SVector<f64, C> {
        SVector::<f64, C>::from_fn(|i, _| self.servos[i].angle)
    }

    fn signed_direction(&self) -> SVector<f64, N> {
        let d = self.arch.forward(&self.r, &self.steering()).direction;
        crate::math::continuing(&d, &self.direction)
    }

    /// The cobot's kinetic energy (a payload's is apart).
    pub fn kinetic_energy(&self) -> f64 {
        let v = self.node_velocity;
        0.5 * v.dot(&(self.mass_matrix(&self.r) * v))
    }

    /// The energy the cobot (`cobot`: its kinetic energy as the ledger measures it)
    /// and the payload hold: kinetic, and height under the world's gravity.
    fn stored_energy(&self, cobot: f64) -> f64 {
        let g = -self.world.gravity.z;
        let h = self.world.integration_parameters.dt;
        let payload = match self.payload.as_ref() {
            Some((p, _)) => match (&p.hanging, &p.riding) {
                (Some(l), _) => l.energy(g, h),
                (_, Some(b)) => b.kinetic_energy() + b.mass * g * b.height,
                _ => 0.0,
            },
            None => 0.0,
        };
        cobot + payload
    }

    /// Places every body where the step sent it, and its colliders with it:
    /// every body is kinematic (the plant's solve moves them all), so rapier's
    /// own step, its broad phase and island solver, has nothing to do.
    fn advance_world(&mut self) {
        for (_, b) in self.world.bodies.iter_mut() {
            if b.is_kinematic() {
                let next = *b.next_position();
                b.set_position(next, false);
            }
        }
        self.world
            .bodies
            .propagate_modified_body_positions_to_colliders(&mut self.world.colliders);
    }

    /// Puts a hanging load's free velocity under gravity into its mover, and
    /// gives its rope as a row of the substep `at`. The rows are taken at the
    /// step's midpoint as the CVTs' are, the tension along the mean of the
    /// last step's and these; the rate asked of the rope's length takes it
    /// back to its length at the step's end (none when it is exactly taut).
    fn prepare_rope(&mut self, at: &Substep<N>) -> Option<super::RopeRow<N>> {
        let Substep {
            r,
            v_before,
            h,
            kick,
            gravity: g,
            midpoint,
        } = *at;
        let r = &r;
        let (p, carrier) = self.payload.as_ref()?;
        let l = p.hanging?;
        let anchor = |x: &SVector<f64, N>| {
            let pose = self.arch.link_pose(*carrier, x);
            Vector3::new(pose[0], pose[1], 0.0)
        };
        let (r_mid, x_mid) = if midpoint {
            (
                r + v_before * (0.5 * h),
                l.position + l.velocity * (0.5 * h),
            )
        } else {
            (*r, l.position)
        };
        self.scene.motion[l.mover].velocity = l.velocity - Vector3::new(0.0, 0.0, g * kick);
        let d = x_mid - anchor(&r_mid);
        let length = d.norm();
        // Nearer the cart than half its length a rope cannot go taut within a
        // step: the load falls free (and the row's direction is undefined at
        // the anchor).
        if !(length > 0.5 * l.rope) {
            return None;
        }
        let n = d / length;
        let b = self.arch.link_jacobian(*carrier, &r_mid);
        let row = b.row(0).transpose() * n.x + b.row(1).transpose() * n.y;
        let now = (l.position - anchor(r)).norm_squared();
        // The node's row, while the rope stays taut from one step to the next
        // (the mean of a slack step's direction and this one's is no node's).
        let (push, load_push) = match self.last_rope {
            Some((last, last_load)) if last_load.dot(&n) > 0.5 => {
                ((last + row) * 0.5, (last_load + n) * 0.5)
            }
            _ => (row, n),
        };
        Some(super::RopeRow {
            load: l.mover,
            mass: l.mass,
            row,
            load_row: n,
            push,
            load_push,
            rhs: (l.rope * l.rope - now) / (2.0 * h * length),
        })
    }

    /// Puts a box's twist into its mover and, while it rides on the deck, gives
    /// the deck's grip on it as rows of the substep `at`: the deck's twist
    /// under the box's centre, both taken at the step's midpoint as the CVTs'
    /// rows are, pushing along the mean of the last step's rows and these while
    /// it grips, and the friction's bounds under gravity over the time the
    /// step's forces act. Off the deck the floor's friction holds it.
    fn prepare_deck(&mut self, at: &Substep<N>) -> Option<Deck<N>> {
        let (p, carrier) = self.payload.as_ref()?;
        let b = p.riding?;
        let grip = b.mu * b.mass * at.gravity * at.kick;
        let mover = &mut self.scene.motion[b.mover];
        mover.velocity = b.velocity;
        mover.floor_impulse = Vector3::zeros();
        (mover.floor, mover.spin) = if b.off {
            (grip, grip * b.gyration())
        } else {
            (0.0, 0.0)
        };
        if b.off {
            return None;
        }
        let half = if at.midpoint { 0.5 * at.h } else { 0.0 };
        let centre = [
            b.pose[0] + b.velocity.x * half,
            b.pose[1] + b.velocity.y * half,
        ];
        let rows = self.deck_rows(*carrier, &(at.r + at.v_before * half), centre);
        Some(Deck {
            mover: b.mover,
            rows,
            push: self.last_deck.map_or(rows, |last| (last + rows) * 0.5),
            slide: grip,
            spin: grip * b.gyration(),
        })
    }

    /// The deck's twist at the floor point `centre` (a box's centre) per task
    /// rate at `r`: the carrier link's twist at its origin, shifted there.
    fn deck_rows(
        &self,
        carrier: usize,
        r: &SVector<f64, N>,
        centre: [f64; 2],
    ) -> SMatrix<f64, 3, N> {
        let pose = self.arch.link_pose(carrier, r);
        let d = Vector2::new(centre[0] - pose[0], centre[1] - pose[1]);
        let shift = Matrix3::new(1.0, 0.0, -d.y, 0.0, 1.0, d.x, 0.0, 0.0, 1.0);
        shift * self.arch.link_jacobian(carrier, r)
    }

    /// A box riding on the deck (not slid off it), and the link that carries it.
    fn on_deck(&self) -> Option<(super::payload::Riding, usize)> {
        let (p, carrier) = self.payload.as_ref()?;
        p.riding.filter(|b| !b.off).map(|b| (b, *carrier))
    }

    /// The CVTs' contacts at `r`, a box riding on the deck adding its weight to
    /// their normal loads where it stands.
    fn loaded_contacts(&self, r: &SVector<f64, N>) -> [Contact; C] {
        let mut contacts = self.contacts;
        if let Some((b, carrier)) = self.on_deck() {
            let pose = self.arch.link_pose(carrier, r);
            let (s, c) = pose[2].sin_cos();
            let (dx, dy) = (b.pose[0] - pose[0], b.pose[1] - pose[1]);
            let at = [c * dx + s * dy, -s * dx + c * dy];
            let g = A::settings(&self.spec).gravity;
            for (contact, share) in contacts
                .iter_mut()
                .zip(self.arch.carried_loads(at, b.mass * g))
            {
                contact.normal += share;
            }
        }
        contacts
    }

    /// The links' mass properties, as rapier computed them.
    pub fn link_masses(&self) -> &[LinkMass] {
        &self.masses
    }

    /// Where the payload's centre is (world frame, m), if there is one.
    pub fn payload_position(&self) -> Option<[f64; 3]> {
        self.payload.as_ref().map(|(p, _)| p.position())
    }

    /// How far a payload box has slid on its deck (m), if there is a payload.
    pub fn payload_slide(&self) -> Option<f64> {
        self.payload.as_ref().map(|(p, _)| p.slide(&self.world))
    }
}

impl<A: Mechanism<N, C> + Kinematics<N, C>, const N: usize, const C: usize> SampledPlant<N, C>
    for MechanismPlant<A, N, C>
{
    fn sensors(&self, time: f64) -> Sensors<N, C> {
        Sensors {
            time,
            config: self.r,
            velocity: self.node_velocity,
            steering: self.steering(),
            force: self.report.wrench,
        }
    }

    fn view(&self, time: f64) -> OperatorView<N> {
        let t = self.direction;
        OperatorView {
            time,
            config: self.r,
            velocity: self.node_velocity,
            direction: t,
            apparent_mass: t.dot(&(self.mass_matrix(&self.r) * t)),
            handle: self.arch.handle(&self.spec, &self.r),
            frame: A::FRAME,
        }
    }

    fn report(&self) -> &PlantReport<N, C> {
        &self.report
    }

    /// One control period: servos follow the commanded rates, then `substeps`
    /// constrained steps under the human's generalised force `wrench`.
    fn step(
        &mut self,
        wrench: &SVector<f64, N>,
        rates: &SVector<f64, C>,
        dt: f64,
    ) -> Result<(), crate::plant::StepError> {
        let n = A::settings(&self.spec).substeps.max(1);
        let h = dt / n as f64;
        self.world.integration_parameters.dt = h;
        let mut report = PlantReport::<N, C> {
            wrench: *wrench,
            ..Default::default()
        };
        let midpoint = A::rows(&self.spec) == RowPose::Midpoint;
        let mut own_energy = 0.0;
        for _ in 0..n {
            let r = self.r;
            self.arch.check(&self.spec, &r, false)?;
            let v_before = self.step_velocity;
            let node = self.node_velocity;
            let mass = self.mass_matrix(&r);
            let applied = *wrench;
            let bias = self.velocity_terms(&r, &node);
            let phi_start = self.steering();
            for (i, s) in self.servos.iter_mut().enumerate() {
                s.step(rates[i], h);
            }
            let first = midpoint && self.last_rows.is_none();
            let kick = if first { 0.5 * h } else { h };
            let rows = if midpoint {
                let phi_mid = 0.5 * (phi_start + self.steering());
                self.arch
                    .constraint_rows(&(r + v_before * (0.5 * h)), &phi_mid)
            } else {
                self.arch.constraint_rows(&r, &phi_start)
            };
            // The impulses act along the node's rows, the mean of the last step's
            // and this one's: a velocity turned from one step's allowed direction
            // to the next by an impulse normal to their bisector keeps its energy,
            // so workless rows stay workless to second order (docs/theory.md
            // section 13). The first step from rest has only its own.
            let impulse_rows = match (&self.last_rows, midpoint) {
                (Some(last), true) => (last + rows) * 0.5,
                _ => rows,
            };
            self.last_rows = midpoint.then_some(rows);
            let n_stops = if self.scene.is_empty() {
                0
            } else {
                let arch = &self.arch;
                self.scene.stops(
                    &self.world,
                    h,
                    &|i| {
                        let pose = arch.link_pose(i, &r);
                        ([pose[0], pose[1]], arch.link_jacobian(i, &r))
                    },
                    &mut self.stops,
                    &mut self.stop_points,
                )
            };
            let n_contacts = n_stops;
            let n_stops = n_stops
                + self
                    .arch
                    .limits(&self.spec, &r, h, &mut self.stops[n_stops..]);
            self.n_stops = n_stops;
            // The mass matrix the step's velocity is measured with, at its midpoint:
            // the coming step's velocity extrapolated, `2 v_k - v_{k-1/2}` (the last
            // step's there would leave an O(h^2) mismatch a step, first order over a
            // run).
            let after = if midpoint {
                self.mass_matrix(&(r + (node * 2.0 - v_before) * (0.5 * h)))
            } else {
                mass
            };
            let gravity = A::settings(&self.spec).gravity;
            let at = Substep {
                r,
                v_before,
                h,
                kick,
                gravity,
                midpoint,
            };
            let rope = self.prepare_rope(&at);
            let mut v = v_before;
            self.scene.prepare(h, gravity);
            let deck = self.prepare_deck(&at);
            let inputs = StepInputs {
                rows: &rows,
                impulse_rows: &impulse_rows,
                mass: &mass,
                force: &(applied + bias),
                applied: &applied,
                human: wrench,
                h,
                kick,
                contacts: &self.loaded_contacts(&r),
                stops: &self.stops[..n_stops],
                rope: rope.as_ref(),
                deck: deck.as_ref(),
            };
            let p = constrained_step(
                &inputs,
                &mut v,
                &mut self.stop_impulse,
                &mut self.scene.motion,
            )?;
            let mut carried = 0.0;
            if let Some((p, _)) = self.payload.as_mut() {
                if let Some(l) = p.hanging.as_mut() {
                    l.velocity = self.scene.motion[l.mover].velocity;
                    l.position += l.velocity * h;
                }
                if let Some(b) = p.riding.as_mut() {
                    b.velocity = self.scene.motion[b.mover].velocity;
                    b.advance(h);
                    if !b.off {
                        carried = b.kinetic_energy();
                    }
                }
            }
            self.last_rope = rope
                .filter(|_| midpoint && p.rope > 0.0)
                .map(|r| (r.row, r.load_row));
            self.last_deck = deck.filter(|_| midpoint && p.gripped).map(|d| d.rows);
            self.ledger.0 += p.work;
            self.ledger.1 += p.dissipated;
            self.human_work += p.human_work;
            own_energy = 0.5 * v.dot(&(after * v));
            report.ledger_energy = own_energy + carried;
            for i in 0..C {
                report.force[i] = p.impulse[i] / h;
                if p.skid[i] {
                    report.skid[i] = 1.0;
                }
            }
            // The end stops' rows follow the obstacles' in the same solve.
            report.stop_force = self.stop_impulse[n_contacts..n_stops].iter().sum::<f64>() / h;
            let next = r + v * h;
            let (bodies, world) = (&self.bodies, &mut self.world);
            self.arch.link_frames(&next, bodies.len(), &mut |i, f| {
                world.bodies[bodies[i]].set_next_kinematic_position(planar_pose(f.pose));
            });
            self.scene.advance(&mut self.world, h);
            if let Some((p, _)) = &self.payload {
                p.place(&mut self.world);
            }
            self.advance_world();
            // A box whose centre left the deck leaves the cobot: its kinetic
            // energy is work done on it, as far as the cobot's ledger goes.
            if let Some(gone) = self
                .payload
                .as_mut()
                .and_then(|(p, _)| p.leave_deck(&self.world))
            {
                self.ledger.0 -= gone;
                self.scene.drop_load();
                report.ledger_energy -= gone;
            }
            self.r = next;
            if first {
                // The velocity half a step before the start, `2 v_0 - v_{1/2}`.
                self.step_velocity = 2.0 * v_before - v;
            }
            self.node_velocity = if midpoint {
                // Extrapolated to the new node. Where that crosses zero the motion
                // stops within the half step (a constant-acceleration extrapolation
                // would run on past it by half the last step's change and report a
                // reversal that never happens): the node is at rest, and the next
                // kick decides whether the motion reverses.
                let ahead = 1.5 * v - 0.5 * self.step_velocity;
                if ahead.dot(&self.step_velocity) < 0.0 {
                    SVector::zeros()
                } else {
                    ahead
                }
            } else {
                v
            };
            self.step_velocity = v;
        }
        let contact = self.scene.measure(
            &self.world,
            h,
            &self.stops[..self.n_stops],
            &self.stop_impulse,
        );
        report.moved = self.scene.moved();
        report.contacts = contact.touching as f64;
        report.contact_force = contact.force;
        report.clearance = contact.clearance;
        report.contact_depth = contact.depth;
        report.contact_point = (0..self.n_stops)
            .filter(|&j| self.stops[j].on_cobot && self.stop_impulse[j] > 0.0)
            .max_by(|&a, &b| self.stop_impulse[a].total_cmp(&self.stop_impulse[b]))
            .map(|j| self.stop_points[j]);
        // Slip at the pose the row reports, with the velocity there; one forward
        // transformation for the allowed direction and the disagreement.
        let steering = self.steering();
        let rows = self.arch.constraint_rows(&self.r, &steering);
        report.slip = rows * self.node_velocity;
        let fwd = crate::cobot::kinematics::forward_of_rows(&rows);
        self.direction = crate::math::continuing(&fwd.direction, &self.direction);
        report.disagreement = fwd.disagreement;
        report.kinetic_energy = self.kinetic_energy();
        report.stored_energy = self.stored_energy(own_energy);
        report.human_work = self.human_work;
        (report.work, report.dissipated) = self.ledger;
        if let Some((p, _)) = &self.payload {
            report.payload_swing = p.swing(&self.world);
            report.payload_slide = p.slide(&self.world);
            report.payload_off = p.off_deck();
            report.payload_position = Some(p.position());
            report.payload_kinetic_energy = p.kinetic_energy();
        }
        report.steering_rate = SVector::<f64, C>::from_fn(|i, _| self.servos[i].rate);
        self.report = report;
        Ok(())
    }

    fn set_servo_fault(&mut self, i: usize, fault: Option<ServoFault>) {
        if let Some(s) = self.servos.get_mut(i) {
            s.fault = fault;
        }
    }

    /// The inertia the wheels' grip carries: the links', and a box riding on
    /// the deck (with its weight in the grip, so that what the grip allows a
    /// turn is the whole load's).
    fn task_inertia(&self) -> SMatrix<f64, N, N> {
        let mut m = self.mass_matrix(&self.r);
        if let Some((b, carrier)) = self.on_deck() {
            let rows = self.deck_rows(carrier, &self.r, [b.pose[0], b.pose[1]]);
            let m_b = Matrix3::from_diagonal(&Vector3::new(b.mass, b.mass, b.inertia));
            m += rows.transpose() * m_b * rows;
        }
        m
    }

    fn grip(&self) -> Option<f64> {
        let loaded = self.loaded_contacts(&self.r);
        Some(loaded.iter().map(|c| c.mu * c.normal).sum())
    }
}

/// The physics plant of a mechanism, built at the state of the run's initial
/// kinematic plant: what each description's `Physical` impl returns.
pub fn physics_plant<A: Mechanism<N, C> + Kinematics<N, C>, const N: usize, const C: usize>(
    arch: &A,
    spec: &A::Spec,
    initial: &KinematicPlant<A, N, C>,
) -> Result<crate::plant::BoxedPlant<N, C>, crate::plant::PlantError> {
    let plant = MechanismPlant::new(
        arch.clone(),
        spec.clone(),
        *initial.config(),
        *initial.steering(),
        *initial.direction(),
    )?;
    Ok(Box::new(plant))
}
