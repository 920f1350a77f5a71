//! Real obstacles: rapier bodies that the cobot's bodies collide with, fixed or
//! moved by the plant's solve. Parry's contact manifolds give the contacts (a
//! face against a face gives its corners, each with its normal and depth); the
//! plant takes every point as a one-sided row of its own constraint solve,
//! beside the CVTs' rows (solved apart, as rapier's solver would, a contact
//! stops a free body and the wheels' reaction is missed; rapier's own step
//! never runs). Each step the scene reports how many obstacles
//! touch the cobot, the total normal contact force, and the least clearance
//! between the cobot's shapes and any obstacle (a parry distance query).

use super::{Mover, Side, Stop, MAX_STOPS};
use crate::plant::{Part, PlantError};
use nalgebra::Vector3;
use rapier3d_f64::parry::query;
use rapier3d_f64::parry::query::{
    ContactManifold, DefaultQueryDispatcher, PersistentQueryDispatcher,
};
use rapier3d_f64::prelude::*;

/// The overlap a box payload's contacts close to, m (not to exactly touching,
/// where parry's normal between two faces is not to be trusted).
const BOX_OVERLAP: f64 = 1e-4;

/// How much of a penetration beyond rapier's allowed error a step pushes out
/// (Baumgarte stabilisation of the contact rows).
const PUSH_OUT: f64 = 0.2;

/// How near (m) a shape pair must be for its contact to enter a step's solve: more
/// than the cobot travels in a step.
const PREDICTION: f64 = 0.05;

/// An obstacle's shape in the floor plane, extruded over its height.
#[derive(Clone, Debug, PartialEq)]
pub enum ObstacleShape {
    /// A box of these half extents (m) along its own axes.
    Box { half_extents: [f64; 2] },
    /// A ball of this radius (m).
    Ball { radius: f64 },
    /// A vertical cylinder of this radius (m).
    Cylinder { radius: f64 },
    /// A convex polygon through these vertices (m, in the obstacle's frame).
    Polygon { vertices: Vec<[f64; 2]> },
}

/// One obstacle, as the world file describes it.
#[derive(Clone, Debug, PartialEq)]
pub struct Obstacle {
    pub shape: ObstacleShape,
    /// Where its frame is in the floor plane, m, and its rotation, rad.
    pub center: [f64; 2],
    pub angle: f64,
    /// Its extent in height, m, centred on the floor plane the cobot moves in.
    pub height: f64,
    /// Its mass, kg: absent, fixed; present, it slides and turns in the floor plane
    /// when the cobot pushes it, against Coulomb friction `floor_mu` on the floor.
    pub mass: Option<f64>,
    /// Coulomb friction against the cobot's links.
    pub mu: f64,
    /// Coulomb friction against the floor, for an obstacle that moves.
    pub floor_mu: f64,
}

/// The most obstacles that move a world may hold.
pub const MAX_MOVERS: usize = 4;

/// An obstacle that moves: its body (kinematic in rapier, placed where its
/// motion takes it), its centre of mass in its own frame, its pose.
#[derive(Clone, Debug)]
struct MoverBody {
    obstacle: usize,
    body: RigidBodyHandle,
    com: [f64; 2],
    /// `(x, y, angle)` of its frame, and where it started.
    pose: [f64; 3],
    start: [f64; 3],
    floor_mu: f64,
    /// Its radius of gyration, m: the lever of the floor's friction on its turning.
    gyration: f64,
}

/// The obstacles in one rapier world, and the cobot's colliders they may touch.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    obstacles: Vec<ColliderHandle>,
    /// Each obstacle's friction against the cobot.
    mus: Vec<f64>,
    /// For each obstacle, its index among the movers, if it moves.
    mover_of: Vec<Option<usize>>,
    movers: Vec<MoverBody>,
    /// The movers' inverse masses and twists, which the contacts change.
    pub motion: Vec<Mover>,
    cobot: Vec<ColliderHandle>,
    touching: usize,
    /// Each pair's contact manifolds, kept between steps: the cobot's links
    /// against each obstacle, then each obstacle against each other.
    manifolds: Vec<Vec<ContactManifold<(), ()>>>,
    /// A payload the cobot carries, and its manifolds against each obstacle,
    /// then against each of the cobot's links.
    load: Option<Load>,
    load_manifolds: Vec<Vec<ContactManifold<(), ()>>>,
}

