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
//! A box on the deck is a planar rigid body of the same solve ([`Riding`]):
//! the deck's Coulomb friction is three rows between it and the cobot
//! ([`super::projection::Deck`]), so it sticks while the grip holds it and
//! slides where it cannot, and the cobot feels it in the step it pulls. Its
//! rapier body is kinematic too, placed where the solve takes it, so that its
//! contacts with obstacles are found and solved as its own rows. A box that
//! slides off the deck lands on the floor below and goes on as an obstacle
//! that moves, with the floor's friction.

use nalgebra::{Vector2, Vector3};
use rapier3d_f64::parry::query;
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

/// A box riding on the carrier's deck, as the plant's solve moves it: a planar
/// rigid body whose twist `(v_x, v_y, omega)` is taken at its centre, held by
/// the deck's friction while it is on it, by the floor's once it slid off.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Riding {
    pub mass: f64,
    /// Its inertia about the vertical through its centre, kg m^2.
    pub inertia: f64,
    /// Coulomb friction against the deck (and the floor, once off it).
    pub mu: f64,
    /// Its centre in the floor plane (m, world frame) and its rotation (rad).
    pub pose: [f64; 3],
    /// Its centre's height, m.
    pub height: f64,
    pub velocity: Vector3<f64>,
    /// Its index among the solve's movers.
    pub mover: usize,
    /// Whether it has left the deck (for good: it is on the floor below).
    pub off: bool,
}

impl Riding {
    /// `(1/m, 1/m, 1/I)`: its twist's inverse mass.
    pub fn inverse_mass(&self) -> Vector3<f64> {
        Vector3::new(1.0 / self.mass, 1.0 / self.mass, 1.0 / self.inertia)
    }

    /// The lever of the friction under it against its turning: its radius of
    /// gyration, as for an obstacle that moves on the floor.
    pub fn gyration(&self) -> f64 {
        (self.inertia / self.mass).sqrt()
    }

    pub fn kinetic_energy(&self) -> f64 {
        let u = self.velocity;
        0.5 * (self.mass * (u.x * u.x + u.y * u.y) + self.inertia * u.z * u.z)
    }

    /// Moves it over a step `h` at its twist: the centre along its velocity,
    /// the rotation about it.
    pub fn advance(&mut self, h: f64) {
        let u = self.velocity;
        self.pose = [
            self.pose[0] + u.x * h,
            self.pose[1] + u.y * h,
            self.pose[2] + u.z * h,
        ];
    }
}

/// A payload in one rapier world.
#[derive(Clone, Debug)]
pub struct Payload {
    pub spec: PayloadSpec,
    body: RigidBodyHandle,
    collider: ColliderHandle,
    carrier: RigidBodyHandle,
    /// Where the box started in the carrier's frame.
    start_offset: Vector2<f64>,
    /// The deck a box rides on (the carrier's collider: its footprint), and the
    /// floor's height below it (the carrier's bottom face).
    deck: Option<ColliderHandle>,
    floor: f64,
    /// A hanging load's state, which the plant's solve moves.
    pub hanging: Option<Hanging>,
    /// A box's state, which the plant's solve moves.
    pub riding: Option<Riding>,
}

