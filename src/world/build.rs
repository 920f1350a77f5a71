//! From a typed world to a runnable scenario, checking everything a run relies on.

use super::schema::*;
use super::Problem;
use crate::cobot::{Architecture, Jib, Kinematics, Scooter, Unicycle};
use crate::control::{FollowerState, Gains, PathFollower};
use crate::operator::{ForceOperator, Frame, Profile, ProfileError, SpeedOperator};
use crate::path::{Helix, Line, Path, Spline};
use crate::plant::physics::{
    JibPhysics, JibPhysicsSpec, PhysicsPlant, ScooterPhysics, ScooterPhysicsSpec, WheelPhysics,
};
use crate::plant::KinematicPlant;
use crate::sim::{MetricsConfig, SimSettings};
use nalgebra::{SMatrix, SVector, Vector2};
use std::sync::Arc;

/// Closest approach of a jib path to the pivot, m: the jib is singular at r = 0.
pub const JIB_MIN_RADIUS: f64 = 0.05;

/// Builds a fresh physics plant for a run (each run, and each sweep case, gets its own).
#[derive(Clone)]
pub struct PlantFactory<const N: usize, const C: usize>(
    pub Arc<dyn Fn() -> Result<Box<dyn PhysicsPlant<N, C>>, String> + Send + Sync>,
);

impl<const N: usize, const C: usize> std::fmt::Debug for PlantFactory<N, C> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("PlantFactory")
    }
}

/// Everything one run needs, for one architecture.
#[derive(Clone, Debug)]
pub struct Scenario<A, const N: usize, const C: usize> {
    pub follower: PathFollower<A, N, C>,
    /// The kinematic plant at the initial state (also the initial state of a physics run).
    pub plant: KinematicPlant<A, N, C>,
    /// The speed operator of the kinematic plant.
    pub operator: SpeedOperator,
    /// The physics plant and its force operator, when the run uses physics.
    pub physics: Option<(PlantFactory<N, C>, ForceOperator<N>)>,
    pub state: FollowerState<N>,
    pub settings: SimSettings,
    pub metrics: MetricsConfig,
    /// What the controller's sensors make of the plant.
    pub sensors: crate::sensors::SensorSpec<C>,
    /// Standard deviation of the human's force wavering (physics), N.
    pub operator_noise: f64,
    pub faults: crate::faults::FaultSchedule,
    /// The supervisor, configured (physics plant).
    pub supervisor: crate::control::Supervisor<N, C>,
    /// The virtual fixtures, when the world has them: then they steer, not the follower.
    pub fixtures: Option<crate::control::fixtures::FixtureSet<A, N, C>>,
}

#[derive(Clone, Debug)]
pub enum AnyScenario {
    Jib(Scenario<Jib, 2, 1>),
    Scooter(Scenario<Scooter, 3, 3>),
    Unicycle(Scenario<Unicycle, 2, 1>),
}

impl AnyScenario {
    /// Runs with only the metrics recorded; the summary holds what was reached even
    /// when the run fails.
    pub fn run_with_metrics(
        &self,
        stop: Option<&std::sync::atomic::AtomicBool>,
    ) -> (Result<(), crate::sim::RunError>, crate::sim::Summary) {
        fn go<A: Architecture<N, C>, const N: usize, const C: usize>(
            s: &Scenario<A, N, C>,
            stop: Option<&std::sync::atomic::AtomicBool>,
        ) -> (Result<(), crate::sim::RunError>, crate::sim::Summary) {
            let start = std::time::Instant::now();
            let mut m = crate::sim::Metrics::new(s.metrics);
            let r = s.run(&s.settings, &mut m, stop);
            (r, m.summary(start.elapsed().as_secs_f64()))
        }
        match self {
            AnyScenario::Jib(s) => go(s, stop),
            AnyScenario::Scooter(s) => go(s, stop),
            AnyScenario::Unicycle(s) => go(s, stop),
        }
    }
}

/// Collects problems while building.
pub(super) struct Check(pub(super) Vec<Problem>);

impl Check {
    pub(super) fn err(&mut self, key: &str, msg: String) {
        self.0.push(Problem::error(key, msg));
    }
    pub(super) fn finite(&mut self, key: &str, v: f64) -> bool {
        if v.is_finite() {
            true
        } else {
            self.err(key, format!("must be a finite number (got {v})"));
            false
        }
    }
    pub(super) fn positive(&mut self, key: &str, v: f64) -> bool {
        if self.finite(key, v) && v <= 0.0 {
            self.err(key, format!("must be positive (got {v})"));
            return false;
        }
        v.is_finite()
    }
    pub(super) fn vector<const N: usize>(
        &mut self,
        key: &str,
        v: &[f64],
    ) -> Option<SVector<f64, N>> {
        if v.len() != N {
            self.err(
                key,
                format!("must have {N} components for this cobot (got {})", v.len()),
            );
            return None;
        }
        let mut ok = true;
        for (i, x) in v.iter().enumerate() {
            ok &= self.finite(&format!("{key}.{i}"), *x);
        }
        ok.then(|| SVector::<f64, N>::from_column_slice(v))
    }
}

pub fn validate(spec: &WorldFile, base: Option<&std::path::Path>) -> Vec<Problem> {
    match build(spec, base) {
        Ok((_, warnings)) => warnings,
        Err(p) => p,
    }
}

