//! From a typed world to a runnable scenario, checking everything a run relies on.
//! Each section resolves in its own module (`cobots`, `plant`, `operator`,
//! `machine`, `fixtures`); this one decides the architecture and the initial
//! state, and assembles the scenario.

use super::check::{path, Check};
use super::cobots::{jib, scooter, scooter_model};
use super::machine;
use super::plant::{jib_physics, resolve_plant, scooter_physics, setup};
use super::schema::*;
use super::Problem;
use crate::cobot::{Kinematics, Unicycle};
use crate::control::{FollowerState, Gains, PathFollower};
use crate::operator::{ForceOperator, Profile};
use crate::path::Path;
use crate::plant::{KinematicPlant, Physical, PlantSetup};
use crate::sim::{AnyScenario, MetricsConfig, Scenario, SimSettings};
use nalgebra::{SMatrix, SVector, Vector2};

/// Closest approach of a jib path to the pivot, m: the jib is singular at r = 0.
pub const JIB_MIN_RADIUS: f64 = 0.05;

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
    let mut c = Check::default();
    let physics = resolve_plant(&mut c, spec);
    let c = &mut c;
    let out = match spec.cobot {
        CobotKind::Jib => {
            let plant = jib(c, "plant", spec.plant.rho, spec.plant.pivot);
            // The model's fields default to the plant's, which are checked there.
            let model = {
                let given = jib(c, "model", spec.model.rho, spec.model.pivot);
                crate::cobot::Jib {
                    rho: spec.model.rho.map_or(plant.rho, |_| given.rho),
                    pivot: spec.model.pivot.map_or(plant.pivot, |_| given.pivot),
                }
            };
            if spec.plant.wheels.is_some() || spec.model.wheels.is_some() {
                c.err(
                    "plant.wheels",
                    "the jib has no wheels (wheels belong to a scooter)".into(),
                );
            }
            let setup = setup(c, spec, base, physics, |c| jib_physics(c, spec));
            assemble(c, spec, plant, model, physics, setup, None)
                .and_then(|s| tried(c, s, "plant.boom_length"))
                .map(AnyScenario::Jib)
        }
        CobotKind::Scooter => {
            let plant = scooter(c, spec);
            let model = scooter_model(c, spec, &plant);
            if spec.plant.rho.is_some() || spec.plant.pivot.is_some() {
                c.err(
                    "plant.rho",
                    "rho and pivot belong to the jib, not to a scooter".into(),
                );
            }
            let setup = setup(c, spec, base, physics, |c| scooter_physics(c, spec));
            assemble(c, spec, plant, model, physics, setup, None)
                .and_then(|s| tried(c, s, "plant"))
                .map(AnyScenario::Scooter)
        }
        CobotKind::Unicycle => {
            if spec.plant.wheels.is_some() || spec.plant.rho.is_some() || spec.plant.pivot.is_some()
            {
                c.err("plant", "the unicycle has no geometry to set".into());
            }
            let setup = setup(c, spec, base, physics, |_| None);
            assemble(c, spec, Unicycle, Unicycle, physics, setup, None).map(AnyScenario::Unicycle)
        }
        CobotKind::Serial => {
            if spec.plant.wheels.is_some() || spec.plant.rho.is_some() || spec.plant.pivot.is_some()
            {
                c.err(
                    "plant",
                    "a serial arm is described by [[joints]] and [[cvts]] (wheels, rho and pivot belong to the other cobots)".into(),
                );
            }
            if !super::serial::check_task(c, spec) {
                None
            } else {
                match spec.joints.len() {
                    2 => arm::<2, 1>(c, spec, base, physics).map(AnyScenario::Serial2),
                    3 => arm::<3, 2>(c, spec, base, physics).map(AnyScenario::Serial3),
                    _ => arm::<4, 3>(c, spec, base, physics).map(AnyScenario::Serial4),
                }
            }
        }
    };
    if spec.cobot != CobotKind::Serial
        && (spec.task.is_some() || !spec.joints.is_empty() || !spec.cvts.is_empty())
    {
        let key = if spec.task.is_some() {
            "task"
        } else if spec.joints.is_empty() {
            "cvts"
        } else {
            "joints"
        };
        c.err(key, format!("task, [[joints]] and [[cvts]] describe a serial arm (cobot = \"serial\"), not the {}", spec.cobot.name()));
    }
    match out {
        Some(s) if !c.0.iter().any(|p| p.severity == super::Severity::Error) => {
            Ok((s, std::mem::take(&mut c.0)))
        }
        _ => {
            if c.0.is_empty() {
                c.err("", "the world could not be built".into());
            }
            Err(std::mem::take(&mut c.0))
        }
    }
}

