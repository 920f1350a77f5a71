//! Serial chains: forward kinematics `R = f(q)` of a chain of revolute and
//! prismatic joints, its Jacobian `F = df/dq` (each column a joint's twist at the
//! tip, from one walk of the chain) and its second derivative by forward-mode
//! automatic differentiation, never typed in per arm. A hyper-dual number
//! `a + b e1 + c e2 + d e1 e2` (`e1^2 = e2^2 = 0`) carries, through one
//! evaluation seeded with `e1 = u`, `e2 = v`, the directional derivatives
//! `Df u`, `Df v` and the mixed second derivative `u^T D^2 f v`: the term
//! `q'^T (d^2 f) q'` of docs/theory.md section 11 in one pass (Fike and Alonso, 2011).

use nalgebra::{SMatrix, SVector, Vector3};
use std::ops::{Add, Mul, Neg, Sub};

/// `re + e1 d1 + e2 d2 + e1 e2 d12`, exact to rounding in all four parts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HyperDual {
    pub re: f64,
    pub d1: f64,
    pub d2: f64,
    pub d12: f64,
}

impl HyperDual {
    pub const fn constant(re: f64) -> Self {
        HyperDual {
            re,
            d1: 0.0,
            d2: 0.0,
            d12: 0.0,
        }
    }

    /// `g(self)` for a scalar function with `g(a), g'(a), g''(a)` given.
    #[inline]
    fn chain(self, g: f64, dg: f64, ddg: f64) -> Self {
        HyperDual {
            re: g,
            d1: dg * self.d1,
            d2: dg * self.d2,
            d12: dg * self.d12 + ddg * self.d1 * self.d2,
        }
    }

    #[inline]
    pub fn sin(self) -> Self {
        let (s, c) = self.re.sin_cos();
        self.chain(s, c, -s)
    }

    #[inline]
    pub fn cos(self) -> Self {
        let (s, c) = self.re.sin_cos();
        self.chain(c, -s, -c)
    }

    /// `atan2(self, x)`: the angle of the point `(x, self)`. Along `e`:
    /// `(x y_e - y x_e) / r^2`; the mixed part differentiates that quotient once
    /// more along `e2`.
    #[inline]
    pub fn atan2(self, x: HyperDual) -> Self {
        let y = self;
        let r2 = x * x + y * y;
        let inv = 1.0 / r2.re;
        let top1 = x.re * y.d1 - y.re * x.d1;
        let top2 = x.re * y.d2 - y.re * x.d2;
        let dtop1 = x.d2 * y.d1 + x.re * y.d12 - y.d2 * x.d1 - y.re * x.d12;
        HyperDual {
            re: y.re.atan2(x.re),
            d1: top1 * inv,
            d2: top2 * inv,
            d12: dtop1 * inv - top1 * r2.d2 * inv * inv,
        }
    }
}

impl Add for HyperDual {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        HyperDual {
            re: self.re + o.re,
            d1: self.d1 + o.d1,
            d2: self.d2 + o.d2,
            d12: self.d12 + o.d12,
        }
    }
}

impl Sub for HyperDual {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        self + (-o)
    }
}

impl Neg for HyperDual {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        HyperDual {
            re: -self.re,
            d1: -self.d1,
            d2: -self.d2,
            d12: -self.d12,
        }
    }
}

impl Mul for HyperDual {
    type Output = Self;
    #[inline]
    fn mul(self, o: Self) -> Self {
        HyperDual {
            re: self.re * o.re,
            d1: self.re * o.d1 + self.d1 * o.re,
            d2: self.re * o.d2 + self.d2 * o.re,
            d12: self.re * o.d12 + self.d1 * o.d2 + self.d2 * o.d1 + self.d12 * o.re,
        }
    }
}

impl Mul<f64> for HyperDual {
    type Output = Self;
    #[inline]
    fn mul(self, k: f64) -> Self {
        HyperDual {
            re: self.re * k,
            d1: self.d1 * k,
            d2: self.d2 * k,
            d12: self.d12 * k,
        }
    }
}

/// What the chain's walk computes in: plain numbers for the pose and the
/// geometric Jacobian, hyper-dual numbers for the second-derivative term.
pub trait Real:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Mul<f64, Output = Self>
{
    fn constant(x: f64) -> Self;
    fn sin_cos(self) -> (Self, Self);
}

impl Real for f64 {
    #[inline]
    fn constant(x: f64) -> Self {
        x
    }
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        f64::sin_cos(self)
    }
}

impl Real for HyperDual {
    #[inline]
    fn constant(x: f64) -> Self {
        HyperDual::constant(x)
    }
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = self.re.sin_cos();
        (self.chain(s, c, -s), self.chain(c, -s, -c))
    }
}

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
        (SVector::from(r), f)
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
        let seeded: [HyperDual; J] = std::array::from_fn(|j| HyperDual {
            re: q[j],
            d1: v[j],
            d2: v[j],
            d12: 0.0,
        });
        let r: [HyperDual; N] = Self::task_of(&self.walk(&seeded));
        SVector::from_fn(|i, _| r[i].d12)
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

    /// Each operation's parts against central differences of a composite
    /// `g(t) = atan2(y sin x + 2, x cos y - y) * x` along `(x, y) = a + t u`
    /// (`d1`, with `e2` along `w`: `d2`, and the mixed `d12`), at 500 points.
    #[test]
    fn hyper_dual_parts_match_central_differences() {
        let g = |x: HyperDual, y: HyperDual| {
            ((y * x.sin() + HyperDual::constant(2.0)).atan2(x * y.cos() - y)) * x
        };
        let plain = |x: f64, y: f64| ((y * x.sin() + 2.0).atan2(x * y.cos() - y)) * x;
        let mut seed = 5;
        let mut compared = 0;
        for _ in 0..500 {
            let (a, b) = (1.5 * lcg(&mut seed), 1.5 * lcg(&mut seed));
            let (u, v) = (lcg(&mut seed), lcg(&mut seed));
            let (p, r) = (lcg(&mut seed), lcg(&mut seed));
            let x = HyperDual {
                re: a,
                d1: u,
                d2: p,
                d12: 0.0,
            };
            let y = HyperDual {
                re: b,
                d1: v,
                d2: r,
                d12: 0.0,
            };
            let out = g(x, y);
            let at = |s: f64, t: f64| plain(a + s * u + t * p, b + s * v + t * r);
            let h = 1e-5;
            let d1 = (at(h, 0.0) - at(-h, 0.0)) / (2.0 * h);
            let d2 = (at(0.0, h) - at(0.0, -h)) / (2.0 * h);
            let k = 1e-4;
            let d12 = (at(k, k) - at(k, -k) - at(-k, k) + at(-k, -k)) / (4.0 * k * k);
            assert!((out.re - at(0.0, 0.0)).abs() < 1e-14);
            assert!(
                (out.d1 - d1).abs() < 1e-7 * (1.0 + d1.abs()),
                "{out:?} {d1}"
            );
            assert!(
                (out.d2 - d2).abs() < 1e-7 * (1.0 + d2.abs()),
                "{out:?} {d2}"
            );
            assert!(
                (out.d12 - d12).abs() < 1e-5 * (1.0 + d12.abs()),
                "{out:?} {d12}"
            );
            compared += 1;
        }
        assert_eq!(compared, 500);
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
