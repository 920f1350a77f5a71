//! The generic transformations of docs/theory.md sections 3 to 5, for any [`Architecture`]:
//! task -> coupling tangent (17) and curvature (18), coupling curvature -> steering
//! rates (22)/(26), and measured steering angles -> task tangent (28)-(31), with
//! the redundant (least-squares) case. The joint-space route (7), (9), (14), (15)
//! is here too, for architectures that define a joint space.

use super::{Architecture, JointSpace};
use crate::math::{null_vector, perp};
use nalgebra::{SMatrix, SVector, Vector2};

/// Below this coupling speed ratio `|J_i T|` a CVT is at its singularity (for a
/// wheel: it sits on the instantaneous centre of rotation) and its steering rate is
/// not defined.
pub const SINGULAR_COUPLING_SPEED: f64 = 1e-9;

/// The forward transformation's result: the allowed task direction (unit, sign not
/// yet fixed) and how well the CVTs agree on it.
#[derive(Clone, Copy, Debug)]
pub struct Forward<const N: usize> {
    pub direction: SVector<f64, N>,
    /// Smallest singular value of the stacked constraint rows: zero when the CVTs
    /// agree on one allowed motion (for Scooter: one centre of rotation).
    pub disagreement: f64,
    /// The next singular value: near zero when the CVTs leave more than one
    /// direction free (a degenerate configuration).
    pub margin: f64,
}

/// Steering rates per unit task pathlength, and whether any CVT was singular.
#[derive(Clone, Copy, Debug)]
pub struct SteeringRates<const C: usize> {
    pub per_length: SVector<f64, C>,
    /// Smallest `|J_i T|` over the CVTs.
    pub min_coupling_speed: f64,
    pub singular: bool,
}

/// The shared step of (7)/(9), (14)/(15) and (17)/(18): a curve's image has
/// velocity `w` and second derivative `a` with respect to the task pathlength; its
/// unit tangent is `w / |w|` and its curvature vector, with respect to its own
/// pathlength, `(I - t t^T) a / |w|^2`.
#[inline]
pub fn tangent_and_curvature<const M: usize>(
    w: &SVector<f64, M>,
    a: &SVector<f64, M>,
) -> (SVector<f64, M>, SVector<f64, M>) {
    let s2 = w.norm_squared();
    let t = w / s2.sqrt();
    (t, (a - t * t.dot(a)) / s2)
}

/// The generic kinematics every architecture gets.
pub trait Kinematics<const N: usize, const C: usize>: Architecture<N, C> {
    /// Coupling tangent `t_i = J_i T / |J_i T|` (17) and the ratio `|J_i T| = ds_i/ds`.
    #[inline]
    fn coupling_tangent(
        &self,
        r: &SVector<f64, N>,
        t: &SVector<f64, N>,
        i: usize,
    ) -> (Vector2<f64>, f64) {
        let w = self.coupling_jacobian(r, i) * t;
        let speed = w.norm();
        (w / speed, speed)
    }

    /// Coupling curvature vector `k_i n_i` (18).
    #[inline]
    fn coupling_curvature(
        &self,
        r: &SVector<f64, N>,
        t: &SVector<f64, N>,
        kn: &SVector<f64, N>,
        i: usize,
    ) -> Vector2<f64> {
        let ji = self.coupling_jacobian(r, i);
        tangent_and_curvature(&(ji * t), &(self.coupling_quadratic(r, t, i) + ji * kn)).1
    }

    /// Signed coupling curvature `k_i = (W t_i) . (k_i n_i)`.
    #[inline]
    fn coupling_signed_curvature(
        &self,
        r: &SVector<f64, N>,
        t: &SVector<f64, N>,
        kn: &SVector<f64, N>,
        i: usize,
    ) -> f64 {
        let (ti, _) = self.coupling_tangent(r, t, i);
        perp(&ti).dot(&self.coupling_curvature(r, t, kn, i))
    }

    /// Steering rates per unit task pathlength that realise the curvature `kN` while
    /// moving along `T`: `d phi_i / ds = k_i |J_i T| / (d beta/d phi)(phi_i)`, the
    /// pathlength form of (22) and (26). Multiply by `s_dot` for rates in time.
    fn steering_rates(
        &self,
        r: &SVector<f64, N>,
        t: &SVector<f64, N>,
        kn: &SVector<f64, N>,
        phi: &SVector<f64, C>,
    ) -> SteeringRates<C> {
        self.steering_rates_with(&self.coupling_jacobians(r), r, t, kn, phi)
    }

