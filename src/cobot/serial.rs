//! Serial-arm cobots described in the world file (docs/theory.md section 11): a chain of `N`
//! joints whose end effector has `N` task coordinates, and `C = N - 1` tetrahedral
//! CVTs, each coupling two joints through mechanical advantages (the `M_i` of
//! equations (12) and (13)): `r_i = (q_j / rho_j, q_k / rho_k)`.
//!
//! The paper's route goes through joint space, `q = L(R)`. `L` is never solved in
//! closed form: `J = dL/dR = F^-1` with `F = df/dq` of the chain's forward
//! kinematics, and the second derivative of `L` along `T` is
//! `-F^-1 (T_q^T (d^2 f) T_q)` with `T_q = F^-1 T` (differentiate `f(L(R)) = R`
//! twice). The joints at a configuration come from Newton's method on `f(q) = R`,
//! started from the last solution, so the arm stays on the branch (elbow up or
//! down) its home pose chose.

use super::chain::{task_coordinates, SerialChain, Walk};
use super::{Architecture, BodyFrame, Cvt, JointSpace};
use crate::math::small_determinant;
use nalgebra::{SMatrix, SVector, Vector2};
use std::sync::Mutex;

/// Below this reciprocal condition of `F = df/dq` (`1 / (|F| |F^-1|)`, Frobenius
/// norms) the arm is stretched or folded: the joint-space route divides by a
/// nearly singular `F`, and the follower reports it.
pub const MIN_JOINT_CONDITIONING: f64 = 1e-3;

/// One CVT of the network: the two joints it couples and their mechanical
/// advantages, `r_i = (q_j / rho_j, q_k / rho_k)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coupling {
    pub joints: [usize; 2],
    pub advantage: [f64; 2],
}

/// Why a CVT network does not leave the arm exactly one degree of freedom.
#[derive(Clone, Debug, PartialEq)]
pub enum NetworkError {
    /// CVT `cvt` names a joint past the chain's end, or one joint twice.
    Joints { cvt: usize, reason: String },
    /// A mechanical advantage that is zero or not finite.
    Advantage { cvt: usize, value: f64 },
    /// CVT `cvt` closes a loop with the CVTs before it: their rows lock the joints
    /// of the loop, and the joints fall into groups the CVTs do not connect.
    Loop { cvt: usize, joints: [usize; 2] },
}

impl std::fmt::Display for NetworkError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NetworkError::Joints { reason, .. } => write!(f, "{reason}"),
            NetworkError::Advantage { value, .. } => write!(
                f,
                "a mechanical advantage must be finite and not zero (got {value})"
            ),
            NetworkError::Loop { joints, .. } => write!(
                f,
                "joints {} and {} are already coupled through the CVTs before this one: the network closes a loop, whose rows lock its joints, and leaves the joints in groups the CVTs do not connect (n joints need n - 1 CVTs that connect them all, one degree of freedom)",
                joints[0], joints[1]
            ),
        }
    }
}

/// Checks that `couplings` leave one degree of freedom to a chain of `n` joints:
/// each tetrahedral CVT imposes one row `n_i^T D_i q_dot = 0` on the two joints it
/// couples, and `n - 1` such rows are independent at general steering exactly
/// when they connect all the joints without a loop (a spanning tree). Even then
/// a joint that two CVTs share makes their rows agree where each rolls along its
/// other joint's axis (the shared joint stands still): the world check warns of
/// paths that go there. The count is the caller's (the type fixes it).
pub fn check_network(n: usize, couplings: &[Coupling]) -> Result<(), NetworkError> {
    let mut root: Vec<usize> = (0..n).collect();
    fn find(root: &mut [usize], mut a: usize) -> usize {
        while root[a] != a {
            root[a] = root[root[a]];
            a = root[a];
        }
        a
    }
    for (i, c) in couplings.iter().enumerate() {
        let [j, k] = c.joints;
        if j >= n || k >= n {
            return Err(NetworkError::Joints {
                cvt: i,
                reason: format!(
                    "joint {} is past the chain's end (its joints are 0 to {})",
                    j.max(k),
                    n - 1
                ),
            });
        }
        if j == k {
            return Err(NetworkError::Joints {
                cvt: i,
                reason: format!("couples joint {j} with itself (a CVT couples two joints)"),
            });
        }
        for &a in &c.advantage {
            if !(a.is_finite() && a != 0.0) {
                return Err(NetworkError::Advantage { cvt: i, value: a });
            }
        }
        let (a, b) = (find(&mut root, j), find(&mut root, k));
        if a == b {
            return Err(NetworkError::Loop {
                cvt: i,
                joints: [j, k],
            });
        }
        root[a] = b;
    }
    Ok(())
}

/// The joint solution at one configuration.
#[derive(Clone, Copy, Debug)]
struct Solved<const N: usize> {
    r: SVector<f64, N>,
    q: SVector<f64, N>,
    /// `F^-1` (zeros where `F` is singular).
    f_inv: SMatrix<f64, N, N>,
    conditioning: f64,
    /// The sign of `det F` there: the branch.
    branch: f64,
    valid: bool,
    /// The chain's walk at `q` (the links' frames come from it).
    walk: Walk<f64, N>,
}

