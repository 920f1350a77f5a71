//! The unit null direction of a stack of constraint rows and its smallest
//! singular value: closed forms for the shapes the cobots have, Jacobi otherwise.

use nalgebra::{SMatrix, SVector, Vector3};

/// Result of [`null_vector`]: the unit null direction of a stack of constraint rows
/// and the smallest singular value (zero when the rows agree exactly).
#[derive(Clone, Copy, Debug)]
pub struct NullVector<const N: usize> {
    pub direction: SVector<f64, N>,
    pub smallest_singular_value: f64,
    pub second_singular_value: f64,
}

/// Right singular vector of the smallest singular value of the `C x N` matrix `a`,
/// allocating nothing. The shapes the cobots have get closed forms: one row in the
/// plane, two rows in space (the cross product), three rows in space that agree to
/// `1e-6` of the second singular value (the adjugate, one power step). Everything
/// else, and whatever those refuse, goes to [`jacobi_null_vector`].
pub fn null_vector<const C: usize, const N: usize>(a: &SMatrix<f64, C, N>) -> NullVector<N> {
    // One row in the plane (the jib): the null vector is the row turned a quarter,
    // exactly, with no disagreement by construction. Jacobi's rotations there never
    // meet their relative test and grind down to subnormal numbers.
    if C == 1 && N == 2 {
        let (x, y) = (a[(0, 0)], a[(0, 1)]);
        let norm = x.hypot(y);
        if norm > 0.0 {
            let mut direction = SVector::<f64, N>::zeros();
            direction[0] = -y / norm;
            direction[1] = x / norm;
            return NullVector {
                direction,
                smallest_singular_value: 0.0,
                second_singular_value: norm,
            };
        }
    }
    if N == 3 && (C == 2 || C == 3) {
        let row = |i: usize| Vector3::new(a[(i, 0)], a[(i, 1)], a[(i, 2)]);
        let found = if C == 2 {
            null_vector_2x3(&row(0), &row(1))
        } else {
            null_vector_3x3(&[row(0), row(1), row(2)])
        };
        if let Some((d, smallest, second)) = found {
            let mut direction = SVector::<f64, N>::zeros();
            direction.copy_from_slice(d.as_slice());
            return NullVector {
                direction,
                smallest_singular_value: smallest,
                second_singular_value: second,
            };
        }
    }
    if N == 4 && C == 3 {
        let row = |i: usize| [a[(i, 0)], a[(i, 1)], a[(i, 2)], a[(i, 3)]];
        if let Some((d, second)) = null_vector_3x4(&[row(0), row(1), row(2)]) {
            let mut direction = SVector::<f64, N>::zeros();
            direction.copy_from_slice(&d);
            return NullVector {
                direction,
                smallest_singular_value: 0.0,
                second_singular_value: second,
            };
        }
    }
    jacobi_null_vector(a)
}

/// Three rows in four dimensions (a four-joint arm's CVTs): the generalised cross
/// product, each component the signed 3 x 3 minor without its column, is the null
/// vector, exactly. The second singular value is the square root of the smallest
/// eigenvalue of the rows' Gram matrix `G`, whose determinant is the product's
/// squared length (Cauchy-Binet): Newton's method on its characteristic cubic from
/// zero, which is concave and rising up to that root, so the steps approach it
/// from below and never pass it. Rows within `1e-4 |A|` of rank two are
/// refused (Jacobi then), where the minors' cancellation would show.
fn null_vector_3x4(r: &[[f64; 4]; 3]) -> Option<([f64; 4], f64)> {
    let minor = |skip: usize| {
        let c: [usize; 3] = match skip {
            0 => [1, 2, 3],
            1 => [0, 2, 3],
            2 => [0, 1, 3],
            _ => [0, 1, 2],
        };
        let m = |i: usize, j: usize| r[i][c[j]];
        m(0, 0) * (m(1, 1) * m(2, 2) - m(1, 2) * m(2, 1))
            - m(0, 1) * (m(1, 0) * m(2, 2) - m(1, 2) * m(2, 0))
            + m(0, 2) * (m(1, 0) * m(2, 1) - m(1, 1) * m(2, 0))
    };
    let n = [minor(0), -minor(1), minor(2), -minor(3)];
    let det = n.iter().map(|x| x * x).sum::<f64>();
    if !(det > 0.0 && det.is_finite()) {
        return None;
    }
    let len = det.sqrt();
    let dot = |a: &[f64; 4], b: &[f64; 4]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let g = [
        [dot(&r[0], &r[0]), dot(&r[0], &r[1]), dot(&r[0], &r[2])],
        [0.0, dot(&r[1], &r[1]), dot(&r[1], &r[2])],
        [0.0, 0.0, dot(&r[2], &r[2])],
    ];
    let trace = g[0][0] + g[1][1] + g[2][2];
    let pairs = g[0][0] * g[1][1] - g[0][1] * g[0][1] + g[0][0] * g[2][2] - g[0][2] * g[0][2]
        + g[1][1] * g[2][2]
        - g[1][2] * g[1][2];
    let mut x: f64 = 0.0;
    for _ in 0..60 {
        let p = ((x - trace) * x + pairs) * x - det;
        let dp = (3.0 * x - 2.0 * trace) * x + pairs;
        if !(dp > 0.0) {
            break;
        }
        let step = -p / dp;
        x += step;
        if !(step > 1e-15 * x) {
            break;
        }
    }
    let second = x.max(0.0).sqrt();
    // The minors cancel as the rows near a plane: the residual grows as
    // `|A|^3 / (s1 s2 s3)`. Rows within 1e-4 of it go to Jacobi.
    if !(second > 1e-4 * trace.sqrt()) {
        return None;
    }
    Some((n.map(|v| v / len), second))
}