/// A payload as the contacts see it: its collider and its index among the
/// movers.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Load {
    collider: ColliderHandle,
    mover: usize,
    /// A body that turns (a box), or a point (a hanging load, whose twist is
    /// its velocity `(v_x, v_y, v_z)`).
    turns: bool,
    /// A box that slid off the deck: the cobot's links meet it as an obstacle,
    /// with friction `mu`.
    on_floor: bool,
    mu: f64,
}

/// What the scene measured at the end of a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactReport {
    /// Obstacles in contact with the cobot or a load it carries.
    pub touching: usize,
    /// Total normal contact force on the cobot, N.
    pub force: f64,
    /// Least distance between the cobot's shapes and any obstacle, m (infinite
    /// without obstacles, 0 in contact).
    pub clearance: f64,
    /// The deepest the cobot is inside an obstacle, m.
    pub depth: f64,
}

/// The pairs `(i, j)`, `i < j`, of obstacles inside each other where they start and
/// of which one or both move (fixed ones may overlap: a room built of boxes). A
/// moving obstacle inside another starts with a contact the solve can only push
/// out at once, a force no push made.
pub fn overlapping(obstacles: &[Obstacle]) -> Vec<(usize, usize)> {
    let placed: Vec<Option<(Pose, SharedShape)>> = obstacles
        .iter()
        .map(|o| {
            let c = o.collider()?.build();
            let pose = Pose::new(
                Vector::new(o.center[0], o.center[1], 0.0),
                Vector::new(0.0, 0.0, o.angle),
            );
            Some((pose * *c.position(), c.shared_shape().clone()))
        })
        .collect();
    let mut out = Vec::new();
    for (i, a) in placed.iter().enumerate() {
        for (j, b) in placed.iter().enumerate().skip(i + 1) {
            let (Some((pa, sa)), Some((pb, sb))) = (a, b) else {
                continue;
            };
            if obstacles[i].mass.is_none() && obstacles[j].mass.is_none() {
                continue;
            }
            // Touching is allowed; inside by more than rounding is not.
            let depth = query::contact(pa, sa.as_ref(), pb, sb.as_ref(), 0.0)
                .ok()
                .flatten()
                .map_or(0.0, |c| -c.dist);
            if depth > 1e-9 {
                out.push((i, j));
            }
        }
    }
    out
}

impl Obstacle {
    /// The obstacle's collider; `None` for a degenerate polygon.
    fn collider(&self) -> Option<ColliderBuilder> {
        let half = self.height / 2.0;
        Some(match &self.shape {
            ObstacleShape::Box { half_extents } => {
                ColliderBuilder::cuboid(half_extents[0], half_extents[1], half)
            }
            ObstacleShape::Ball { radius } => ColliderBuilder::ball(*radius),
            // rapier's cylinders stand along y: turn this one up along z.
            ObstacleShape::Cylinder { radius } => ColliderBuilder::cylinder(half, *radius)
                .rotation(Vector::new(std::f64::consts::FRAC_PI_2, 0.0, 0.0)),
            ObstacleShape::Polygon { vertices } => {
                let pts: Vec<Vector> = vertices
                    .iter()
                    .flat_map(|v| {
                        [
                            Vector::new(v[0], v[1], -half),
                            Vector::new(v[0], v[1], half),
                        ]
                    })
                    .collect();
                ColliderBuilder::convex_hull(&pts)?
            }
        })
    }
}

/// Points a pair's manifold gives at most (a box's face on a face: its two ends
/// in the floor plane, which the top and bottom edges share).
const MANIFOLD_POINTS: usize = 4;

/// One contact point: the normal out of the obstacle toward the part, the point
/// on the part, and the distance (negative inside).
type Point = ([f64; 2], [f64; 2], f64);