/// The scenario and the warnings, or every problem found.
pub fn build(
    spec: &WorldFile,
    base: Option<&std::path::Path>,
) -> Result<(AnyScenario, Vec<Problem>), Vec<Problem>> {
    let mut c = Check(Vec::new());
    let physics = resolve_plant(&mut c, spec);
    let out = match spec.cobot {
        CobotKind::Jib => {
            let plant = jib(&mut c, "plant", spec.plant.rho, spec.plant.pivot);
            let model = jib(
                &mut c,
                "model",
                spec.model.rho.or(spec.plant.rho),
                spec.model.pivot.or(spec.plant.pivot),
            );
            if spec.plant.wheels.is_some() || spec.model.wheels.is_some() {
                c.err(
                    "plant.wheels",
                    "the jib has no wheels (wheels belong to a scooter)".into(),
                );
            }
            let phys = if physics {
                jib_physics(&mut c, spec)
            } else {
                None
            };
            assemble(&mut c, spec, plant, model).map(|mut s| {
                if let Some(ps) = phys {
                    attach_jib_physics(&mut c, &mut s, ps, spec, base);
                }
                AnyScenario::Jib(s)
            })
        }
        CobotKind::Scooter => {
            let plant = scooter(&mut c, spec);
            let model = scooter_model(&mut c, spec, &plant);
            if spec.plant.rho.is_some() || spec.plant.pivot.is_some() {
                c.err(
                    "plant.rho",
                    "rho and pivot belong to the jib, not to a scooter".into(),
                );
            }
            let phys = if physics {
                scooter_physics(&mut c, spec)
            } else {
                None
            };
            assemble(&mut c, spec, plant, model).map(|mut s| {
                if let Some(ps) = phys {
                    attach_scooter_physics(&mut c, &mut s, ps, spec, base);
                }
                AnyScenario::Scooter(s)
            })
        }
        CobotKind::Unicycle => {
            if spec.plant.wheels.is_some() || spec.plant.rho.is_some() || spec.plant.pivot.is_some()
            {
                c.err("plant", "the unicycle has no geometry to set".into());
            }
            assemble(&mut c, spec, Unicycle, Unicycle).map(AnyScenario::Unicycle)
        }
    };
    match out {
        Some(s) if !c.0.iter().any(|p| p.severity == super::Severity::Error) => Ok((s, c.0)),
        _ => {
            if c.0.is_empty() {
                c.err("", "the world could not be built".into());
            }
            Err(c.0)
        }
    }
}

/// Physics where the cobot has a physics model (Scooter), unless the world says.
fn resolve_plant(c: &mut Check, spec: &WorldFile) -> bool {
    let has_physics = matches!(spec.cobot, CobotKind::Scooter | CobotKind::Jib);
    match spec.sim.plant {
        Some(PlantKind::Physics) if !has_physics => {
            c.err(
                "sim.plant",
                format!(
                    "the {} has no physics model yet: use plant = \"kinematic\"",
                    match spec.cobot {
                        CobotKind::Jib => "jib",
                        CobotKind::Unicycle => "unicycle",
                        CobotKind::Scooter => "scooter",
                    }
                ),
            );
            false
        }
        Some(PlantKind::Physics) => true,
        Some(PlantKind::Kinematic) => false,
        None => has_physics,
    }
}

