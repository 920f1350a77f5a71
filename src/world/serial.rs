//! A serial arm from `[[joints]]` and `[[cvts]]`: its chain, its CVT network
//! (refused unless it leaves one degree of freedom), the controller's model with
//! the `[model]` overrides, and the start on the branch the joints' `start` chose.

use super::check::Check;
use super::schema::*;
use crate::cobot::chain::{ChainJoint, JointKind, SerialChain};
use crate::cobot::serial::{Coupling, NetworkError, MIN_JOINT_CONDITIONING};
use crate::cobot::{JointSpace, SerialArm};
use crate::path::Path;
use nalgebra::{SVector, Vector3};

/// The task space the world names, or the one the joint count gives.
pub(super) fn check_task(c: &mut Check, spec: &WorldFile) -> bool {
    let n = spec.joints.len();
    if !(2..=4).contains(&n) {
        c.err(
            "joints",
            format!("a serial arm has as many joints as task coordinates: 2 for (x, y), 3 for (x, y, theta), 4 for (x, y, z, theta) (got {n})"),
        );
        return false;
    }
    if let Some(t) = spec.task {
        if t.dimension() != n {
            c.err(
                "task",
                format!(
                    "the task \"{}\" has {} coordinates, so the arm needs {} joints (it has {n})",
                    t.name(),
                    t.dimension(),
                    t.dimension()
                ),
            );
            return false;
        }
    }
    true
}

/// The chain, with the model's link overrides when `model` is given.
fn chain<const N: usize>(
    c: &mut Check,
    spec: &WorldFile,
    model: Option<&[ModelJointSpec]>,
) -> Option<SerialChain<N>> {
    let mut ok = true;
    let mut joints = [ChainJoint {
        kind: JointKind::Revolute,
        axis: Vector3::z(),
        link: Vector3::zeros(),
    }; N];
    for (k, j) in spec.joints.iter().enumerate().take(N) {
        let key = |f: &str| format!("joints.{k}.{f}");
        let kind = match j.kind {
            JointKindSpec::Revolute => JointKind::Revolute,
            JointKindSpec::Prismatic => JointKind::Prismatic,
        };
        let axis = match (j.axis, kind) {
            (Some(a), _) => Vector3::from(a),
            (None, JointKind::Revolute) => Vector3::z(),
            (None, JointKind::Prismatic) => {
                c.err(
                    &key("axis"),
                    "a prismatic joint needs the axis it slides along".into(),
                );
                ok = false;
                continue;
            }
        };
        for (i, v) in axis.iter().enumerate() {
            ok &= c.finite(&format!("joints.{k}.axis.{i}"), *v);
        }
        let (length, link, prefix) = match model.and_then(|m| m.get(k)) {
            Some(m) if m.length.is_some() || m.link.is_some() => {
                (m.length, m.link, format!("model.joints.{k}"))
            }
            _ => (j.length, j.link, format!("joints.{k}")),
        };
        let link = match (length, link) {
            (Some(l), None) => {
                ok &= c.finite(&format!("{prefix}.length"), l);
                Vector3::new(l, 0.0, 0.0)
            }
            (None, Some(l)) => {
                for (i, v) in l.iter().enumerate() {
                    ok &= c.finite(&format!("{prefix}.link.{i}"), *v);
                }
                Vector3::from(l)
            }
            (None, None) => Vector3::zeros(),
            (Some(_), Some(_)) => {
                c.err(
                    &format!("{prefix}.link"),
                    "give the link's length or its vector, not both".into(),
                );
                ok = false;
                Vector3::zeros()
            }
        };
        ok &= c.finite(&key("start"), j.start);
        joints[k] = ChainJoint { kind, axis, link };
    }
    let base = spec.plant.base.unwrap_or([0.0; 3]);
    for (i, v) in base.iter().enumerate() {
        ok &= c.finite(&format!("plant.base.{i}"), *v);
    }
    if !ok {
        return None;
    }
    match SerialChain::new(joints, Vector3::from(base)) {
        Ok(chain) => Some(chain),
        Err((k, why)) => {
            c.err(&format!("joints.{k}.axis"), why);
            None
        }
    }
}

/// The CVT couplings, with the model's advantages when `model` is given.
fn couplings<const C: usize>(spec: &WorldFile, model: Option<&[ModelCvtSpec]>) -> [Coupling; C] {
    std::array::from_fn(|i| {
        let cvt = &spec.cvts[i];
        let advantage = model
            .and_then(|m| m.get(i))
            .and_then(|m| m.advantage)
            .or(cvt.advantage)
            .unwrap_or([1.0, 1.0]);
        Coupling {
            joints: cvt.joints,
            advantage,
        }
    })
}