/// The points where `part` is within `PREDICTION` of `obstacle`: parry's contact
/// manifold of the pair, each point with its own distance, points that coincide
/// in the floor plane (an extruded face's top and bottom) taken once. `manifolds`
/// is the pair's own, kept from step to step (parry reuses it, though its
/// convex-convex routines still clone the points they track).
fn near(
    part: &Collider,
    obstacle: &Collider,
    manifolds: &mut Vec<ContactManifold<(), ()>>,
    out: &mut [Point; MANIFOLD_POINTS],
) -> usize {
    let (p1, p2) = (part.position(), obstacle.position());
    let pos12 = p1.inv_mul(p2);
    if DefaultQueryDispatcher
        .contact_manifolds(
            &pos12,
            part.shape(),
            obstacle.shape(),
            PREDICTION,
            manifolds,
            &mut None,
        )
        .is_err()
    {
        return 0;
    }
    let mut n = 0;
    for m in manifolds.iter() {
        let away = -p1.transform_vector(m.local_n1);
        let away = [away.x, away.y];
        for c in &m.points {
            let at = p1.transform_point(c.local_p1);
            let at = [at.x, at.y];
            let seen = out[..n]
                .iter_mut()
                .find(|(_, q, _)| (q[0] - at[0]).abs() < 1e-9 && (q[1] - at[1]).abs() < 1e-9);
            match seen {
                Some(o) => o.2 = o.2.min(c.dist),
                None if n < MANIFOLD_POINTS => {
                    out[n] = (away, at, c.dist);
                    n += 1;
                }
                None => {}
            }
        }
    }
    n
}

/// How far apart two colliders are, m (0 touching or inside; unbounded where
/// parry cannot say).
fn gap(a: &Collider, b: &Collider) -> f64 {
    query::distance(a.position(), a.shape(), b.position(), b.shape())
        .map_or(f64::INFINITY, |d| d.distance)
}

impl Scene {
    /// Puts `obstacles` into `world` beside the cobot's `cobot` colliders.
    pub fn build(
        world: &mut PhysicsWorld,
        obstacles: &[Obstacle],
        cobot: Vec<ColliderHandle>,
    ) -> Result<Self, PlantError> {
        let mut handles = Vec::with_capacity(obstacles.len());
        let (mut mover_of, mut movers, mut motion) = (Vec::new(), Vec::new(), Vec::new());
        // Named at the first moving obstacle past the limit.
        if let Some((i, _)) = obstacles
            .iter()
            .enumerate()
            .filter(|(_, o)| o.mass.is_some())
            .nth(MAX_MOVERS)
        {
            return Err(PlantError::new(
                Part::Obstacle(i),
                format!("at most {MAX_MOVERS} obstacles may move"),
            ));
        }
        for (i, o) in obstacles.iter().enumerate() {
            let collider = o.collider().ok_or_else(|| {
                PlantError::new(
                    Part::Obstacle(i),
                    format!("obstacle {i}: the polygon is degenerate"),
                )
            })?;
            let at = Vector::new(o.center[0], o.center[1], 0.0);
            let rotation = Vector::new(0.0, 0.0, o.angle);
            let body = match o.mass {
                None => RigidBodyBuilder::fixed().translation(at).rotation(rotation),
                Some(_) => RigidBodyBuilder::kinematic_position_based()
                    .translation(at)
                    .rotation(rotation)
                    .can_sleep(false),
            };
            let collider = match o.mass {
                Some(m) => collider.mass(m),
                None => collider,
            };
            let (b, c) = world.insert(body, collider);
            mover_of.push(o.mass.map(|_| movers.len()));
            if o.mass.is_some() {
                let mp = world.bodies[b].mass_properties().local_mprops;
                let inertia = mp.reconstruct_inertia_matrix().z_axis.z;
                let pose = [o.center[0], o.center[1], o.angle];
                movers.push(MoverBody {
                    obstacle: i,
                    body: b,
                    com: [mp.local_com.x, mp.local_com.y],
                    pose,
                    start: pose,
                    floor_mu: o.floor_mu,
                    gyration: (inertia / mp.mass()).sqrt(),
                });
                motion.push(Mover {
                    inverse_mass: Vector3::new(1.0 / mp.mass(), 1.0 / mp.mass(), 1.0 / inertia),
                    ..Mover::default()
                });
            }
            for &part in &cobot {
                if gap(&world.colliders[part], &world.colliders[c]) <= 0.0 {
                    return Err(PlantError::new(
                        Part::Obstacle(i),
                        format!("the cobot starts inside obstacle {i}"),
                    ));
                }
            }
            handles.push(c);
        }
        Ok(Scene {
            obstacles: handles.clone(),
            mus: obstacles.iter().map(|o| o.mu).collect(),
            mover_of,
            movers,
            motion,
            manifolds: vec![Vec::new(); handles.len() * (cobot.len() + handles.len())],
            cobot,
            touching: 0,
            load: None,
            load_manifolds: Vec::new(),
        })
    }

