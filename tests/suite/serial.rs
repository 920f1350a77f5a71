//! Serial-arm cobots from the world file: what the world check refuses (and
//! where), and the rigid-body plant against the exact reduced model of an arm
//! whose CVTs are held.

use crate::common;

use cobot::cobot::chain::{ChainJoint, JointKind, SerialChain};
use cobot::cobot::serial::Coupling;
use cobot::cobot::{Cvt, Kinematics, SerialArm};
use cobot::plant::physics::{ArmLink, ArmPhysicsSpec, Contact, MechanismPlant};
use cobot::plant::SampledPlant;
use cobot::world::World;
use nalgebra::{Matrix3, SVector, Vector2, Vector3};

/// The problems a world with `set` applied to `arm3_line` has: (key, message).
fn problems(base: &str, set: &[(&str, &str)]) -> Vec<(String, String)> {
    let set: Vec<(String, String)> = set
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    match World::from_text(base, common::bundled(base), &set).and_then(|w| w.build()) {
        Ok(_) => Vec::new(),
        Err(e) => e
            .errors()
            .map(|p| (p.key.clone(), p.message.clone()))
            .collect(),
    }
}

fn refused(base: &str, set: &[(&str, &str)], key: &str, words: &str) {
    let p = problems(base, set);
    assert!(
        p.iter().any(|(k, m)| k == key && m.contains(words)),
        "{set:?}: expected `{words}` at {key}, got {p:?}"
    );
}

#[test]
fn the_bundled_arms_build() {
    for name in ["arm3_line", "arm4_paper"] {
        assert!(
            problems(name, &[]).is_empty(),
            "{name}: {:?}",
            problems(name, &[])
        );
    }
}

#[test]
fn a_network_that_does_not_leave_one_degree_of_freedom_is_refused() {
    // The paper's arm with its last CVT coupling joints 1 and 2: joints 0, 1 and 2
    // in a loop, joint 3 coupled to nothing.
    refused(
        "arm4_paper",
        &[("cvts.2.joints", "[1, 2]")],
        "cvts.2.joints",
        "closes a loop",
    );
    refused(
        "arm3_line",
        &[("cvts.1.joints", "[0, 1]")],
        "cvts.1.joints",
        "closes a loop",
    );
    refused(
        "arm3_line",
        &[("cvts.1.joints", "[2, 2]")],
        "cvts.1.joints",
        "with itself",
    );
    refused(
        "arm3_line",
        &[("cvts.1.joints", "[1, 3]")],
        "cvts.1.joints",
        "past the chain's end",
    );
    refused(
        "arm3_line",
        &[("cvts.2.kind", "tetrahedral"), ("cvts.2.joints", "[0, 2]")],
        "cvts",
        "3 joints need 2 CVTs",
    );
    refused(
        "arm3_line",
        &[("cvts.0.advantage", "[0.0, 1.0]")],
        "cvts.0.advantage",
        "not zero",
    );
}

#[test]
fn an_arm_the_task_cannot_use_is_refused_by_key() {
    refused("arm3_line", &[("task", "scara")], "task", "needs 4 joints");
    refused(
        "arm3_line",
        &[("joints.1.axis", "[1.0, 0.0, 0.0]")],
        "joints.1.axis",
        "turns about the vertical",
    );
    refused(
        "arm3_line",
        &[("joints.1.kind", "prismatic")],
        "joints.1.axis",
        "needs the axis",
    );
    // Straight out: the elbow at 0 is the stretched arm.
    refused(
        "arm3_line",
        &[("joints.1.start", "0.0"), ("joints.2.start", "0.0")],
        "joints",
        "stretched or folded",
    );
    refused(
        "arm3_line",
        &[("initial.config", "[3.0, 0.0, 0.0]")],
        "initial.config",
        "cannot reach",
    );
    // A line that leaves the workspace within the stretch the person pushes.
    refused(
        "arm3_line",
        &[("operator.profile", "[[0.0, 0.5], [6.0, 0.5]]")],
        "path",
        "inside the stretch this run can reach",
    );
    refused(
        "jib_line",
        &[("joints.0.kind", "revolute")],
        "joints",
        "describe a serial arm",
    );
}

