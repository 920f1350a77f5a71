//! Every transformation of docs/theory.md sections 3 to 6 against central finite
//! differences at random configurations.

use cobot::cobot::chain::{ChainJoint, JointKind, SerialChain};
use cobot::cobot::kinematics::{
    coupling_from_joint, joint_tangent_curvature, task_tangent_from_joint,
};
use cobot::cobot::serial::{check_network, Coupling, NetworkError};
use cobot::cobot::{Architecture, Cvt, Jib, JointSpace, Kinematics, Scooter, SerialArm, Unicycle};
use cobot::control::PathFollower;
use nalgebra::{SMatrix, SVector, Vector2};
use proptest::prelude::*;

const H: f64 = 1e-4;

/// A test curve through `r0` with unit tangent `t` and curvature `kn` at s = 0
/// (arclength to second order there).
fn curve<const N: usize>(
    r0: &SVector<f64, N>,
    t: &SVector<f64, N>,
    kn: &SVector<f64, N>,
    s: f64,
) -> SVector<f64, N> {
    r0 + t * s + kn * (0.5 * s * s)
}

/// Tangent and curvature vector of a curve `f(s)` at 0 by central differences
/// (parameterisation-free: `(f'' - (f'' . t) t) / |f'|^2`), and `|f'|`. Both
/// differences are Richardson-extrapolated (fourth order): on tight random
/// curves the plain central difference's error, `H^2 / 6` times the third
/// derivative, reaches 1e-7.
fn fd_tangent_curvature<const M: usize>(
    f: impl Fn(f64) -> SVector<f64, M>,
) -> (SVector<f64, M>, SVector<f64, M>, f64) {
    let z = f(0.0);
    let d = |h: f64| {
        let (p, m) = (f(h), f(-h));
        ((p - m) / (2.0 * h), (p - z * 2.0 + m) / (h * h))
    };
    let ((a1, a2), (b1, b2)) = (d(H), d(H / 2.0));
    let d1 = (b1 * 4.0 - a1) / 3.0;
    let d2 = (b2 * 4.0 - a2) / 3.0;
    let speed = d1.norm();
    let t = d1 / speed;
    (t, (d2 - t * t.dot(&d2)) / (speed * speed), speed)
}

/// The derivative at 0 of `f` by central differences of steps `h` and `h / 2`,
/// Richardson-extrapolated (fourth order).
fn derivative<const M: usize>(f: impl Fn(f64) -> SVector<f64, M>, h: f64) -> SVector<f64, M> {
    let d = |h: f64| (f(h) - f(-h)) / (2.0 * h);
    (d(h / 2.0) * 4.0 - d(h)) / 3.0
}

fn unit<const N: usize>(v: SVector<f64, N>) -> SVector<f64, N> {
    v / v.norm()
}

fn normal_to<const N: usize>(t: &SVector<f64, N>, v: SVector<f64, N>) -> SVector<f64, N> {
    v - t * t.dot(&v)
}

/// (17) and (18) against finite differences of the coupling points.
fn check_coupling<A: cobot::plant::Physical<N, C>, const N: usize, const C: usize>(
    a: &A,
    r0: SVector<f64, N>,
    t: SVector<f64, N>,
    kn: SVector<f64, N>,
) {
    for i in 0..C {
        let (ti, ratio) = a.coupling_tangent(&r0, &t, i);
        let kni = a.coupling_curvature(&r0, &t, &kn, i);
        let (ti_fd, kni_fd, ratio_fd) =
            fd_tangent_curvature(|s| a.coupling_point(&curve(&r0, &t, &kn, s), i));
        assert!((ti - ti_fd).norm() < 1e-7, "(17) cvt {i}: {ti} vs {ti_fd}");
        assert!(
            (ratio - ratio_fd).abs() < 1e-7 * ratio.max(1.0),
            "|J_i T| cvt {i}: {ratio} vs {ratio_fd}"
        );
        let scale = kni.norm().max(1.0);
        assert!(
            (kni - kni_fd).norm() < 2e-5 * scale,
            "(18) cvt {i}: {kni} vs {kni_fd}"
        );
        // The coupling Jacobian itself.
        // Richardson-extrapolated too: an arm's short links make the third
        // derivatives of `L` large.
        let jac = a.coupling_jacobian(&r0, i);
        for k in 0..N {
            let e = SVector::<f64, N>::from_fn(|j, _| if j == k { 1.0 } else { 0.0 });
            let fd = derivative(|h| a.coupling_point(&(r0 + e * h), i), H);
            assert!(
                (jac.column(k) - fd).norm() < 1e-7 * jac.norm().max(1.0),
                "J_{i} column {k}: {} vs {fd}",
                jac.column(k)
            );
        }
    }
}

