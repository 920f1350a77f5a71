//! Serial chains: forward kinematics `R = f(q)` of a chain of revolute and
//! prismatic joints, its Jacobian `F = df/dq` (each column a joint's twist at the
//! tip, from one walk of the chain) and its second derivative by forward-mode
//! automatic differentiation, never typed in per arm. A hyper-dual number
//! `a + b e1 + c e2 + d e1 e2` (`e1^2 = e2^2 = 0`) carries, through one
//! evaluation seeded with `e1 = u`, `e2 = v`, the directional derivatives
//! `Df u`, `Df v` and the mixed second derivative `u^T D^2 f v`: the term
//! `q'^T (d^2 f) q'` of docs/theory.md section 11 in one pass (Fike and Alonso, 2011).

use crate::math::hyper_dual::{HyperDual, Real};
use nalgebra::{SMatrix, SVector, Vector3};

/// A joint of a serial chain.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// Turns the rest of the chain about its axis (through the joint) by `q`, rad.
    Revolute,
    /// Slides the rest of the chain along its axis by `q`, m.
    Prismatic,
}

/// One joint and the link that follows it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChainJoint {
    pub kind: JointKind,
    /// The joint's axis (unit), in the frame before it. A revolute joint's is the
    /// vertical, up or down: the task's heading is a turn about the vertical, and a
    /// tilted axis would tilt the end effector out of the task space.
    pub axis: Vector3<f64>,
    /// The link after the joint: where the next joint (or the end effector) sits,
    /// in the frame after the joint.
    pub link: Vector3<f64>,
}

/// The names of an arm's task coordinates, which its number of joints chooses
/// (an arm has as many joints as task coordinates): `(x, y)` for a planar arm's
/// end point, `(x, y, theta)` with its heading, `(x, y, z, theta)` SCARA-like.
pub const fn task_coordinates<const N: usize>() -> [&'static str; N] {
    let mut out = [""; N];
    out[0] = "x";
    out[1] = "y";
    if N == 4 {
        out[2] = "z";
    }
    if N >= 3 {
        out[N - 1] = "theta";
    }
    out
}

/// The chain walked once from the base: each joint's position (before it moves)
/// and the frame angle before it, each link's frame (origin and angle, after its
/// joint), and the tip.
#[derive(Clone, Copy, Debug)]
pub struct Walk<T, const J: usize> {
    pub joint: [[T; 3]; J],
    pub angle_before: [T; J],
    pub link_origin: [[T; 3]; J],
    pub link_angle: [T; J],
    pub tip: [T; 3],
    pub heading: T,
}

/// `v` turned by the angle whose sine and cosine are `(s, c)` about the vertical.
#[inline]
fn turned<T: Real>(s: T, c: T, v: &Vector3<f64>) -> [T; 3] {
    [c * v.x - s * v.y, s * v.x + c * v.y, T::constant(v.z)]
}