    /// Adds a payload whose contacts with the obstacles are found with
    /// `collider`: a mover of the solve of inverse mass `inverse_mass`, a body
    /// that `turns` (its twist `(v_x, v_y, omega)` at its centre) or a point
    /// (its velocity `(v_x, v_y, v_z)`), with friction `mu` against the cobot's
    /// links should it meet them. Returns its index among the movers.
    pub fn carry(
        &mut self,
        world: &PhysicsWorld,
        collider: ColliderHandle,
        inverse_mass: Vector3<f64>,
        turns: bool,
        mu: f64,
    ) -> Result<usize, PlantError> {
        for (i, &o) in self.obstacles.iter().enumerate() {
            if gap(&world.colliders[collider], &world.colliders[o]) <= 0.0 {
                let what = if turns {
                    "the box, on the deck,".to_string()
                } else {
                    format!(
                        "the load, a ball of {} m radius a rope's length below the cart,",
                        super::payload::LOAD_RADIUS
                    )
                };
                return Err(PlantError::new(
                    Part::Payload,
                    format!(
                        "the payload starts inside obstacle {i}: {what} must start clear of it"
                    ),
                ));
            }
        }
        let mover = self.motion.len();
        self.motion.push(Mover {
            inverse_mass,
            ..Mover::default()
        });
        self.load = Some(Load {
            collider,
            mover,
            turns,
            on_floor: false,
            mu,
        });
        self.load_manifolds = vec![Vec::new(); self.obstacles.len() + self.cobot.len()];
        Ok(mover)
    }

    /// The carried box has slid off the deck: from now on the cobot's links
    /// meet it as an obstacle that moves.
    pub fn drop_load(&mut self) {
        if let Some(l) = &mut self.load {
            l.on_floor = true;
        }
    }

    /// Whether nothing can touch the cobot or its payload: no obstacles, and no
    /// box on the floor.
    pub fn is_empty(&self) -> bool {
        self.obstacles.is_empty() && !self.load.is_some_and(|l| l.on_floor)
    }