/// A serial arm with `N` joints, `N` task coordinates and `C` CVTs.
///
/// The last joint solution is kept (behind a lock, so that the arm stays `Sync`
/// for sweeps): the controller asks for the Jacobians, the quadratic terms and the
/// constraint rows at one configuration, and they share one Newton solve; the next
/// configuration starts from it.
#[derive(Debug)]
pub struct SerialArm<const N: usize, const C: usize> {
    pub chain: SerialChain<N>,
    pub couplings: [Coupling; C],
    /// The joint coordinates the branch starts from.
    pub home: SVector<f64, N>,
    solved: Mutex<Solved<N>>,
}

impl<const N: usize, const C: usize> SerialArm<N, C> {
    /// The arm, or why its CVT network does not leave one degree of freedom.
    pub fn new(
        chain: SerialChain<N>,
        couplings: [Coupling; C],
        home: SVector<f64, N>,
    ) -> Result<Self, NetworkError> {
        if C + 1 != N {
            return Err(NetworkError::Joints {
                cvt: 0,
                reason: format!("{N} joints need {} CVTs (got {C})", N - 1),
            });
        }
        check_network(N, &couplings)?;
        let walk = chain.walk(&home.into());
        Ok(SerialArm {
            chain,
            couplings,
            home,
            solved: Mutex::new(Solved {
                r: SVector::repeat(f64::NAN),
                q: home,
                f_inv: SMatrix::zeros(),
                conditioning: 0.0,
                branch: 0.0,
                valid: false,
                walk,
            }),
        })
    }

    /// The joint solution at `r`: Newton's method on `f(q) = R`, started from the
    /// last solution carried to `r` by its own `F^-1` (a first-order predictor;
    /// the home pose at first). Each step is halved until it keeps the branch
    /// (the sign of `det F` at the last solution) and shrinks the residual; the
    /// solve ends at a residual of `1e-14` of the scale, or where rounding stops
    /// it shrinking below `1e-10`. A configuration out of reach on the branch,
    /// or a singular `F`, gives conditioning 0.
    fn solve(&self, r: &SVector<f64, N>) -> Solved<N> {
        let mut s = self.solved.lock().unwrap_or_else(|e| e.into_inner());
        if s.valid && s.r == *r {
            return *s;
        }
        let warm = s.valid && s.conditioning > 0.0;
        let eval = |q: &SVector<f64, N>| self.chain.walk_and_jacobian::<N>(q);
        let (mut q, (mut walk, mut x, mut f), branch) = if warm {
            let ahead = s.f_inv * (r - s.r);
            let q = if ahead.amax() <= 0.25 {
                s.q + ahead
            } else {
                s.q
            };
            let at = eval(&q);
            if small_determinant(&at.2) * s.branch > 0.0 {
                (q, at, s.branch)
            } else {
                (s.q, eval(&s.q), s.branch)
            }
        } else {
            let at = eval(&self.home);
            let branch = small_determinant(&at.2).signum();
            (self.home, at, branch)
        };
        let scale = 1.0 + r.amax();
        let mut converged = false;
        for _ in 0..60 {
            let e = r - x;
            let residual = e.amax();
            if residual <= 1e-14 * scale {
                converged = true;
                break;
            }
            let Some(inv) = f.try_inverse() else {
                break;
            };
            let mut dq = inv * e;
            // A long step would jump branches: at most a quarter radian (or metre).
            let step = dq.amax();
            if step > 0.25 {
                dq *= 0.25 / step;
            }
            // Backtracking: a step must stay on the branch and shrink the residual
            // (near full stretch a whole Newton step would fold the elbow over).
            let mut accepted = false;
            for _ in 0..30 {
                let trial = q + dq;
                let (wt, xt, ft) = eval(&trial);
                if small_determinant(&ft) * branch > 0.0 && (r - xt).amax() < residual {
                    (q, walk, x, f) = (trial, wt, xt, ft);
                    accepted = true;
                    break;
                }
                dq *= 0.5;
            }
            if !accepted {
                converged = residual <= 1e-10 * scale;
                break;
            }
        }
        let mut out = Solved {
            r: *r,
            q,
            f_inv: SMatrix::zeros(),
            conditioning: 0.0,
            branch,
            valid: true,
            walk,
        };
        if let Some(inv) = f.try_inverse().filter(|_| converged) {
            out.f_inv = inv;
            out.conditioning = 1.0 / (f.norm() * inv.norm());
            if !out.conditioning.is_finite() {
                out.conditioning = 0.0;
            }
        }
        *s = out;
        out
    }

    /// The chain's walk at the joints `q` of `r`, the joint Jacobian `dq/dR`
    /// there and `q`, from one joint solve.
    pub(crate) fn joint_solution(
        &self,
        r: &SVector<f64, N>,
    ) -> (Walk<f64, N>, SMatrix<f64, N, N>, SVector<f64, N>) {
        let s = self.solve(r);
        (s.walk, s.f_inv, s.q)
    }

