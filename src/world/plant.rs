//! The plant section: which plant runs (decided once), and each cobot's physical
//! description, checked.

use super::check::Check;
use super::operator::{force_operator, speed_operator};
use super::schema::*;
use super::Problem;
use crate::actuators::ServoSpec;
use crate::path::Path;
use crate::plant::physics::{
    ArmLink, ArmPhysicsSpec, Contact, JibPhysicsSpec, Obstacle, ObstacleShape, PayloadSpec,
    ScooterPhysicsSpec, WheelPhysics,
};
use crate::plant::{Physical, PlantSetup};

/// Physics where the cobot has a physics model (Scooter), unless the world says.
pub(super) fn resolve_plant(c: &mut Check, spec: &WorldFile) -> bool {
    let has_physics = !matches!(spec.cobot, CobotKind::Unicycle);
    match spec.sim.plant {
        Some(PlantKind::Physics) if !has_physics => {
            c.err(
                super::PLANT_KEY,
                format!(
                    "the {} has no physics model yet: use plant = \"kinematic\"",
                    spec.cobot.name()
                ),
            );
            false
        }
        Some(PlantKind::Physics) => true,
        Some(PlantKind::Kinematic) => false,
        None => has_physics,
    }
}

/// The plant setup: the physics plant with its description (made by `physical`)
/// and force operator, or the kinematic plant with its speed operator.
pub(super) fn setup<A: Physical<N, C>, const N: usize, const C: usize>(
    c: &mut Check,
    spec: &WorldFile,
    base: Option<&std::path::Path>,
    physics: bool,
    physical: impl FnOnce(&mut Check) -> Option<A::Spec>,
) -> Option<PlantSetup<A, N, C>> {
    if physics {
        let described = physical(c);
        let operator = force_operator::<N>(c, spec, base);
        Some(PlantSetup::Physics {
            spec: described?,
            operator: operator?,
        })
    } else {
        let operator = speed_operator(c, &spec.operator)?;
        Some(PlantSetup::Kinematic { operator })
    }
}

pub(super) fn scooter_physics(c: &mut Check, spec: &WorldFile) -> Option<ScooterPhysicsSpec> {
    let p = &spec.plant;
    let mass = p.chassis_mass();
    let thickness = p.thickness.unwrap_or(DEFAULT_THICKNESS);
    let gravity = p.gravity();
    let mut ok = c.mass("plant.mass", mass)
        & c.positive("plant.thickness", thickness)
        & c.positive("plant.gravity", gravity);
    let handle = p.handle.unwrap_or([0.0, 0.0]);
    ok &= c.finite("plant.handle.0", handle[0]) & c.finite("plant.handle.1", handle[1]);
    let mut wheels = [WheelPhysics {
        mu: DEFAULT_MU,
        creep: default_creep(),
    }; 3];
    if let Some(ws) = &p.wheels {
        for (i, w) in ws.iter().enumerate().take(3) {
            ok &= c.non_negative(&format!("plant.wheels.{i}.mu"), "friction", w.mu)
                & c.non_negative(&format!("plant.wheels.{i}.creep"), "creep", w.creep);
            wheels[i] = WheelPhysics {
                mu: w.mu,
                creep: w.creep,
            };
        }
    }
    let servo = servo_spec(c, spec);
    let substeps = substeps(spec);
    let payload = payload(c, spec, CobotKind::Scooter, mass);
    Some(ScooterPhysicsSpec {
        rows: Default::default(),
        obstacles: obstacles(c, spec)?,
        payload: payload?,
        mass,
        thickness,
        wheels,
        servo: servo?,
        handle,
        gravity,
        substeps: substeps?,
    })
    .filter(|_| ok)
}