/// A run that meets a singular pose stops with the reason, and the error's kind
/// groups it with the follower's other singularities: a person pushes the arm's
/// end effector along the line (a force script, which the world check cannot
/// foresee) until the arm is stretched.
#[test]
fn a_run_into_a_singular_pose_stops_with_the_reason() {
    let text = common::bundled("arm3_line");
    let operator = text.find("[operator]").unwrap();
    let sim = text.find("[sim]").unwrap();
    let text = format!(
        "{}[operator]\nkind = \"script\"\nkeys = [[0.0, 4.0, 1.6, 0.0], [30.0, 4.0, 1.6, 0.0]]\n\n{}",
        &text[..operator],
        text[sim..].replace("plant = \"kinematic\"", "plant = \"physics\"").replace("duration = 6.0", "duration = 30.0")
    );
    let world = World::from_text("arm3_pushed", &text, &[]).unwrap();
    let cobot::world::AnyScenario::Serial3(s) = world.build().unwrap() else {
        unreachable!()
    };
    let Err((e, sink)) = common::run(&s) else {
        panic!("the run pushed the arm 30 s without meeting the stretched arm")
    };
    assert_eq!(e.kind(), "singular", "{e}");
    assert!(e.to_string().contains("stretch"), "{e}");
    // It got there following the line, reaching out: the wrist (the end
    // effector less the last link) at the upper arm's and forearm's full 0.9 m.
    let last = sink.rows.last().unwrap();
    let wrist = Vector2::new(
        last.config[0] - 0.2 * last.config[2].cos(),
        last.config[1] - 0.2 * last.config[2].sin(),
    );
    assert!(
        (wrist.norm() - 0.9).abs() < 1e-3,
        "wrist at {:.6} m",
        wrist.norm()
    );
    assert!(last.distance < 1e-3, "{} off the line", last.distance);
}

/// CVT `k` on joints `k` and `k + 1`, both at advantage 1: a chain's network.
fn chained<const C: usize>() -> [Coupling; C] {
    std::array::from_fn(|k| Coupling {
        joints: [k, k + 1],
        advantage: [1.0, 1.0],
    })
}