fn scooter_physics(c: &mut Check, spec: &WorldFile) -> Option<ScooterPhysicsSpec> {
    let p = &spec.plant;
    let mass = p.mass.unwrap_or(20.0);
    let thickness = p.thickness.unwrap_or(0.05);
    let gravity = p.gravity.unwrap_or(9.81);
    let mut ok = c.positive("plant.mass", mass)
        & c.positive("plant.thickness", thickness)
        & c.positive("plant.gravity", gravity);
    let handle = p.handle.unwrap_or([0.0, 0.0]);
    ok &= c.finite("plant.handle.0", handle[0]) & c.finite("plant.handle.1", handle[1]);
    let mut wheels = [WheelPhysics {
        mu: 0.8,
        creep: super::schema::default_creep(),
    }; 3];
    if let Some(ws) = &p.wheels {
        for (i, w) in ws.iter().enumerate().take(3) {
            if !(w.mu.is_finite() && w.mu >= 0.0) {
                c.err(
                    &format!("plant.wheels.{i}.mu"),
                    format!("friction must be a finite number >= 0 (got {})", w.mu),
                );
                ok = false;
            }
            if !(w.creep.is_finite() && w.creep >= 0.0) {
                c.err(
                    &format!("plant.wheels.{i}.creep"),
                    format!("creep must be a finite number >= 0 (got {})", w.creep),
                );
                ok = false;
            }
            wheels[i] = WheelPhysics {
                mu: w.mu,
                creep: w.creep,
            };
        }
    }
    let servo = servo_spec(c, spec);
    let substeps = substeps(c, spec);
    Some(ScooterPhysicsSpec {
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

/// Gives a scenario its physics plant and force operator. `build` makes a fresh
/// plant at the scenario's initial state; it is tried once here, so that an
/// impossible machine is a validation error (reported at `key`).
fn attach_physics<A: Architecture<N, C>, const N: usize, const C: usize>(
    c: &mut Check,
    s: &mut Scenario<A, N, C>,
    servo: &crate::actuators::ServoSpec,
    key: &str,
    spec: &WorldFile,
    base: Option<&std::path::Path>,
    build: impl Fn() -> Result<Box<dyn PhysicsPlant<N, C>>, String> + Send + Sync + 'static,
) {
    let Some(op) = force_operator::<N>(c, spec, base) else {
        return;
    };
    if let Err(e) = build() {
        c.err(key, e);
        return;
    }
    if let Some(warning) = servo_warning(&*s.follower.path, servo, spec) {
        c.0.push(Problem::warning("plant.servo.rate_limit", warning));
    }
    s.physics = Some((PlantFactory(Arc::new(build)), op));
}

fn attach_scooter_physics(
    c: &mut Check,
    s: &mut Scenario<Scooter, 3, 3>,
    ps: ScooterPhysicsSpec,
    spec: &WorldFile,
    base: Option<&std::path::Path>,
) {
    let (arch, config, steering, direction) = (
        s.plant.arch.clone(),
        s.plant.config,
        s.plant.steering,
        s.plant.direction,
    );
    let servo = ps.servo;
    if let (Some(f), None) = (
        &mut s.fixtures,
        spec.fixtures.as_ref().and_then(|f| f.free.inertia),
    ) {
        // Free mode's apparent rotational inertia defaults to the chassis's own.
        if let Ok(p) = ScooterPhysics::new(arch.clone(), ps.clone(), config, steering, direction) {
            f.free.inverse_inertia[2] = 1.0 / p.task_mass_matrix()[(2, 2)];
        }
    }
    attach_physics(c, s, &servo, "plant", spec, base, move || {
        ScooterPhysics::new(arch.clone(), ps.clone(), config, steering, direction)
            .map(|p| Box::new(p) as Box<dyn PhysicsPlant<3, 3>>)
    });
}

fn attach_jib_physics(
    c: &mut Check,
    s: &mut Scenario<Jib, 2, 1>,
    ps: JibPhysicsSpec,
    spec: &WorldFile,
    base: Option<&std::path::Path>,
) {
    let (arch, config, steering, direction) = (
        s.plant.arch.clone(),
        s.plant.config,
        s.plant.steering[0],
        s.plant.direction,
    );
    let servo = ps.servo;
    attach_physics(c, s, &servo, "plant.boom_length", spec, base, move || {
        JibPhysics::new(arch.clone(), ps.clone(), config, steering, direction)
            .map(|p| Box::new(p) as Box<dyn PhysicsPlant<2, 1>>)
    });
}

/// Steering at the path's curvature and the operator's top speed needs about
/// `kappa * v` rad/s (22): warn when the servo cannot turn that fast.
fn servo_warning<const N: usize>(
    path: &dyn Path<N>,
    servo: &crate::actuators::ServoSpec,
    spec: &WorldFile,
) -> Option<String> {
    let v = match &spec.operator {
        OperatorSpec::Speed { speed, profile, .. } => speed.map(f64::abs).or_else(|| {
            profile
                .as_ref()
                .map(|p| p.iter().map(|k| k[1].abs()).fold(0.0, f64::max))
        })?,
        _ => return None,
    };
    let need = path.max_curvature() * v;
    (need > servo.rate_limit).then(|| format!("following the path's tightest curvature ({:.3}) at the operator's top speed ({v:.3}) needs about {need:.2} rad/s of steering, more than this servo's rate limit ({} rad/s): expect the cobot to leave the path there", path.max_curvature(), servo.rate_limit))
}

fn substeps(c: &mut Check, spec: &WorldFile) -> Option<u32> {
    if spec.sim.substeps == 0 || spec.sim.substeps > 1000 {
        c.err(
            "sim.substeps",
            format!("must be between 1 and 1000 (got {})", spec.sim.substeps),
        );
        return None;
    }
    Some(spec.sim.substeps)
}

fn servo_spec(c: &mut Check, spec: &WorldFile) -> Option<crate::actuators::ServoSpec> {
    let servo = spec.plant.servo.unwrap_or_default();
    let ok = c.positive("plant.servo.rate_limit", servo.rate_limit)
        & c.positive("plant.servo.accel_limit", servo.accel_limit)
        & c.positive("plant.servo.bandwidth", servo.bandwidth);
    ok.then_some(servo)
}

fn jib_physics(c: &mut Check, spec: &WorldFile) -> Option<JibPhysicsSpec> {
    let p = &spec.plant;
    let (boom_mass, boom_length, cart_mass) = (
        p.boom_mass.unwrap_or(15.0),
        p.boom_length.unwrap_or(3.0),
        p.cart_mass.unwrap_or(10.0),
    );
    let (cvt_mu, cvt_preload, cvt_creep) = (
        p.cvt_mu.unwrap_or(0.8),
        p.cvt_preload.unwrap_or(500.0),
        p.cvt_creep.unwrap_or(super::schema::default_creep()),
    );
    let mut ok = c.positive("plant.boom_mass", boom_mass)
        & c.positive("plant.boom_length", boom_length)
        & c.positive("plant.cart_mass", cart_mass)
        & c.positive("plant.cvt_preload", cvt_preload);
    for (key, v) in [("plant.cvt_mu", cvt_mu), ("plant.cvt_creep", cvt_creep)] {
        if !(v.is_finite() && v >= 0.0) {
            c.err(key, format!("must be a finite number >= 0 (got {v})"));
            ok = false;
        }
    }
    let servo = servo_spec(c, spec);
    let substeps = substeps(c, spec);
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
    })
    .filter(|_| ok)
}

fn force_operator<const N: usize>(
    c: &mut Check,
    spec: &WorldFile,
    base: Option<&std::path::Path>,
) -> Option<ForceOperator<N>> {
    let keys_from = |c: &mut Check, keys: &[Vec<f64>]| -> Option<Vec<(f64, [f64; 3])>> {
        let mut out: Vec<(f64, [f64; 3])> = Vec::with_capacity(keys.len());
        for (i, k) in keys.iter().enumerate() {
            let key = format!("operator.keys.{i}");
            if k.len() < 3 || k.len() > 4 {
                c.err(
                    &key,
                    format!(
                        "a key is [t, fx, fy] or [t, fx, fy, tz] (got {} numbers)",
                        k.len()
                    ),
                );
                return None;
            }
            if k.iter().any(|v| !v.is_finite()) {
                c.err(&key, "must be finite numbers".into());
                return None;
            }
            if let Some(last) = out.last() {
                if k[0] <= last.0 {
                    c.err(
                        &key,
                        format!("key times must increase ({} is not after {})", k[0], last.0),
                    );
                    return None;
                }
            }
            out.push((k[0], [k[1], k[2], k.get(3).copied().unwrap_or(0.0)]));
        }
        if out.is_empty() {
            c.err("operator.keys", "the script has no keys".into());
            return None;
        }
        Some(out)
    };
    match &spec.operator {
        OperatorSpec::Speed { gain, .. } => {
            let op = operator(c, &spec.operator)?;
            let gain = gain.unwrap_or(200.0);
            c.positive("operator.gain", gain)
                .then_some(ForceOperator::Speed {
                    profile: op.profile,
                    gain,
                })
        }
        OperatorSpec::Script {
            keys,
            frame,
            interpolation,
        } => {
            let keys = keys_from(c, keys)?;
            Some(ForceOperator::Script {
                keys,
                frame: if *frame == FrameSpec::Body {
                    Frame::Body
                } else {
                    Frame::World
                },
                hold: *interpolation == Interpolation::Step,
            })
        }
        OperatorSpec::Replay { file } => {
            let shown = base
                .map(|b| b.join(file).display().to_string())
                .unwrap_or_else(|| file.clone());
            let text = match super::bundled::read(base, file) {
                Ok(t) => t,
                Err(e) => {
                    c.err(
                        "operator.file",
                        format!("cannot read the force log {shown}: {e}"),
                    );
                    return None;
                }
            };
            match crate::operator::force::read_force_log(&text) {
                Ok(keys) => Some(ForceOperator::Script {
                    keys,
                    frame: Frame::World,
                    hold: false,
                }),
                Err(e) => {
                    c.err("operator.file", format!("{shown}: {e}"));
                    None
                }
            }
        }
        OperatorSpec::Goal {
            goal,
            stiffness,
            damping,
        } => {
            let ok = c.finite("operator.goal.0", goal[0])
                & c.finite("operator.goal.1", goal[1])
                & c.positive("operator.stiffness", *stiffness);
            if !(damping.is_finite() && *damping >= 0.0) {
                c.err(
                    "operator.damping",
                    format!("must be a finite number >= 0 (got {damping})"),
                );
                return None;
            }
            ok.then_some(ForceOperator::Goal {
                goal: *goal,
                stiffness: *stiffness,
                damping: *damping,
            })
        }
    }
}

fn jib(c: &mut Check, section: &str, rho: Option<f64>, pivot: Option<[f64; 2]>) -> Jib {
    let rho = rho.unwrap_or(1.0);
    c.positive(&format!("{section}.rho"), rho);
    let p = pivot.unwrap_or([0.0, 0.0]);
    c.finite(&format!("{section}.pivot.0"), p[0]);
    c.finite(&format!("{section}.pivot.1"), p[1]);
    Jib {
        rho,
        pivot: Vector2::new(p[0], p[1]),
    }
}

fn scooter(c: &mut Check, spec: &WorldFile) -> Scooter {
    let mut s = Scooter::default();
    if let Some(w) = &spec.plant.wheels {
        if w.len() != 3 {
            c.err(
                "plant.wheels",
                format!("Scooter has exactly 3 wheels (got {})", w.len()),
            );
            return s;
        }
        for (i, wheel) in w.iter().enumerate() {
            c.finite(&format!("plant.wheels.{i}.x"), wheel.x);
            c.finite(&format!("plant.wheels.{i}.y"), wheel.y);
            s.wheels[i] = Vector2::new(wheel.x, wheel.y);
        }
    }
    check_wheels(c, "plant.wheels", &s);
    s
}

fn scooter_model(c: &mut Check, spec: &WorldFile, plant: &Scooter) -> Scooter {
    let mut s = plant.clone();
    if let Some(w) = &spec.model.wheels {
        // Entries set the model's wheels by index; the rest are the plant's.
        if w.len() > 3 {
            c.err(
                "model.wheels",
                format!("Scooter has exactly 3 wheels (got {})", w.len()),
            );
            return s;
        }
        for (i, wheel) in w.iter().enumerate() {
            if let Some(x) = wheel.x {
                c.finite(&format!("model.wheels.{i}.x"), x);
                s.wheels[i].x = x;
            }
            if let Some(y) = wheel.y {
                c.finite(&format!("model.wheels.{i}.y"), y);
                s.wheels[i].y = y;
            }
        }
        check_wheels(c, "model.wheels", &s);
    }
    s
}

/// Wheels that coincide or stand on one line leave the chassis free to turn about
/// that line's normal: the forward transformation loses rank.
fn check_wheels(c: &mut Check, key: &str, s: &Scooter) {
    let w = &s.wheels;
    for i in 0..3 {
        for j in (i + 1)..3 {
            if (w[i] - w[j]).norm() < 1e-3 {
                c.err(
                    &format!("{key}.{j}"),
                    format!("wheels {i} and {j} coincide (closer than 1 mm)"),
                );
                return;
            }
        }
    }
    let area2 = (w[1] - w[0]).perp(&(w[2] - w[0]));
    let size = (w[1] - w[0]).norm().max((w[2] - w[0]).norm());
    if area2.abs() < 1e-3 * size * size {
        c.err(key, "the three wheels stand on one line: the chassis could not be steered about every centre of rotation".into());
    }
}

pub(super) fn path<const N: usize>(
    c: &mut Check,
    prefix: &str,
    spec: &PathSpec,
) -> Option<Arc<dyn Path<N>>> {
    match spec {
        PathSpec::Line { point, direction } => {
            let p = c.vector::<N>(&format!("{prefix}.point"), point)?;
            let d = c.vector::<N>(&format!("{prefix}.direction"), direction)?;
            match Line::new(p, d) {
                Some(l) => Some(Arc::new(l)),
                None => {
                    c.err(&format!("{prefix}.direction"), "must not be zero".into());
                    None
                }
            }
        }
        PathSpec::Circle {
            center,
            radius,
            start_angle,
            theta,
            turn,
        } => {
            let ok = c.positive(&format!("{prefix}.radius"), *radius)
                & c.finite(&format!("{prefix}.center.0"), center[0])
                & c.finite(&format!("{prefix}.center.1"), center[1])
                & c.finite(&format!("{prefix}.start_angle"), *start_angle)
                & c.finite(&format!("{prefix}.theta"), *theta);
            ok.then(|| {
                Arc::new(Helix::<N> {
                    center: *center,
                    radius: *radius,
                    start_angle: *start_angle,
                    start_height: *theta,
                    pitch: 0.0,
                    turn: turn_sign(*turn),
                }) as Arc<dyn Path<N>>
            })
        }
        PathSpec::Helix {
            center,
            radius,
            pitch,
            start_angle,
            start_theta,
            turn,
        } => {
            if N != 3 {
                c.err(&format!("{prefix}.kind"), "a helix climbs in theta: only Scooter has a third task coordinate (use a circle)".into());
                return None;
            }
            let ok = c.positive(&format!("{prefix}.radius"), *radius)
                & c.finite(&format!("{prefix}.pitch"), *pitch)
                & c.finite(&format!("{prefix}.center.0"), center[0])
                & c.finite(&format!("{prefix}.center.1"), center[1])
                & c.finite(&format!("{prefix}.start_angle"), *start_angle)
                & c.finite(&format!("{prefix}.start_theta"), *start_theta);
            ok.then(|| {
                Arc::new(Helix::<N> {
                    center: *center,
                    radius: *radius,
                    start_angle: *start_angle,
                    start_height: *start_theta,
                    pitch: *pitch,
                    turn: turn_sign(*turn),
                }) as Arc<dyn Path<N>>
            })
        }
        PathSpec::Waypoints { points } => {
            let mut pts = Vec::with_capacity(points.len());
            for (i, p) in points.iter().enumerate() {
                pts.push(c.vector::<N>(&format!("{prefix}.points.{i}"), p)?);
            }
            match Spline::new(&pts) {
                Ok(s) => {
                    // The spline is C2, but sharp turns between waypoints need a curvature the
                    // cobot cannot steer smoothly: flag radii under 1 cm.
                    if s.max_curvature() > 100.0 {
                        c.err(&format!("{prefix}.points"), format!("the waypoints turn too sharply: the smooth path through them bends to a radius of {:.4} (under 0.01); space the points out or smooth the corner", 1.0 / s.max_curvature()));
                        return None;
                    }
                    Some(Arc::new(s))
                }
                Err(crate::path::spline::SplineError::TooFewPoints) => {
                    c.err(
                        &format!("{prefix}.points"),
                        format!(
                            "a waypoint path needs at least 3 points (got {})",
                            pts.len()
                        ),
                    );
                    None
                }
                Err(crate::path::spline::SplineError::TooLarge) => {
                    c.err(&format!("{prefix}.points"), "the waypoints are too far apart to compute with (the path's length overflows)".into());
                    None
                }
                Err(crate::path::spline::SplineError::RepeatedPoint(i)) => {
                    c.err(
                        &format!("{prefix}.points.{i}"),
                        format!("waypoint {i} repeats waypoint {}", i - 1),
                    );
                    None
                }
            }
        }
    }
}

fn turn_sign(t: Turn) -> f64 {
    match t {
        Turn::Ccw => 1.0,
        Turn::Cw => -1.0,
    }
}

fn gains<const N: usize>(c: &mut Check, spec: &ControllerSpec) -> Option<Gains<N>> {
    match (&spec.kp, &spec.kd) {
        (None, None) => c
            .positive("controller.lambda", spec.lambda)
            .then(|| Gains::double_pole(spec.lambda)),
        (Some(kp), Some(kd)) => {
            let kp = c.vector::<N>("controller.kp", kp)?;
            let kd = c.vector::<N>("controller.kd", kd)?;
            let mut ok = true;
            for i in 0..N {
                ok &= c.positive(&format!("controller.kp.{i}"), kp[i]);
                ok &= c.positive(&format!("controller.kd.{i}"), kd[i]);
            }
            ok.then(|| Gains {
                kp: SMatrix::from_diagonal(&kp),
                kd: SMatrix::from_diagonal(&kd),
            })
        }
        (Some(_), None) => {
            c.err(
                "controller.kd",
                "kp is given without kd: give both, or lambda alone".into(),
            );
            None
        }
        (None, Some(_)) => {
            c.err(
                "controller.kp",
                "kd is given without kp: give both, or lambda alone".into(),
            );
            None
        }
    }
}

fn operator(c: &mut Check, spec: &OperatorSpec) -> Option<SpeedOperator> {
    match spec {
        OperatorSpec::Speed { speed, profile, .. } => {
            match (speed, profile) {
                (Some(v), None) => c.finite("operator.speed", *v).then(|| SpeedOperator {
                    profile: Profile::constant(*v),
                }),
                (None, Some(p)) => match Profile::new(p.iter().map(|k| (k[0], k[1])).collect()) {
                    Ok(profile) => Some(SpeedOperator { profile }),
                    Err(ProfileError::Empty) => {
                        c.err("operator.profile", "the speed profile has no knots".into());
                        None
                    }
                    Err(ProfileError::NotFinite(i)) => {
                        c.err(
                            &format!("operator.profile.{i}"),
                            "must be finite numbers [t, speed]".into(),
                        );
                        None
                    }
                    Err(ProfileError::Unsorted(i)) => {
                        c.err(
                            &format!("operator.profile.{i}"),
                            format!(
                                "knot times must increase (knot {i} is not after knot {})",
                                i - 1
                            ),
                        );
                        None
                    }
                },
                (Some(_), Some(_)) => {
                    c.err(
                        "operator.speed",
                        "give either speed or profile, not both".into(),
                    );
                    None
                }
                (None, None) => {
                    c.err("operator", "the speed operator needs `speed` (constant) or `profile` ([[t, speed], ...])".into());
                    None
                }
            }
        }
        // Force operators drive the physics plant; the kinematic plant's speed is
        // then unused, but a kinematic run with a force operator is an error.
        _ => Some(SpeedOperator {
            profile: Profile::constant(0.0),
        }),
    }
}

fn assemble<A: Architecture<N, C>, const N: usize, const C: usize>(
    c: &mut Check,
    spec: &WorldFile,
    plant_arch: A,
    model: A,
) -> Option<Scenario<A, N, C>> {
    let path = path::<N>(c, "path", &spec.path);
    let gains = gains::<N>(c, &spec.controller);
    let operator = operator(c, &spec.operator);
    let physics = matches!(spec.sim.plant, Some(PlantKind::Physics))
        || (spec.sim.plant.is_none() && spec.cobot != CobotKind::Unicycle);
    if !physics && !matches!(spec.operator, OperatorSpec::Speed { .. }) {
        c.err("operator.kind", "the kinematic plant is driven by a speed operator; force operators (script, replay, goal) need the physics plant".into());
    }
    if c.finite("controller.heading_gain", spec.controller.heading_gain)
        && spec.controller.heading_gain < 0.0
    {
        c.err(
            "controller.heading_gain",
            format!(
                "must not be negative (got {})",
                spec.controller.heading_gain
            ),
        );
    }
    if !(spec.controller.min_alignment.is_finite()
        && spec.controller.min_alignment > 0.0
        && spec.controller.min_alignment < 1.0)
    {
        c.err(
            "controller.min_alignment",
            format!(
                "must be between 0 and 1 (got {})",
                spec.controller.min_alignment
            ),
        );
    }
    let sim_ok = c.positive("sim.dt", spec.sim.dt) & c.positive("sim.duration", spec.sim.duration);
    if spec.sim.log_every == 0 {
        c.err("sim.log_every", "must be at least 1".into());
    }
    if sim_ok && spec.sim.duration / spec.sim.dt > 1e9 {
        c.err(
            "sim.dt",
            format!(
                "{} steps is more than this tool runs ({} s at dt = {} s)",
                (spec.sim.duration / spec.sim.dt) as u64,
                spec.sim.duration,
                spec.sim.dt
            ),
        );
    }
    if !(spec.metrics.settle_tolerance.is_finite() && spec.metrics.settle_tolerance > 0.0) {
        c.err(
            "metrics.settle_tolerance",
            format!("must be positive (got {})", spec.metrics.settle_tolerance),
        );
    }
    let config = c.vector::<N>("initial.config", &spec.initial.config)?;
    // The initial direction of motion and the steering that realises it.
    let (direction, steering) = match (&spec.initial.direction, &spec.initial.steering) {
        (Some(d), None) => {
            let d = c.vector::<N>("initial.direction", d)?;
            if !(d.norm() > 0.0) {
                c.err("initial.direction", "must not be zero".into());
                return None;
            }
            let t = d.normalize();
            let phi = plant_arch.steering_for(&config, &t, &SVector::zeros());
            let fwd = plant_arch.forward(&config, &phi);
            if fwd.disagreement > 1e-9 || fwd.direction.dot(&t).abs() < 1.0 - 1e-9 {
                c.err(
                    "initial.direction",
                    "this cobot cannot move in that direction from the initial configuration"
                        .into(),
                );
                return None;
            }
            (t, phi)
        }
        (None, Some(s)) => {
            let phi = c.vector::<C>("initial.steering", s)?;
            let fwd = plant_arch.forward(&config, &phi);
            if fwd.disagreement > 1e-6 {
                c.err("initial.steering", format!("the steering angles do not agree on one allowed motion (disagreement {:.3e}): the wheels would scrub", fwd.disagreement));
                return None;
            }
            // Sign: CVT 0 rolls forward along its steering tangent.
            let cvt0 = plant_arch.cvts()[0];
            let w = plant_arch.coupling_jacobian(&config, 0) * fwd.direction;
            let t = if w.dot(&cvt0.tangent(phi[0])) < 0.0 {
                -fwd.direction
            } else {
                fwd.direction
            };
            (t, phi)
        }
        (Some(_), Some(_)) => {
            c.err(
                "initial.steering",
                "give either direction or steering, not both".into(),
            );
            return None;
        }
        (None, None) => {
            c.err(
                "initial",
                "give the initial `direction` of motion or the `steering` angles".into(),
            );
            return None;
        }
    };
    let (path, gains, operator) = (path?, gains?, operator?);
    if let Some(sp) = spec.initial.sp {
        c.finite("initial.sp", sp);
    }
    let follower = PathFollower {
        model,
        path: path.clone(),
        gains,
        heading_gain: spec.controller.heading_gain,
        min_alignment: spec.controller.min_alignment,
    };
    let state = follower.initial_state(&config, &direction, spec.initial.sp);
    let tp = path.eval(state.sp).tangent;
    let fixtures = match &spec.fixtures {
        Some(fx) => {
            if !physics {
                c.err("fixtures", "virtual fixtures respond to the human's force: they need the physics plant (sim.plant = \"physics\")".into());
            }
            let mass = match spec.cobot {
                CobotKind::Scooter => spec.plant.mass.unwrap_or(20.0),
                CobotKind::Jib => spec.plant.cart_mass.unwrap_or(10.0),
                CobotKind::Unicycle => 1.0,
            };
            // Scooter's default inertia is the chassis's, set once its body is built.
            Some(super::fixtures::fixture_set::<A, N, C>(
                c,
                spec,
                fx,
                &follower.model,
                &config,
                direction,
                mass,
                1.0,
            )?)
        }
        None => None,
    };
    if fixtures.is_none() && direction.dot(&tp).abs() < spec.controller.min_alignment.max(1e-3) {
        c.err("initial.direction", format!("the initial direction of motion is perpendicular to the path at s_p = {:.4} (T . T_p = {:.2e}): the path-following law is singular there; start moving along the path", state.sp, direction.dot(&tp)));
    }
    if spec.cobot == CobotKind::Jib && fixtures.is_none() {
        check_jib_reach(
            c,
            spec,
            &plant_arch_pivot(spec),
            &*path,
            &state,
            &direction,
            &operator,
            &config,
        );
    }
    let plant = KinematicPlant::new(plant_arch, config, steering, direction);
    Some(Scenario {
        follower,
        plant,
        operator,
        physics: None,
        state,
        settings: SimSettings {
            dt: spec.sim.dt,
            duration: spec.sim.duration,
            log_every: spec.sim.log_every.max(1),
        },
        metrics: MetricsConfig {
            settle_tolerance: spec.metrics.settle_tolerance,
            steering_rate_limit: physics.then(|| spec.plant.servo.unwrap_or_default().rate_limit),
        },
        sensors: sensor_spec::<C>(c, spec, physics),
        operator_noise: spec.noise.operator,
        faults: fault_schedule(c, spec, physics, C),
        supervisor: supervisor::<N, C>(c, spec),
        fixtures,
    })
}

fn supervisor<const N: usize, const C: usize>(
    c: &mut Check,
    spec: &WorldFile,
) -> crate::control::Supervisor<N, C> {
    let sv = &spec.controller.supervisor;
    let key = |k: &str| format!("controller.supervisor.{k}");
    c.positive(&key("disagreement_limit"), sv.disagreement_limit);
    c.positive(&key("follow_limit"), sv.follow_limit);
    c.positive(&key("jump_limit"), sv.jump_limit);
    for (k, v) in [
        ("confirm_time", sv.confirm_time),
        ("clear_time", sv.clear_time),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            c.err(
                &key(k),
                format!("must be a finite number of seconds >= 0 (got {v})"),
            );
        }
    }
    let dt = spec.sim.dt.max(1e-12);
    let steps = |t: f64| {
        if t.is_finite() {
            (t / dt).round().clamp(0.0, 1e9) as u32
        } else {
            0
        }
    };
    let servo = spec.plant.servo.unwrap_or_default();
    let mut s = crate::control::Supervisor::new(servo, spec.sim.dt);
    s.disagreement_limit = sv.disagreement_limit;
    s.follow_limit = sv.follow_limit;
    s.jump_limit = sv.jump_limit;
    s.confirm_steps = steps(sv.confirm_time).max(1);
    s.clear_steps = steps(sv.clear_time).max(1);
    s
}