pub(super) fn jib_physics(c: &mut Check, spec: &WorldFile) -> Option<JibPhysicsSpec> {
    let p = &spec.plant;
    let (boom_mass, boom_length, cart_mass) = (
        p.boom_mass.unwrap_or(DEFAULT_BOOM_MASS),
        p.boom_length(),
        p.cart_mass(),
    );
    let (cvt_mu, cvt_preload, cvt_creep) = (
        p.cvt_mu.unwrap_or(DEFAULT_MU),
        p.cvt_preload.unwrap_or(DEFAULT_CVT_PRELOAD),
        p.cvt_creep.unwrap_or(default_creep()),
    );
    let mut ok = c.mass("plant.boom_mass", boom_mass)
        & c.positive("plant.boom_length", boom_length)
        & c.mass("plant.cart_mass", cart_mass)
        & c.positive("plant.cvt_preload", cvt_preload);
    ok &= c.non_negative("plant.cvt_mu", "friction", cvt_mu)
        & c.non_negative("plant.cvt_creep", "creep", cvt_creep);
    let servo = servo_spec(c, spec);
    let substeps = substeps(spec);
    let payload = payload(c, spec, CobotKind::Jib, cart_mass);
    let gravity = p.gravity();
    ok &= c.positive("plant.gravity", gravity);
    if p.mass.is_some() || p.thickness.is_some() || p.handle.is_some() {
        c.err("plant.mass", "mass, thickness and handle describe Scooter's chassis; the jib has boom_mass, boom_length and cart_mass".into());
        ok = false;
    }
    Some(JibPhysicsSpec {
        boom_mass,
        boom_length,
        cart_mass,
        cvt_mu,
        cvt_preload,
        cvt_creep,
        servo: servo?,
        substeps: substeps?,
        payload: payload?,
        gravity,
        obstacles: obstacles(c, spec)?,
    })
    .filter(|_| ok)
}

/// Default mass (kg) and width (m) of a serial arm's link.
pub const DEFAULT_LINK_MASS: f64 = 2.0;
pub const DEFAULT_LINK_WIDTH: f64 = 0.05;

pub(super) fn arm_physics(c: &mut Check, spec: &WorldFile) -> Option<ArmPhysicsSpec> {
    let p = &spec.plant;
    let cvt = Contact {
        mu: p.cvt_mu.unwrap_or(DEFAULT_MU),
        normal: p.cvt_preload.unwrap_or(DEFAULT_CVT_PRELOAD),
        creep: p.cvt_creep.unwrap_or(default_creep()),
    };
    let mut ok = c.positive("plant.cvt_preload", cvt.normal)
        & c.non_negative("plant.cvt_mu", "friction", cvt.mu)
        & c.non_negative("plant.cvt_creep", "creep", cvt.creep);
    let mut links = Vec::with_capacity(spec.joints.len());
    for j in &spec.joints {
        let link = ArmLink {
            mass: j.mass.unwrap_or(DEFAULT_LINK_MASS),
            width: j.width.unwrap_or(DEFAULT_LINK_WIDTH),
        };
        links.push(link);
    }
    let gravity = p.gravity();
    ok &= c.positive("plant.gravity", gravity);
    for (key, given) in [
        ("plant.mass", p.mass.is_some()),
        ("plant.thickness", p.thickness.is_some()),
        ("plant.handle", p.handle.is_some()),
        ("plant.boom_mass", p.boom_mass.is_some()),
        ("plant.boom_length", p.boom_length.is_some()),
        ("plant.cart_mass", p.cart_mass.is_some()),
    ] {
        if given {
            c.err(key, "a serial arm's links take their mass and width in [[joints]] (mass, width); the hand holds the end effector".into());
            ok = false;
        }
    }
    if spec.payload.is_some() {
        c.err("payload", "a serial arm carries no payload yet (a suspended load hangs from the jib's cart, a box rides on Scooter)".into());
        ok = false;
    }
    let servo = servo_spec(c, spec);
    let substeps = substeps(spec);
    Some(ArmPhysicsSpec {
        links,
        cvt,
        servo: servo?,
        substeps: substeps?,
        gravity,
        obstacles: obstacles(c, spec)?,
        limits: spec.joints.iter().map(|j| [j.min, j.max]).collect(),
    })
    .filter(|_| ok)
}

/// How far inside the deck's edge a box's centre must start, m: on the edge it
/// would leave the deck at the first rounding.
const DECK_EDGE: f64 = 1e-3;

/// The radians of the load-and-cart swing a step takes above which the world
/// gets a warning: at 0.5 the step's swing frequency is about 1 % off
/// (`(omega h)^2 / 24`) and its energy no longer kept to the invariants'
/// bounds. From 1 (about 4 % off; at 2 the step cannot follow the swing at
/// all) the world is refused.
const SWING_STEP_WARNED: f64 = 0.5;
const SWING_STEP_REFUSED: f64 = 1.0;