/// A planar three-revolute arm with its CVTs held: their rows in joint space are
/// constant, so the arm moves on the line `q = q0 + sigma u`. Its exact reduced
/// model: `m(sigma) sigma'' + m'(sigma) sigma'^2 / 2 = Q(sigma)`, `m = u^T M_q u`
/// with the bars' joint-space mass matrix written out here, `Q = F . (df/dq u)`
/// for the constant end-effector wrench `F`. Every joint moves (an elbow held
/// still by both CVTs would leave two directions free), and the force is small
/// enough that in 10 s the elbow stays far from straight or folded.
#[test]
fn an_arm_with_its_cvts_held_matches_its_reduced_model() {
    let lengths = [0.5, 0.4, 0.2];
    let masses = [3.0, 2.0, 1.0];
    let width = 0.05;
    let joints = std::array::from_fn(|k| ChainJoint {
        kind: JointKind::Revolute,
        axis: Vector3::z(),
        link: Vector3::new(lengths[k], 0.0, 0.0),
    });
    let chain = SerialChain::new(joints, Vector3::zeros()).unwrap();
    let q0 = SVector::<f64, 3>::new(-0.4, 1.7, -0.8);
    let arm = SerialArm::<3, 2>::new(chain, chained(), q0).unwrap();
    let u = SVector::<f64, 3>::new(1.0, 0.3, -0.5).normalize();
    let phi = SVector::<f64, 2>::new(
        Cvt::Tetrahedral.angle_of(&Vector2::new(u[0], u[1])),
        Cvt::Tetrahedral.angle_of(&Vector2::new(u[1], u[2])),
    );
    let r0 = arm.chain.task::<3>(&q0);
    let direction = arm.forward(&r0, &phi).direction;
    let spec = ArmPhysicsSpec {
        links: masses.iter().map(|&mass| ArmLink { mass, width }).collect(),
        cvt: Contact {
            mu: 0.8,
            normal: 500.0,
            creep: 0.0,
        },
        servo: Default::default(),
        substeps: 4,
        gravity: 9.81,
        obstacles: Vec::new(),
        limits: vec![[None, None]; 3],
    };
    let mut plant = MechanismPlant::new(arm.clone(), spec, r0, phi, direction).unwrap();
    // Along the end effector's first motion, 0.03 N and 0.01 N m.
    let start = arm.chain.jacobian::<3>(&q0) * u;
    let wrench = SVector::<f64, 3>::new(start.x, start.y, 0.0).normalize() * 0.03
        + SVector::<f64, 3>::new(0.0, 0.0, 0.01 * start.z.signum());
    let dt = 1e-3;
    for _ in 0..10_000 {
        plant.step(&wrench, &SVector::zeros(), dt).unwrap();
    }
    let ke = plant.kinetic_energy();

    // The bars' joint-space mass matrix: each link's centre at half its length,
    // `I = m (L^2 + w^2) / 12` about it.
    let mass_matrix = |q: &SVector<f64, 3>| {
        let mut m = Matrix3::<f64>::zeros();
        let mut angle = 0.0;
        let mut origin = Vector2::zeros();
        let mut joint_at = [Vector2::zeros(); 3];
        for i in 0..3 {
            joint_at[i] = origin;
            angle += q[i];
            let dir = Vector2::new(angle.cos(), angle.sin());
            let centre = origin + dir * (lengths[i] / 2.0);
            let mut jv = nalgebra::Matrix2x3::<f64>::zeros();
            let mut jw = nalgebra::RowVector3::<f64>::zeros();
            for k in 0..=i {
                let d = centre - joint_at[k];
                jv[(0, k)] = -d.y;
                jv[(1, k)] = d.x;
                jw[k] = 1.0;
            }
            let inertia = masses[i] * (lengths[i] * lengths[i] + width * width) / 12.0;
            m += jv.transpose() * jv * masses[i] + jw.transpose() * jw * inertia;
            origin += dir * lengths[i];
        }
        m
    };
    let pose = |q: &SVector<f64, 3>| {
        let (a1, a2, a3) = (q[0], q[0] + q[1], q[0] + q[1] + q[2]);
        SVector::<f64, 3>::new(
            lengths[0] * a1.cos() + lengths[1] * a2.cos() + lengths[2] * a3.cos(),
            lengths[0] * a1.sin() + lengths[1] * a2.sin() + lengths[2] * a3.sin(),
            a3,
        )
    };
    let m_of = |s: f64| {
        let q = q0 + u * s;
        u.dot(&(mass_matrix(&q) * u))
    };
    let dm = |s: f64| (m_of(s + 1e-6) - m_of(s - 1e-6)) / 2e-6;
    let force = |s: f64| {
        let dq = u * 1e-6;
        let q = q0 + u * s;
        wrench.dot(&((pose(&(q + dq)) - pose(&(q - dq))) / 2e-6))
    };
    let accel = |s: f64, v: f64| (force(s) - 0.5 * dm(s) * v * v) / m_of(s);
    let (mut s, mut v) = (0.0f64, 0.0f64);
    let h = 1e-4;
    for _ in 0..100_000 {
        let (k1s, k1v) = (v, accel(s, v));
        let (k2s, k2v) = (
            v + 0.5 * h * k1v,
            accel(s + 0.5 * h * k1s, v + 0.5 * h * k1v),
        );
        let (k3s, k3v) = (
            v + 0.5 * h * k2v,
            accel(s + 0.5 * h * k2s, v + 0.5 * h * k2v),
        );
        let (k4s, k4v) = (v + h * k3v, accel(s + h * k3s, v + h * k3v));
        s += h / 6.0 * (k1s + 2.0 * k2s + 2.0 * k3s + k4s);
        v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    }
    let reduced = 0.5 * m_of(s) * v * v;
    let relative = (ke - reduced).abs() / reduced;
    let where_plant = plant.config();
    let where_reduced = pose(&(q0 + u * s));
    eprintln!(
        "kinetic energy after 10 s: plant {ke:.9} J, reduced model {reduced:.9} J ({relative:.2e} relative); sigma {s:.4}; pose off by {:.2e}",
        (where_plant - where_reduced).norm()
    );
    // A real motion: the arm swung through half a radian and more, every joint
    // turning, still speeding up.
    assert!(
        s.abs() > 0.5 && reduced > 1e-3,
        "sigma {s}, energy {reduced}"
    );
    // Measured: 6.0e-9 and 1.7e-9 m; held to about ten times that.
    assert!(relative < 6e-8, "{relative:.3e}");
    assert!((where_plant - where_reduced).norm() < 2e-8);
    // The joints stayed on the line: the CVTs held.
    let q = {
        use cobot::cobot::JointSpace;
        plant.arch.joints(&where_plant)
    };
    let along = u.dot(&(q - q0));
    assert!(
        (q - q0 - u * along).norm() < 1e-8,
        "off the line by {:.2e}",
        (q - q0 - u * along).norm()
    );
}