    /// The reciprocal condition of `F` at `r` (0 out of reach).
    pub fn conditioning(&self, r: &SVector<f64, N>) -> f64 {
        self.solve(r).conditioning
    }

    /// `D_i F^-1`: rows `j` and `k` of `F^-1`, divided by their advantages.
    #[inline]
    fn rows_of(&self, f_inv: &SMatrix<f64, N, N>, i: usize) -> SMatrix<f64, 2, N> {
        let c = &self.couplings[i];
        let mut out = SMatrix::<f64, 2, N>::zeros();
        for (row, (&j, &rho)) in c.joints.iter().zip(c.advantage.iter()).enumerate() {
            out.row_mut(row).copy_from(&(f_inv.row(j) / rho));
        }
        out
    }

    /// `T^T (dJ/dR) T = -F^-1 (T_q^T (d^2 f) T_q)`, `T_q = F^-1 T`.
    #[inline]
    fn second_of_l(&self, s: &Solved<N>, t: &SVector<f64, N>) -> SVector<f64, N> {
        let tq = s.f_inv * t;
        -(s.f_inv * self.chain.second_derivative::<N>(&s.q, &tq))
    }
}

impl<const N: usize, const C: usize> Clone for SerialArm<N, C> {
    fn clone(&self) -> Self {
        let s = *self.solved.lock().unwrap_or_else(|e| e.into_inner());
        SerialArm {
            chain: self.chain.clone(),
            couplings: self.couplings,
            home: self.home,
            solved: Mutex::new(s),
        }
    }
}

/// Two arms are the same cobot when their chains, networks and branches are;
/// the kept solution is not part of it.
impl<const N: usize, const C: usize> PartialEq for SerialArm<N, C> {
    fn eq(&self, other: &Self) -> bool {
        self.chain == other.chain && self.couplings == other.couplings && self.home == other.home
    }
}

impl<const N: usize, const C: usize> Architecture<N, C> for SerialArm<N, C> {
    const COORDINATES: [&'static str; N] = task_coordinates::<N>();
    const NAME: &'static str = "serial";
    const FRAME: BodyFrame = BodyFrame {
        heading: if N >= 3 { Some(N - 1) } else { None },
    };

    fn body(&self) -> super::Body {
        super::Body::Chain
    }

    fn joint_count(&self) -> usize {
        N
    }

    fn joint_angles(&self, r: &SVector<f64, N>, out: &mut Vec<f64>) {
        out.extend(self.joints(r).iter());
    }

    fn chain_points(&self, r: &SVector<f64, N>, out: &mut Vec<[f64; 2]>) {
        out.clear();
        let w = self.chain.walk::<f64>(&self.joints(r).into());
        out.extend(w.joint.iter().map(|p| [p[0], p[1]]));
        out.push([w.tip[0], w.tip[1]]);
    }

    fn cvts(&self) -> [Cvt; C] {
        [Cvt::Tetrahedral; C]
    }

    fn coupling_point(&self, r: &SVector<f64, N>, i: usize) -> Vector2<f64> {
        self.transmission(i) * self.joints(r)
    }

    fn coupling_jacobian(&self, r: &SVector<f64, N>, i: usize) -> SMatrix<f64, 2, N> {
        self.rows_of(&self.solve(r).f_inv, i)
    }

    fn coupling_quadratic(
        &self,
        r: &SVector<f64, N>,
        t: &SVector<f64, N>,
        i: usize,
    ) -> Vector2<f64> {
        self.transmission(i) * self.joint_quadratic(r, t)
    }

    fn coupling_jacobians(&self, r: &SVector<f64, N>) -> [SMatrix<f64, 2, N>; C] {
        let s = self.solve(r);
        std::array::from_fn(|i| self.rows_of(&s.f_inv, i))
    }

    fn coupling_quadratics(&self, r: &SVector<f64, N>, t: &SVector<f64, N>) -> [Vector2<f64>; C] {
        let l2 = self.joint_quadratic(r, t);
        std::array::from_fn(|i| self.transmission(i) * l2)
    }

    fn joint_conditioning(&self, r: &SVector<f64, N>) -> f64 {
        self.conditioning(r)
    }
}

impl<const N: usize, const C: usize> JointSpace<N, C, N> for SerialArm<N, C> {
    fn joints(&self, r: &SVector<f64, N>) -> SVector<f64, N> {
        self.solve(r).q
    }

    fn joint_jacobian(&self, r: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        self.solve(r).f_inv
    }

    fn joint_quadratic(&self, r: &SVector<f64, N>, t: &SVector<f64, N>) -> SVector<f64, N> {
        let s = self.solve(r);
        self.second_of_l(&s, t)
    }

    fn transmission(&self, i: usize) -> SMatrix<f64, 2, N> {
        let c = &self.couplings[i];
        let mut d = SMatrix::<f64, 2, N>::zeros();
        d[(0, c.joints[0])] = 1.0 / c.advantage[0];
        d[(1, c.joints[1])] = 1.0 / c.advantage[1];
        d
    }
}