/// A serial arm of `N` joints and `C` CVTs.
fn arm<const N: usize, const C: usize>(
    c: &mut Check,
    spec: &WorldFile,
    base: Option<&std::path::Path>,
    physics: bool,
) -> Option<Scenario<crate::cobot::SerialArm<N, C>, N, C>> {
    let (plant, model, config) = super::serial::arms::<N, C>(c, spec)?;
    let setup = setup(c, spec, base, physics, |c| {
        super::plant::arm_physics(c, spec)
    });
    let s = assemble(c, spec, plant, model, physics, setup, Some(config))?;
    if s.fixtures.is_none() {
        if let Some(stretch) = reach_stretch(
            spec,
            &s.setup,
            &*s.follower.path,
            &s.state,
            s.plant.direction(),
        ) {
            // The arm must reach the path, and so must the controller's model of it.
            let path = &*s.follower.path;
            let (sp, model) = (s.state.sp, &s.follower.model);
            super::serial::check_reach(c, "the arm", s.plant.arch(), path, sp, stretch, &config);
            if *model != *s.plant.arch() && !c.0.iter().any(|p| p.key == "path") {
                let whose = "the controller's model of the arm";
                super::serial::check_reach(c, whose, model, path, sp, stretch, &config);
            }
        }
    }
    tried(c, s, "joints")
}