    /// The contacts of the cobot's links as one-sided rows in its task coordinates
    /// for a step of length `h`: every point of each pair's contact manifold
    /// within `PREDICTION` (parry's, at the step's start), all in one solve; with
    /// a gap the point may close it within the step, inside an obstacle it is pushed
    /// out. `link(i)` gives link i's origin in the floor plane and its Jacobian `B_i`
    /// (its twist `(v_x, v_y, omega)` at the origin per task rate).
    pub fn stops<const N: usize>(
        &mut self,
        world: &PhysicsWorld,
        h: f64,
        link: &dyn Fn(usize) -> ([f64; 2], nalgebra::SMatrix<f64, 3, N>),
        out: &mut [Stop<N>; MAX_STOPS],
        at: &mut [[f64; 2]; MAX_STOPS],
    ) -> usize {
        // The pairs' manifolds, taken out while the rows borrow the scene.
        let mut manifolds = std::mem::take(&mut self.manifolds);
        let mut load_manifolds = std::mem::take(&mut self.load_manifolds);
        let allowed = world.integration_parameters.allowed_linear_error();
        let rhs = |dist: f64| {
            if dist >= 0.0 {
                -dist / h
            } else {
                PUSH_OUT * (-dist - allowed).max(0.0) / h
            }
        };
        // The rows of a point `p` of a body whose twist is taken at `o`, along the
        // normal `n` and the floor-plane tangent.
        let rows = |p: [f64; 2], o: [f64; 2], n: [f64; 2]| {
            let (dx, dy) = (p[0] - o[0], p[1] - o[1]);
            let t = [-n[1], n[0]];
            (
                Vector3::new(n[0], n[1], dx * n[1] - dy * n[0]),
                Vector3::new(t[0], t[1], dx * t[1] - dy * t[0]),
            )
        };
        // A moving obstacle's side of a contact at `p` along `n`.
        let side = |m: usize, p: [f64; 2], n: [f64; 2]| {
            let (row, tangent) = rows(p, self.mover_com(m), n);
            Side {
                mover: m,
                row,
                tangent,
            }
        };
        // A free body's side `this` of a contact `(away, p, dist)` with obstacle
        // `k`, which moves too if it is a mover.
        let between = |this: Side, k: usize, (away, p, dist): Point| Stop {
            rhs: rhs(dist),
            mu: self.mus[k],
            sides: [Some(this), self.mover_of[k].map(|q| side(q, p, away))],
            ..Stop::NONE
        };
        // Link `i`'s side of a contact `(away, p, dist)` with friction `mu`
        // against a body whose side is `other` if it moves.
        let on_link = |i: usize, (away, p, dist): Point, mu: f64, other: Option<Side>| {
            let (origin, b) = link(i);
            let (normal, along) = rows(p, origin, away);
            Stop {
                row: b.transpose() * normal,
                rhs: rhs(dist),
                tangent: b.transpose() * along,
                mu,
                on_cobot: true,
                sides: [other, None],
            }
        };
        let mut n = 0;
        let mut points = [([0.0; 2], [0.0; 2], 0.0); MANIFOLD_POINTS];
        let pairs = self.cobot.len() + self.obstacles.len();
        'all: {
            for (k, (&o, &mu)) in self.obstacles.iter().zip(&self.mus).enumerate() {
                let obstacle = &world.colliders[o];
                let mover = self.mover_of[k];
                for (i, &c) in self.cobot.iter().enumerate() {
                    let found = near(
                        &world.colliders[c],
                        obstacle,
                        &mut manifolds[k * pairs + i],
                        &mut points,
                    );
                    for &(away, p, dist) in &points[..found] {
                        if n == MAX_STOPS {
                            break 'all;
                        }
                        let side = mover.map(|m| side(m, p, away));
                        out[n] = on_link(i, (away, p, dist), mu, side);
                        at[n] = p;
                        n += 1;
                    }
                }
            }
            // A moving obstacle against a fixed one (only its side moves) or against a
            // moving one later in the list (both sides move).
            for (m, body) in self.movers.iter().enumerate() {
                let moving = &world.colliders[self.obstacles[body.obstacle]];
                for (k, &o) in self.obstacles.iter().enumerate() {
                    let other = self.mover_of[k];
                    if other.is_some_and(|q| q <= m) {
                        continue;
                    }
                    let found = near(
                        moving,
                        &world.colliders[o],
                        &mut manifolds[body.obstacle * pairs + self.cobot.len() + k],
                        &mut points,
                    );
                    for &(away, p, dist) in &points[..found] {
                        if n == MAX_STOPS {
                            break 'all;
                        }
                        let (normal, along) = rows(p, self.mover_com(m), away);
                        let this = Side {
                            mover: m,
                            row: -normal,
                            tangent: -along,
                        };
                        out[n] = between(this, k, (away, p, dist));
                        at[n] = p;
                        n += 1;
                    }
                }
            }
            // A payload against any obstacle: a hanging load is a point, its
            // side moves along the floor-plane normal (a wall's face) without
            // turning; a box's turns about its centre.
            if let Some(load) = self.load {
                let shape = &world.colliders[load.collider];
                let centre = shape.position().translation;
                let centre = [centre.x, centre.y];
                let side_of = |away: [f64; 2], p: [f64; 2]| {
                    if load.turns {
                        rows(p, centre, away)
                    } else {
                        (
                            Vector3::new(away[0], away[1], 0.0),
                            Vector3::new(-away[1], away[0], 0.0),
                        )
                    }
                };
                // The obstacles, then (a box on the floor, which the cobot no
                // longer carries) the cobot's links, which meet it as an
                // obstacle that moves, with its own friction.
                let links = if load.on_floor { self.cobot.len() } else { 0 };
                let partners = self.obstacles.len() + links;
                for (j, manifold) in load_manifolds.iter_mut().enumerate().take(partners) {
                    let link = j.checked_sub(self.obstacles.len());
                    let other = match link {
                        None => self.obstacles[j],
                        Some(i) => self.cobot[i],
                    };
                    let found = near(shape, &world.colliders[other], manifold, &mut points);
                    // A point under or over a face has no floor-plane normal:
                    // the load's rows move it in the plane only.
                    for &(away, p, dist) in points[..found]
                        .iter()
                        .filter(|(away, _, _)| away[0].hypot(away[1]) > 1e-6)
                    {
                        if n == MAX_STOPS {
                            break 'all;
                        }
                        // A box's faces meet others face on (the chassis's,
                        // a wall's): closed to exactly touching, parry's
                        // normal there can come out reversed, and a face on
                        // the far side is taken for a deep contact. Its
                        // contacts close to a tenth of a millimetre's overlap
                        // instead.
                        let dist = if load.turns { dist + BOX_OVERLAP } else { dist };
                        let (normal, along) = side_of(away, p);
                        let this = Side {
                            mover: load.mover,
                            row: -normal,
                            tangent: -along,
                        };
                        out[n] = match link {
                            None => Stop {
                                on_cobot: !load.on_floor,
                                ..between(this, j, (away, p, dist))
                            },
                            Some(i) => {
                                on_link(i, ([-away[0], -away[1]], p, dist), load.mu, Some(this))
                            }
                        };
                        at[n] = p;
                        n += 1;
                    }
                }
            }
        }
        self.manifolds = manifolds;
        self.load_manifolds = load_manifolds;
        n
    }

    /// Mover `m`'s centre of mass in the floor plane.
    fn mover_com(&self, m: usize) -> [f64; 2] {
        let b = &self.movers[m];
        let (s, c) = b.pose[2].sin_cos();
        [
            b.pose[0] + c * b.com[0] - s * b.com[1],
            b.pose[1] + s * b.com[0] + c * b.com[1],
        ]
    }

    /// Sets the floor's friction on the obstacles that move for a step `h` under
    /// gravity `g`, before the step's solve.
    pub fn prepare(&mut self, h: f64, g: f64) {
        for (m, motion) in self.movers.iter().zip(self.motion.iter_mut()) {
            motion.floor = m.floor_mu * g * h / motion.inverse_mass.x;
            motion.spin = motion.floor * m.gyration;
            motion.floor_impulse = Vector3::zeros();
        }
    }

    /// Moves the obstacles that move over a step `h` (the solve has applied the
    /// floor's friction to each): its pose follows its twist, and rapier places
    /// it there in the coming step.
    pub fn advance(&mut self, world: &mut PhysicsWorld, h: f64) {
        for (m, motion) in self.movers.iter_mut().zip(self.motion.iter_mut()) {
            let u = &motion.velocity;
            // The frame moves with the centre of mass's velocity and turns about it.
            let (s, c) = m.pose[2].sin_cos();
            let d = [c * m.com[0] - s * m.com[1], s * m.com[0] + c * m.com[1]];
            let angle = m.pose[2] + u.z * h;
            let (s1, c1) = angle.sin_cos();
            let d1 = [c1 * m.com[0] - s1 * m.com[1], s1 * m.com[0] + c1 * m.com[1]];
            m.pose = [
                m.pose[0] + u.x * h + d[0] - d1[0],
                m.pose[1] + u.y * h + d[1] - d1[1],
                angle,
            ];
            world.bodies[m.body].set_next_kinematic_position(Pose::new(
                Vector::new(m.pose[0], m.pose[1], 0.0),
                Vector::new(0.0, 0.0, angle),
            ));
        }
    }

    /// Where each obstacle that moves is against where it started, as the rigid
    /// motion `(x, y, angle)` that takes its start to its place now (rotation about
    /// the world origin, then translation): its index and that motion.
    pub fn moved(&self) -> crate::plant::Moved {
        let mut out = [None; MAX_MOVERS];
        for (slot, m) in out.iter_mut().zip(&self.movers) {
            let turn = m.pose[2] - m.start[2];
            let (s, c) = turn.sin_cos();
            let x0 = [
                c * m.start[0] - s * m.start[1],
                s * m.start[0] + c * m.start[1],
            ];
            *slot = Some((m.obstacle, [m.pose[0] - x0[0], m.pose[1] - x0[1], turn]));
        }
        out
    }

    /// Contacts and clearance after a step of length `h` whose stops took
    /// `impulses` (N s).
    pub fn measure<const N: usize>(
        &mut self,
        world: &PhysicsWorld,
        h: f64,
        stops: &[Stop<N>],
        impulses: &[f64],
    ) -> ContactReport {
        let on_cobot: f64 = stops
            .iter()
            .zip(impulses)
            .filter(|(s, _)| s.on_cobot)
            .map(|(_, l)| l)
            .sum();
        let mut report = ContactReport {
            touching: 0,
            force: on_cobot / h,
            clearance: f64::INFINITY,
            depth: 0.0,
        };
        let allowed = world.integration_parameters.allowed_linear_error();
        // The obstacles, and a box that slid off the deck, which is one of them
        // from then on.
        let dropped = self.load.filter(|l| l.on_floor).map(|l| l.collider);
        // The cobot's links and a load it carries.
        let carried = self.load.filter(|l| !l.on_floor).map(|l| l.collider);
        for &o in self.obstacles.iter().chain(dropped.as_ref()) {
            let obstacle = &world.colliders[o];
            let mut touches = false;
            for &c in self.cobot.iter().chain(carried.as_ref()) {
                let part = &world.colliders[c];
                let d = gap(part, obstacle);
                report.clearance = report.clearance.min(d.max(0.0));
                touches |= d <= allowed;
                if d <= 0.0 {
                    if let Ok(Some(ct)) = query::contact(
                        part.position(),
                        part.shape(),
                        obstacle.position(),
                        obstacle.shape(),
                        0.0,
                    ) {
                        report.depth = report.depth.max(-ct.dist);
                    }
                }
            }
            report.touching += usize::from(touches);
        }
        self.touching = report.touching;
        report
    }

    /// The obstacles' outlines in the floor plane (for drawing), `segments` per
    /// round one.
    pub fn outlines(obstacles: &[Obstacle], segments: usize) -> Vec<Vec<[f64; 2]>> {
        obstacles
            .iter()
            .map(|o| {
                let local: Vec<[f64; 2]> = match &o.shape {
                    ObstacleShape::Box {
                        half_extents: [a, b],
                    } => {
                        vec![[-a, -b], [*a, -b], [*a, *b], [-a, *b]]
                    }
                    ObstacleShape::Ball { radius } | ObstacleShape::Cylinder { radius } => (0
                        ..segments)
                        .map(|k| {
                            let t = std::f64::consts::TAU * k as f64 / segments as f64;
                            [radius * t.cos(), radius * t.sin()]
                        })
                        .collect(),
                    ObstacleShape::Polygon { vertices } => vertices.clone(),
                };
                let (s, c) = o.angle.sin_cos();
                let mut pts: Vec<[f64; 2]> = local
                    .iter()
                    .map(|p| {
                        [
                            o.center[0] + c * p[0] - s * p[1],
                            o.center[1] + s * p[0] + c * p[1],
                        ]
                    })
                    .collect();
                pts.push(pts[0]);
                pts
            })
            .collect()
    }
}
