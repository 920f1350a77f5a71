use super::{closest_by_sampling, refine_closest, Path, PathPoint};
use nalgebra::SVector;

/// Gauss-Legendre nodes and weights on [0, 1] (8 points): exact for polynomials of
/// degree 15, and the speed of a cubic is smooth, so segment lengths are accurate
/// to rounding for reasonable waypoints.
#[allow(clippy::excessive_precision)] // the published 17-digit values
const GL_X: [f64; 8] = [
    0.019855071751231856,
    0.10166676129318664,
    0.2372337950418355,
    0.4082826787521751,
    0.5917173212478249,
    0.7627662049581645,
    0.8983332387068134,
    0.9801449282487681,
];
/// Parameter sub-intervals per segment in the arclength table.
const SUB: usize = 16;

#[allow(clippy::excessive_precision)] // the published 17-digit values
const GL_W: [f64; 8] = [
    0.05061426814518813,
    0.11119051722668724,
    0.15685332293894363,
    0.18134189168918100,
    0.18134189168918100,
    0.15685332293894363,
    0.11119051722668724,
    0.05061426814518813,
];

/// A natural cubic spline through waypoints (C2: continuous curvature), built on a
/// chord-length parameter and reparameterised by arclength. Beyond its ends it
/// continues along the end tangents.
#[derive(Clone, Debug)]
pub struct Spline<const N: usize> {
    /// Per segment: coefficients `a + b u + c u^2 + d u^3`, `u` in [0, h].
    coeffs: Vec<[SVector<f64, N>; 4]>,
    knots: Vec<f64>,
    /// Cumulative arclength at each knot.
    lengths: Vec<f64>,
    /// Cumulative arclength at `SUB` equal parameter steps inside each segment, so that
    /// inverting the arclength integrates only a short stretch (accurate to rounding).
    sub_lengths: Vec<f64>,
    max_curvature: f64,
}

#[derive(Debug, PartialEq)]
pub enum SplineError {
    TooFewPoints,
    RepeatedPoint(usize),
    /// The points are so far apart that the arithmetic overflows.
    TooLarge,
    /// The curve turns back on itself in segment `segment` (from waypoint
    /// `segment` to the next): its parametric speed falls to `speed` there (1 on a
    /// straight chord), a cusp where the tangent flips and the curvature is unbounded.
    Cusp {
        segment: usize,
        speed: f64,
    },
}

/// The least parametric speed (per unit chord-length parameter) a segment may
/// reach: below it the curve is as good as a cusp (a radius of the order of
/// `speed^2` times the segment's size).
const MIN_SPEED: f64 = 1e-3;