/// A physics plant is made once here, so that an impossible machine is a
/// validation error (reported at `key`), not a failed run.
fn tried<A: Physical<N, C>, const N: usize, const C: usize>(
    c: &mut Check,
    s: Scenario<A, N, C>,
    key: &str,
) -> Option<Scenario<A, N, C>> {
    // With the file's problems already told, a plant built from it would only
    // fail for one of them again (coinciding wheels leave no chassis).
    let told = c.0.iter().any(|p| p.severity == super::Severity::Error);
    if s.is_physics() && !told {
        if let Err(e) = s.make_plant() {
            let at = match e.part {
                crate::plant::Part::Cobot => key.to_string(),
                crate::plant::Part::Obstacle(i) => format!("obstacles.{i}"),
                crate::plant::Part::Payload => "payload".to_string(),
            };
            c.err(&at, e.message);
            return None;
        }
    }
    Some(s)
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

/// The scenario of one architecture: `plant_arch` the true cobot, `model` the
/// controller's, `setup` the plant (`None` when its section had problems; `physics`
/// says which plant the world asked for).
fn assemble<A: Physical<N, C>, const N: usize, const C: usize>(
    c: &mut Check,
    spec: &WorldFile,
    plant_arch: A,
    model: A,
    physics: bool,
    setup: Option<PlantSetup<A, N, C>>,
    start: Option<SVector<f64, N>>,
) -> Option<Scenario<A, N, C>> {
    let path = path::<N>(c, "path", &spec.path);
    let gains = gains::<N>(c, &spec.controller);
    if !spec.obstacles.is_empty() && !physics {
        c.err("obstacles", "real obstacles are rigid bodies: they need the physics plant (sim.plant = \"physics\")".into());
    }
    if spec.payload.is_some() && !physics {
        c.err("payload", "a payload is a rigid body under gravity: it needs the physics plant (sim.plant = \"physics\")".into());
    }
    if spec.fixtures.is_some() && !physics {
        c.err("fixtures", "virtual fixtures respond to the human's force: they need the physics plant (sim.plant = \"physics\")".into());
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
    let alignment_ok = spec.controller.min_alignment.is_finite()
        && spec.controller.min_alignment > 0.0
        && spec.controller.min_alignment < 1.0;
    if !alignment_ok {
        c.err(
            "controller.min_alignment",
            format!(
                "must be between 0 and 1 (got {})",
                spec.controller.min_alignment
            ),
        );
    }
    let sim_ok = c.positive("sim.dt", spec.sim.dt) & c.positive("sim.duration", spec.sim.duration);
    let every_ok = c.count("sim.log_every", spec.sim.log_every);
    c.count("sim.substeps", spec.sim.substeps);
    let delay_ok = c.count("sim.delay", spec.sim.delay);
    let settings = SimSettings {
        dt: spec.sim.dt,
        duration: spec.sim.duration,
        log_every: spec.sim.log_every.get(),
    };
    if sim_ok && spec.sim.duration / spec.sim.dt > 1e9 {
        c.err(
            "sim.duration",
            format!(
                "{:.3e} steps is more than this tool runs (at most 1e9 steps; sim.duration = {:e} s at sim.dt = {:e} s)",
                spec.sim.duration / spec.sim.dt,
                spec.sim.duration,
                spec.sim.dt
            ),
        );
    } else if sim_ok && spec.sim.dt > spec.sim.duration {
        c.err(
            "sim.dt",
            format!(
                "is longer than sim.duration ({} s against {} s): the run would take no step",
                short(spec.sim.dt),
                short(spec.sim.duration)
            ),
        );
    } else if sim_ok {
        let (steps, every, delay) = (settings.steps(), settings.log_every, spec.sim.delay.get());
        if every_ok && every >= steps {
            c.warn(
                "sim.log_every",
                format!("{every} is the run's {steps} steps or more: the CSV and the recording log its first and last steps only"),
            );
        }
        // The controller at the last step sees the reading `delay` steps old;
        // from `steps - 1` on that is the start's.
        if delay_ok && delay > 0 && delay + 1 >= steps {
            c.warn(
                "sim.delay",
                format!("a delay of {delay} steps in a run of {steps}: the controller sees no reading taken after the start"),
            );
        }
        // The run takes the nearest whole number of steps.
        let ratio = spec.sim.duration / spec.sim.dt;
        if (ratio - steps as f64).abs() > 1e-6 * (steps as f64).max(1.0) {
            c.warn(
                "sim.duration",
                format!(
                    "{} s is not a whole number of {} s steps (sim.dt): the run takes {steps} steps, {} s",
                    short(spec.sim.duration),
                    short(spec.sim.dt),
                    short(steps as f64 * spec.sim.dt)
                ),
            );
        }
    }
    if !(spec.metrics.settle_tolerance.is_finite() && spec.metrics.settle_tolerance > 0.0) {
        c.err(
            "metrics.settle_tolerance",
            format!("must be positive (got {})", spec.metrics.settle_tolerance),
        );
    }
    let config = match start {
        Some(r) => r,
        None if spec.initial.config.is_empty() => {
            c.err(
                "initial.config",
                "missing: give the configuration R(0) in task coordinates".into(),
            );
            return None;
        }
        None => c.vector::<N>("initial.config", &spec.initial.config)?,
    };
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
    let (path, gains, setup) = (path?, gains?, setup?);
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
    let switches = spec
        .fixtures
        .as_ref()
        .map(|fx| super::fixtures::switches(c, fx))
        .unwrap_or_default();
    let fixtures = match &spec.fixtures {
        Some(fx) => {
            // Free mode's apparent mass defaults to the mass the person pushes.
            let mass = match spec.cobot {
                CobotKind::Scooter => spec.plant.chassis_mass(),
                CobotKind::Jib => spec.plant.cart_mass(),
                CobotKind::Unicycle => 1.0,
                CobotKind::Serial => spec
                    .joints
                    .iter()
                    .map(|j| j.mass.unwrap_or(super::plant::DEFAULT_LINK_MASS))
                    .sum(),
            };
            Some(super::fixtures::fixture_set::<A, N, C>(
                c,
                spec,
                fx,
                &follower.model,
                &config,
                direction,
                mass,
            )?)
        }
        None => None,
    };
    // Against a bad min_alignment (already reported) the start is not judged.
    if alignment_ok
        && fixtures.is_none()
        && direction.dot(&tp).abs() < spec.controller.min_alignment.max(1e-3)
    {
        c.err("initial.direction", format!("the initial direction of motion is too close to perpendicular to the path at s_p = {:.4} (T . T_p = {:.2e}, under controller.min_alignment = {}): the path-following law is singular there; start moving along the path", state.sp, direction.dot(&tp), spec.controller.min_alignment.max(1e-3)));
    }
    if spec.cobot == CobotKind::Jib && fixtures.is_none() {
        let pivot = spec.plant.pivot.unwrap_or([0.0, 0.0]);
        let pivot = Vector2::new(pivot[0], pivot[1]);
        if let Some(stretch) = reach_stretch(spec, &setup, &*path, &state, &direction) {
            check_jib_reach(c, &pivot, &*path, stretch, &config);
        }
    }
    if physics {
        super::plant::warn_servo(c, &*path, spec);
    }
    let plant = KinematicPlant::new(plant_arch, config, steering, direction);
    Some(Scenario {
        follower,
        plant,
        setup,
        state,
        settings,
        metrics: MetricsConfig {
            settle_tolerance: spec.metrics.settle_tolerance,
            steering_rate_limit: physics.then(|| spec.plant.servo.unwrap_or_default().rate_limit),
        },
        sensors: machine::sensor_spec::<C>(c, spec, physics),
        operator_noise: spec.noise.operator,
        faults: machine::fault_schedule(c, spec, physics, N, C),
        supervisor: machine::supervisor::<N, C>(c, spec),
        fixtures,
        switches,
    })
}

/// The stretch `[a, b]` of path a run with a speed operator can reach, given how
/// far the operator pushes each way (`None` under a force operator).
fn reach_stretch<A: Physical<N, C>, const N: usize, const C: usize>(
    spec: &WorldFile,
    setup: &PlantSetup<A, N, C>,
    path: &dyn Path<N>,
    state: &FollowerState<N>,
    t0: &SVector<f64, N>,
) -> Option<(f64, f64)> {
    let still = Profile::constant(0.0);
    let profile = match setup {
        PlantSetup::Kinematic { operator } => &operator.profile,
        PlantSetup::Physics {
            operator: ForceOperator::Speed { profile, .. },
            ..
        } => profile,
        PlantSetup::Physics { .. } => &still,
    };
    let (mut fwd, mut back) = (0.0, 0.0);
    let k = profile.knots();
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
    let first = *k.first()?;
    let last = *k.last()?;
    let tail = (spec.sim.duration - last.0).max(0.0);
    fwd += first.0.max(0.0) * first.1.max(0.0) + tail * last.1.max(0.0);
    back += first.0.max(0.0) * (-first.1).max(0.0) + tail * (-last.1).max(0.0);
    let forward = t0.dot(&path.eval(state.sp).tangent) >= 0.0;
    Some(if forward {
        (state.sp - back, state.sp + fwd)
    } else {
        (state.sp - fwd, state.sp + back)
    })
}

/// The jib is singular at the pivot (r = 0): check the stretch of path the run can
/// reach.
fn check_jib_reach<const N: usize>(
    c: &mut Check,
    pivot: &Vector2<f64>,
    path: &dyn Path<N>,
    (a, b): (f64, f64),
    config: &SVector<f64, N>,
) {
    if (Vector2::new(config[0], config[1]) - pivot).norm() < JIB_MIN_RADIUS {
        c.err("initial.config", format!("the cart starts within {JIB_MIN_RADIUS} m of the pivot, where the jib is singular (r -> 0)"));
    }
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

/// A number as the file would give it, or in exponent form where that is
/// long (1e308 has 309 digits).
fn short(x: f64) -> String {
    let plain = x.to_string();
    if plain.len() > 12 {
        format!("{x:e}")
    } else {
        plain
    }
}
