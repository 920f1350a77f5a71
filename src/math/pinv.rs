//! The pseudo-inverse of a symmetric positive semi-definite matrix.

use nalgebra::SMatrix;

/// Pseudo-inverse of a symmetric positive semi-definite matrix by cyclic Jacobi
/// eigen-decomposition; eigenvalues below `1e-12` of the largest count as zero.
/// Allocation-free, any size.
pub fn sym_pinv<const C: usize>(k: &SMatrix<f64, C, C>) -> SMatrix<f64, C, C> {
    let mut a = *k;
    let mut v = SMatrix::<f64, C, C>::identity();
    for _sweep in 0..50 {
        let mut off = 0.0;
        for p in 0..C {
            for q in (p + 1)..C {
                off += a[(p, q)] * a[(p, q)];
            }
        }
        if off <= 1e-30 * (a.norm_squared() + 1e-300) {
            break;
        }
        for p in 0..C {
            for q in (p + 1)..C {
                if a[(p, q)] == 0.0 {
                    continue;
                }
                let theta = (a[(q, q)] - a[(p, p)]) / (2.0 * a[(p, q)]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for r in 0..C {
                    let (arp, arq) = (a[(r, p)], a[(r, q)]);
                    a[(r, p)] = c * arp - s * arq;
                    a[(r, q)] = s * arp + c * arq;
                }
                for r in 0..C {
                    let (apr, aqr) = (a[(p, r)], a[(q, r)]);
                    a[(p, r)] = c * apr - s * aqr;
                    a[(q, r)] = s * apr + c * aqr;
                }
                for r in 0..C {
                    let (vrp, vrq) = (v[(r, p)], v[(r, q)]);
                    v[(r, p)] = c * vrp - s * vrq;
                    v[(r, q)] = s * vrp + c * vrq;
                }
            }
        }
    }
    let largest = (0..C).map(|i| a[(i, i)].abs()).fold(0.0, f64::max);
    let mut out = SMatrix::<f64, C, C>::zeros();
    for i in 0..C {
        let e = a[(i, i)];
        if e > 1e-12 * largest && e > 0.0 {
            let col = v.column(i);
            out += col * col.transpose() / e;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3;

    #[test]
    fn pinv_of_a_rank_two_matrix_satisfies_the_penrose_conditions() {
        let b = SMatrix::<f64, 3, 2>::new(1.0, 0.5, -0.3, 2.0, 0.7, -1.1);
        let k: Matrix3<f64> = b * b.transpose();
        let p = sym_pinv(&k);
        assert!((k * p * k - k).norm() < 1e-12);
        assert!((p * k * p - p).norm() < 1e-12);
        let full = Matrix3::new(4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0);
        assert!((sym_pinv(&full) * full - Matrix3::identity()).norm() < 1e-12);
    }
}