/// (7) and (9) against finite differences of L(R(s)), and the joint route (14),
/// (15) against the direct one (17), (18).
fn check_joint<A: JointSpace<N, C, J>, const N: usize, const C: usize, const J: usize>(
    a: &A,
    r0: SVector<f64, N>,
    t: SVector<f64, N>,
    kn: SVector<f64, N>,
) {
    let (tj, kj) = joint_tangent_curvature::<A, N, C, J>(a, &r0, &t, &kn);
    let (tj_fd, kj_fd, _) = fd_tangent_curvature(|s| a.joints(&curve(&r0, &t, &kn, s)));
    assert!((tj - tj_fd).norm() < 1e-7, "(7): {tj} vs {tj_fd}");
    assert!(
        (kj - kj_fd).norm() < 2e-5 * kj.norm().max(1.0),
        "(9): {kj} vs {kj_fd}"
    );
    // Each CVT's coupling coordinates are its transmission times the joints:
    // both routes to their tangent and curvature against finite differences of
    // those along the curve.
    for i in 0..C {
        let d = a.transmission(i);
        let (ti_fd, kni_fd, _) = fd_tangent_curvature(|s| d * a.joints(&curve(&r0, &t, &kn, s)));
        let joint = coupling_from_joint::<A, N, C, J>(a, i, &tj, &kj);
        let direct = (
            a.coupling_tangent(&r0, &t, i).0,
            a.coupling_curvature(&r0, &t, &kn, i),
        );
        for (route, (ti, kni)) in [("(14), (15)", joint), ("(17), (18)", direct)] {
            assert!(
                (ti - ti_fd).norm() < 1e-7,
                "{route} cvt {i}: {ti} vs {ti_fd}"
            );
            assert!(
                (kni - kni_fd).norm() < 2e-5 * kni.norm().max(1.0),
                "{route} cvt {i}: {kni} vs {kni_fd}"
            );
        }
    }
}

/// The steering rates (22)/(26) in pathlength form against finite differences of
/// the steering angle that realises the curve's tangent.
fn check_steering<A: cobot::plant::Physical<N, C>, const N: usize, const C: usize>(
    a: &A,
    r0: SVector<f64, N>,
    t: SVector<f64, N>,
    kn: SVector<f64, N>,
) {
    let phi0 = a.steering_for(&r0, &t, &SVector::zeros());
    let angle_at = |s: f64| {
        let r = curve(&r0, &t, &kn, s);
        let ts = unit(t + kn * s); // the curve's unit tangent at s
        a.steering_for(&r, &ts, &phi0)
    };
    let rates = a.steering_rates(&r0, &t, &kn, &phi0);
    // Richardson-extrapolated central difference: fourth order, since near a wheel on
    // the centre of rotation the angle's higher derivatives are large.
    let fd = derivative(angle_at, H);
    for i in 0..C {
        assert!(
            (rates.per_length[i] - fd[i]).abs() < 1e-6 * fd[i].abs().max(1.0),
            "steering rate cvt {i}: {} vs {}",
            rates.per_length[i],
            fd[i]
        );
    }
}