/// Robustness to a link length off in the controller's model (the sweep of
/// docs/performance.md): on `arm3_line`, the forearm believed 5 to 40 mm short or long. The
/// final error vanishes with the model exact and grows with the model's error
/// each way; the run never fails.
#[test]
fn the_final_error_grows_with_a_link_length_off_in_the_model() {
    let final_error = |length: f64| {
        let s = common::scenario(
            "arm3_line",
            &[("model.joints.1.length", &length.to_string())],
        );
        let cobot::world::AnyScenario::Serial3(s) = s else {
            unreachable!()
        };
        let sink = common::run(&s).unwrap_or_else(|(e, _)| panic!("{length}: {e}"));
        sink.rows.last().unwrap().error.norm()
    };
    let exact = final_error(0.4);
    assert!(exact < 1e-5, "{exact:.3e}");
    let mut compared = 0;
    for side in [-1.0, 1.0] {
        let mut last = exact;
        for off in [0.005, 0.01, 0.02, 0.04] {
            let e = final_error(0.4 + side * off);
            eprintln!(
                "forearm {:+.3} m in the model: final error {e:.4e}",
                side * off
            );
            assert!(e > last, "{off}: {e:.3e} after {last:.3e}");
            // Roughly in proportion: the error is the model's, the loop is exact.
            assert!(e > 0.1 * off && e < off, "{off}: {e:.3e}");
            last = e;
            compared += 1;
        }
    }
    assert_eq!(compared, 8);
}

/// The ideal plant refuses a pose its arm cannot take: carried out of reach, or
/// to full stretch, it stops the run rather than move along a direction the
/// CVTs do not define.
#[test]
fn the_kinematic_plant_refuses_a_pose_out_of_the_arms_reach() {
    let cobot::world::AnyScenario::Serial3(s) = common::scenario("arm3_line", &[]) else {
        unreachable!()
    };
    assert!(s.plant.check().is_ok());
    let mut compared = 0;
    for (config, words) in [
        ([1.2, 0.0, 0.0], "out of its reach"),
        ([1.1, 0.0, 0.0], "stretched or folded"),
    ] {
        let mut plant = s.plant.clone();
        let steering = *plant.steering();
        let e = plant
            .move_to(SVector::from(config), steering, 0.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains(words), "{config:?}: {e}");
        compared += 1;
    }
    assert_eq!(compared, 2);
}