/// The `[payload]`, checked: a positive mass, and what its kind needs (a rope on
/// the jib, a box on Scooter); `None` inside means no payload.
fn payload(
    c: &mut Check,
    spec: &WorldFile,
    cobot: CobotKind,
    carrier_mass: f64,
) -> Option<Option<PayloadSpec>> {
    let Some(p) = &spec.payload else {
        return Some(None);
    };
    let mut ok = c.mass("payload.mass", p.mass);
    let misplaced = |c: &mut Check, key: &str, kind: &str| {
        c.err(
            &format!("payload.{key}"),
            format!("a {kind} payload has no {key}"),
        );
        false
    };
    let out = match p.kind {
        PayloadKindSpec::Suspended => {
            if cobot != CobotKind::Jib {
                c.err(
                    "payload.kind",
                    "a suspended load hangs from the jib's cart; Scooter carries kind = \"box\""
                        .into(),
                );
                return None;
            }
            for (key, given) in [
                ("offset", p.offset.is_some()),
                ("half_extents", p.half_extents.is_some()),
                ("mu", p.mu.is_some()),
            ] {
                if given {
                    ok &= misplaced(c, key, "suspended");
                }
            }
            let Some(rope) = p.rope else {
                c.err(
                    "payload.rope",
                    "a suspended load needs its rope's length, m".into(),
                );
                return None;
            };
            let swing = p.swing.unwrap_or([0.0, 0.0]);
            // The load swings with the cart at most at sqrt((g/L)(1 + m/M)),
            // M the least mass the cart moves with (its own, radially).
            let step = spec.sim.dt / spec.sim.substeps.get() as f64;
            let omega = (spec.plant.gravity() / rope * (1.0 + p.mass / carrier_mass)).sqrt();
            let angle = omega * step;
            if ok && rope > 0.0 && angle >= SWING_STEP_WARNED && substeps(spec).is_some() {
                let what = format!("the load and the cart swing together at up to {omega:.1} rad/s (from payload.mass, payload.rope and plant.cart_mass), {angle:.2} rad a step of {step} s");
                let fix = format!(
                    "a lighter load, a longer rope, or sim.dt at most {:.2e} s",
                    SWING_STEP_WARNED / omega * spec.sim.substeps.get() as f64
                );
                if angle >= SWING_STEP_REFUSED {
                    c.err("payload.rope", format!("{what}: the step cannot follow it (at most {SWING_STEP_REFUSED} rad a step); {fix}"));
                    ok = false;
                } else {
                    c.0.push(Problem::warning(
                        "payload.rope",
                        format!("{what}: its frequency is about {:.1} % off and its energy not kept to the invariants' bounds (below {SWING_STEP_WARNED} rad a step it is); {fix}", 100.0 * angle * angle / 24.0),
                    ));
                }
            }
            ok &= c.positive("payload.rope", rope)
                & c.finite("payload.swing.0", swing[0])
                & c.finite("payload.swing.1", swing[1]);
            if ok && swing[0].hypot(swing[1]) >= std::f64::consts::FRAC_PI_2 {
                c.err(
                    "payload.swing",
                    "the rope's tilt from the vertical must be under pi/2 rad".into(),
                );
                ok = false;
            }
            PayloadSpec::Suspended {
                mass: p.mass,
                rope,
                swing,
            }
        }
        PayloadKindSpec::Box => {
            if cobot != CobotKind::Scooter {
                c.err(
                    "payload.kind",
                    "a box rides on Scooter's deck; the jib carries kind = \"suspended\"".into(),
                );
                return None;
            }
            if p.rope.is_some() {
                ok &= misplaced(c, "rope", "box");
            }
            if p.swing.is_some() {
                ok &= misplaced(c, "swing", "box");
            }
            let offset = p.offset.unwrap_or([0.0, 0.0]);
            let half_extents = p.half_extents.unwrap_or(DEFAULT_PAYLOAD_HALF_EXTENTS);
            let mu = p.mu.unwrap_or(DEFAULT_MU);
            ok &= c.finite("payload.offset.0", offset[0])
                & c.finite("payload.offset.1", offset[1])
                & c.non_negative("payload.mu", "friction", mu);
            for (i, e) in half_extents.iter().enumerate() {
                ok &= c.positive(&format!("payload.half_extents.{i}"), *e);
            }
            // The deck is the wheels' triangle: a box whose centre is off it has
            // nothing under it.
            let deck: Vec<[f64; 2]> = match &spec.plant.wheels {
                Some(w) => w.iter().map(|w| [w.x, w.y]).collect(),
                None => crate::cobot::Scooter::default()
                    .wheels
                    .iter()
                    .map(|w| [w.x, w.y])
                    .collect(),
            };
            if ok && deck.len() >= 3 && !inside_convex(&deck, offset, DECK_EDGE) {
                c.err(
                    "payload.offset",
                    format!("{offset:?} is off the deck or on its edge (the wheels' triangle in the chassis frame; a box's centre stands at least {} mm inside it): the box would have nothing under it", DECK_EDGE * 1e3),
                );
                ok = false;
            }
            PayloadSpec::Box {
                mass: p.mass,
                half_extents,
                offset,
                mu,
            }
        }
    };
    ok.then_some(Some(out))
}