/// Steering at the rates (22)/(26) turns the allowed direction at the commanded
/// curvature: the forward transformation's direction along `R + T s`,
/// `phi + phi' s` has derivative `kN` (central differences, extrapolated).
fn check_realised<A: cobot::plant::Physical<N, C>, const N: usize, const C: usize>(
    a: &A,
    r0: SVector<f64, N>,
    t: SVector<f64, N>,
    kn: SVector<f64, N>,
) {
    let phi = a.steering_for(&r0, &t, &SVector::zeros());
    let rates = a.steering_rates(&r0, &t, &kn, &phi).per_length;
    let along = |s: f64| {
        let d = a.forward(&(r0 + t * s), &(phi + rates * s)).direction;
        if d.dot(&t) < 0.0 {
            -d
        } else {
            d
        }
    };
    // A tenth of the other checks' step: an arm with short links turns its
    // direction fast, and the extrapolated difference's error falls as h^4.
    let fd = derivative(along, H / 10.0);
    assert!(
        (fd - kn).norm() < 1e-6 * kn.norm().max(1.0),
        "realised curvature {fd} vs commanded {kn}"
    );
}

/// The forward transformation inverts the tangent transformation.
fn check_forward<A: cobot::plant::Physical<N, C>, const N: usize, const C: usize>(
    a: &A,
    r0: SVector<f64, N>,
    t: SVector<f64, N>,
) {
    let phi = a.steering_for(&r0, &t, &SVector::zeros());
    let f = a.forward(&r0, &phi);
    assert!(
        (f.direction.dot(&t).abs() - 1.0).abs() < 1e-12,
        "forward: {} vs {t}",
        f.direction
    );
    assert!(f.disagreement < 1e-12, "disagreement {}", f.disagreement);
}

fn v2() -> impl Strategy<Value = SVector<f64, 2>> {
    (-1.0..1.0f64, -1.0..1.0f64)
        .prop_map(|(a, b)| SVector::<f64, 2>::new(a, b))
        .prop_filter("non-zero", |v| v.norm() > 0.1)
}
fn v3() -> impl Strategy<Value = SVector<f64, 3>> {
    (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64)
        .prop_map(|(a, b, c)| SVector::<f64, 3>::new(a, b, c))
        .prop_filter("non-zero", |v| v.norm() > 0.1)
}

fn jib() -> impl Strategy<Value = Jib> {
    (0.3..3.0f64, -0.5..0.5f64, -0.5..0.5f64).prop_map(|(rho, px, py)| Jib {
        rho,
        pivot: Vector2::new(px, py),
    })
}

fn scooter() -> impl Strategy<Value = Scooter> {
    (
        0.1..0.5f64,
        0.0..1.0f64,
        0.1..0.5f64,
        1.5..2.5f64,
        0.1..0.5f64,
        3.5..4.5f64,
    )
        .prop_map(|(r0, a0, r1, a1, r2, a2)| {
            let at = |r: f64, a: f64| Vector2::new(r * a.cos(), r * a.sin());
            Scooter {
                wheels: [at(r0, a0), at(r1, a1), at(r2, a2)],
            }
        })
}

/// A random arm of `N` joints: revolute joints about the vertical (either way up),
/// links of 0.2 to 0.6 m with a sideways offset; a SCARA arm's joint 2 a slide
/// with a vertical component, a planar arm's joint 1 sometimes a slide in the
/// plane. Its CVTs form a random spanning tree of the joints (each joint after
/// the first coupled to an earlier one, then shuffled and turned), with random
/// advantages of either sign.
#[derive(Clone, Debug)]
struct ArmCase {
    joints: Vec<(bool, [f64; 3], [f64; 3])>,
    tree: Vec<([usize; 2], [f64; 2])>,
    q: Vec<f64>,
}