#[inline]
fn plus<T: Real>(a: &[T; 3], b: &[T; 3]) -> [T; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// A serial chain of `J` joints from a fixed base. Every turn is about the
/// vertical, so a frame's angle is the sum of the revolute joints before it
/// (signed by their axes), unwrapped, and the heading needs no `atan2`.
#[derive(Clone, Debug, PartialEq)]
pub struct SerialChain<const J: usize> {
    pub joints: [ChainJoint; J],
    /// Where the first joint sits, m.
    pub base: Vector3<f64>,
}

impl<const J: usize> SerialChain<J> {
    /// Refuses a joint whose axis is not a unit vector, or a revolute joint whose
    /// axis is not vertical (naming the joint).
    pub fn new(joints: [ChainJoint; J], base: Vector3<f64>) -> Result<Self, (usize, String)> {
        for (k, j) in joints.iter().enumerate() {
            if !((j.axis.norm() - 1.0).abs() < 1e-9) {
                return Err((
                    k,
                    format!(
                        "the axis must be a unit vector (its length is {})",
                        j.axis.norm()
                    ),
                ));
            }
            if j.kind == JointKind::Revolute && !(j.axis.z.abs() > 1.0 - 1e-9) {
                return Err((k, "a revolute joint turns about the vertical (axis [0, 0, 1] or [0, 0, -1]): the task's heading is a turn about the vertical, and a tilted axis would tilt the end effector out of the task space".into()));
            }
        }
        Ok(SerialChain { joints, base })
    }

    /// The walk at joints `q`.
    pub fn walk<T: Real>(&self, q: &[T; J]) -> Walk<T, J> {
        let zero = T::constant(0.0);
        let mut p = [
            T::constant(self.base.x),
            T::constant(self.base.y),
            T::constant(self.base.z),
        ];
        let (mut theta, mut s, mut c) = (zero, zero, T::constant(1.0));
        let mut w = Walk {
            joint: [[zero; 3]; J],
            angle_before: [zero; J],
            link_origin: [[zero; 3]; J],
            link_angle: [zero; J],
            tip: [zero; 3],
            heading: zero,
        };
        for (k, joint) in self.joints.iter().enumerate() {
            w.joint[k] = p;
            w.angle_before[k] = theta;
            match joint.kind {
                JointKind::Revolute => {
                    theta = theta + q[k] * joint.axis.z.signum();
                    (s, c) = theta.sin_cos();
                }
                JointKind::Prismatic => {
                    let a = turned(s, c, &joint.axis);
                    p = plus(&p, &[a[0] * q[k], a[1] * q[k], a[2] * q[k]]);
                }
            }
            w.link_origin[k] = p;
            w.link_angle[k] = theta;
            p = plus(&p, &turned(s, c, &joint.link));
        }
        w.tip = p;
        w.heading = theta;
        w
    }

    /// The task coordinates of a walk's tip.
    #[inline]
    fn task_of<T: Real, const N: usize>(w: &Walk<T, J>) -> [T; N] {
        let mut out = [w.heading; N];
        out[0] = w.tip[0];
        out[1] = w.tip[1];
        if N == 4 {
            out[2] = w.tip[2];
        }
        out
    }

    /// `R = f(q)`.
    pub fn task<const N: usize>(&self, q: &SVector<f64, J>) -> SVector<f64, N> {
        let r: [f64; N] = Self::task_of(&self.walk(&(*q).into()));
        SVector::from(r)
    }

    /// The twist of a point `p` of the chain beyond joint `k` per unit rate of that
    /// joint: `(v_x, v_y, v_z, omega)`, from the walk `w`.
    #[inline]
    pub fn joint_twist(&self, w: &Walk<f64, J>, k: usize, p: &[f64; 3]) -> [f64; 4] {
        let joint = &self.joints[k];
        match joint.kind {
            JointKind::Revolute => {
                let s = joint.axis.z.signum();
                let o = &w.joint[k];
                [-s * (p[1] - o[1]), s * (p[0] - o[0]), 0.0, s]
            }
            JointKind::Prismatic => {
                let (sn, cs) = w.angle_before[k].sin_cos();
                let a = turned(sn, cs, &joint.axis);
                [a[0], a[1], a[2], 0.0]
            }
        }
    }

    /// `R = f(q)` and `F = df/dq`, from one walk: each column is the tip's twist
    /// per unit rate of its joint.
    pub fn task_and_jacobian<const N: usize>(
        &self,
        q: &SVector<f64, J>,
    ) -> (SVector<f64, N>, SMatrix<f64, N, J>) {
        let (_, r, f) = self.walk_and_jacobian(q);
        (r, f)
    }

    /// The same with the walk they come from (for the links' frames there).
    pub fn walk_and_jacobian<const N: usize>(
        &self,
        q: &SVector<f64, J>,
    ) -> (Walk<f64, J>, SVector<f64, N>, SMatrix<f64, N, J>) {
        let w = self.walk(&(*q).into());
        let r: [f64; N] = Self::task_of(&w);
        let mut f = SMatrix::<f64, N, J>::zeros();
        for k in 0..J {
            let t = self.joint_twist(&w, k, &w.tip);
            f[(0, k)] = t[0];
            f[(1, k)] = t[1];
            if N == 4 {
                f[(2, k)] = t[2];
            }
            if N >= 3 {
                f[(N - 1, k)] = t[3];
            }
        }
        (w, SVector::from(r), f)
    }

    /// `F = df/dq`.
    pub fn jacobian<const N: usize>(&self, q: &SVector<f64, J>) -> SMatrix<f64, N, J> {
        self.task_and_jacobian(q).1
    }

    /// `v^T (d^2 f) v`, one component per task coordinate, in one hyper-dual walk
    /// seeded with `e1 = e2 = v`.
    pub fn second_derivative<const N: usize>(
        &self,
        q: &SVector<f64, J>,
        v: &SVector<f64, J>,
    ) -> SVector<f64, N> {
        self.second_walk(q, v).1
    }

    /// The hyper-dual walk seeded with `e1 = e2 = v` at `q`: every frame's
    /// `v^T (d^2 .) v` in its `d12` parts, with the tip's `v^T (d^2 f) v`.
    pub fn second_walk<const N: usize>(
        &self,
        q: &SVector<f64, J>,
        v: &SVector<f64, J>,
    ) -> (Walk<HyperDual, J>, SVector<f64, N>) {
        let seeded: [HyperDual; J] = std::array::from_fn(|j| HyperDual {
            re: q[j],
            d1: v[j],
            d2: v[j],
            d12: 0.0,
        });
        let w = self.walk(&seeded);
        let r: [HyperDual; N] = Self::task_of(&w);
        (w, SVector::from_fn(|i, _| r[i].d12))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    fn planar3(seed: &mut u64) -> SerialChain<3> {
        let z = Vector3::z();
        SerialChain {
            joints: std::array::from_fn(|_| ChainJoint {
                kind: JointKind::Revolute,
                axis: z,
                link: Vector3::new(0.3 + 0.4 * lcg(seed).abs(), 0.0, 0.0),
            }),
            base: Vector3::zeros(),
        }
    }

    fn scara4(seed: &mut u64) -> SerialChain<4> {
        let z = Vector3::z();
        let link = |s: &mut u64| Vector3::new(0.3 + 0.3 * lcg(s).abs(), 0.05 * lcg(s), 0.0);
        SerialChain {
            joints: [
                ChainJoint {
                    kind: JointKind::Revolute,
                    axis: z,
                    link: link(seed),
                },
                ChainJoint {
                    kind: JointKind::Revolute,
                    axis: z,
                    link: link(seed),
                },
                ChainJoint {
                    kind: JointKind::Prismatic,
                    axis: -z,
                    link: Vector3::zeros(),
                },
                ChainJoint {
                    kind: JointKind::Revolute,
                    axis: z,
                    link: Vector3::new(0.05, 0.0, 0.0),
                },
            ],
            base: Vector3::new(0.1, -0.2, 0.8),
        }
    }

    /// The Jacobian and the second-derivative term against central differences of
    /// `f`, on random planar three-revolute arms and random SCARA-like arms: F to
    /// 1e-8, `v^T D^2 f v` to 1e-5 (the differences' own error), 200 arms each.
    #[test]
    fn derivatives_match_central_differences() {
        fn check<const J: usize, const N: usize>(chain: &SerialChain<J>, seed: &mut u64) -> usize {
            let q = SVector::<f64, J>::from_fn(|_, _| 1.5 * lcg(seed));
            let v = SVector::<f64, J>::from_fn(|_, _| lcg(seed));
            let f: SMatrix<f64, N, J> = chain.jacobian(&q);
            let h = 1e-6;
            for k in 0..J {
                let mut e = SVector::<f64, J>::zeros();
                e[k] = h;
                let d = (chain.task::<N>(&(q + e)) - chain.task::<N>(&(q - e))) / (2.0 * h);
                assert!(
                    (f.column(k) - d).norm() < 1e-8,
                    "{k}: {} vs {d}",
                    f.column(k)
                );
            }
            let h = 1e-4;
            let fd = (chain.task::<N>(&(q + v * h)) - chain.task::<N>(&q) * 2.0
                + chain.task::<N>(&(q - v * h)))
                / (h * h);
            let exact: SVector<f64, N> = chain.second_derivative(&q, &v);
            assert!(
                (exact - fd).norm() < 1e-5 * (1.0 + fd.norm()),
                "{exact} vs {fd}"
            );
            J + 1
        }
        let mut seed = 11;
        let mut compared = 0;
        for _ in 0..200 {
            let arm = planar3(&mut seed);
            compared += check::<3, 3>(&arm, &mut seed);
            let scara = scara4(&mut seed);
            compared += check::<4, 4>(&scara, &mut seed);
        }
        assert_eq!(compared, 200 * (4 + 5));
    }

    /// A planar three-revolute arm's pose has the closed form
    /// `x = sum l_i cos(q_1 + .. + q_i)`, `theta = q_1 + q_2 + q_3`.
    #[test]
    fn a_planar_arm_has_its_closed_form() {
        let mut seed = 3;
        let arm = planar3(&mut seed);
        let q = SVector::<f64, 3>::new(0.4, -1.1, 0.7);
        let l: Vec<f64> = arm.joints.iter().map(|j| j.link.x).collect();
        let (a1, a2, a3) = (q[0], q[0] + q[1], q[0] + q[1] + q[2]);
        let x = l[0] * a1.cos() + l[1] * a2.cos() + l[2] * a3.cos();
        let y = l[0] * a1.sin() + l[1] * a2.sin() + l[2] * a3.sin();
        let r: SVector<f64, 3> = arm.task(&q);
        assert!((r - SVector::<f64, 3>::new(x, y, a3)).norm() < 1e-15, "{r}");
    }
}
