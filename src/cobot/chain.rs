//! Serial chains (the groundwork of issue 13): forward kinematics `R = f(q)` of a
//! chain of revolute and prismatic joints, and its derivatives by forward-mode
//! automatic differentiation, never typed in per arm. A hyper-dual number
//! `a + b e1 + c e2 + d e1 e2` (`e1^2 = e2^2 = 0`) carries, through one
//! evaluation seeded with `e1 = u`, `e2 = v`, the directional derivatives
//! `Df u`, `Df v` and the mixed second derivative `u^T D^2 f v`: the Jacobian
//! `F = df/dq` column by column, and the term `q'^T (d^2 f) q'` of SPEC section 11
//! in one pass (Fike and Alonso, 2011).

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

/// A joint of a serial chain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointKind {
    /// Turns the rest of the chain about its axis (through the joint) by `q`, rad.
    Revolute,
    /// Slides the rest of the chain along its axis by `q`, m.
    Prismatic,
}

/// One joint and the link that follows it, in the frame the chain reaches there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChainJoint {
    pub kind: JointKind,
    /// The joint's axis (unit), in the frame before it.
    pub axis: Vector3<f64>,
    /// The link after the joint: where the next joint (or the end effector) sits,
    /// in the frame after the joint.
    pub link: Vector3<f64>,
}

/// Which end-effector coordinates make the task space.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TaskCoordinates {
    /// `(x, y, theta)`: a planar arm's end point and heading.
    PlanarPose,
    /// `(x, y, z, theta)`: SCARA-like.
    Scara,
}

/// A serial chain of `J` joints from a fixed base at the origin.
#[derive(Clone, Debug, PartialEq)]
pub struct SerialChain<const J: usize> {
    pub joints: [ChainJoint; J],
    pub task: TaskCoordinates,
}

type V3 = [HyperDual; 3];

/// Rodrigues' rotation of `p` about the unit axis `a` by angle `q`.
fn rotate(p: &V3, a: &Vector3<f64>, q: HyperDual) -> V3 {
    let (s, c) = (q.sin(), q.cos());
    let k = |i: usize| HyperDual::constant(a[i]);
    let dot = p[0] * k(0) + p[1] * k(1) + p[2] * k(2);
    let cross = [
        k(1) * p[2] - k(2) * p[1],
        k(2) * p[0] - k(0) * p[2],
        k(0) * p[1] - k(1) * p[0],
    ];
    let one_minus_c = HyperDual::constant(1.0) - c;
    std::array::from_fn(|i| p[i] * c + cross[i] * s + k(i) * (dot * one_minus_c))
}

impl<const J: usize> SerialChain<J> {
    /// The end effector's task coordinates at joints `q`, in hyper-dual numbers.
    /// The chain is walked from the tip: the end point in the last joint's frame is
    /// carried back through each joint in turn, and the heading is the angle of
    /// the tip frame's x axis in the floor plane.
    pub fn task_dual<const N: usize>(&self, q: &[HyperDual; J]) -> [HyperDual; N] {
        let zero = HyperDual::constant(0.0);
        let mut point: V3 = [zero; 3];
        let mut x_axis: V3 = [HyperDual::constant(1.0), zero, zero];
        for (j, joint) in self.joints.iter().enumerate().rev() {
            for (p, l) in point.iter_mut().zip(joint.link.iter()) {
                *p = *p + HyperDual::constant(*l);
            }
            match joint.kind {
                JointKind::Revolute => {
                    point = rotate(&point, &joint.axis, q[j]);
                    x_axis = rotate(&x_axis, &joint.axis, q[j]);
                }
                JointKind::Prismatic => {
                    for (p, a) in point.iter_mut().zip(joint.axis.iter()) {
                        *p = *p + q[j] * *a;
                    }
                }
            }
        }
        let heading = x_axis[1].atan2(x_axis[0]);
        let mut out = [zero; N];
        match self.task {
            TaskCoordinates::PlanarPose => {
                out[0] = point[0];
                out[1] = point[1];
                out[2] = heading;
            }
            TaskCoordinates::Scara => {
                out[0] = point[0];
                out[1] = point[1];
                out[2] = point[2];
                out[3] = heading;
            }
        }
        out
    }

    fn seeded(q: &SVector<f64, J>, u: &SVector<f64, J>, v: &SVector<f64, J>) -> [HyperDual; J] {
        std::array::from_fn(|j| HyperDual {
            re: q[j],
            d1: u[j],
            d2: v[j],
            d12: 0.0,
        })
    }

    /// `R = f(q)`.
    pub fn task<const N: usize>(&self, q: &SVector<f64, J>) -> SVector<f64, N> {
        let z = SVector::<f64, J>::zeros();
        let r: [HyperDual; N] = self.task_dual(&Self::seeded(q, &z, &z));
        SVector::from_fn(|i, _| r[i].re)
    }

    /// `F = df/dq`, one forward pass per joint.
    pub fn jacobian<const N: usize>(&self, q: &SVector<f64, J>) -> SMatrix<f64, N, J> {
        let z = SVector::<f64, J>::zeros();
        let mut f = SMatrix::<f64, N, J>::zeros();
        for k in 0..J {
            let mut e = z;
            e[k] = 1.0;
            let r: [HyperDual; N] = self.task_dual(&Self::seeded(q, &e, &z));
            for i in 0..N {
                f[(i, k)] = r[i].d1;
            }
        }
        f
    }

    /// `v^T (d^2 f) v`, one component per task coordinate, in one pass.
    pub fn second_derivative<const N: usize>(
        &self,
        q: &SVector<f64, J>,
        v: &SVector<f64, J>,
    ) -> SVector<f64, N> {
        let r: [HyperDual; N] = self.task_dual(&Self::seeded(q, v, v));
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
            task: TaskCoordinates::PlanarPose,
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
            task: TaskCoordinates::Scara,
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
