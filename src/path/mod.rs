//! Planned paths in task space, parameterised by their own pathlength `s`: each
//! gives the point `R_p(s)`, the unit tangent `T_p = dR_p/ds` and the curvature
//! vector `k_p N_p = dT_p/ds`, plus the closest point to a configuration.

mod contour;
mod helix;
mod line;
pub mod spline;

pub use contour::{Contour, ContourError, Nearest};
pub use helix::Helix;
pub use line::Line;
pub use spline::Spline;

use nalgebra::SVector;

#[derive(Clone, Copy, Debug)]
pub struct PathPoint<const N: usize> {
    pub point: SVector<f64, N>,
    pub tangent: SVector<f64, N>,
    pub curvature: SVector<f64, N>,
}

pub trait Path<const N: usize>: Send + Sync + std::fmt::Debug {
    /// Point, tangent and curvature at pathlength `s`. Defined for every real `s`:
    /// open paths continue straight beyond their ends.
    fn eval(&self, s: f64) -> PathPoint<N>;

    /// The pathlength range that is the planned path itself: `(0, L)` for an open
    /// path, `None` for an unbounded or periodic one.
    fn span(&self) -> Option<(f64, f64)>;

    /// The length of one lap of a closed path (a circle, a closed spline, a
    /// wall's contour); `None` for an open or unbounded one.
    fn period(&self) -> Option<f64> {
        None
    }

    /// Pathlength of the point closest to `r`. With a `hint`, the local minimum
    /// nearest to it (what a tracker wants); without, the global one.
    fn closest(&self, r: &SVector<f64, N>, hint: Option<f64>) -> f64;

    /// Largest curvature along the planned part (for validation and servo checks).
    fn max_curvature(&self) -> f64;

    /// A polyline of the planned part (for drawing), spacing at most `step`.
    fn polyline(&self, step: f64, default_span: (f64, f64)) -> Vec<SVector<f64, N>> {
        let (a, b) = self.span().unwrap_or(default_span);
        let n = (((b - a) / step).ceil() as usize).clamp(2, 100_000);
        (0..=n)
            .map(|k| self.eval(a + (b - a) * k as f64 / n as f64).point)
            .collect()
    }
}

/// Newton refinement of a closest-point pathlength: solves
/// `(R_p(s) - r) . T_p(s) = 0`, whose derivative is `1 + (R_p - r) . k_p N_p`.
pub(crate) fn refine_closest<const N: usize, P: Path<N> + ?Sized>(
    path: &P,
    r: &SVector<f64, N>,
    mut s: f64,
) -> f64 {
    for _ in 0..30 {
        let p = path.eval(s);
        let d = p.point - r;
        let g = d.dot(&p.tangent);
        let h = 1.0 + d.dot(&p.curvature);
        // Where the second derivative is not positive Newton would climb: take a
        // gradient step instead.
        let step = if h > 0.1 { g / h } else { g };
        s -= step;
        if step.abs() < 1e-14 * (1.0 + s.abs()) {
            break;
        }
    }
    s
}

/// Global closest point by dense sampling of `[a, b]`, then Newton.
pub(crate) fn closest_by_sampling<const N: usize, P: Path<N> + ?Sized>(
    path: &P,
    r: &SVector<f64, N>,
    a: f64,
    b: f64,
    samples: usize,
) -> f64 {
    let mut best = (f64::INFINITY, a);
    for k in 0..=samples {
        let s = a + (b - a) * k as f64 / samples as f64;
        let d = (path.eval(s).point - r).norm_squared();
        if d < best.0 {
            best = (d, s);
        }
    }
    refine_closest(path, r, best.1)
}

#[cfg(test)]
pub(crate) mod testing {
    use super::*;

    /// Checks tangent and curvature against central differences of the point, and
    /// unit speed (arclength parameterisation), at `s`.
    pub fn check_differential<const N: usize>(path: &dyn Path<N>, s: f64, tol: f64) {
        let h = 1e-4;
        let p = path.eval(s);
        let pp = path.eval(s + h);
        let pm = path.eval(s - h);
        let t_fd = (pp.point - pm.point) / (2.0 * h);
        let k_fd = (pp.point - 2.0 * p.point + pm.point) / (h * h);
        assert!(
            (p.tangent.norm() - 1.0).abs() < 1e-12,
            "tangent not unit at s={s}"
        );
        assert!(
            (t_fd - p.tangent).norm() < tol,
            "tangent at s={s}: {} vs {}",
            p.tangent,
            t_fd
        );
        assert!(
            (k_fd - p.curvature).norm() < tol * 10.0,
            "curvature at s={s}: {} vs {}",
            p.curvature,
            k_fd
        );
        assert!(
            p.curvature.dot(&p.tangent).abs() < 1e-9,
            "curvature not normal at s={s}"
        );
    }
}