fn v3(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

impl Payload {
    /// Adds the payload to `world`, attached to (or resting on) `carrier`, whose
    /// top face is at height `deck` (m) for a box, its collider `carrier_collider`.
    /// World gravity becomes `-g z`; every body in rapier is kinematic, placed
    /// where the plant's solve takes it.
    pub fn build(
        world: &mut PhysicsWorld,
        carrier: RigidBodyHandle,
        spec: &PayloadSpec,
        gravity: f64,
        deck: f64,
        carrier_collider: Option<ColliderHandle>,
    ) -> Self {
        world.gravity = Vector::new(0.0, 0.0, -gravity);
        let pose = *world.bodies[carrier].position();
        let (shape, at, rotation, start_offset) = match spec {
            PayloadSpec::Suspended { rope, swing, .. } => {
                let tilt = swing[0].hypot(swing[1]);
                let toward = if tilt > 0.0 {
                    Vector::new(swing[0] / tilt, swing[1] / tilt, 0.0)
                } else {
                    Vector::ZERO
                };
                let hang = (toward * tilt.sin() - Vector::Z * tilt.cos()) * *rope;
                (
                    ColliderBuilder::ball(LOAD_RADIUS),
                    pose.translation + hang,
                    Vector::ZERO,
                    Vector2::zeros(),
                )
            }
            PayloadSpec::Box {
                half_extents: e,
                offset,
                ..
            } => (
                ColliderBuilder::cuboid(e[0], e[1], e[2]),
                pose.transform_point(Vector::new(offset[0], offset[1], deck + e[2])),
                pose.rotation.to_scaled_axis(),
                Vector2::new(offset[0], offset[1]),
            ),
        };
        let (body, collider) = world.insert(
            RigidBodyBuilder::kinematic_position_based()
                .translation(at)
                .rotation(rotation)
                .can_sleep(false),
            shape,
        );
        Payload {
            spec: spec.clone(),
            body,
            collider,
            carrier,
            start_offset,
            deck: carrier_collider.filter(|_| matches!(spec, PayloadSpec::Box { .. })),
            floor: -deck,
            hanging: match spec {
                PayloadSpec::Suspended { mass, rope, .. } => Some(Hanging {
                    mass: *mass,
                    rope: *rope,
                    position: v3(at),
                    velocity: Vector3::zeros(),
                    mover: 0,
                }),
                PayloadSpec::Box { .. } => None,
            },
            riding: match spec {
                PayloadSpec::Box {
                    mass,
                    half_extents: e,
                    mu,
                    ..
                } => Some(Riding {
                    mass: *mass,
                    inertia: mass * (e[0] * e[0] + e[1] * e[1]) / 3.0,
                    mu: *mu,
                    pose: [at.x, at.y, rotation.z],
                    height: at.z,
                    velocity: Vector3::zeros(),
                    mover: 0,
                    off: false,
                }),
                PayloadSpec::Suspended { .. } => None,
            },
        }
    }

    /// Whether a box payload has slid off its deck (never for a rope).
    pub fn off_deck(&self) -> bool {
        self.riding.is_some_and(|b| b.off)
    }

    /// After a step: whether a box still on the deck has its centre past the
    /// carrier's footprint. If so it lands on the floor below, level with the
    /// carrier's bottom face (the fall taken as inelastic and instant), beside
    /// the carrier: moved straight out from the carrier's centre until it is
    /// clear of it (by a millimetre more than a contact's allowed error), as a
    /// box tipping over the deck's edge falls. This returns its kinetic
    /// energy, which leaves the cobot with it.
    pub fn leave_deck(&mut self, world: &PhysicsWorld) -> Option<f64> {
        let (Some(b), Some(deck)) = (&mut self.riding, self.deck) else {
            return None;
        };
        if b.off {
            return None;
        }
        let d = &world.colliders[deck];
        let at = d.position().translation;
        // The footprint: the point at the deck's own height.
        if d.shape()
            .contains_point(d.position(), Vector::new(b.pose[0], b.pose[1], at.z))
        {
            return None;
        }
        b.off = true;
        if let PayloadSpec::Box { half_extents, .. } = self.spec {
            b.height = self.floor + half_extents[2];
        }
        let shape = world.colliders[self.collider].shape();
        let out = Vector::new(b.pose[0] - at.x, b.pose[1] - at.y, 0.0).normalize();
        let placed = |s: f64| {
            Pose::new(
                Vector::new(b.pose[0], b.pose[1], b.height) + out * s,
                Vector::new(0.0, 0.0, b.pose[2]),
            )
        };
        let clear = |s: f64| {
            query::distance(d.position(), d.shape(), &placed(s), shape)
                .is_ok_and(|x| x.distance > 0.0)
        };
        // The least move out that clears it, to a micrometre: it was on the
        // deck, so a move by both shapes' sizes does.
        let size = |a: Aabb| a.half_extents().length();
        let (mut lo, mut hi) = (
            0.0,
            2.0 * (size(d.compute_aabb()) + size(shape.compute_local_aabb())),
        );
        if out.x.is_finite() && !clear(lo) && clear(hi) {
            while hi - lo > 1e-6 {
                let mid = 0.5 * (lo + hi);
                if clear(mid) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            // Clear of it by a millimetre more than a contact's allowed error,
            // so that the landing is no contact of its own.
            let moved = hi + world.integration_parameters.allowed_linear_error() + 1e-3;
            b.pose[0] += out.x * moved;
            b.pose[1] += out.y * moved;
        }
        Some(b.kinetic_energy())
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
                let c = self.position();
                let at = carrier.inverse_transform_point(Vector::new(c[0], c[1], c[2]));
                (Vector2::new(at.x, at.y) - self.start_offset).norm()
            }
        }
    }

    /// The payload's collider.
    pub fn collider(&self) -> ColliderHandle {
        self.collider
    }

    /// Where the payload is: its centre, m (world frame).
    pub fn position(&self) -> [f64; 3] {
        if let Some(l) = &self.hanging {
            return [l.position.x, l.position.y, l.position.z];
        }
        match &self.riding {
            Some(b) => [b.pose[0], b.pose[1], b.height],
            None => [0.0; 3],
        }
    }

    /// The payload's kinetic energy, J (a hanging load's over the last step).
    pub fn kinetic_energy(&self) -> f64 {
        match (&self.hanging, &self.riding) {
            (Some(l), _) => 0.5 * l.mass * l.velocity.norm_squared(),
            (_, Some(b)) => b.kinetic_energy(),
            _ => 0.0,
        }
    }

    /// Moves the payload's body to where the solve took it, for the coming
    /// step's contacts.
    pub fn place(&self, world: &mut PhysicsWorld) {
        let pose = match (&self.hanging, &self.riding) {
            (Some(l), _) => Pose::new(
                Vector::new(l.position.x, l.position.y, l.position.z),
                Vector::ZERO,
            ),
            (_, Some(b)) => Pose::new(
                Vector::new(b.pose[0], b.pose[1], b.height),
                Vector::new(0.0, 0.0, b.pose[2]),
            ),
            _ => return,
        };
        world.bodies[self.body].set_next_kinematic_position(pose);
    }
}