/// Steering at the path's curvature and the operator's top speed needs about
/// `kappa * v` rad/s (22): warn when the servo cannot turn that fast.
pub(super) fn servo_warning<const N: usize>(
    path: &dyn Path<N>,
    servo: &ServoSpec,
    spec: &WorldFile,
) -> Option<String> {
    let v = spec.operator.top_speed()?;
    let need = path.max_curvature() * v;
    (need > servo.rate_limit).then(|| format!("following the path's tightest curvature ({:.3} per task unit: 1/m for a planar path) at the operator's top speed ({v:.3} task units/s) needs about {need:.2} rad/s of steering, more than this servo's rate limit ({} rad/s): expect the cobot to leave the path there", path.max_curvature(), servo.rate_limit))
}

/// The physics plant's substeps (checked with the rest of `[sim]`, on
/// either plant).
fn substeps(spec: &WorldFile) -> Option<u32> {
    spec.sim
        .substeps
        .problem()
        .is_none()
        .then(|| spec.sim.substeps.get() as u32)
}

fn servo_spec(c: &mut Check, spec: &WorldFile) -> Option<ServoSpec> {
    let servo = spec.plant.servo.unwrap_or_default();
    let ok = c.positive("plant.servo.rate_limit", servo.rate_limit)
        & c.positive("plant.servo.accel_limit", servo.accel_limit)
        & c.positive("plant.servo.bandwidth", servo.bandwidth);
    ok.then_some(servo)
}

/// The warning a physics world gets when its servo is too slow for the path.
pub(super) fn warn_servo<const N: usize>(c: &mut Check, path: &dyn Path<N>, spec: &WorldFile) {
    let servo = spec.plant.servo.unwrap_or_default();
    if let Some(warning) = servo_warning(path, &servo, spec) {
        c.0.push(Problem::warning("plant.servo.rate_limit", warning));
    }
}