impl<const N: usize> Spline<N> {
    pub fn new(points: &[SVector<f64, N>]) -> Result<Self, SplineError> {
        let n = points.len();
        if n < 3 {
            return Err(SplineError::TooFewPoints);
        }
        let mut knots = vec![0.0; n];
        for i in 1..n {
            let h = (points[i] - points[i - 1]).norm();
            if !(h > 1e-9) {
                return Err(SplineError::RepeatedPoint(i));
            }
            knots[i] = knots[i - 1] + h;
        }
        // Natural spline second derivatives m_i: tridiagonal system (Thomas algorithm).
        let h: Vec<f64> = (0..n - 1).map(|i| knots[i + 1] - knots[i]).collect();
        let mut m = vec![SVector::<f64, N>::zeros(); n];
        let mut diag = vec![1.0; n];
        let mut rhs = vec![SVector::<f64, N>::zeros(); n];
        let mut upper = vec![0.0; n];
        for i in 1..n - 1 {
            diag[i] = 2.0 * (h[i - 1] + h[i]);
            upper[i] = h[i];
            rhs[i] =
                6.0 * ((points[i + 1] - points[i]) / h[i] - (points[i] - points[i - 1]) / h[i - 1]);
        }
        // forward sweep (lower coefficient of row i is h[i-1]; rows 0 and n-1 are m = 0)
        for i in 1..n - 1 {
            let lower = if i >= 2 { h[i - 1] } else { 0.0 };
            let w = lower / diag[i - 1];
            diag[i] -= w * upper[i - 1];
            let prev = rhs[i - 1];
            rhs[i] -= prev * w;
        }
        for i in (1..n - 1).rev() {
            m[i] = (rhs[i] - m[i + 1] * upper[i]) / diag[i];
        }
        let mut coeffs = Vec::with_capacity(n - 1);
        for i in 0..n - 1 {
            let hi = h[i];
            let a = points[i];
            let b = (points[i + 1] - points[i]) / hi - (m[i + 1] + m[i] * 2.0) * (hi / 6.0);
            let c = m[i] / 2.0;
            let d = (m[i + 1] - m[i]) / (6.0 * hi);
            coeffs.push([a, b, c, d]);
        }
        let mut spline = Spline {
            coeffs,
            knots,
            lengths: vec![0.0; n],
            sub_lengths: vec![0.0; (n - 1) * SUB + 1],
            max_curvature: 0.0,
        };
        for (i, hi) in h.iter().enumerate().take(n - 1) {
            let du = hi / SUB as f64;
            for j in 0..SUB {
                let k = i * SUB + j;
                spline.sub_lengths[k + 1] = spline.sub_lengths[k]
                    + spline.length_between(i, j as f64 * du, (j + 1) as f64 * du);
            }
            spline.lengths[i + 1] = spline.sub_lengths[(i + 1) * SUB];
        }
        if !spline.lengths[n - 1].is_finite()
            || spline
                .coeffs
                .iter()
                .flatten()
                .any(|c| !c.iter().all(|v| v.is_finite()))
        {
            return Err(SplineError::TooLarge);
        }
        // The exact least speed of each segment: where the curve turns back (a cusp,
        // collinear waypoints that reverse) the curvature is unbounded at one point
        // that sampling misses, and a near-cusp's peak sits at the speed's minimum.
        let mut slowest = Vec::with_capacity(n - 1);
        for (i, &hi) in h.iter().enumerate() {
            let (u, speed) = spline.slowest(i, hi);
            if !(speed >= MIN_SPEED) {
                return Err(SplineError::Cusp { segment: i, speed });
            }
            slowest.push((i, u));
        }
        let at_slowest = slowest
            .iter()
            .map(|&(i, u)| spline.point_of(i, u).curvature.norm())
            .fold(0.0, f64::max);
        // Sample every sub-interval, so that a short, sharp segment is not missed.
        spline.max_curvature = (0..spline.sub_lengths.len() - 1)
            .flat_map(|k| (0..4).map(move |j| (k, j)))
            .map(|(k, j)| {
                let (a, b) = (spline.sub_lengths[k], spline.sub_lengths[k + 1]);
                spline
                    .eval(a + (b - a) * (j as f64 + 0.5) / 4.0)
                    .curvature
                    .norm()
            })
            .fold(at_slowest, f64::max);
        Ok(spline)
    }

    /// Where segment `seg` is slowest on [0, h], and its speed there: the roots of
    /// `d/du |x'|^2 / 2 = x' . x''`, a cubic, bracketed on a grid and bisected.
    fn slowest(&self, seg: usize, h: f64) -> (f64, f64) {
        let g = |u: f64| {
            let [_, d1, d2] = self.derivs(seg, u);
            d1.dot(&d2)
        };
        let speed = |u: f64| self.derivs(seg, u)[1].norm();
        let mut best = if speed(0.0) <= speed(h) {
            (0.0, speed(0.0))
        } else {
            (h, speed(h))
        };
        const CELLS: usize = 64;
        let mut lo = 0.0;
        let mut g_lo = g(0.0);
        for k in 1..=CELLS {
            let hi = h * k as f64 / CELLS as f64;
            let g_hi = g(hi);
            // A minimum of the speed: x' . x'' goes from negative to positive.
            if g_lo < 0.0 && g_hi >= 0.0 {
                let (mut a, mut b) = (lo, hi);
                for _ in 0..80 {
                    let m = 0.5 * (a + b);
                    if g(m) < 0.0 {
                        a = m;
                    } else {
                        b = m;
                    }
                }
                let v = speed(0.5 * (a + b));
                if v < best.1 {
                    best = (0.5 * (a + b), v);
                }
            }
            lo = hi;
            g_lo = g_hi;
        }
        best
    }

