//! Scooter (docs/theory.md section 7): a chassis with pose `R = [x, y, theta]` on three
//! steered wheels at chassis-fixed points `(l_i1, l_i2)`. Joint space stacks the
//! three wheel contact points; coupling space `i` is wheel `i`'s point.

use super::{Architecture, Cvt, JointSpace};
use nalgebra::{SMatrix, SVector, Vector2};

#[derive(Clone, Debug, PartialEq)]
pub struct Scooter {
    /// Wheel contact points in the chassis frame, metres.
    pub wheels: [Vector2<f64>; 3],
}

impl Default for Scooter {
    /// An equilateral triangle of wheels 0.25 m from the chassis reference point.
    fn default() -> Self {
        let at = |deg: f64| {
            let a = deg.to_radians();
            Vector2::new(0.25 * a.cos(), 0.25 * a.sin())
        };
        Scooter {
            wheels: [at(0.0), at(120.0), at(240.0)],
        }
    }
}

impl Architecture<3, 3> for Scooter {
    const COORDINATES: [&'static str; 3] = ["x", "y", "theta"];
    const NAME: &'static str = "scooter";
    const FRAME: super::BodyFrame = super::BodyFrame { heading: Some(2) };

    /// The chassis: the wheel triangle.
    fn body(&self) -> super::Body {
        super::Body::Chassis {
            outline: self.wheels.iter().map(|w| [w.x, w.y]).collect(),
        }
    }

    fn cvts(&self) -> [Cvt; 3] {
        [Cvt::Wheel; 3]
    }

    fn coupling_point(&self, r: &SVector<f64, 3>, i: usize) -> Vector2<f64> {
        let (s, c) = r[2].sin_cos();
        let l = self.wheels[i];
        Vector2::new(r[0] + l.x * c - l.y * s, r[1] + l.x * s + l.y * c) // (47)
    }

    fn coupling_jacobian(&self, r: &SVector<f64, 3>, i: usize) -> SMatrix<f64, 2, 3> {
        wheel_jacobian(&self.wheels[i], r[2].sin_cos())
    }

    fn coupling_quadratic(
        &self,
        r: &SVector<f64, 3>,
        t: &SVector<f64, 3>,
        i: usize,
    ) -> Vector2<f64> {
        wheel_quadratic(&self.wheels[i], r[2].sin_cos(), t[2])
    }

    fn coupling_jacobians(&self, r: &SVector<f64, 3>) -> [SMatrix<f64, 2, 3>; 3] {
        let sc = r[2].sin_cos();
        self.wheels.map(|l| wheel_jacobian(&l, sc))
    }

    fn coupling_quadratics(&self, r: &SVector<f64, 3>, t: &SVector<f64, 3>) -> [Vector2<f64>; 3] {
        let sc = r[2].sin_cos();
        self.wheels.map(|l| wheel_quadratic(&l, sc, t[2]))
    }
}

/// (49) for the wheel at chassis point `l`, given `(sin theta, cos theta)`.
#[inline]
fn wheel_jacobian(l: &Vector2<f64>, (s, c): (f64, f64)) -> SMatrix<f64, 2, 3> {
    SMatrix::<f64, 2, 3>::new(1.0, 0.0, -l.x * s - l.y * c, 0.0, 1.0, l.x * c - l.y * s)
}

/// (50): the Hessians are diag(0, 0, h), so `T^T H T = h * T_theta^2`.
#[inline]
fn wheel_quadratic(l: &Vector2<f64>, (s, c): (f64, f64), t_theta: f64) -> Vector2<f64> {
    let w2 = t_theta * t_theta;
    Vector2::new((-l.x * c + l.y * s) * w2, (-l.x * s - l.y * c) * w2)
}

impl JointSpace<3, 3, 6> for Scooter {
    fn joints(&self, r: &SVector<f64, 3>) -> SVector<f64, 6> {
        let mut q = SVector::<f64, 6>::zeros();
        for i in 0..3 {
            q.fixed_rows_mut::<2>(2 * i)
                .copy_from(&self.coupling_point(r, i));
        }
        q
    }

    fn joint_jacobian(&self, r: &SVector<f64, 3>) -> SMatrix<f64, 6, 3> {
        let mut j = SMatrix::<f64, 6, 3>::zeros();
        for i in 0..3 {
            j.fixed_rows_mut::<2>(2 * i)
                .copy_from(&self.coupling_jacobian(r, i));
        }
        j
    }

    fn joint_quadratic(&self, r: &SVector<f64, 3>, t: &SVector<f64, 3>) -> SVector<f64, 6> {
        let mut h = SVector::<f64, 6>::zeros();
        for i in 0..3 {
            h.fixed_rows_mut::<2>(2 * i)
                .copy_from(&self.coupling_quadratic(r, t, i));
        }
        h
    }

    fn transmission(&self, i: usize) -> SMatrix<f64, 2, 6> {
        let mut d = SMatrix::<f64, 2, 6>::zeros();
        d[(0, 2 * i)] = 1.0;
        d[(1, 2 * i + 1)] = 1.0;
        d
    }
}
