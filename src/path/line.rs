use super::{Path, PathPoint};
use nalgebra::SVector;

/// A straight line through `origin` along `direction`; `s = 0` at the origin.
#[derive(Clone, Debug)]
pub struct Line<const N: usize> {
    pub origin: SVector<f64, N>,
    pub direction: SVector<f64, N>,
}

impl<const N: usize> Line<N> {
    /// `None` when the direction is zero or not finite.
    pub fn new(origin: SVector<f64, N>, direction: SVector<f64, N>) -> Option<Self> {
        let n = direction.norm();
        (n > 0.0 && n.is_finite()).then(|| Line {
            origin,
            direction: direction / n,
        })
    }
}

impl<const N: usize> Path<N> for Line<N> {
    fn eval(&self, s: f64) -> PathPoint<N> {
        PathPoint {
            point: self.origin + self.direction * s,
            tangent: self.direction,
            curvature: SVector::zeros(),
        }
    }
    fn span(&self) -> Option<(f64, f64)> {
        None
    }
    fn closest(&self, r: &SVector<f64, N>, _hint: Option<f64>) -> f64 {
        (r - self.origin).dot(&self.direction)
    }
    fn max_curvature(&self) -> f64 {
        0.0
    }
}
