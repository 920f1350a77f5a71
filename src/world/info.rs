//! The facts of a world before it runs (`cobot info`): the path's length and
//! tightest radius, the steering the tightest point needs at the top speed against
//! the servos' limit, the grip against the largest force expected, and the
//! fixtures, obstacles and payload.

use super::schema::{CobotKind, OperatorSpec, PathSpec, ShapeSpec, DEFAULT_MU};
use super::{AnyScenario, World};
use serde::Serialize;
use std::fmt;

/// What `cobot info` reports; `None` where a fact does not apply.
#[derive(Clone, Debug, Serialize)]
pub struct Facts {
    pub file: String,
    pub cobot: &'static str,
    pub plant: &'static str,
    pub dt: f64,
    pub duration: f64,
    pub steps: u64,
    pub path: String,
    /// The planned path's length (task units); `None` for a line, a helix or a
    /// closed path.
    pub path_length: Option<f64>,
    /// One lap of a closed path (a circle, a closed spline), task units.
    pub lap_length: Option<f64>,
    /// The tightest radius of curvature (task units); `None` for a straight path.
    pub tightest_radius: Option<f64>,
    /// A speed operator's top speed, task units/s.
    pub top_speed: Option<f64>,
    /// The steering rate the tightest point needs at the top speed, `kappa v`
    /// (rad/s), and the servos' rate limit (physics plant).
    pub steering_needed: Option<f64>,
    pub servo_rate_limit: Option<f64>,
    /// The largest force the operator is expected to apply, N, and how it is
    /// estimated.
    pub largest_force: Option<f64>,
    pub force_from: Option<String>,
    /// The lateral force the grip holds, N (Scooter: the least wheel friction
    /// times the weight; the jib: the CVT's friction times its preload), and its
    /// ratio to the largest force (below 1: expect skids).
    pub grip: Option<f64>,
    pub grip_margin: Option<f64>,
    pub fixtures: Vec<String>,
    pub obstacles: usize,
    pub payload: Option<String>,
    /// The end stops the physics plant holds the mechanism with, in words.
    pub stops: Option<String>,
    /// A serial arm's joints and CVT network, in words.
    pub arm: Option<String>,
    pub faults: usize,
}