fn arm_case(n: usize) -> impl Strategy<Value = ArmCase> {
    let joint = (
        any::<bool>(),
        0.2..0.6f64,
        -0.1..0.1f64,
        -1.0..1.0f64,
        -1.0..1.0f64,
    );
    let edge = (
        any::<prop::sample::Index>(),
        any::<bool>(),
        0.3..3.0f64,
        0.3..3.0f64,
        any::<bool>(),
    );
    (
        prop::collection::vec(joint, n),
        prop::collection::vec(edge, n - 1),
        prop::collection::vec(-2.5..2.5f64, n),
        any::<prop::sample::Index>(),
        any::<bool>(),
    )
        .prop_map(move |(joints, edges, q, order, slide)| {
            let joints = joints
                .iter()
                .enumerate()
                .map(|(k, &(up, len, side, ax, ay))| {
                    let prismatic = (n == 4 && k == 2) || (n < 4 && slide && k == 1);
                    let axis = if !prismatic {
                        [0.0, 0.0, if up { 1.0 } else { -1.0 }]
                    } else if n == 4 {
                        let v = nalgebra::Vector3::new(0.3 * ax, 0.3 * ay, -1.0).normalize();
                        [v.x, v.y, v.z]
                    } else {
                        let v = nalgebra::Vector3::new(1.0 + ax.abs(), ay, 0.0).normalize();
                        [v.x, v.y, v.z]
                    };
                    (prismatic, axis, [len, side, 0.0])
                })
                .collect();
            let mut tree: Vec<([usize; 2], [f64; 2])> = edges
                .iter()
                .enumerate()
                .map(|(k, (to, flip, a, b, neg))| {
                    let (j, k) = (to.index(k + 1), k + 1);
                    let sign = if *neg { -1.0 } else { 1.0 };
                    if *flip {
                        ([k, j], [*a, sign * b])
                    } else {
                        ([j, k], [*a, sign * b])
                    }
                })
                .collect();
            let turn = order.index(n - 1);
            tree.rotate_left(turn);
            ArmCase { joints, tree, q }
        })
}

impl ArmCase {
    fn arm<const N: usize, const C: usize>(&self) -> SerialArm<N, C> {
        let joints = std::array::from_fn(|k| {
            let (prismatic, axis, link) = self.joints[k];
            ChainJoint {
                kind: if prismatic {
                    JointKind::Prismatic
                } else {
                    JointKind::Revolute
                },
                axis: axis.into(),
                link: link.into(),
            }
        });
        let chain = SerialChain::new(joints, nalgebra::Vector3::new(0.1, -0.2, 0.3)).unwrap();
        let couplings = std::array::from_fn(|i| Coupling {
            joints: self.tree[i].0,
            advantage: self.tree[i].1,
        });
        let q = SVector::<f64, N>::from_fn(|k, _| self.q[k]);
        SerialArm::new(chain, couplings, q).unwrap()
    }
}

/// Every transformation of an arm at its start pose `f(q)`, against central
/// differences, where `F` is well conditioned and no CVT is at its singularity;
/// false for a case outside that.
fn check_arm<const N: usize, const C: usize>(
    case: &ArmCase,
    t: SVector<f64, N>,
    k: SVector<f64, N>,
    kscale: f64,
) -> bool {
    let a = case.arm::<N, C>();
    let r0 = a.chain.task::<N>(&a.home);
    if a.joint_conditioning(&r0) < 0.02 {
        return false;
    }
    assert!((a.joints(&r0) - a.home).norm() < 1e-12, "L(f(q)) = q");
    let t = unit(t);
    let kn = normal_to(&t, k) * kscale;
    let min_speed = (0..C)
        .map(|i| (a.coupling_jacobian(&r0, i) * t).norm())
        .fold(f64::INFINITY, f64::min);
    if min_speed < 0.05 {
        return false;
    }
    check_coupling(&a, r0, t, kn);
    check_joint::<SerialArm<N, C>, N, C, N>(&a, r0, t, kn);
    check_steering(&a, r0, t, kn);
    check_realised(&a, r0, t, kn);
    check_forward(&a, r0, t);
    let (tj, _) = joint_tangent_curvature::<SerialArm<N, C>, N, C, N>(&a, &r0, &t, &kn);
    let back = task_tangent_from_joint::<SerialArm<N, C>, N, C>(&a, &r0, &tj).unwrap();
    assert!((back - t).norm() < 1e-10, "(33): {back} vs {t}");
    true
}

/// 300 random arms of `N` joints with random networks, tangents and curvatures:
/// how many were checked (the rest fell outside the domain).
fn arms_checked<const N: usize, const C: usize, S: Strategy<Value = SVector<f64, N>>>(
    tangent: impl Fn() -> S,
) -> usize {
    use proptest::strategy::ValueTree;
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let all = (arm_case(N), tangent(), tangent(), 0.0..3.0f64);
    (0..300)
        .filter(|_| {
            let (case, t, k, kscale) = all.new_tree(&mut runner).unwrap().current();
            check_arm::<N, C>(&case, t, k, kscale)
        })
        .count()
}