fn network_error(c: &mut Check, prefix: &str, e: NetworkError) {
    let key = match &e {
        NetworkError::Joints { cvt, .. } | NetworkError::Loop { cvt, .. } => {
            format!("cvts.{cvt}.joints")
        }
        NetworkError::Advantage { cvt, .. } => format!("{prefix}.{cvt}.advantage"),
    };
    c.err(&key, e.to_string());
}

/// The true arm and the controller's, both starting their branch at the joints'
/// `start`, and the start configuration `R(0)`.
pub(super) fn arms<const N: usize, const C: usize>(
    c: &mut Check,
    spec: &WorldFile,
) -> Option<(SerialArm<N, C>, SerialArm<N, C>, SVector<f64, N>)> {
    if spec.cvts.len() != C {
        c.err(
            "cvts",
            format!(
                "{N} joints need {C} CVTs for one degree of freedom (n - 1 couplings for n joints; got {})",
                spec.cvts.len()
            ),
        );
        return None;
    }
    // The model's lists set entries by index: no more than the arm has.
    let model_joints = spec.model.joints.as_deref();
    let model_cvts = spec.model.cvts.as_deref();
    for (key, given, count) in [
        ("model.joints", model_joints.map_or(0, <[_]>::len), N),
        ("model.cvts", model_cvts.map_or(0, <[_]>::len), C),
    ] {
        if given > count {
            let what = if key == "model.joints" {
                "joints"
            } else {
                "CVTs"
            };
            c.err(
                key,
                format!("the arm has {count} {what} (got {given} entries)"),
            );
            return None;
        }
    }
    // A link's body is the physics plant's, but a world is one world on either
    // plant: its mass and width are checked on both.
    let mut bodies = true;
    for (k, j) in spec.joints.iter().enumerate() {
        if let Some(m) = j.mass {
            bodies &= c.mass(&format!("joints.{k}.mass"), m);
        }
        if let Some(w) = j.width {
            bodies &= c.positive(&format!("joints.{k}.width"), w);
        }
        let mut limits = true;
        for (key, limit) in [("min", j.min), ("max", j.max)] {
            if let Some(v) = limit {
                limits &= c.finite(&format!("joints.{k}.{key}"), v);
            }
        }
        if let (true, Some(lo), Some(hi)) = (limits, j.min, j.max) {
            if !(lo < hi) {
                c.err(
                    &format!("joints.{k}.max"),
                    format!("must be above joints.{k}.min ({lo}; got {hi})"),
                );
                limits = false;
            }
        }
        bodies &= limits;
    }
    let limited = spec
        .joints
        .iter()
        .any(|j| j.min.is_some() || j.max.is_some());
    if limited && spec.sim.plant != Some(super::schema::PlantKind::Physics) {
        c.warn(
            "joints",
            "joint limits act on the physics plant only (`sim.plant = \"physics\"`); the kinematic plant moves as the controller steers".into(),
        );
    }
    let plant_chain = chain::<N>(c, spec, None);
    let (true, Some(plant_chain)) = (bodies, plant_chain) else {
        return None;
    };
    let model_chain = chain::<N>(c, spec, model_joints)?;
    let home = SVector::<f64, N>::from_fn(|k, _| spec.joints[k].start);
    let mut arm = |chain, model: Option<&[ModelCvtSpec]>, prefix: &str| {
        SerialArm::new(chain, couplings::<C>(spec, model), home)
            .map_err(|e| network_error(c, prefix, e))
            .ok()
    };
    let plant = arm(plant_chain, None, "cvts")?;
    let model = arm(model_chain, model_cvts, "model.cvts")?;
    let (config, key) = if spec.initial.config.is_empty() {
        (plant.chain.task::<N>(&home), "joints")
    } else {
        (
            c.vector::<N>("initial.config", &spec.initial.config)?,
            "initial.config",
        )
    };
    if bodies && !start_within_limits(c, spec, &plant, &config, key) {
        return None;
    }
    for (arm, whose) in [
        (&plant, "the arm"),
        (&model, "the controller's model of the arm"),
    ] {
        let k = arm.conditioning(&config);
        // Where the start is the joints' own pose, the joint solve cannot miss it:
        // a zero there is df/dq without an inverse at that pose.
        if k == 0.0 && key == "joints" {
            c.err(key, format!("{whose} starts at a singular pose (df/dq has no inverse where its joints start: a link of zero length, two joints on one axis, or the arm fully stretched or folded): the joint-space route divides by it"));
            return None;
        }
        if k == 0.0 {
            c.err(key, format!("{whose} cannot reach the start {config:?} from its joints' start (no joint angles near them put the end effector there)"));
            return None;
        }
        if k < MIN_JOINT_CONDITIONING {
            c.err(key, format!("{whose} starts stretched or folded (df/dq has reciprocal condition {k:.2e}, under {MIN_JOINT_CONDITIONING:.0e}): the joint-space route divides by it"));
            return None;
        }
    }
    Some((plant, model, config))
}