fn fault_schedule(
    c: &mut Check,
    spec: &WorldFile,
    physics: bool,
    cvts: usize,
) -> crate::faults::FaultSchedule {
    use crate::actuators::ServoFault;
    use crate::faults::{Fault, FaultKind};
    use crate::sensors::{Channel, SensorFault};
    let mut out = crate::faults::FaultSchedule::default();
    for (i, f) in spec.faults.iter().enumerate() {
        let key = |k: &str| format!("faults.{i}.{k}");
        if !physics {
            c.err(
                &format!("faults.{i}"),
                "faults need the physics plant".into(),
            );
            continue;
        }
        let timing = c.finite(&key("start"), f.start) & c.positive(&key("duration"), f.duration);
        if f.start < 0.0 {
            c.err(&key("start"), format!("must be >= 0 (got {})", f.start));
        }
        let channel = |c: &mut Check| match f.sensor {
            Some(ChannelSpec::Config) => Some(Channel::Config),
            Some(ChannelSpec::Steering) => Some(Channel::Steering),
            Some(ChannelSpec::Force) => Some(Channel::Force),
            None => {
                c.err(
                    &key("sensor"),
                    "a sensor fault names its sensor: \"config\", \"steering\" or \"force\"".into(),
                );
                None
            }
        };
        let kind = match f.kind {
            FaultKindSpec::ServoStuck | FaultKindSpec::ServoSlow => {
                if f.cvt >= cvts {
                    c.err(
                        &key("cvt"),
                        format!(
                            "this cobot has {cvts} CVT(s), numbered from 0 (got {})",
                            f.cvt
                        ),
                    );
                    continue;
                }
                let fault = if f.kind == FaultKindSpec::ServoStuck {
                    ServoFault::Stuck
                } else {
                    match f.factor {
                        Some(x) if x.is_finite() && x > 0.0 && x < 1.0 => ServoFault::Slow(x),
                        other => {
                            c.err(
                                &key("factor"),
                                format!(
                                    "servo_slow needs a factor between 0 and 1 (got {other:?})"
                                ),
                            );
                            continue;
                        }
                    }
                };
                FaultKind::Servo { cvt: f.cvt, fault }
            }
            FaultKindSpec::SensorDropout => match channel(c) {
                Some(ch) => FaultKind::Sensor(SensorFault::Dropout(ch)),
                None => continue,
            },
            FaultKindSpec::SensorNan => match channel(c) {
                Some(ch) => FaultKind::Sensor(SensorFault::NotANumber(ch)),
                None => continue,
            },
            FaultKindSpec::SensorSpike => match (channel(c), f.magnitude) {
                (Some(ch), Some(m)) if m.is_finite() => {
                    FaultKind::Sensor(SensorFault::Spike(ch, m))
                }
                (Some(_), other) => {
                    c.err(
                        &key("magnitude"),
                        format!("sensor_spike needs a finite magnitude (got {other:?})"),
                    );
                    continue;
                }
                (None, _) => continue,
            },
            FaultKindSpec::ForceSpike => {
                match &f.force {
                    Some(v) if (2..=3).contains(&v.len()) && v.iter().all(|x| x.is_finite()) => {
                        FaultKind::ForceSpike([v[0], v[1], v.get(2).copied().unwrap_or(0.0)])
                    }
                    other => {
                        c.err(&key("force"), format!("force_spike needs force = [fx, fy] or [fx, fy, tz] (got {other:?})"));
                        continue;
                    }
                }
            }
            FaultKindSpec::SkipUpdate => FaultKind::SkipUpdate,
        };
        if timing {
            out.faults.push(Fault {
                kind,
                start: f.start,
                duration: f.duration,
            });
        }
    }
    out
}