#[test]
fn arm_transformations_match_finite_differences() {
    let planar = arms_checked::<2, 1, _>(v2);
    let pose = arms_checked::<3, 2, _>(v3);
    let scara = arms_checked::<4, 3, _>(v4);
    eprintln!(
        "of 300 random arms each: {planar} planar, {pose} planar-pose and {scara} SCARA checked"
    );
    for n in [planar, pose, scara] {
        assert!(n >= 150, "{planar}, {pose}, {scara}");
    }
}

fn v4() -> impl Strategy<Value = SVector<f64, 4>> {
    (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64)
        .prop_map(|(a, b, c, d)| SVector::<f64, 4>::new(a, b, c, d))
        .prop_filter("non-zero", |v| v.norm() > 0.1)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    // The boom angle is atan2's, which jumps by 2 pi with the boom along -x: finite
    // differences across the jump mean nothing, so the boom keeps 0.01 rad from it.
    #[test]
    fn jib_transformations_match_finite_differences(a in jib(), dir in (-std::f64::consts::PI + 0.01..std::f64::consts::PI - 0.01), radius in 0.5..2.0f64, t in v2(), k in v2(), kscale in 0.0..3.0f64) {
        let r0 = SVector::<f64, 2>::new(a.pivot.x + radius * dir.cos(), a.pivot.y + radius * dir.sin());
        let t = unit(t);
        let kn = normal_to(&t, k) * kscale;
        check_coupling(&a, r0, t, kn);
        check_joint::<Jib, 2, 1, 2>(&a, r0, t, kn);
        check_steering(&a, r0, t, kn);
        check_realised(&a, r0, t, kn);
        check_forward(&a, r0, t);
        // (33): joint space back to task space.
        let (tj, _) = joint_tangent_curvature::<Jib, 2, 1, 2>(&a, &r0, &t, &kn);
        let back = task_tangent_from_joint::<Jib, 2, 1>(&a, &r0, &tj).unwrap();
        prop_assert!((back - t).norm() < 1e-12);
    }

    #[test]
    fn scooter_transformations_match_finite_differences(a in scooter(), r in v3(), t in v3(), k in v3(), kscale in 0.0..3.0f64) {
        let t = unit(t);
        let kn = normal_to(&t, k) * kscale;
        // Stay away from a wheel sitting on the centre of rotation, where (18) is singular.
        let min_speed = (0..3).map(|i| (a.coupling_jacobian(&r, i) * t).norm()).fold(f64::INFINITY, f64::min);
        prop_assume!(min_speed > 0.05);
        check_coupling(&a, r, t, kn);
        check_joint::<Scooter, 3, 3, 6>(&a, r, t, kn);
        check_steering(&a, r, t, kn);
        check_realised(&a, r, t, kn);
        check_forward(&a, r, t);
    }

    #[test]
    fn unicycle_transformations_match_finite_differences(r in v2(), t in v2(), k in v2(), kscale in 0.0..3.0f64) {
        let t = unit(t);
        let kn = normal_to(&t, k) * kscale;
        check_coupling(&Unicycle, r, t, kn);
        check_joint::<Unicycle, 2, 1, 2>(&Unicycle, r, t, kn);
        check_steering(&Unicycle, r, t, kn);
        check_forward(&Unicycle, r, t);
    }

    #[test]
    fn tetrahedral_dbeta_dphi_is_equation_26(phi in -3.1..3.1f64) {
        let beta = |p: f64| { let t = Cvt::Tetrahedral.tangent(p); t.y.atan2(t.x) };
        let d = cobot::math::wrap_pi(beta(phi + H) - beta(phi - H)) / (2.0 * H);
        let c = phi.cos();
        prop_assert!((d - std::f64::consts::SQRT_2 / (1.0 + c * c)).abs() < 1e-7);
        prop_assert!((Cvt::Tetrahedral.dbeta_dphi(phi) - d).abs() < 1e-7);
    }

    #[test]
    fn m_times_its_closed_form_inverse_is_identity(t in v3(), tp in v3()) {
        let t = unit(t);
        let tp = unit(tp);
        prop_assume!(t.dot(&tp).abs() > 0.05);
        let m = PathFollower::<Scooter, 3, 3>::m_matrix(&t, &tp);
        let mi = PathFollower::<Scooter, 3, 3>::m_inverse(&t, &tp);
        prop_assert!((m * mi - SMatrix::<f64, 3, 3>::identity()).norm() < 1e-9 / t.dot(&tp).abs());
        prop_assert!((m.determinant() + t.dot(&tp)).abs() < 1e-12);
    }

    #[test]
    fn scooter_forward_is_least_squares_when_wheels_disagree(a in scooter(), r in v3(), t in v3(), noise in (-0.05..0.05f64, -0.05..0.05f64, -0.05..0.05f64)) {
        let t = unit(t);
        let min_speed = (0..3).map(|i| (a.coupling_jacobian(&r, i) * t).norm()).fold(f64::INFINITY, f64::min);
        prop_assume!(min_speed > 0.05);
        let mut phi = a.steering_for(&r, &t, &SVector::zeros());
        phi += SVector::<f64, 3>::new(noise.0, noise.1, noise.2);
        let rows = a.constraint_rows(&r, &phi);
        let f = a.forward(&r, &phi);
        // The direction minimises |A T| over unit vectors: no other direction does better.
        let best = (rows * f.direction).norm();
        prop_assert!((best - f.disagreement).abs() < 1e-12);
        let svd = rows.svd(false, false);
        prop_assert!((svd.singular_values.min() - f.disagreement).abs() < 1e-12);
    }
}

