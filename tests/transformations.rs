//! Every transformation of SPEC sections 3 to 6 against central finite
//! differences at random configurations.

use cobot::cobot::kinematics::{
    coupling_from_joint, joint_tangent_curvature, task_tangent_from_joint,
};
use cobot::cobot::{Architecture, Cvt, Jib, JointSpace, Kinematics, Scooter, Unicycle};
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
        let jac = a.coupling_jacobian(&r0, i);
        for k in 0..N {
            let mut e = SVector::<f64, N>::zeros();
            e[k] = H;
            let fd = (a.coupling_point(&(r0 + e), i) - a.coupling_point(&(r0 - e), i)) / (2.0 * H);
            assert!((jac.column(k) - fd).norm() < 1e-7, "J_{i} column {k}");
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
    for i in 0..C {
        let (ti, kni) = coupling_from_joint::<A, N, C, J>(a, i, &tj, &kj);
        let (ti_d, _) = a.coupling_tangent(&r0, &t, i);
        let kni_d = a.coupling_curvature(&r0, &t, &kn, i);
        assert!((ti - ti_d).norm() < 1e-12, "(14) vs (17), cvt {i}");
        assert!(
            (kni - kni_d).norm() < 1e-9 * kni_d.norm().max(1.0),
            "(15) vs (18), cvt {i}: {kni} vs {kni_d}"
        );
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
    let d = |h: f64| (angle_at(h) - angle_at(-h)) / (2.0 * h);
    let fd = (d(H / 2.0) * 4.0 - d(H)) / 3.0;
    for i in 0..C {
        assert!(
            (rates.per_length[i] - fd[i]).abs() < 1e-6 * fd[i].abs().max(1.0),
            "steering rate cvt {i}: {} vs {}",
            rates.per_length[i],
            fd[i]
        );
    }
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
