//! Real obstacles: fixed rapier bodies that the cobot's bodies collide with.
//! Rapier's narrow phase finds the contacts (points, normals, depths); the plant
//! takes them as one-sided rows of its own constraint solve, beside the CVTs'
//! rows (rapier's solver, which does not know the CVTs, is told to leave the
//! cobot's contacts alone: solved apart, a contact stops a free body, and the
//! wheels' reaction is missed). Each step the scene reports how many obstacles
//! touch the cobot, the total normal contact force, and the least clearance
//! between the cobot's shapes and any obstacle (a parry distance query).

use super::{Stop, MAX_STOPS};
use rapier3d_f64::parry::query;
use rapier3d_f64::prelude::*;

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
    /// Fixed (the world check refuses a mass until obstacles that move are modelled).
    pub mass: Option<f64>,
    /// Coulomb friction against the cobot's links.
    pub mu: f64,
}

/// The obstacles in one rapier world, and the cobot's colliders they may touch.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    obstacles: Vec<ColliderHandle>,
    /// Each obstacle's friction against the cobot.
    mus: Vec<f64>,
    cobot: Vec<ColliderHandle>,
    touching: usize,
}

/// What the scene measured at the end of a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactReport {
    /// Obstacles in contact with the cobot.
    pub touching: usize,
    /// Total normal contact force on the cobot, N.
    pub force: f64,
    /// Least distance between the cobot's shapes and any obstacle, m (infinite
    /// without obstacles, 0 in contact).
    pub clearance: f64,
    /// The deepest the cobot is inside an obstacle, m.
    pub depth: f64,
}

impl Obstacle {
    fn collider(&self) -> Result<ColliderBuilder, String> {
        let half = self.height / 2.0;
        Ok(match &self.shape {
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
                ColliderBuilder::convex_hull(&pts).ok_or("the polygon is degenerate")?
            }
        })
    }
}

impl Scene {
    /// Puts `obstacles` into `world` beside the cobot's `cobot` colliders.
    pub fn build(
        world: &mut PhysicsWorld,
        obstacles: &[Obstacle],
        cobot: Vec<ColliderHandle>,
    ) -> Result<Self, String> {
        let mut handles = Vec::with_capacity(obstacles.len());
        for (i, o) in obstacles.iter().enumerate() {
            let collider = o.collider().map_err(|e| format!("obstacle {i}: {e}"))?;
            let at = Vector::new(o.center[0], o.center[1], 0.0);
            let rotation = Vector::new(0.0, 0.0, o.angle);
            let body = match o.mass {
                None => RigidBodyBuilder::fixed().translation(at).rotation(rotation),
                Some(_) => RigidBodyBuilder::dynamic()
                    .translation(at)
                    .rotation(rotation)
                    .enabled_translations(true, true, false)
                    .enabled_rotations(false, false, true)
                    .can_sleep(false),
            };
            let collider = match o.mass {
                Some(m) => collider.mass(m),
                None => collider,
            };
            // Rapier finds the contacts; the plant solves them with the CVTs.
            let collider = collider.solver_groups(InteractionGroups::none());
            let (_, c) = world.insert(body, collider);
            let shape = world.colliders[c].shape();
            let pose = world.colliders[c].position();
            for &part in &cobot {
                let p = &world.colliders[part];
                let d = query::distance(p.position(), p.shape(), pose, shape)
                    .map_or(f64::INFINITY, |d| d.distance);
                if d <= 0.0 {
                    return Err(format!("the cobot starts inside obstacle {i}"));
                }
            }
            handles.push(c);
        }
        Ok(Scene {
            obstacles: handles,
            mus: obstacles.iter().map(|o| o.mu).collect(),
            cobot,
            touching: 0,
        })
    }

    pub fn is_empty(&self) -> bool {
        self.obstacles.is_empty()
    }

    /// The contacts of the cobot's links as one-sided rows in its task coordinates
    /// for a step of length `h`: the deepest point of each pair of shapes within
    /// `PREDICTION` of each other (parry's contact query at the step's start); with
    /// a gap the point may close it within the step, inside an obstacle it is pushed
    /// out. `link(i)` gives link i's origin in the floor plane and its Jacobian `B_i`
    /// (its twist `(v_x, v_y, omega)` at the origin per task rate).
    pub fn stops<const N: usize>(
        &self,
        world: &PhysicsWorld,
        h: f64,
        link: &dyn Fn(usize) -> ([f64; 2], nalgebra::SMatrix<f64, 3, N>),
        out: &mut [Stop<N>; MAX_STOPS],
        points: &mut [[f64; 2]; MAX_STOPS],
    ) -> usize {
        let allowed = world.integration_parameters.allowed_linear_error();
        let mut n = 0;
        for (&o, &mu) in self.obstacles.iter().zip(&self.mus) {
            let obstacle = &world.colliders[o];
            for (i, &c) in self.cobot.iter().enumerate() {
                let part = &world.colliders[c];
                let Ok(Some(ct)) = query::contact(
                    part.position(),
                    part.shape(),
                    obstacle.position(),
                    obstacle.shape(),
                    PREDICTION,
                ) else {
                    continue;
                };
                if n == MAX_STOPS {
                    return n;
                }
                // `normal2` points out of the obstacle, toward the cobot.
                let (away, p) = (ct.normal2, ct.point1);
                let (origin, b) = link(i);
                let (dx, dy) = (p.x - origin[0], p.y - origin[1]);
                let row = b.transpose()
                    * nalgebra::Vector3::new(away.x, away.y, dx * away.y - dy * away.x);
                // The tangent in the floor plane, for friction.
                let (tx, ty) = (-away.y, away.x);
                let tangent = b.transpose() * nalgebra::Vector3::new(tx, ty, dx * ty - dy * tx);
                let rhs = if ct.dist >= 0.0 {
                    -ct.dist / h
                } else {
                    PUSH_OUT * (-ct.dist - allowed).max(0.0) / h
                };
                out[n] = Stop {
                    row,
                    rhs,
                    tangent,
                    mu,
                };
                points[n] = [p.x, p.y];
                n += 1;
            }
        }
        n
    }

    /// Contacts and clearance after a step of length `h` whose stops took
    /// `impulses` (N s).
    pub fn measure(&mut self, world: &PhysicsWorld, h: f64, impulses: &[f64]) -> ContactReport {
        let mut report = ContactReport {
            touching: 0,
            force: impulses.iter().sum::<f64>() / h,
            clearance: f64::INFINITY,
            depth: 0.0,
        };
        let allowed = world.integration_parameters.allowed_linear_error();
        for &o in &self.obstacles {
            let obstacle = &world.colliders[o];
            let mut touches = false;
            for &c in &self.cobot {
                let part = &world.colliders[c];
                let d = query::distance(
                    part.position(),
                    part.shape(),
                    obstacle.position(),
                    obstacle.shape(),
                )
                .map_or(f64::INFINITY, |d| d.distance);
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