    fn derivs(&self, seg: usize, u: f64) -> [SVector<f64, N>; 3] {
        let [a, b, c, d] = &self.coeffs[seg];
        [
            a + (b + (c + d * u) * u) * u,
            b + (c * 2.0 + d * (3.0 * u)) * u,
            c * 2.0 + d * (6.0 * u),
        ]
    }

    /// Arclength of segment `seg` between parameters `u0` and `u1`.
    fn length_between(&self, seg: usize, u0: f64, u1: f64) -> f64 {
        let du = u1 - u0;
        GL_X.iter()
            .zip(GL_W)
            .map(|(&x, w)| w * self.derivs(seg, u0 + x * du)[1].norm())
            .sum::<f64>()
            * du
    }

    fn total(&self) -> f64 {
        *self.lengths.last().unwrap()
    }

    fn point_of(&self, seg: usize, u: f64) -> PathPoint<N> {
        let [p, d1, d2] = self.derivs(seg, u);
        let speed = d1.norm();
        let tangent = d1 / speed;
        let curvature = (d2 - tangent * tangent.dot(&d2)) / (speed * speed);
        PathPoint {
            point: p,
            tangent,
            curvature,
        }
    }
}

impl<const N: usize> Path<N> for Spline<N> {
    fn eval(&self, s: f64) -> PathPoint<N> {
        let last = self.coeffs.len() - 1;
        if s <= 0.0 {
            let mut p = self.point_of(0, 0.0);
            p.point += p.tangent * s;
            p.curvature = SVector::zeros();
            return p;
        }
        let total = self.total();
        if s >= total {
            let h = self.knots[last + 1] - self.knots[last];
            let mut p = self.point_of(last, h);
            p.point += p.tangent * (s - total);
            p.curvature = SVector::zeros();
            return p;
        }
        // Sub-interval of the arclength table holding s, then Newton from its start.
        let k = (self.sub_lengths.partition_point(|&l| l <= s) - 1).min(self.sub_lengths.len() - 2);
        let seg = (k / SUB).min(last);
        let h = self.knots[seg + 1] - self.knots[seg];
        let du = h / SUB as f64;
        let u0 = (k - seg * SUB) as f64 * du;
        let target = s - self.sub_lengths[k];
        let mut u = u0 + du * target / (self.sub_lengths[k + 1] - self.sub_lengths[k]);
        for _ in 0..20 {
            let err = self.length_between(seg, u0, u) - target;
            let step = err / self.derivs(seg, u)[1].norm();
            // max/min rather than clamp: a NaN step must not panic.
            u = (u - step).max(u0).min(u0 + du);
            if step.abs() < 1e-15 * h {
                break;
            }
        }
        self.point_of(seg, u)
    }

    fn span(&self) -> Option<(f64, f64)> {
        Some((0.0, self.total()))
    }

    fn closest(&self, r: &SVector<f64, N>, hint: Option<f64>) -> f64 {
        match hint {
            Some(h) => refine_closest(self, r, h),
            None => closest_by_sampling(self, r, 0.0, self.total(), 64 * self.coeffs.len()),
        }
    }