    /// [`Kinematics::steering_rates`] with the coupling Jacobians at `r` given.
    fn steering_rates_with(
        &self,
        jacobians: &[SMatrix<f64, 2, N>; C],
        r: &SVector<f64, N>,
        t: &SVector<f64, N>,
        kn: &SVector<f64, N>,
        phi: &SVector<f64, C>,
    ) -> SteeringRates<C> {
        let cvts = self.cvts();
        let quadratics = self.coupling_quadratics(r, t);
        let mut out = SVector::<f64, C>::zeros();
        let mut min_speed = f64::INFINITY;
        for i in 0..C {
            let ji = &jacobians[i];
            let w = ji * t;
            let s2 = w.norm_squared();
            let speed = s2.sqrt();
            min_speed = min_speed.min(speed);
            if speed < SINGULAR_COUPLING_SPEED {
                continue; // the rate is unbounded here; the caller reports it
            }
            // k_i |J_i T| = (W t_i) . (q_i + J_i kN) / |J_i T|^2 * |J_i T|: the projection of
            // (18) drops out because W t_i is orthogonal to t_i.
            let a = quadratics[i] + ji * kn;
            let k_times_speed = perp(&w).dot(&a) / s2;
            out[i] = k_times_speed / cvts[i].dbeta_dphi(phi[i]);
        }
        SteeringRates {
            per_length: out,
            min_coupling_speed: min_speed,
            singular: min_speed < SINGULAR_COUPLING_SPEED,
        }
    }

    /// The constraint rows `(W t_i(phi_i))^T J_i(R)` (28), stacked C x N.
    fn constraint_rows(&self, r: &SVector<f64, N>, phi: &SVector<f64, C>) -> SMatrix<f64, C, N> {
        let cvts = self.cvts();
        let jacobians = self.coupling_jacobians(r);
        let mut a = SMatrix::<f64, C, N>::zeros();
        for i in 0..C {
            let n = perp(&cvts[i].tangent(phi[i]));
            a.row_mut(i).copy_from(&(n.transpose() * jacobians[i]));
        }
        a
    }

    /// Forward transformation: measured steering angles -> allowed task direction
    /// (docs/theory.md section 5). The unit null vector of the constraint rows; least squares
    /// when there are more rows than `N - 1`.
    fn forward(&self, r: &SVector<f64, N>, phi: &SVector<f64, C>) -> Forward<N> {
        forward_of_rows(&self.constraint_rows(r, phi))
    }

    /// Steering angles that make `T` the allowed direction, each the one nearest to
    /// `current` modulo pi. CVTs at their singularity keep their current angle.
    fn steering_for(
        &self,
        r: &SVector<f64, N>,
        t: &SVector<f64, N>,
        current: &SVector<f64, C>,
    ) -> SVector<f64, C> {
        self.steering_for_with(&self.coupling_jacobians(r), t, current)
    }

    /// [`Kinematics::steering_for`] with the coupling Jacobians given.
    fn steering_for_with(
        &self,
        jacobians: &[SMatrix<f64, 2, N>; C],
        t: &SVector<f64, N>,
        current: &SVector<f64, C>,
    ) -> SVector<f64, C> {
        let cvts = self.cvts();
        let mut phi = *current;
        for i in 0..C {
            let w = jacobians[i] * t;
            if w.norm() >= SINGULAR_COUPLING_SPEED {
                phi[i] = cvts[i].nearest_angle_of(&w, current[i]);
            }
        }
        phi
    }
}

impl<A, const N: usize, const C: usize> Kinematics<N, C> for A where A: Architecture<N, C> {}

/// The forward transformation of constraint rows already stacked (28).
#[inline]
pub fn forward_of_rows<const N: usize, const C: usize>(rows: &SMatrix<f64, C, N>) -> Forward<N> {
    let nv = null_vector(rows);
    Forward {
        direction: nv.direction,
        disagreement: nv.smallest_singular_value,
        margin: nv.second_singular_value,
    }
}

/// Joint-space tangent `T_J` (7) and curvature `k_J N_J` (9).
pub fn joint_tangent_curvature<A, const N: usize, const C: usize, const J: usize>(
    arch: &A,
    r: &SVector<f64, N>,
    t: &SVector<f64, N>,
    kn: &SVector<f64, N>,
) -> (SVector<f64, J>, SVector<f64, J>)
where
    A: JointSpace<N, C, J>,
{
    let jac = arch.joint_jacobian(r);
    tangent_and_curvature(&(jac * t), &(arch.joint_quadratic(r, t) + jac * kn))
}

/// Coupling tangent (14) and curvature (15) from the joint-space ones.
pub fn coupling_from_joint<A, const N: usize, const C: usize, const J: usize>(
    arch: &A,
    i: usize,
    tj: &SVector<f64, J>,
    kjnj: &SVector<f64, J>,
) -> (Vector2<f64>, Vector2<f64>)
where
    A: JointSpace<N, C, J>,
{
    let d = arch.transmission(i);
    tangent_and_curvature(&(d * tj), &(d * kjnj))
}

/// Forward transformation from joint space (33): `T = J^-1 T_J / |J^-1 T_J|`, for
/// square joint Jacobians. `None` at a singular `J`.
pub fn task_tangent_from_joint<A, const N: usize, const C: usize>(
    arch: &A,
    r: &SVector<f64, N>,
    tj: &SVector<f64, N>,
) -> Option<SVector<f64, N>>
where
    A: JointSpace<N, C, N>,
{
    let inv = arch.joint_jacobian(r).try_inverse()?;
    let v = inv * tj;
    Some(v / v.norm())
}