/// Offsets (the sensors' true calibration error and the controller's belief,
/// which defaults to the truth), noise and delay.
fn sensor_spec<const C: usize>(
    c: &mut Check,
    spec: &WorldFile,
    physics: bool,
) -> crate::sensors::SensorSpec<C> {
    let mut s = crate::sensors::SensorSpec::<C>::ideal();
    match spec.cobot {
        CobotKind::Scooter => {
            if let Some(ws) = &spec.plant.wheels {
                for (i, w) in ws.iter().enumerate().take(C) {
                    c.finite(
                        &format!("plant.wheels.{i}.steering_offset"),
                        w.steering_offset,
                    );
                    s.steering_offset[i] = w.steering_offset;
                }
            }
            s.model_offset = s.steering_offset;
            if let Some(ws) = &spec.model.wheels {
                for (i, w) in ws.iter().enumerate().take(C) {
                    if let Some(o) = w.steering_offset {
                        c.finite(&format!("model.wheels.{i}.steering_offset"), o);
                        s.model_offset[i] = o;
                    }
                }
            }
        }
        CobotKind::Jib => {
            let o = spec.plant.cvt_offset.unwrap_or(0.0);
            c.finite("plant.cvt_offset", o);
            s.steering_offset[0] = o;
            s.model_offset[0] = spec.model.cvt_offset.unwrap_or(o);
            c.finite("model.cvt_offset", s.model_offset[0]);
        }
        CobotKind::Unicycle => {}
    }
    let n = &spec.noise;
    for (key, v) in [
        ("noise.config", n.config),
        ("noise.steering", n.steering),
        ("noise.force", n.force),
        ("noise.operator", n.operator),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            c.err(
                key,
                format!("a standard deviation must be a finite number >= 0 (got {v})"),
            );
        } else if v > 0.0 && !physics {
            c.err(key, "noise needs the physics plant (the kinematic plant is the paper's continuous, noise-free loop)".into());
        }
    }
    if spec.sim.delay > 0 && !physics {
        c.err("sim.delay", "a control delay needs the physics plant (the kinematic plant closes the loop continuously)".into());
    }
    if spec.sim.delay > 10_000 {
        c.err(
            "sim.delay",
            format!("at most 10000 steps (got {})", spec.sim.delay),
        );
    }
    s.config_noise = n.config.max(0.0);
    s.steering_noise = n.steering.max(0.0);
    s.force_noise = n.force.max(0.0);
    s.delay = spec.sim.delay.min(10_000) as usize;
    s.seed = spec.sim.seed;
    s
}