/// The `[[obstacles]]`, checked: positive sizes, convex polygons, a positive mass
/// or none (fixed).
pub(super) fn obstacles(c: &mut Check, spec: &WorldFile) -> Option<Vec<Obstacle>> {
    let mut out = Vec::with_capacity(spec.obstacles.len());
    let mut ok = true;
    for (i, o) in spec.obstacles.iter().enumerate() {
        let key = |k: &str| format!("obstacles.{i}.{k}");
        ok &= c.finite(&key("center.0"), o.center[0])
            & c.finite(&key("center.1"), o.center[1])
            & c.finite(&key("angle"), o.angle)
            & c.positive(&key("height"), o.height);
        if let Some(m) = o.mass {
            ok &= c.mass(&key("mass"), m);
        }
        ok &= c.non_negative(&key("floor_mu"), "friction", o.floor_mu);
        if o.mass.is_none() && o.floor_mu != DEFAULT_FLOOR_MU {
            c.err(
                &key("floor_mu"),
                "a fixed obstacle does not slide on the floor: `floor_mu` needs a `mass`".into(),
            );
            ok = false;
        }
        let needs = |c: &mut Check, what: &str, given: bool| {
            if !given {
                c.err(
                    &key(what),
                    format!("a {:?} obstacle needs `{what}`", o.shape).to_lowercase(),
                );
            }
            given
        };
        ok &= c.non_negative(&key("mu"), "friction", o.mu);
        // A size the shape does not take is a mistake, not a spare.
        let takes = match o.shape {
            ObstacleShapeSpec::Box => "half_extents",
            ObstacleShapeSpec::Ball | ObstacleShapeSpec::Cylinder => "radius",
            ObstacleShapeSpec::Polygon => "vertices",
        };
        for (field, given) in [
            ("half_extents", o.half_extents.is_some()),
            ("radius", o.radius.is_some()),
            ("vertices", o.vertices.is_some()),
        ] {
            if given && field != takes {
                let shape = format!("{:?}", o.shape).to_lowercase();
                c.err(
                    &key(field),
                    format!("a {shape} obstacle takes no `{field}` (its size is `{takes}`)"),
                );
                ok = false;
            }
        }
        let shape = match o.shape {
            ObstacleShapeSpec::Box => match o.half_extents {
                Some([a, b])
                    if c.positive(&key("half_extents.0"), a)
                        & c.positive(&key("half_extents.1"), b) =>
                {
                    Some(ObstacleShape::Box {
                        half_extents: [a, b],
                    })
                }
                h => {
                    needs(c, "half_extents", h.is_some());
                    None
                }
            },
            ObstacleShapeSpec::Ball | ObstacleShapeSpec::Cylinder => match o.radius {
                Some(r) if c.positive(&key("radius"), r) => {
                    Some(if o.shape == ObstacleShapeSpec::Ball {
                        ObstacleShape::Ball { radius: r }
                    } else {
                        ObstacleShape::Cylinder { radius: r }
                    })
                }
                r => {
                    needs(c, "radius", r.is_some());
                    None
                }
            },
            ObstacleShapeSpec::Polygon => match &o.vertices {
                Some(v) => match convex_polygon(v) {
                    Ok(()) => Some(ObstacleShape::Polygon {
                        vertices: v.clone(),
                    }),
                    Err(e) => {
                        c.err(&key("vertices"), e);
                        None
                    }
                },
                None => {
                    needs(c, "vertices", false);
                    None
                }
            },
        };
        match shape {
            Some(shape) => out.push(Obstacle {
                shape,
                center: o.center,
                angle: o.angle,
                height: o.height,
                mass: o.mass,
                mu: o.mu,
                floor_mu: o.floor_mu,
            }),
            None => ok = false,
        }
    }
    if ok {
        for (i, j) in crate::plant::physics::overlapping(&out) {
            let moving = if out[j].mass.is_some() { j } else { i };
            c.err(
                &format!("obstacles.{moving}.center"),
                format!("obstacle {moving} moves and starts overlapping obstacle {}: a moving obstacle must start clear of the others", i + j - moving),
            );
            ok = false;
        }
    }
    ok.then_some(out)
}

/// Whether `p` lies inside the convex polygon `v` (either orientation), at
/// least `margin` from each of its edges.
fn inside_convex(v: &[[f64; 2]], p: [f64; 2], margin: f64) -> bool {
    let n = v.len();
    let heights: Vec<f64> = (0..n)
        .map(|i| {
            let (a, b) = (v[i], v[(i + 1) % n]);
            let cross = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
            cross / (b[0] - a[0]).hypot(b[1] - a[1])
        })
        .collect();
    heights.iter().all(|s| *s >= margin) || heights.iter().all(|s| *s <= -margin)
}

/// At least three finite vertices turning one way (rapier and the wall around it
/// take its convex hull).
fn convex_polygon(v: &[[f64; 2]]) -> Result<(), String> {
    if v.len() < 3 {
        return Err(format!(
            "a polygon needs at least 3 vertices (got {})",
            v.len()
        ));
    }
    if v.iter().flatten().any(|x| !x.is_finite()) {
        return Err("the vertices must be finite numbers".into());
    }
    let n = v.len();
    let mut sign = 0.0f64;
    for i in 0..n {
        let (a, b, c) = (v[i], v[(i + 1) % n], v[(i + 2) % n]);
        let cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]);
        if cross.abs() < 1e-12 {
            return Err(format!("vertices {i} to {} lie on one line", (i + 2) % n));
        }
        if sign != 0.0 && cross.signum() != sign {
            return Err(format!(
                "the polygon is not convex at vertex {}",
                (i + 1) % n
            ));
        }
        sign = cross.signum();
    }
    Ok(())
}