/// Two rows in space: their cross product is the null vector, exactly. The second
/// singular value is the smaller one of the rows' 2 x 2 Gram matrix, whose
/// determinant is `|r0 x r1|^2` (Lagrange's identity).
fn null_vector_2x3(r0: &Vector3<f64>, r1: &Vector3<f64>) -> Option<(Vector3<f64>, f64, f64)> {
    let c = r0.cross(r1);
    let det = c.norm_squared();
    if !(det > 0.0) {
        return None;
    }
    let trace = r0.norm_squared() + r1.norm_squared();
    Some((c / det.sqrt(), 0.0, smaller_of_pair(trace, det)))
}

/// `sigma_2` from the sum `s = sigma_1^2 + sigma_2^2` and the product
/// `p = sigma_1^2 sigma_2^2`: the smaller root of `x^2 - s x + p`, in the form that
/// does not cancel.
#[inline]
fn smaller_of_pair(s: f64, p: f64) -> f64 {
    let p = p.max(0.0);
    (2.0 * p / (s + (s * s - 4.0 * p).max(0.0).sqrt())).sqrt()
}

/// Three rows that (nearly) agree on one direction. The columns of the adjugate are
/// the cross products of row pairs, `adj A = V diag(s2 s3, s1 s3, s1 s2) U^T` up to
/// sign, so its largest column is the null direction `v3` polluted by `s3 / s2`;
/// one power step with `adj adj^T` cuts that to `(s3 / s2)^3`. When the rows
/// disagree by more than `1e-6 s2`, or leave more than one direction free, the
/// caller falls back to Jacobi.
fn null_vector_3x3(r: &[Vector3<f64>; 3]) -> Option<(Vector3<f64>, f64, f64)> {
    let adj = [r[1].cross(&r[2]), r[2].cross(&r[0]), r[0].cross(&r[1])];
    let n2 = [
        adj[0].norm_squared(),
        adj[1].norm_squared(),
        adj[2].norm_squared(),
    ];
    let k = if n2[0] >= n2[1] && n2[0] >= n2[2] {
        0
    } else if n2[1] >= n2[2] {
        1
    } else {
        2
    };
    if !(n2[k] > 0.0) {
        return None;
    }
    let c = adj[k];
    let v = adj[0] * adj[0].dot(&c) + adj[1] * adj[1].dot(&c) + adj[2] * adj[2].dot(&c);
    let v = v / v.norm();
    let smallest = Vector3::new(r[0].dot(&v), r[1].dot(&v), r[2].dot(&v)).norm();
    // Invariants: |A|_F^2 = sum s_i^2 and |adj A|_F^2 = sum of the pairs' products.
    let frobenius = r[0].norm_squared() + r[1].norm_squared() + r[2].norm_squared();
    let s3 = smallest * smallest;
    let sum = frobenius - s3;
    let second = smaller_of_pair(sum, n2[0] + n2[1] + n2[2] - s3 * sum);
    if !(smallest <= 1e-6 * second) {
        return None;
    }
    Some((v, smallest, second))
}