    fn max_curvature(&self) -> f64 {
        self.max_curvature
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::path::testing::check_differential;
    use nalgebra::Vector2;

    fn wiggle() -> Spline<2> {
        let pts: Vec<_> = [(0.0, 0.0), (1.0, 0.5), (2.0, -0.3), (3.0, 0.8), (4.5, 0.0)]
            .iter()
            .map(|&(x, y)| Vector2::new(x, y))
            .collect();
        Spline::new(&pts).unwrap()
    }

    #[test]
    fn spline_is_arclength_parameterised_and_curvature_is_exact() {
        let sp = wiggle();
        let total = sp.span().unwrap().1;
        for k in 1..60 {
            let s = total * k as f64 / 60.0;
            // The third derivative jumps at knots (the spline is C2, not C3), which a
            // second difference straddling a knot sees as an O(h) error: stay clear.
            if sp.lengths.iter().any(|l| (l - s).abs() < 1e-3) {
                continue;
            }
            check_differential(&sp, s, 1e-6);
        }
    }

    #[test]
    fn spline_curvature_is_continuous_across_knots() {
        let sp = wiggle();
        for i in 1..sp.lengths.len() - 1 {
            let s = sp.lengths[i];
            let a = sp.eval(s - 1e-7).curvature;
            let b = sp.eval(s + 1e-7).curvature;
            assert!(
                (a - b).norm() < 1e-4,
                "curvature jumps at knot {i}: {a} vs {b}"
            );
        }
    }

    #[test]
    fn spline_passes_through_its_waypoints() {
        let sp = wiggle();
        let expect = [(1.0, 0.5), (2.0, -0.3), (3.0, 0.8)];
        for (i, (x, y)) in expect.iter().enumerate() {
            let p = sp.eval(sp.lengths[i + 1]).point;
            assert!((p - Vector2::new(*x, *y)).norm() < 1e-9);
        }
    }

    #[test]
    fn cusps_and_near_cusps_are_found_where_sampling_misses_them() {
        let p = |v: &[(f64, f64)]| {
            v.iter()
                .map(|&(x, y)| Vector2::new(x, y))
                .collect::<Vec<_>>()
        };
        // Collinear waypoints that reverse: the speed is exactly zero at one point,
        // where the curvature of the collinear curve is 0/0.
        match Spline::new(&p(&[(1.0, 0.5), (2.0, 0.5), (1.0, 0.5)])) {
            Err(SplineError::Cusp { segment, speed }) => {
                assert!(segment <= 1 && speed < 1e-9, "{segment} {speed}")
            }
            other => panic!("{other:?}"),
        }
        match Spline::new(&p(&[(1.0, 0.5), (2.0, 0.5), (1.0, 0.5000001), (2.0, 0.5)])) {
            Err(SplineError::Cusp { speed, .. }) => assert!(speed < 1e-6, "{speed}"),
            other => panic!("{other:?}"),
        }
        // A sharp but regular turn passes the speed test and its curvature peak is
        // found at the slowest point: the max over the dense samples agrees.
        let sharp = Spline::new(&p(&[
            (0.0, 0.0),
            (1.0, 0.0),
            (1.05, 0.05),
            (1.0, 0.1),
            (0.0, 0.1),
        ]))
        .unwrap();
        let sampled = (0..200_000)
            .map(|k| {
                sharp
                    .eval(sharp.total() * k as f64 / 200_000.0)
                    .curvature
                    .norm()
            })
            .fold(0.0, f64::max);
        assert!(
            sharp.max_curvature() >= sampled * (1.0 - 1e-6),
            "{} against {sampled}",
            sharp.max_curvature()
        );
        assert!(
            sharp.max_curvature() < sampled * 1.01,
            "{} against {sampled}",
            sharp.max_curvature()
        );
        // The bundled-like wiggle is far from either.
        assert!(wiggle().max_curvature() < 10.0);
    }

    #[test]
    fn repeated_points_are_rejected() {
        let pts = [
            Vector2::new(0.0, 0.0),
            Vector2::new(1.0, 0.0),
            Vector2::new(1.0, 0.0),
        ];
        assert_eq!(
            Spline::new(&pts).unwrap_err(),
            SplineError::RepeatedPoint(2)
        );
    }
}