/// An arm keeps its last joint solution between calls; a scenario run twice
/// still gives the same bits, on both plants.
#[test]
fn an_arm_scenario_run_twice_gives_the_same_bits() {
    let mut compared = 0;
    for plant in ["kinematic", "physics"] {
        let cobot::world::AnyScenario::Serial4(s) = common::scenario(
            "arm4_paper",
            &[("sim.plant", plant), ("sim.duration", "2.0")],
        ) else {
            unreachable!()
        };
        let bits = |sink: cobot::sim::MemorySink<4, 3>| -> Vec<u64> {
            let mut out = Vec::new();
            for r in &sink.rows {
                out.extend(
                    r.config
                        .iter()
                        .chain(r.steering.iter())
                        .map(|v| v.to_bits()),
                );
                out.push(r.sp.to_bits());
            }
            out
        };
        let first = bits(common::run(&s).unwrap_or_else(|(e, _)| panic!("{e}")));
        let second = bits(common::run(&s).unwrap_or_else(|(e, _)| panic!("{e}")));
        assert!(first.len() > 10_000, "{plant}: {}", first.len());
        assert_eq!(first, second, "{plant}");
        compared += first.len();
    }
    assert!(compared > 20_000);
}

/// The joint angles of an arm's run, row by row.
fn joint_angles<const N: usize, const C: usize>(
    s: &cobot::sim::Scenario<SerialArm<N, C>, N, C>,
    rows: &[cobot::sim::StepRow<N, C>],
) -> Vec<Vec<f64>> {
    use cobot::cobot::Architecture;
    rows.iter()
        .map(|r| {
            let mut q = Vec::new();
            s.plant.arch().joint_angles(&r.config, &mut q);
            q
        })
        .collect()
}

/// An arm pushed past a joint's limit rests at the limit: the limit is a
/// one-sided row of the step's solve, the run logs one `stop` event when the
/// joint comes onto it (when the free arm's joint crossed it, to the control
/// step) and goes on held by it, with `stop_force` carrying what holds it. The
/// elbow of arm3_line, limited halfway along its travel: measured 1.8e-10 rad
/// past the limit at worst, onto it at 3.221 s with 110.8 N, held at the end
/// with 3.77 N and 4e-7 m/s left.
#[test]
fn an_arm_pushed_past_a_joint_limit_rests_at_the_limit() {
    let arm = |set: &[(&str, &str)]| match common::scenario("arm3_line", set) {
        cobot::sim::AnyScenario::Serial3(s) => s,
        _ => unreachable!(),
    };
    let free = arm(&[("sim.plant", "physics")]);
    let rows = common::run(&free).unwrap().rows;
    let q = joint_angles(&free, &rows);
    let k = 1;
    let (first, last) = (q[0][k], q[q.len() - 1][k]);
    // The elbow folds: its limit from below, halfway.
    assert!(last < first - 1.0, "{first} to {last}");
    let limit = 0.5 * (first + last);
    let crossed = rows[q.iter().position(|q| q[k] < limit).unwrap()].time;
    let held = arm(&[
        ("sim.plant", "physics"),
        ("joints.1.min", &limit.to_string()),
    ]);
    let sink = common::run(&held).unwrap_or_else(|(e, _)| panic!("{e}"));
    let q = joint_angles(&held, &sink.rows);
    let worst = q.iter().map(|q| limit - q[k]).fold(f64::MIN, f64::max);
    assert!(worst < 2e-9, "{worst:.3e} rad past the limit");
    let stops: Vec<(f64, f64)> = sink
        .events
        .iter()
        .filter_map(|e| match e {
            cobot::sim::Event::Stop { time, force } => Some((*time, *force)),
            _ => None,
        })
        .collect();
    assert_eq!(stops.len(), 1, "{stops:?}");
    assert!(
        (stops[0].0 - crossed).abs() <= 1.5e-3,
        "onto it at {} s, the free arm crossed at {crossed} s",
        stops[0].0
    );
    let end = &sink.rows[sink.rows.len() - 1];
    assert!(
        end.speed.abs() < 1e-5 && end.plant.stop_force > 1.0,
        "{} m/s, {} N",
        end.speed,
        end.plant.stop_force
    );
    assert!((q[q.len() - 1][k] - limit).abs() < 2e-9);
    // Until the limit holds it the arm moves as the free arm did (to rounding:
    // the limit's rows call the joint solve, whose warm start then differs).
    let before = sink
        .rows
        .iter()
        .position(|r| r.time >= crossed - 0.1)
        .unwrap();
    let apart = (sink.rows[before].config - rows[before].config).amax();
    assert!(apart < 1e-12, "{apart:.3e}");
}

