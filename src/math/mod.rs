//! The numbers the kinematics, the controller and the plant share: small f64
//! helpers here (the paper's rotation `W`, angles that wrap, a direction kept
//! continuous), and in rooms of their own the null vector of a stack of
//! constraint rows ([`null_vector`]), the pseudo-inverse of a symmetric matrix
//! ([`sym_pinv`]) and the hyper-dual numbers of second derivatives
//! ([`hyper_dual`]).

pub mod hyper_dual;
mod null_vector;
mod pinv;

pub use null_vector::{jacobi_null_vector, null_vector, NullVector};
pub use pinv::sym_pinv;

use nalgebra::{SMatrix, SVector, Vector2};

/// The 90 degree counter-clockwise rotation `W = [[0, -1], [1, 0]]` of the paper.
#[inline]
pub fn perp(v: &Vector2<f64>) -> Vector2<f64> {
    Vector2::new(-v.y, v.x)
}

/// The planar cross product `a x b` (the z component).
#[inline]
pub fn cross2(a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
    a.x * b.y - a.y * b.x
}

/// The rotation about z of a body kept in the floor plane (its only rotation), in
/// (-pi, pi].
#[inline]
pub fn yaw(q: &rapier3d_f64::math::Rotation) -> f64 {
    (2.0 * (q.w * q.z + q.x * q.y)).atan2(1.0 - 2.0 * (q.y * q.y + q.z * q.z))
}

/// `direction` with the sign that continues `heading`: a null vector's sign is
/// arbitrary, the motion's is not.
#[inline]
pub fn continuing<const N: usize>(
    direction: &SVector<f64, N>,
    heading: &SVector<f64, N>,
) -> SVector<f64, N> {
    if direction.dot(heading) < 0.0 {
        -direction
    } else {
        *direction
    }
}

/// The convex hull of planar points, counter-clockwise from the leftmost
/// (then lowest), without collinear points (Andrew's monotone chain).
pub fn convex_hull(points: &[Vector2<f64>]) -> Vec<Vector2<f64>> {
    let mut p: Vec<Vector2<f64>> = points.to_vec();
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let turn = |o: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>| cross2(&(a - o), &(b - o));
    let mut hull: Vec<Vector2<f64>> = Vec::with_capacity(2 * p.len());
    for pass in [p.clone(), p.iter().rev().copied().collect()] {
        let floor = hull.len();
        for q in pass {
            while hull.len() >= floor + 2
                && turn(&hull[hull.len() - 2], &hull[hull.len() - 1], &q) <= 1e-12
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    hull
}

/// Wraps an angle to (-pi, pi].
#[inline]
pub fn wrap_pi(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    // `%` is exact and returns `a` itself below the period: skip the slow fmod.
    let mut w = if a.abs() < two_pi { a } else { a % two_pi };
    if w > std::f64::consts::PI {
        w -= two_pi;
    } else if w <= -std::f64::consts::PI {
        w += two_pi;
    }
    w
}

/// Wraps an angle difference to (-pi/2, pi/2]: a CVT's line of motion has period pi.
#[inline]
pub fn wrap_half_pi(a: f64) -> f64 {
    let pi = std::f64::consts::PI;
    let mut w = if a.abs() < pi { a } else { a % pi };
    if w > pi / 2.0 {
        w -= pi;
    } else if w <= -pi / 2.0 {
        w += pi;
    }
    w
}

/// The determinant of a square matrix of size 1 to 4 (an arm's `F`), by
/// cofactors, with no trait bounds on `N`; NaN for larger sizes.
pub fn small_determinant<const N: usize>(m: &SMatrix<f64, N, N>) -> f64 {
    let d2 = |a: usize, b: usize, c: usize, d: usize| m[(a, c)] * m[(b, d)] - m[(a, d)] * m[(b, c)];
    let d3 = |r: [usize; 3], c: [usize; 3]| {
        m[(r[0], c[0])] * d2(r[1], r[2], c[1], c[2]) - m[(r[0], c[1])] * d2(r[1], r[2], c[0], c[2])
            + m[(r[0], c[2])] * d2(r[1], r[2], c[0], c[1])
    };
    match N {
        1 => m[(0, 0)],
        2 => d2(0, 1, 0, 1),
        3 => d3([0, 1, 2], [0, 1, 2]),
        4 => {
            let rows = [1, 2, 3];
            m[(0, 0)] * d3(rows, [1, 2, 3]) - m[(0, 1)] * d3(rows, [0, 2, 3])
                + m[(0, 2)] * d3(rows, [0, 1, 3])
                - m[(0, 3)] * d3(rows, [0, 1, 2])
        }
        _ => f64::NAN,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator in [-1, 1), so the cases are the same every
    /// run (the tests of every math room draw from it).
    pub(super) fn lcg(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    #[test]
    fn small_determinants_match_nalgebra() {
        let mut seed = 23;
        for _ in 0..100 {
            let a2 = SMatrix::<f64, 2, 2>::from_fn(|_, _| lcg(&mut seed));
            let a3 = SMatrix::<f64, 3, 3>::from_fn(|_, _| lcg(&mut seed));
            let a4 = SMatrix::<f64, 4, 4>::from_fn(|_, _| lcg(&mut seed));
            assert!((small_determinant(&a2) - a2.determinant()).abs() < 1e-14);
            assert!((small_determinant(&a3) - a3.determinant()).abs() < 1e-14);
            assert!((small_determinant(&a4) - a4.determinant()).abs() < 1e-13);
        }
    }

    #[test]
    fn wraps() {
        assert!((wrap_pi(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_half_pi(3.0) - (3.0 - std::f64::consts::PI)).abs() < 1e-12);
    }
}