fn plant_arch_pivot(spec: &WorldFile) -> Vector2<f64> {
    let p = spec.plant.pivot.unwrap_or([0.0, 0.0]);
    Vector2::new(p[0], p[1])
}

/// The jib is singular at the pivot (r = 0): check the stretch of path the run can
/// reach, given how far the operator pushes each way.
#[allow(clippy::too_many_arguments)]
fn check_jib_reach<const N: usize>(
    c: &mut Check,
    spec: &WorldFile,
    pivot: &Vector2<f64>,
    path: &dyn Path<N>,
    state: &FollowerState<N>,
    t0: &SVector<f64, N>,
    op: &SpeedOperator,
    config: &SVector<f64, N>,
) {
    if (Vector2::new(config[0], config[1]) - pivot).norm() < JIB_MIN_RADIUS {
        c.err("initial.config", format!("the cart starts within {JIB_MIN_RADIUS} m of the pivot, where the jib is singular (r -> 0)"));
    }
    let (mut fwd, mut back) = (0.0, 0.0);
    let k = op.profile.knots();
    for w in k.windows(2) {
        let (t0k, v0) = w[0];
        let (t1k, v1) = w[1];
        // Split the segment at a sign change so each part integrates one way.
        let dt = t1k - t0k;
        let (pos, neg) = if v0 * v1 >= 0.0 {
            let a = 0.5 * (v0 + v1) * dt;
            (a.max(0.0), (-a).max(0.0))
        } else {
            let tz = dt * v0.abs() / (v0.abs() + v1.abs());
            let a0 = 0.5 * v0 * tz;
            let a1 = 0.5 * v1 * (dt - tz);
            (a0.max(0.0) + a1.max(0.0), (-a0).max(0.0) + (-a1).max(0.0))
        };
        fwd += pos;
        back += neg;
    }
    // Before the first and after the last knot the speed is held.
    let first = k[0];
    let last = k[k.len() - 1];
    let tail = (spec.sim.duration - last.0).max(0.0);
    fwd += first.0.max(0.0) * first.1.max(0.0) + tail * last.1.max(0.0);
    back += first.0.max(0.0) * (-first.1).max(0.0) + tail * (-last.1).max(0.0);
    let sign = if t0.dot(&path.eval(state.sp).tangent) >= 0.0 {
        1.0
    } else {
        -1.0
    };
    let (a, b) = if sign > 0.0 {
        (state.sp - back, state.sp + fwd)
    } else {
        (state.sp - fwd, state.sp + back)
    };
    let n = (((b - a) / 0.01).ceil() as usize).clamp(10, 1_000_000);
    for i in 0..=n {
        let s = a + (b - a) * i as f64 / n as f64;
        let p = path.eval(s).point;
        let r = (Vector2::new(p[0], p[1]) - pivot).norm();
        if r < JIB_MIN_RADIUS {
            c.err("path", format!("the path passes within {r:.3} m of the jib's pivot at s = {s:.3}, inside the stretch this run can reach; the jib is singular at r = 0 (keep the path at least {JIB_MIN_RADIUS} m away)"));
            return;
        }
    }
}