impl Facts {
    pub fn of(world: &World, scenario: &AnyScenario) -> Facts {
        let spec = &world.spec;
        let (physics, steps, (span, kappa, lap)) = crate::each_scenario!(scenario, s => (
            s.is_physics(),
            s.settings.steps(),
            path_facts(&*s.follower.path)
        ));
        let top_speed = spec.operator.top_speed();
        let servo = physics.then(|| spec.plant.servo.unwrap_or_default().rate_limit);
        let (largest_force, force_from) = match largest_force(world, physics) {
            Some((f, how)) => (Some(f), Some(how)),
            None => (None, None),
        };
        // The grip's lateral force, N, and for a body the grip carries whole
        // (Scooter's chassis on its wheels) the sideways acceleration it gives.
        let (grip, grip_accel) = if !physics {
            (None, None)
        } else {
            match spec.cobot {
                CobotKind::Scooter => {
                    // A box on the deck rests on the wheels too.
                    let carried = spec
                        .payload
                        .as_ref()
                        .filter(|p| p.kind == super::schema::PayloadKindSpec::Box)
                        .map_or(0.0, |p| p.mass);
                    let accel = spec.plant.least_wheel_mu() * spec.plant.gravity();
                    (
                        Some(accel * (spec.plant.chassis_mass() + carried)),
                        Some(accel),
                    )
                }
                CobotKind::Jib | CobotKind::Serial => (
                    Some(
                        spec.plant.cvt_mu.unwrap_or(DEFAULT_MU)
                            * spec
                                .plant
                                .cvt_preload
                                .unwrap_or(super::schema::DEFAULT_CVT_PRELOAD),
                    ),
                    None,
                ),
                CobotKind::Unicycle => (None, None),
            }
        };
        let fx = spec.fixtures.as_ref();
        let mut fixtures = Vec::new();
        if let Some(f) = fx {
            for (i, w) in f.walls.iter().enumerate() {
                let shape = match (&w.shape, w.around) {
                    (_, Some(o)) => format!("around obstacle {o}"),
                    (Some(ShapeSpec::Circle), _) => {
                        format!("a circle of radius {} m", w.radius.unwrap_or(f64::NAN))
                    }
                    (Some(ShapeSpec::Polygon), _) => format!(
                        "a polygon of {} vertices (corners rounded to {} m)",
                        w.vertices.as_ref().map_or(0, Vec::len),
                        w.corner_radius
                    ),
                    (None, None) => "no shape".into(),
                };
                let over = grip_accel
                    .filter(|&g| w.max_accel > g)
                    .map_or(String::new(), |g| {
                        format!(", more than the grip gives ({g:.2} m/s^2, the least wheel mu times g): its turns will skid")
                    });
                fixtures.push(format!(
                    "wall {i}: {shape}, forbidding the {}; at most {} m/s^2 sideways{over}",
                    match w.forbid {
                        super::schema::ForbidSpec::Inside => "inside",
                        super::schema::ForbidSpec::Outside => "outside",
                    },
                    w.max_accel
                ));
            }
            for (j, g) in f.guides.iter().enumerate() {
                fixtures.push(format!(
                    "guide {j}: a {} path, capturing within {} at up to {} degrees; {}",
                    path_kind(&g.path),
                    g.capture_radius,
                    g.capture_angle,
                    g.release_force
                        .map_or("two-sided (it holds)".to_string(), |r| {
                            format!("breaks away above {r} N across it")
                        })
                ));
            }
        }
        Facts {
            file: world.file.clone(),
            cobot: spec.cobot.name(),
            plant: if physics { "physics" } else { "kinematic" },
            dt: spec.sim.dt,
            duration: spec.sim.duration,
            steps,
            path: path_kind(&spec.path),
            path_length: span.map(|(a, b)| b - a),
            lap_length: lap,
            tightest_radius: (kappa > 0.0).then(|| 1.0 / kappa),
            top_speed,
            steering_needed: top_speed.filter(|_| kappa > 0.0).map(|v| kappa * v),
            servo_rate_limit: servo,
            largest_force,
            force_from,
            grip,
            grip_margin: match (grip, largest_force) {
                (Some(g), Some(f)) if f > 0.0 => Some(g / f),
                _ => None,
            },
            fixtures,
            obstacles: spec.obstacles.len(),
            arm: (spec.cobot == CobotKind::Serial).then(|| {
                let joints: Vec<&str> = spec
                    .joints
                    .iter()
                    .map(|j| match j.kind {
                        super::schema::JointKindSpec::Revolute => "revolute",
                        super::schema::JointKindSpec::Prismatic => "prismatic",
                    })
                    .collect();
                let cvts: Vec<String> = spec
                    .cvts
                    .iter()
                    .map(|c| format!("{}-{}", c.joints[0], c.joints[1]))
                    .collect();
                format!(
                    "{} joints ({}); CVTs coupling joints {}",
                    joints.len(),
                    joints.join(", "),
                    cvts.join(", ")
                )
            }),
            payload: spec.payload.as_ref().map(|p| match p.kind {
                super::schema::PayloadKindSpec::Suspended => format!(
                    "{} kg on a {} m rope from the cart (unknown to the controller)",
                    p.mass,
                    p.rope.unwrap_or(f64::NAN)
                ),
                super::schema::PayloadKindSpec::Box => {
                    format!(
                        "a {} kg box on the deck (unknown to the controller)",
                        p.mass
                    )
                }
            }),
            stops: physics.then(|| stops(spec)).flatten(),
            faults: spec.faults.len(),
        }
    }
}

/// A path's span, tightest curvature and lap length.
fn path_facts<const N: usize>(
    p: &dyn crate::path::Path<N>,
) -> (Option<(f64, f64)>, f64, Option<f64>) {
    (p.span(), p.max_curvature(), p.period())
}

fn path_kind(p: &PathSpec) -> String {
    serde_json::to_value(p)
        .ok()
        .and_then(|v| v.get("kind").and_then(|k| k.as_str()).map(str::to_string))
        .unwrap_or_default()
}