#[test]
fn joint_limits_are_checked_by_key() {
    refused(
        "arm3_line",
        &[("joints.1.min", "1.0"), ("joints.1.max", "0.5")],
        "joints.1.max",
        "must be above joints.1.min",
    );
    refused(
        "arm3_line",
        &[("joints.1.max", "2.0")],
        "joints.1.start",
        "outside the joint's limits [-inf, 2]",
    );
    refused(
        "arm3_line",
        &[("joints.0.min", "nan")],
        "joints.0.min",
        "finite",
    );
}

#[test]
fn an_initial_config_that_puts_a_joint_outside_its_limits_is_refused() {
    // Where the joint solve puts the elbow for this end-effector pose: 2.5 rad.
    refused(
        "arm3_line",
        &[
            ("joints.1.min", "2.55"),
            (
                "initial.config",
                "[0.49834321741979754, 0.023105808811421213, 0.0]",
            ),
        ],
        "initial.config",
        "puts joint 1 at 2.500000, which is outside the joint's limits [2.55, inf]",
    );
    // Limits that are wrong themselves say that alone, not also that the start is outside them.
    let p = problems(
        "arm3_line",
        &[("joints.1.min", "1.0"), ("joints.1.max", "0.5")],
    );
    assert_eq!(p.len(), 1, "{p:?}");
}