impl<A: Architecture<N, C>, const N: usize, const C: usize> Scenario<A, N, C> {
    /// Runs the scenario on its plant (physics or kinematic) with `settings`.
    pub fn run(
        &self,
        settings: &SimSettings,
        sink: &mut dyn crate::sim::Sink<N, C>,
        stop: Option<&std::sync::atomic::AtomicBool>,
    ) -> Result<(), crate::sim::RunError> {
        match &self.physics {
            Some((factory, op)) => {
                let mut plant = (factory.0)().map_err(crate::sim::RunError::Setup)?;
                let machine = crate::sim::Machine {
                    sensors: crate::sensors::SensorModel::new(self.sensors.clone()),
                    operator_noise: self.operator_noise,
                    faults: &self.faults,
                    supervisor: self.supervisor.clone(),
                };
                let path = &*self.follower.path;
                match &self.fixtures {
                    Some(f) => crate::sim::run_sampled(
                        &mut f.clone(),
                        path,
                        plant.as_mut(),
                        op,
                        machine,
                        settings,
                        sink,
                        stop,
                    ),
                    None => crate::sim::run_sampled(
                        &mut crate::control::PathControl::new(self.follower.clone(), self.state),
                        path,
                        plant.as_mut(),
                        op,
                        machine,
                        settings,
                        sink,
                        stop,
                    ),
                }
            }
            None => crate::sim::run_kinematic(
                &self.follower,
                self.plant.clone(),
                &self.operator,
                &self.sensors,
                self.state,
                settings,
                sink,
                stop,
            )
            .map(|_| ()),
        }
    }

    pub fn coordinates(&self) -> crate::sim::Columns {
        crate::sim::Columns {
            coordinates: A::COORDINATES.to_vec(),
            cvts: C,
            physics: self.physics.is_some(),
        }
    }
}