/// The largest force the operator applies, as far as the world says, and how
/// that was found.
fn largest_force(world: &World, physics: bool) -> Option<(f64, String)> {
    let hypot = |k: &[f64]| {
        k.get(1)
            .copied()
            .unwrap_or(0.0)
            .hypot(k.get(2).copied().unwrap_or(0.0))
    };
    match &world.spec.operator {
        OperatorSpec::Script { keys, .. } => Some((
            keys.iter().map(|k| hypot(k)).fold(0.0, f64::max),
            "the script's largest key".into(),
        )),
        OperatorSpec::Replay { file } => {
            let text = super::bundled::read(world.base_dir().as_deref(), file).ok()?;
            let keys = crate::operator::force::read_force_log(&text).ok()?;
            Some((
                keys.iter()
                    .map(|(_, f)| f[0].hypot(f[1]))
                    .fold(0.0, f64::max),
                "the log's largest row".into(),
            ))
        }
        OperatorSpec::Goal {
            goal, stiffness, ..
        } => {
            let c = &world.spec.initial.config;
            let d = (goal[0] - c.first().copied().unwrap_or(0.0))
                .hypot(goal[1] - c.get(1).copied().unwrap_or(0.0));
            Some((stiffness * d, "the spring's pull at the start".into()))
        }
        OperatorSpec::Speed { gain, .. } if physics => {
            let v = world.spec.operator.top_speed()?;
            Some((
                gain.unwrap_or(200.0) * v,
                "the speed controller's gain times the top speed".into(),
            ))
        }
        OperatorSpec::Speed { .. } => None,
        OperatorSpec::Human(h) => Some((
            h.max_force,
            "the most the person gives (operator.max_force)".into(),
        )),
    }
}

impl fmt::Display for Facts {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let row = |f: &mut fmt::Formatter<'_>, k: &str, v: String| writeln!(f, "  {k:<34} {v}");
        writeln!(
            f,
            "{}: {} on the {} plant",
            self.file, self.cobot, self.plant
        )?;
        row(
            f,
            "steps",
            format!("{} ({} s at dt = {} s)", self.steps, self.duration, self.dt),
        )?;
        if let Some(a) = &self.arm {
            row(f, "arm", a.clone())?;
        }
        row(f, "path", self.path.clone())?;
        row(
            f,
            "path length",
            match (self.path_length, self.lap_length) {
                (Some(l), _) => format!("{l:.4}"),
                (None, Some(l)) => format!("a loop of {l:.4} a lap"),
                (None, None) => "unbounded".into(),
            },
        )?;
        row(
            f,
            "tightest radius",
            self.tightest_radius
                .map_or("straight".into(), |r| format!("{r:.4} (task units)")),
        )?;
        if let Some(v) = self.top_speed {
            row(f, "top speed", format!("{v:.3} task units/s"))?;
        }
        match (self.steering_needed, self.servo_rate_limit) {
            (Some(n), Some(l)) => row(
                f,
                "steering at the tightest point",
                format!(
                    "{n:.3} rad/s against the servos' {l} rad/s ({:.0} %){}",
                    100.0 * n / l,
                    if n > l {
                        ": too fast, expect to leave the path"
                    } else {
                        ""
                    }
                ),
            )?,
            (Some(n), None) => row(
                f,
                "steering at the tightest point",
                format!("{n:.3} rad/s (ideal servos)"),
            )?,
            _ => {}
        }
        if let (Some(force), Some(how)) = (self.largest_force, &self.force_from) {
            row(f, "largest force expected", format!("{force:.2} N ({how})"))?;
        }
        if let Some(g) = self.grip {
            row(
                f,
                "grip",
                match self.grip_margin {
                    Some(m) => format!(
                        "{g:.1} N, {m:.2} times the largest force{}",
                        if m < 1.0 { ": expect skids" } else { "" }
                    ),
                    None => format!("{g:.1} N"),
                },
            )?;
        }
        for x in &self.fixtures {
            row(f, "fixture", x.clone())?;
        }
        if self.obstacles > 0 {
            row(f, "obstacles", self.obstacles.to_string())?;
        }
        if let Some(p) = &self.payload {
            row(f, "payload", p.clone())?;
        }
        if let Some(s) = &self.stops {
            row(f, "end stops", s.clone())?;
        }
        if self.faults > 0 {
            row(f, "faults", self.faults.to_string())?;
        }
        Ok(())
    }
}

/// The end stops and joint limits the physics plant holds the mechanism with.
fn stops(spec: &super::schema::WorldFile) -> Option<String> {
    match spec.cobot {
        CobotKind::Jib => Some(format!(
            "the cart from r = {} m (the pivot) to r = {} m (the boom's end)",
            crate::plant::physics::PIVOT_STOP,
            crate::plant::physics::outer_stop(spec.plant.boom_length())
        )),
        CobotKind::Serial => {
            let limits: Vec<String> = spec
                .joints
                .iter()
                .enumerate()
                .filter(|(_, j)| j.min.is_some() || j.max.is_some())
                .map(|(k, j)| {
                    let unit = match j.kind {
                        super::schema::JointKindSpec::Prismatic => "m",
                        _ => "rad",
                    };
                    let (min, max) = j.limits_text();
                    format!("joint {k} from {min} to {max} {unit}")
                })
                .collect();
            (!limits.is_empty()).then(|| limits.join("; "))
        }
        _ => None,
    }
}