/// [`null_vector`] by one-sided (Hestenes) Jacobi SVD alone: any shape, the
/// reference the closed forms are tested against, and their fallback. It has the
/// high relative accuracy of Jacobi methods, so the residual of rows that agree
/// exactly is at rounding level. For `C < N` the missing rows are zero, which the
/// algorithm handles naturally (zero columns pair with zero singular values).
pub fn jacobi_null_vector<const C: usize, const N: usize>(a: &SMatrix<f64, C, N>) -> NullVector<N> {
    let mut u = *a; // columns are rotated until mutually orthogonal
    let mut v = SMatrix::<f64, N, N>::identity();
    for _sweep in 0..30 {
        let mut rotated = false;
        for p in 0..N {
            for q in (p + 1)..N {
                let alpha = u.column(p).norm_squared();
                let beta = u.column(q).norm_squared();
                let gamma = u.column(p).dot(&u.column(q));
                if gamma.abs() <= 1e-300 || gamma.abs() <= f64::EPSILON * (alpha * beta).sqrt() {
                    continue;
                }
                rotated = true;
                let zeta = (beta - alpha) / (2.0 * gamma);
                let t = zeta.signum() / (zeta.abs() + (1.0 + zeta * zeta).sqrt());
                let t = if zeta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (1.0 + t * t).sqrt();
                let s = c * t;
                for k in 0..C {
                    let up = u[(k, p)];
                    let uq = u[(k, q)];
                    u[(k, p)] = c * up - s * uq;
                    u[(k, q)] = s * up + c * uq;
                }
                for k in 0..N {
                    let vp = v[(k, p)];
                    let vq = v[(k, q)];
                    v[(k, p)] = c * vp - s * vq;
                    v[(k, q)] = s * vp + c * vq;
                }
            }
        }
        if !rotated {
            break;
        }
    }
    let mut sigma = [0.0; N];
    for (j, s) in sigma.iter_mut().enumerate() {
        *s = u.column(j).norm();
    }
    let mut smallest = 0;
    for j in 1..N {
        if sigma[j] < sigma[smallest] {
            smallest = j;
        }
    }
    let second = (0..N)
        .filter(|&j| j != smallest)
        .map(|j| sigma[j])
        .fold(f64::INFINITY, f64::min);
    NullVector {
        direction: v.column(smallest).into_owned(),
        smallest_singular_value: sigma[smallest],
        second_singular_value: second,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::tests::lcg;
    use nalgebra::{Matrix1x2, Matrix2x3, Matrix3};

    #[test]
    fn null_vector_of_one_row_in_the_plane_is_the_cofactor() {
        let a = Matrix1x2::new(0.3, -1.7);
        let n = null_vector(&a);
        let cof = nalgebra::Vector2::new(1.7, 0.3).normalize();
        assert!((n.direction.dot(&cof).abs() - 1.0).abs() < 1e-15);
        assert!(n.smallest_singular_value < 1e-15);
    }

    #[test]
    fn null_vector_of_two_rows_in_space_is_the_cross_product() {
        let a = Matrix2x3::new(0.2, -1.0, 0.7, 1.3, 0.4, -0.9);
        let n = null_vector(&a);
        let r0 = a.row(0).transpose();
        let r1 = a.row(1).transpose();
        let cross = r0.cross(&r1).normalize();
        assert!((n.direction.dot(&cross).abs() - 1.0).abs() < 1e-14);
        assert!(n.smallest_singular_value < 1e-14);
    }

    #[test]
    fn smallest_singular_value_matches_nalgebra_svd() {
        let a = Matrix3::new(0.2, -1.0, 0.7, 1.3, 0.4, -0.9, 1.5, -0.6, -0.2);
        let n = null_vector(&a);
        let svd = a.svd(false, true);
        let min = svd.singular_values.min();
        assert!((n.smallest_singular_value - min).abs() < 1e-13);
        let residual = (a * n.direction).norm();
        assert!((residual - min).abs() < 1e-13);
    }

    /// The closed forms against Jacobi on rows that agree to `1e-16 .. 1e-3` of their
    /// scale (Scooter's wheels, from rounding up to a model that disagrees): the
    /// direction to 1e-13 (sign free), both singular values to 1e-13 of the norm,
    /// and how many cases each path took.
    #[test]
    fn closed_forms_match_jacobi() {
        let mut seed = 7;
        let (mut closed, mut fell_back) = (0, 0);
        for case in 0..3000 {
            let v = Vector3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed)).normalize();
            let mut a = Matrix3::zeros();
            let spread = 10f64.powf(-16.0 + 13.0 * (case % 14) as f64 / 13.0);
            for i in 0..3 {
                let r = Vector3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed));
                let r = r - v * v.dot(&r) + v * (spread * lcg(&mut seed));
                a.set_row(i, &r.transpose());
            }
            let fast = null_vector(&a);
            let slow = jacobi_null_vector(&a);
            let norm = a.norm();
            assert!(
                (fast.direction.dot(&slow.direction).abs() - 1.0).abs() < 1e-13,
                "case {case}: {fast:?} vs {slow:?}"
            );
            assert!(
                (fast.smallest_singular_value - slow.smallest_singular_value).abs() < 1e-13 * norm
            );
            assert!((fast.second_singular_value - slow.second_singular_value).abs() < 1e-13 * norm);
            let took_closed = null_vector_3x3(&[
                a.row(0).transpose(),
                a.row(1).transpose(),
                a.row(2).transpose(),
            ])
            .is_some();
            // The rule, judged on Jacobi's values (away from the boundary).
            let ratio = slow.smallest_singular_value / slow.second_singular_value;
            if !(0.99e-6..1.01e-6).contains(&ratio) {
                assert_eq!(took_closed, ratio <= 1e-6, "case {case}: ratio {ratio:e}");
            }
            if took_closed {
                closed += 1;
            } else {
                fell_back += 1;
            }
            // Two of the rows, as a 2 x 3 (a serial arm's shape): the cross product.
            let b = a.fixed_rows::<2>(0).into_owned();
            let fast = null_vector(&b);
            let slow = jacobi_null_vector(&b);
            assert!((fast.direction.dot(&slow.direction).abs() - 1.0).abs() < 1e-13);
            assert!(slow.smallest_singular_value < 1e-13 * norm);
            assert!((fast.second_singular_value - slow.second_singular_value).abs() < 1e-13 * norm);
        }
        // Spreads 1e-16 to 1e-7 mostly take the closed form, 1e-6 and wider fall back.
        assert_eq!(closed + fell_back, 3000);
        assert!(
            closed > 2000 && fell_back > 500,
            "{closed} closed, {fell_back} fell back"
        );
    }

    /// Three rows in four dimensions (a four-joint arm's CVT rows): the generalised
    /// cross product against Jacobi, on 2000 random stacks whose third row ranges
    /// from independent to within 1e-12 of the plane of the other two (those
    /// within 1e-4 take Jacobi).
    #[test]
    fn three_rows_in_four_dimensions_match_jacobi() {
        let mut seed = 19;
        let (mut compared, mut closed) = (0, 0);
        for case in 0..2000 {
            let mut a = SMatrix::<f64, 3, 4>::from_fn(|_, _| lcg(&mut seed));
            let near = 10f64.powf(-12.0 + 12.0 * (case % 13) as f64 / 12.0);
            let (x, y) = (lcg(&mut seed), lcg(&mut seed));
            let mixed = a.row(0) * x + a.row(1) * y;
            let third = mixed + a.row(2) * near;
            a.set_row(2, &third);
            let fast = null_vector(&a);
            let slow = jacobi_null_vector(&a);
            let norm = a.norm();
            // The null direction is as well defined as the gap to the next singular
            // value: rounding moves it by about 1e-16 |A| / sigma_3.
            let angle = (fast.direction - slow.direction)
                .norm()
                .min((fast.direction + slow.direction).norm());
            assert!(
                angle < 1e-14 * norm / slow.second_singular_value,
                "case {case}: {fast:?} vs {slow:?}"
            );
            assert!((a * fast.direction).norm() < 1e-12 * norm, "case {case}");
            let rows = |i: usize| [a[(i, 0)], a[(i, 1)], a[(i, 2)], a[(i, 3)]];
            let took = null_vector_3x4(&[rows(0), rows(1), rows(2)]).is_some();
            let ratio = slow.second_singular_value / norm;
            if !(0.5e-4..2e-4).contains(&ratio) {
                assert_eq!(took, ratio > 1e-4, "case {case}: {ratio:e}");
            }
            closed += took as usize;
            assert!(
                (fast.second_singular_value - slow.second_singular_value).abs() < 1e-12 * norm,
                "case {case}: {} vs {}",
                fast.second_singular_value,
                slow.second_singular_value
            );
            compared += 1;
        }
        assert_eq!(compared, 2000);
        // The spreads 1e-3 to 1 (4 of the 13) take the closed form.
        assert!(
            (500..750).contains(&closed),
            "{closed} took the closed form"
        );
    }
}
