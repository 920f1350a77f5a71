//! Payloads the controller does not know: a load hanging from the jib's cart on a
//! rope, a box riding on Scooter's deck.
//!
//! A hanging load is a point mass in the plant's own solve: the rope is one
//! row beside the CVTs' (`RopeRow`), taut or slack, solved with them in the
//! same step, so the cobot feels the load's inertia as it moves, not a step
//! later. Its rapier body is kinematic, a small ball placed where the solve
//! takes the load, so that its contacts with obstacles are found (and solved as
//! the load's own rows).
//!
//! A box is a dynamic rapier body under gravity; rapier solves its contacts
//! with the deck (with friction, so the box can slide) against the cobot's
//! body, which is kinematic in rapier: its motion is the plant's constrained
//! solve. The coupling back is partitioned, one substep behind: the impulse
//! rapier gave the box over a step (its momentum change in the floor plane;
//! gravity's is vertical) is the reaction on the carrier in the next solve. A
//! box that sticks to the deck would make that lag ring (the reaction of a
//! velocity-matching contact, fed back late, alternates in sign when the box is
//! heavy against the cobot), so a box's rigid inertia rides with the carrier in
//! the solve ([`Payload::rigid_inertia`]) and only the impulse beyond what that
//! solve gave it is fed back: nothing while the box sticks, the friction force
//! less the box's own inertia while it slides. Both sides count the same
//! momentum, so nothing is lost or made over a run.

use nalgebra::{Matrix3, SMatrix, SVector, Vector2, Vector3};
use rapier3d_f64::prelude::*;

/// A payload as the world file describes it.
#[derive(Clone, Debug, PartialEq)]
pub enum PayloadSpec {
    /// A point load of `mass` (kg) on a rope of length `rope` (m) from the carrier,
    /// the rope tilted at the start by `|swing|` rad from the vertical toward the
    /// horizontal direction of `swing`.
    Suspended {
        mass: f64,
        rope: f64,
        swing: [f64; 2],
    },
    /// A box of `mass` (kg) and `half_extents` (m) on the deck, its centre at
    /// `offset` (m, carrier frame), held by friction `mu` against the deck.
    Box {
        mass: f64,
        half_extents: [f64; 3],
        offset: [f64; 2],
        mu: f64,
    },
}

impl PayloadSpec {
    pub fn mass(&self) -> f64 {
        match self {
            PayloadSpec::Suspended { mass, .. } | PayloadSpec::Box { mass, .. } => *mass,
        }
    }
}

/// A hanging load's radius, m, for its contacts with obstacles only: its
/// dynamics are a point mass's.
pub const LOAD_RADIUS: f64 = 0.05;

/// A load hanging on a rope, as the plant's solve moves it: a point mass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hanging {
    pub mass: f64,
    /// The rope's length, m.
    pub rope: f64,
    /// Where the load is (world frame, m), and its velocity over the last step (m/s).
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    /// Its index among the solve's movers.
    pub mover: usize,
}

impl Hanging {
    /// Kinetic energy and height under gravity `g` (J), the height taken at the
    /// mean of the last step's two ends, `h` long: the energy the step's
    /// leapfrog keeps (docs/theory.md section 13).
    pub fn energy(&self, g: f64, h: f64) -> f64 {
        let z = self.position.z - 0.5 * h * self.velocity.z;
        0.5 * self.mass * self.velocity.norm_squared() + self.mass * g * z
    }
}

/// A payload in one rapier world.
#[derive(Clone, Debug)]
pub struct Payload {
    pub spec: PayloadSpec,
    body: RigidBodyHandle,
    collider: ColliderHandle,
    carrier: RigidBodyHandle,
    /// Momentum before the step under way: linear, and angular about the centre
    /// of mass (world frame), with the centre of mass then.
    before: (Vector3<f64>, Vector3<f64>, Vector3<f64>),
    /// The point the carrier's twist is taken at over that step, and the impulse its
    /// solve gave the payload's rigid inertia.
    carried: (Vector2<f64>, Vector3<f64>),
    /// The reaction on the carrier over the last step, in carrier twist
    /// coordinates at the point given to [`Payload::after_step`]: (Fx, Fy, Mz), N and N m.
    pull: Vector3<f64>,
    /// Where the box started in the carrier's frame.
    start_offset: Vector2<f64>,
    /// The floor a box lands on once it slides off the deck (the carrier's
    /// bottom face's plane), and the deck it rode on (the carrier's collider).
    floor: Option<ColliderHandle>,
    deck: Option<ColliderHandle>,
    /// Whether the box has left the deck (for good: it is on the floor below).
    off: bool,
    /// A hanging load's state, which the plant's solve moves.
    pub hanging: Option<Hanging>,
}

