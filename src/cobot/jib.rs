//! The jib cobot (docs/theory.md section 7): a boom turning about a vertical pivot, a cart
//! sliding along it, and one tetrahedral CVT coupling the cart radius (through a
//! cable drive of ratio `rho`) to the boom angle.

use super::{Architecture, Cvt, JointSpace};
use nalgebra::{Matrix2, SMatrix, SVector, Vector2};

#[derive(Clone, Debug, PartialEq)]
pub struct Jib {
    /// Cable ratio: the CVT's first coupling coordinate is `r / rho`.
    pub rho: f64,
    /// Pivot position in the task plane.
    pub pivot: Vector2<f64>,
}

impl Default for Jib {
    fn default() -> Self {
        Jib {
            rho: 1.0,
            pivot: Vector2::zeros(),
        }
    }
}

impl Jib {
    #[inline]
    fn rel(&self, r: &SVector<f64, 2>) -> (f64, f64, f64) {
        let x = r[0] - self.pivot.x;
        let y = r[1] - self.pivot.y;
        (x, y, (x * x + y * y).sqrt())
    }

    /// Hessians `H_r` and `H_theta` of (46) at `r` (relative to the pivot).
    pub fn hessians(&self, r: &SVector<f64, 2>) -> (Matrix2<f64>, Matrix2<f64>) {
        let (x, y, rr) = self.rel(r);
        let r3 = rr * rr * rr;
        let r4 = r3 * rr;
        let hr = Matrix2::new(y * y, -x * y, -x * y, x * x) / r3;
        let ht = Matrix2::new(2.0 * x * y, y * y - x * x, y * y - x * x, -2.0 * x * y) / r4;
        (hr, ht)
    }
}

impl Architecture<2, 1> for Jib {
    const COORDINATES: [&'static str; 2] = ["x", "y"];
    const NAME: &'static str = "jib";

    fn body(&self) -> super::Body {
        super::Body::Boom {
            pivot: [self.pivot.x, self.pivot.y],
        }
    }

    fn cvts(&self) -> [Cvt; 1] {
        [Cvt::Tetrahedral]
    }

    fn coupling_point(&self, r: &SVector<f64, 2>, _i: usize) -> Vector2<f64> {
        let q = self.joints(r);
        Vector2::new(q[0] / self.rho, q[1])
    }

    fn coupling_jacobian(&self, r: &SVector<f64, 2>, _i: usize) -> SMatrix<f64, 2, 2> {
        self.transmission(0) * self.joint_jacobian(r)
    }

    fn coupling_quadratic(
        &self,
        r: &SVector<f64, 2>,
        t: &SVector<f64, 2>,
        _i: usize,
    ) -> Vector2<f64> {
        self.transmission(0) * self.joint_quadratic(r, t)
    }
}

impl JointSpace<2, 1, 2> for Jib {
    fn joints(&self, r: &SVector<f64, 2>) -> SVector<f64, 2> {
        let (x, y, rr) = self.rel(r);
        SVector::<f64, 2>::new(rr, y.atan2(x))
    }

    fn joint_jacobian(&self, r: &SVector<f64, 2>) -> SMatrix<f64, 2, 2> {
        let (x, y, rr) = self.rel(r);
        let r2 = rr * rr;
        Matrix2::new(x / rr, y / rr, -y / r2, x / r2)
    }

    fn joint_quadratic(&self, r: &SVector<f64, 2>, t: &SVector<f64, 2>) -> SVector<f64, 2> {
        let (hr, ht) = self.hessians(r);
        SVector::<f64, 2>::new(t.dot(&(hr * t)), t.dot(&(ht * t)))
    }

    fn transmission(&self, _i: usize) -> SMatrix<f64, 2, 2> {
        Matrix2::new(1.0 / self.rho, 0.0, 0.0, 1.0)
    }
}