/// Whether every joint starts within its limits: at the joints' `start`, or
/// where the joint solve puts the arm for `initial.config` (`key` says which).
fn start_within_limits<const N: usize, const C: usize>(
    c: &mut Check,
    spec: &WorldFile,
    arm: &SerialArm<N, C>,
    config: &SVector<f64, N>,
    key: &str,
) -> bool {
    let q = if key == "joints" {
        SVector::<f64, N>::from_fn(|k, _| spec.joints[k].start)
    } else {
        arm.joints(config)
    };
    let mut ok = true;
    for (k, j) in spec.joints.iter().enumerate().take(N) {
        let below = j.min.is_some_and(|lo| q[k] < lo);
        let above = j.max.is_some_and(|hi| q[k] > hi);
        if below || above {
            let (at, what) = if key == "joints" {
                (format!("joints.{k}.start"), format!("{}", q[k]))
            } else {
                (
                    "initial.config".to_string(),
                    format!("puts joint {k} at {:.6}, which", q[k]),
                )
            };
            let (min, max) = j.limits_text();
            c.err(
                &at,
                format!("{what} is outside the joint's limits [{min}, {max}]"),
            );
            ok = false;
        }
    }
    ok
}

/// The stretch `[a, b]` of the path the run can reach must keep the model arm
/// away from its singular poses: walked from the start both ways, as the
/// controller's joint solution would follow it. A joint that two or more CVTs
/// couple and that stands still on the way gets a warning: there each of those
/// CVTs rolls along its other joint's axis, their rows agree on `q_j' = 0`, and
/// the network leaves two directions free (a degenerate configuration).
pub(super) fn check_reach<const N: usize, const C: usize>(
    c: &mut Check,
    whose: &str,
    arm: &SerialArm<N, C>,
    path: &dyn Path<N>,
    start: f64,
    (a, b): (f64, f64),
    config: &SVector<f64, N>,
) {
    let shared: Vec<usize> = (0..N)
        .filter(|j| {
            arm.couplings
                .iter()
                .filter(|c| c.joints.contains(j))
                .count()
                >= 2
        })
        .collect();
    let mut warned = false;
    for end in [b, a] {
        let walker = arm.clone();
        walker.conditioning(config);
        let n = (((end - start).abs() / 0.005).ceil() as usize).clamp(10, 200_000);
        let mut last: Option<SVector<f64, N>> = None;
        for i in 0..=n {
            let s = start + (end - start) * i as f64 / n as f64;
            let point = path.eval(s);
            let k = walker.conditioning(&point.point);
            if k >= MIN_JOINT_CONDITIONING && !warned {
                let rates = walker.joint_jacobian(&point.point) * point.tangent;
                if let Some(before) = last {
                    if let Some(&j) = shared.iter().find(|&&j| rates[j] * before[j] <= 0.0) {
                        let cvts: Vec<String> = (0..C)
                            .filter(|&i| arm.couplings[i].joints.contains(&j))
                            .map(|i| i.to_string())
                            .collect();
                        c.warn("path", format!("joint {j} stands still near s = {s:.3} while CVTs {} couple it: there their rows agree and leave two directions free, and the arm is not held to the path (let a joint that one CVT couples stand still, or keep this one moving)", cvts.join(" and ")));
                        warned = true;
                    }
                }
                last = Some(rates);
            }
            if !(k >= MIN_JOINT_CONDITIONING) {
                let why = if k == 0.0 {
                    format!("out of {whose}'s reach")
                } else {
                    format!("where {whose} is stretched or folded (df/dq has reciprocal condition {k:.2e}, under {MIN_JOINT_CONDITIONING:.0e})")
                };
                c.err("path", format!("the path passes {why} at s = {s:.3}, inside the stretch this run can reach; keep it inside the workspace, away from full stretch and fold"));
                return;
            }
        }
    }
}