/// The floor's half thickness, m (a slab under the carrier's bottom face).
const FLOOR_DEPTH: f64 = 0.5;

fn v3(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

impl Payload {
    /// Adds the payload to `world`, attached to (or resting on) `carrier`, whose
    /// top face is at height `deck` (m) for a box. World gravity becomes `-g z`;
    /// the cobot's own bodies are kinematic and do not feel it.
    pub fn build(
        world: &mut PhysicsWorld,
        carrier: RigidBodyHandle,
        spec: &PayloadSpec,
        gravity: f64,
        deck: f64,
        carrier_collider: Option<ColliderHandle>,
    ) -> Self {
        world.gravity = Vector::new(0.0, 0.0, -gravity);
        // One solver substep: rapier's further substeps end with a relaxation pass
        // whose velocity the payload has not moved with, and the momentum balance
        // below needs the velocity the step moved it by.
        world.integration_parameters.num_solver_iterations = 1;
        let pose = *world.bodies[carrier].position();
        let (body, collider, start_offset) = match spec {
            PayloadSpec::Suspended { rope, swing, .. } => {
                let tilt = swing[0].hypot(swing[1]);
                let toward = if tilt > 0.0 {
                    Vector::new(swing[0] / tilt, swing[1] / tilt, 0.0)
                } else {
                    Vector::ZERO
                };
                let hang = (toward * tilt.sin() - Vector::Z * tilt.cos()) * *rope;
                let at = pose.translation + hang;
                let (body, collider) = world.insert(
                    RigidBodyBuilder::kinematic_position_based()
                        .translation(at)
                        .can_sleep(false),
                    ColliderBuilder::ball(LOAD_RADIUS),
                );
                (body, collider, Vector2::zeros())
            }
            PayloadSpec::Box {
                mass,
                half_extents: e,
                offset,
                mu,
            } => {
                let local = Vector::new(offset[0], offset[1], deck + e[2]);
                let at = pose.transform_point(local);
                let collider = ColliderBuilder::cuboid(e[0], e[1], e[2])
                    .mass(*mass)
                    .friction(*mu)
                    .friction_combine_rule(CoefficientCombineRule::Min)
                    .restitution(0.0);
                let (body, collider) = world.insert(
                    RigidBodyBuilder::dynamic()
                        .translation(at)
                        .rotation(pose.rotation.to_scaled_axis())
                        .can_sleep(false),
                    collider,
                );
                if let Some(c) = carrier_collider {
                    // The deck's own friction is the box's: the combine rule takes the least.
                    world.colliders[c].set_friction(f64::MAX);
                }
                (body, collider, Vector2::new(offset[0], offset[1]))
            }
        };
        // A box that slides off the deck lands on the floor, level with the
        // carrier's bottom face, with the box's own friction.
        let floor = matches!(spec, PayloadSpec::Box { .. }).then(|| {
            let slab = ColliderBuilder::cuboid(1e4, 1e4, FLOOR_DEPTH)
                .translation(Vector::new(0.0, 0.0, -deck - FLOOR_DEPTH))
                .friction(f64::MAX)
                .friction_combine_rule(CoefficientCombineRule::Min);
            world.colliders.insert(slab)
        });
        let mut p = Payload {
            spec: spec.clone(),
            body,
            collider,
            carrier,
            before: (Vector3::zeros(), Vector3::zeros(), Vector3::zeros()),
            carried: (Vector2::zeros(), Vector3::zeros()),
            pull: Vector3::zeros(),
            start_offset,
            floor,
            deck: carrier_collider.filter(|_| floor.is_some()),
            off: false,
            hanging: match spec {
                PayloadSpec::Suspended { mass, rope, .. } => Some(Hanging {
                    mass: *mass,
                    rope: *rope,
                    position: v3(world.bodies[body].translation()),
                    velocity: Vector3::zeros(),
                    mover: 0,
                }),
                PayloadSpec::Box { .. } => None,
            },
        };
        p.before = p.momentum(world);
        p
    }

    /// Linear momentum, angular momentum about the centre of mass, centre of mass.
    fn momentum(&self, world: &PhysicsWorld) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let b = &world.bodies[self.body];
        let mp = b.mass_properties().local_mprops;
        let inertia = mp.reconstruct_inertia_matrix();
        let rot = *b.rotation();
        let l_local = inertia * (rot.inverse() * b.angvel());
        (
            v3(b.linvel()) * mp.mass(),
            v3(rot * l_local),
            v3(b.center_of_mass()),
        )
    }

    /// Rigid inertia the carrier's solve carries, about `point` in carrier twist
    /// coordinates `(x, y, theta)`: the box's (it rides the deck), none for a rope.
    pub fn rigid_inertia(&self, world: &PhysicsWorld, point: Vector2<f64>) -> Matrix3<f64> {
        match self.spec {
            PayloadSpec::Suspended { .. } => Matrix3::zeros(),
            // Off the deck the box no longer rides with the carrier.
            PayloadSpec::Box { .. } if self.off => Matrix3::zeros(),
            PayloadSpec::Box { .. } => {
                let b = &world.bodies[self.body];
                let mp = b.mass_properties().local_mprops;
                let c = b.center_of_mass();
                let d = Vector2::new(c.x, c.y) - point;
                super::planar_mass_matrix(mp.mass(), mp.reconstruct_inertia_matrix().z_axis.z, d)
            }
        }
    }

    /// The centripetal force the rigid inertia needs at the carrier's turning rate
    /// `w` (the term a solve with [`Payload::rigid_inertia`] adds to its forces).
    pub fn rigid_bias(&self, world: &PhysicsWorld, point: Vector2<f64>, w: f64) -> Vector3<f64> {
        match self.spec {
            PayloadSpec::Suspended { .. } => Vector3::zeros(),
            PayloadSpec::Box { .. } if self.off => Vector3::zeros(),
            PayloadSpec::Box { mass, .. } => {
                let c = world.bodies[self.body].center_of_mass();
                let d = Vector2::new(c.x, c.y) - point;
                Vector3::new(mass * w * w * d.x, mass * w * w * d.y, 0.0)
            }
        }
    }

    /// Call before `world.step()`, with the point the carrier's twist coordinates
    /// are taken at and the impulse the carrier's solve gave the payload's rigid
    /// inertia over the step (`M_p (v_k - v_{k-1}) - kick * bias_p`; zero for a rope).
    pub fn before_step(&mut self, world: &PhysicsWorld, point: Vector2<f64>, rigid: Vector3<f64>) {
        self.before = self.momentum(world);
        self.carried = (point, rigid);
    }

    /// Call after `world.step()`: the reaction on the carrier over the step `h`, as a
    /// wrench at the point given to `before_step`, less what the carrier's solve
    /// already gave the payload's rigid inertia. Both sides count the same momentum,
    /// so over many steps their difference telescopes: nothing is lost or made.
    ///
    /// `struck` is the floor-plane impulse obstacles gave the payload over the
    /// step (rapier solves those contacts too): it is the obstacles', not the
    /// carrier's, and is taken out (its moment about a box's centre is not: a box
    /// struck off its centre line passes that turn to the carrier).
    pub fn after_step(&mut self, world: &PhysicsWorld, h: f64, struck: [f64; 2]) {
        let (p0, l0, c0) = self.before;
        if self.off {
            // On the floor the box touches the carrier only where the carrier
            // runs into it: the reaction is that contact's impulse (its normal
            // part, through the box's centre), not the box's momentum change,
            // which the floor's friction is part of.
            let j = self
                .deck
                .map_or(Vector::ZERO, |d| self.impulse_from(world, d));
            let (o, _) = self.carried;
            let d = Vector2::new(c0.x - o.x, c0.y - o.y);
            self.pull = Vector3::new(-j.x, -j.y, -(d.x * j.y - d.y * j.x)) / h;
            return;
        }
        let (p1, l1, _) = self.momentum(world);
        // What rapier's contacts gave the box: its momentum change less
        // gravity's impulse (vertical, so only the floor-plane part is kept) and
        // the floor's, which is not the carrier's either.
        let floor = self
            .floor
            .map_or(Vector::ZERO, |f| self.impulse_from(world, f));
        let impulse = p1 - p0 - Vector3::new(struck[0] + floor.x, struck[1] + floor.y, 0.0);
        let (o, rigid) = self.carried;
        let d = Vector2::new(c0.x - o.x, c0.y - o.y);
        let moment = d.x * impulse.y - d.y * impulse.x + (l1.z - l0.z);
        self.pull = -(Vector3::new(impulse.x, impulse.y, moment) - rigid) / h;
        self.off = self.off || !self.over_deck(world);
    }

    /// The contact impulse (N s, world) collider `other` gave the payload in the
    /// last rapier step.
    fn impulse_from(&self, world: &PhysicsWorld, other: ColliderHandle) -> Vector {
        world
            .narrow_phase
            .contact_pair(self.collider, other)
            .map_or(Vector::ZERO, |pair| {
                let t = pair.total_impulse();
                // The manifold's normal points from collider 1 to collider 2.
                if pair.collider1 == self.collider {
                    -t
                } else {
                    t
                }
            })
    }

    /// Whether a box payload has slid off its deck (never for a rope).
    pub fn off_deck(&self) -> bool {
        self.off
    }

    /// Whether a box payload's centre is over its deck (the carrier's
    /// footprint); always for a rope.
    fn over_deck(&self, world: &PhysicsWorld) -> bool {
        let Some(deck) = self.deck else {
            return true;
        };
        let d = &world.colliders[deck];
        let c = world.bodies[self.body].translation();
        let at = d.position().translation;
        // The footprint: the point at the deck's own height.
        d.shape()
            .contains_point(d.position(), Vector::new(c.x, c.y, at.z))
    }

    /// The reaction of the last step, in carrier twist coordinates: `B^T pull` is
    /// the generalised force for a carrier whose twist is `B q_dot`.
    pub fn pull(&self) -> Vector3<f64> {
        self.pull
    }

    /// The generalised force on coordinates whose carrier twist is `b q_dot`.
    pub fn generalised<const N: usize>(&self, b: &SMatrix<f64, 3, N>) -> SVector<f64, N> {
        b.transpose() * self.pull
    }

    /// The rope's angle from the vertical, rad (0 for a box).
    pub fn swing(&self, world: &PhysicsWorld) -> f64 {
        match &self.hanging {
            Some(l) => {
                let top = v3(world.bodies[self.carrier].translation());
                let d = top - l.position;
                (d.x.hypot(d.y)).atan2(d.z)
            }
            None => 0.0,
        }
    }

    /// How far the box has slid on the deck from where it started, m (0 for a rope).
    pub fn slide(&self, world: &PhysicsWorld) -> f64 {
        match self.spec {
            PayloadSpec::Suspended { .. } => 0.0,
            PayloadSpec::Box { .. } => {
                let carrier = world.bodies[self.carrier].position();
                let at = carrier.inverse_transform_point(world.bodies[self.body].translation());
                (Vector2::new(at.x, at.y) - self.start_offset).norm()
            }
        }
    }

    /// The payload's collider.
    pub fn collider(&self) -> ColliderHandle {
        self.collider
    }

    /// Where the payload is: its centre, m (world frame).
    pub fn position(&self, world: &PhysicsWorld) -> [f64; 3] {
        if let Some(l) = &self.hanging {
            return [l.position.x, l.position.y, l.position.z];
        }
        let t = world.bodies[self.body].translation();
        [t.x, t.y, t.z]
    }

    /// The payload's kinetic energy, J (a hanging load's over the last step).
    pub fn kinetic_energy(&self, world: &PhysicsWorld) -> f64 {
        match &self.hanging {
            Some(l) => 0.5 * l.mass * l.velocity.norm_squared(),
            None => world.bodies[self.body].kinetic_energy(),
        }
    }

    /// Moves a hanging load's body to where the solve took it, for the coming
    /// rapier step (which finds its contacts there).
    pub fn place(&self, world: &mut PhysicsWorld) {
        if let Some(l) = &self.hanging {
            let p = l.position;
            world.bodies[self.body]
                .set_next_kinematic_position(Pose::new(Vector::new(p.x, p.y, p.z), Vector::ZERO));
        }
    }
}