/// Every network of `n - 1` CVTs on `n` joints (up to 5) with distinct pairs: the
/// check accepts exactly the spanning trees (Cayley: `n^(n-2)` of them), and
/// refuses the rest as loops, naming the CVT that closes one; for each accepted
/// tree the stacked rows `n_i^T D_i` have rank `n - 1` at random steering.
#[test]
fn a_cvt_network_is_accepted_exactly_when_it_is_a_spanning_tree() {
    for n in 2..=5usize {
        let pairs: Vec<[usize; 2]> = (0..n)
            .flat_map(|j| ((j + 1)..n).map(move |k| [j, k]))
            .collect();
        let (mut accepted, mut refused) = (0, 0);
        let mut pick = vec![0usize; n - 1];
        // Every (n - 1)-subset of the pairs, in order.
        fn subsets(
            from: usize,
            m: usize,
            pick: &mut Vec<usize>,
            depth: usize,
            out: &mut Vec<Vec<usize>>,
        ) {
            if depth == pick.len() {
                out.push(pick.clone());
                return;
            }
            for i in from..m {
                pick[depth] = i;
                subsets(i + 1, m, pick, depth + 1, out);
            }
        }
        let mut all = Vec::new();
        subsets(0, pairs.len(), &mut pick, 0, &mut all);
        let mut seed = 1u64;
        for subset in all {
            let couplings: Vec<Coupling> = subset
                .iter()
                .map(|&i| Coupling {
                    joints: pairs[i],
                    advantage: [1.0, 2.0],
                })
                .collect();
            match check_network(n, &couplings) {
                Ok(()) => {
                    accepted += 1;
                    let mut rows = nalgebra::DMatrix::<f64>::zeros(n - 1, n);
                    for (i, c) in couplings.iter().enumerate() {
                        seed = seed
                            .wrapping_mul(6364136223846793005)
                            .wrapping_add(1442695040888963407);
                        let phi = (seed >> 11) as f64 / (1u64 << 53) as f64 * 6.0 - 3.0;
                        let normal = Cvt::Tetrahedral.tangent(phi);
                        rows[(i, c.joints[0])] = -normal.y / c.advantage[0];
                        rows[(i, c.joints[1])] = normal.x / c.advantage[1];
                    }
                    assert_eq!(rows.rank(1e-9), n - 1, "{couplings:?}");
                }
                Err(NetworkError::Loop { cvt, .. }) => {
                    refused += 1;
                    assert!(cvt < n - 1);
                }
                Err(e) => panic!("{e}"),
            }
        }
        let cayley = n.pow(n.saturating_sub(2) as u32);
        assert_eq!(accepted, cayley, "n = {n}");
        assert!(n < 4 || refused > 0, "n = {n}");
        eprintln!("{n} joints: {accepted} trees accepted, {refused} networks with a loop refused");
    }
}