/// An arm's link twist rates `B_i_dot v` (and its links' lift rates) come
/// from the joint solve at `r` and one hyper-dual walk. They are the
/// derivatives of the links' twists `B_i` along `v`, each side its own joint
/// solve, by central differences Richardson-extrapolated (error of order h^4,
/// h the step in the largest coordinate): at the poses and velocities
/// `arm3_line` and `arm4_paper` visit on the physics plant, and on an arm of
/// two slides (one tilted, at its base) at random poses and velocities of
/// every component, where the links' lift rates are not zero (a SCARA arm's
/// one slide sets z alone, so its lift rates are; here they reach 4.4 `|v|^2`).
/// Measured at h = 3e-4: at most 2.7e-10, 1.6e-9 and 5.8e-11 of `|v|^2` (the
/// differences' own noise:
/// their joint solves converge to 1e-14 of the scale); from h = 3e-2 to 1e-3
/// the gap falls as h^4 (2.8e-4, 3.3e-6, 2.7e-8, 3.3e-10 on `arm3_line`), as
/// it must where the rates are the derivatives. Held to about ten times.
#[test]
fn an_arms_link_twist_rates_are_the_derivatives_of_its_twists() {
    use cobot::plant::physics::Mechanism;
    /// The worst gap over the samples `(r, v)`, of `|v|^2`, and the largest
    /// lift rate seen.
    fn worst<const N: usize, const C: usize>(
        arch: &SerialArm<N, C>,
        samples: &[(SVector<f64, N>, SVector<f64, N>)],
    ) -> (f64, f64) {
        assert!(samples.len() >= 12, "{} samples", samples.len());
        let (mut worst, mut lifts) = (0.0f64, 0.0f64);
        for (r, v) in samples {
            let mut exact = vec![(Vector3::zeros(), 0.0); N];
            arch.link_motions(r, v, N, &mut |i, _, b, l| exact[i] = (b, l));
            let central = |i: usize, e: f64| {
                let d = v * e;
                let b = (arch.link_jacobian(i, &(r + d)) - arch.link_jacobian(i, &(r - d))) * v
                    / (2.0 * e);
                let l =
                    (arch.link_lift(i, &(r + d)) - arch.link_lift(i, &(r - d))).dot(v) / (2.0 * e);
                (b, l)
            };
            let e = 3e-4 / v.amax().max(1e-9);
            let scale = v.norm_squared().max(1e-12);
            for (i, (b, l)) in exact.iter().enumerate() {
                let (b1, l1) = central(i, e);
                let (b2, l2) = central(i, e / 2.0);
                let (rb, rl) = ((b2 * 4.0 - b1) / 3.0, (4.0 * l2 - l1) / 3.0);
                let gap = ((b - rb).amax() / scale).max((l - rl).abs() / scale);
                assert!(
                    gap.is_finite() && b.iter().all(|x| x.is_finite()),
                    "{b} {l}"
                );
                worst = worst.max(gap);
                lifts = lifts.max(rl.abs() / scale);
            }
        }
        (worst, lifts)
    }
    /// Twelve poses and velocities a physics run of a bundled arm visits.
    fn visited<const N: usize, const C: usize>(
        name: &str,
        s: &cobot::world::Scenario<SerialArm<N, C>, N, C>,
    ) -> Vec<(SVector<f64, N>, SVector<f64, N>)> {
        let sink = common::run(s).unwrap_or_else(|(e, _)| panic!("{name}: {e}"));
        let rows = &sink.rows;
        (1..rows.len() - 1)
            .step_by(rows.len() / 12)
            .map(|k| {
                let v = (rows[k + 1].config - rows[k - 1].config)
                    / (rows[k + 1].time - rows[k - 1].time);
                (rows[k].config, v)
            })
            .collect()
    }
    let physics = [("sim.plant", "\"physics\"")];
    let cobot::world::AnyScenario::Serial3(a3) = common::scenario("arm3_line", &physics) else {
        unreachable!()
    };
    let cobot::world::AnyScenario::Serial4(a4) = common::scenario("arm4_paper", &physics) else {
        unreachable!()
    };
    assert!(a3.is_physics() && a4.is_physics());
    let (w3, _) = worst(a3.plant.arch(), &visited("arm3_line", &a3));
    let (w4, _) = worst(a4.plant.arch(), &visited("arm4_paper", &a4));
    // Two slides, the first tilted: the links beyond it rise as it slides, and
    // the task's z is the sum of both, so neither slide's rate is fixed by z.
    let joint = |kind, axis: [f64; 3], link: [f64; 3]| ChainJoint {
        kind,
        axis: Vector3::from(axis),
        link: Vector3::from(link),
    };
    let chain = SerialChain::new(
        [
            joint(JointKind::Prismatic, [0.6, 0.0, 0.8], [0.0, 0.0, 0.0]),
            joint(JointKind::Revolute, [0.0, 0.0, 1.0], [0.5, 0.0, 0.0]),
            joint(JointKind::Prismatic, [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]),
            joint(JointKind::Revolute, [0.0, 0.0, 1.0], [0.3, 0.1, 0.0]),
        ],
        Vector3::zeros(),
    )
    .unwrap();
    let home = SVector::<f64, 4>::new(0.2, 0.7, 0.1, -0.9);
    let slides = SerialArm::<4, 3>::new(chain, chained(), home).unwrap();
    let mut seed = 7u64;
    let mut uniform = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let samples: Vec<_> = (0..12)
        .map(|_| {
            let q = home + SVector::<f64, 4>::from_fn(|_, _| 0.2 * uniform());
            let v = SVector::<f64, 4>::from_fn(|_, _| uniform());
            (slides.chain.task::<4>(&q), v)
        })
        .collect();
    let (ws, lifts) = worst(&slides, &samples);
    eprintln!("worst of |v|^2: arm3_line {w3:.2e}, arm4_paper {w4:.2e}, two slides {ws:.2e} (lift rates up to {lifts:.2e})");
    assert!(
        lifts > 0.05,
        "the lift rates tested are {lifts:.2e} of |v|^2"
    );
    assert!(
        w3 < 3e-9 && w4 < 1.6e-8 && ws < 6e-10,
        "{w3:.2e} {w4:.2e} {ws:.2e}"
    );
}
