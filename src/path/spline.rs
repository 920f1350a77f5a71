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

/// A cubic spline through waypoints (C2: continuous curvature), built on a
/// chord-length parameter and reparameterised by arclength: natural (zero
/// curvature at the ends; beyond them it continues along the end tangents) or
/// closed (periodic, back to the first point, pathlength wrapping at the length).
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
    /// The parametric speed `|x'(u)|` and `x' . x''` at the same steps: with them
    /// the parameter as a function of arclength, `u' = 1 / |x'|` and
    /// `u'' = -x' . x'' / |x'|^4`, is a quintic Hermite interpolant on each step, a
    /// start for Newton close enough that one correction usually finishes.
    sub_speeds: Vec<f64>,
    sub_bends: Vec<f64>,
    max_curvature: f64,
    /// A loop: pathlength wraps at the length, and there are no ends.
    closed: bool,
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
    /// The natural spline through `points` (zero curvature at both ends).
    pub fn new(points: &[SVector<f64, N>]) -> Result<Self, SplineError> {
        Self::build(points, false)
    }

    /// The periodic spline through `points` and back to the first: a closed loop,
    /// C2 everywhere, the wrap included. Pathlength runs on past the loop's length
    /// (a second lap is `s + L`).
    pub fn closed(points: &[SVector<f64, N>]) -> Result<Self, SplineError> {
        Self::build(points, true)
    }

    fn build(points: &[SVector<f64, N>], closed: bool) -> Result<Self, SplineError> {
        if points.len() < 3 {
            return Err(SplineError::TooFewPoints);
        }
        // A loop is the open spline's machinery over the points and the first again.
        let mut looped;
        let points = if closed {
            looped = points.to_vec();
            looped.push(points[0]);
            &looped[..]
        } else {
            points
        };
        let n = points.len();
        let mut knots = vec![0.0; n];
        for i in 1..n {
            let h = (points[i] - points[i - 1]).norm();
            if !(h > 1e-9) {
                return Err(SplineError::RepeatedPoint(if closed && i == n - 1 {
                    0
                } else {
                    i
                }));
            }
            knots[i] = knots[i - 1] + h;
        }
        let h: Vec<f64> = (0..n - 1).map(|i| knots[i + 1] - knots[i]).collect();
        let m = if closed {
            periodic_second_derivatives(points, &h)
        } else {
            natural_second_derivatives(points, &h)
        };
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
            sub_speeds: vec![0.0; (n - 1) * SUB + 1],
            sub_bends: vec![0.0; (n - 1) * SUB + 1],
            max_curvature: 0.0,
            closed,
        };
        for (i, hi) in h.iter().enumerate().take(n - 1) {
            let du = hi / SUB as f64;
            for j in 0..SUB {
                let k = i * SUB + j;
                spline.sub_lengths[k + 1] = spline.sub_lengths[k]
                    + spline.length_between(i, j as f64 * du, (j + 1) as f64 * du);
                let [_, d1, d2] = spline.derivs(i, j as f64 * du);
                (spline.sub_speeds[k], spline.sub_bends[k]) = (d1.norm(), d1.dot(&d2));
            }
            let [_, d1, d2] = spline.derivs(i, *hi);
            let end = (i + 1) * SUB;
            (spline.sub_speeds[end], spline.sub_bends[end]) = (d1.norm(), d1.dot(&d2));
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

    /// The segment and parameter at arclength `s` (inside the spline), and how many
    /// arclength integrals it took. The sub-interval of the table holding `s`, the
    /// Hermite interpolant of `u(s)` there, then Newton on the integral from the
    /// sub-interval's start. Newton converges quadratically: once the error left
    /// after a step, `(L'' / 2 L') step^2` with `L' = |x'|` and
    /// `L'' = x' . x'' / |x'|`, is below `1e-16 h`, the step is the last.
    fn parameter_of(&self, s: f64) -> ((usize, f64), u32) {
        let last = self.coeffs.len() - 1;
        let k = (self.sub_lengths.partition_point(|&l| l <= s) - 1).min(self.sub_lengths.len() - 2);
        let seg = (k / SUB).min(last);
        let h = self.knots[seg + 1] - self.knots[seg];
        let du = h / SUB as f64;
        let u0 = (k - seg * SUB) as f64 * du;
        let target = s - self.sub_lengths[k];
        let ds = self.sub_lengths[k + 1] - self.sub_lengths[k];
        // In units of the step: t = (s - s_k) / ds, U = (u - u0) / du.
        let t = target / ds;
        let slope = |j: usize| ds / (self.sub_speeds[j] * du);
        let bend = |j: usize| -ds * ds * self.sub_bends[j] / (du * self.sub_speeds[j].powi(4));
        let (t2, t3) = (t * t, t * t * t);
        let (t4, t5) = (t3 * t, t3 * t2);
        let hermite = (10.0 * t3 - 15.0 * t4 + 6.0 * t5)
            + (t - 6.0 * t3 + 8.0 * t4 - 3.0 * t5) * slope(k)
            + (-4.0 * t3 + 7.0 * t4 - 3.0 * t5) * slope(k + 1)
            + 0.5 * (t2 - 3.0 * t3 + 3.0 * t4 - t5) * bend(k)
            + 0.5 * (t3 - 2.0 * t4 + t5) * bend(k + 1);
        let mut u = u0 + du * hermite.clamp(0.0, 1.0);
        let mut integrals = 0;
        for _ in 0..20 {
            let err = self.length_between(seg, u0, u) - target;
            integrals += 1;
            let [_, d1, d2] = self.derivs(seg, u);
            let speed = d1.norm();
            let step = err / speed;
            // max/min rather than clamp: a NaN step must not panic.
            u = (u - step).max(u0).min(u0 + du);
            let left = 0.5 * (d1.dot(&d2) / (speed * speed)).abs() * step * step;
            if step.abs() < 1e-15 * h || left < 1e-16 * h {
                break;
            }
        }
        ((seg, u), integrals)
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

/// The natural spline's second derivatives at the knots (zero at both ends): a
/// tridiagonal system, by the Thomas algorithm.
fn natural_second_derivatives<const N: usize>(
    points: &[SVector<f64, N>],
    h: &[f64],
) -> Vec<SVector<f64, N>> {
    let n = points.len();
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
    m
}

/// The periodic spline's second derivatives at the knots of a loop (`points`
/// ends with its first point again): the cyclic tridiagonal system over the
/// `k = n - 1` distinct knots, by the Thomas algorithm and the Sherman-Morrison
/// correction for its two corner entries.
fn periodic_second_derivatives<const N: usize>(
    points: &[SVector<f64, N>],
    h: &[f64],
) -> Vec<SVector<f64, N>> {
    let k = points.len() - 1;
    let hp = |i: usize| h[(i + k - 1) % k]; // the segment before knot i
                                            // Row i: hp(i) m_{i-1} + 2 (hp(i) + h_i) m_i + h_i m_{i+1} = rhs_i, cyclic.
    let lower: Vec<f64> = (0..k).map(hp).collect();
    let upper: Vec<f64> = (0..k).map(|i| h[i]).collect();
    let diag: Vec<f64> = (0..k).map(|i| 2.0 * (hp(i) + h[i])).collect();
    let rhs: Vec<SVector<f64, N>> = (0..k)
        .map(|i| {
            let prev = points[(i + k - 1) % k];
            6.0 * ((points[i + 1] - points[i]) / h[i] - (points[i] - prev) / hp(i))
        })
        .collect();
    // A x = rhs with A = T + u v^T: T the tridiagonal part with its first and last
    // diagonal entries changed by gamma, u = (gamma, 0.., upper_{k-1}),
    // v = (1, 0.., lower_0 / gamma).
    let gamma = -diag[0];
    let (alpha, beta) = (upper[k - 1], lower[0]);
    let mut d = diag.clone();
    d[0] -= gamma;
    d[k - 1] -= alpha * beta / gamma;
    let solve = |b: &[SVector<f64, N>]| -> Vec<SVector<f64, N>> {
        let mut c = vec![0.0; k];
        let mut x = b.to_vec();
        let mut dd = d.clone();
        c[0] = upper[0] / dd[0];
        x[0] /= dd[0];
        for i in 1..k {
            dd[i] -= lower[i] * c[i - 1];
            if i < k - 1 {
                c[i] = upper[i] / dd[i];
            }
            let prev = x[i - 1];
            x[i] = (x[i] - prev * lower[i]) / dd[i];
        }
        for i in (0..k - 1).rev() {
            let next = x[i + 1];
            x[i] -= next * c[i];
        }
        x
    };
    let y = solve(&rhs);
    let mut u = vec![SVector::<f64, N>::zeros(); k];
    u[0] = SVector::repeat(gamma);
    u[k - 1] = SVector::repeat(alpha);
    let z = solve(&u);
    // x = y - (v . y) / (1 + v . z) z, componentwise (each coordinate its own system).
    let mut m = vec![SVector::<f64, N>::zeros(); k + 1];
    for j in 0..N {
        let vy = y[0][j] + beta / gamma * y[k - 1][j];
        let vz = z[0][j] + beta / gamma * z[k - 1][j];
        let f = vy / (1.0 + vz);
        for i in 0..k {
            m[i][j] = y[i][j] - f * z[i][j];
        }
    }
    m[k] = m[0];
    m
}

impl<const N: usize> Path<N> for Spline<N> {
    fn eval(&self, s: f64) -> PathPoint<N> {
        let last = self.coeffs.len() - 1;
        let s = if self.closed {
            // Into [0, L): the remainder of a tiny negative s can round to L.
            let w = s.rem_euclid(self.total());
            if w >= self.total() {
                0.0
            } else {
                w
            }
        } else {
            s
        };
        if s <= 0.0 && !self.closed {
            let mut p = self.point_of(0, 0.0);
            p.point += p.tangent * s;
            p.curvature = SVector::zeros();
            return p;
        }
        let total = self.total();
        if s >= total && !self.closed {
            let h = self.knots[last + 1] - self.knots[last];
            let mut p = self.point_of(last, h);
            p.point += p.tangent * (s - total);
            p.curvature = SVector::zeros();
            return p;
        }
        let (seg, u) = self.parameter_of(s).0;
        self.point_of(seg, u)
    }

    fn span(&self) -> Option<(f64, f64)> {
        (!self.closed).then(|| (0.0, self.total()))
    }

    fn period(&self) -> Option<f64> {
        self.closed.then(|| self.total())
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

    /// Inverting the arclength: where the parameter lands (its arclength from the
    /// segment's start against `s`, to 1e-13 of the segment) and how many integrals
    /// it took, over 20,000 pathlengths along the spline.
    #[test]
    fn arclength_inversion_takes_one_integral_mostly() {
        let sp = wiggle();
        let total = sp.total();
        let (mut sum, mut most, mut n, mut before) = (0u32, 0u32, 0u32, 0u32);
        let mut histogram = [0u32; 4];
        for i in 0..20_000 {
            let s = total * (i as f64 + 0.5) / 20_000.0;
            let ((seg, u), integrals) = sp.parameter_of(s);
            // The reference: Newton on the same table run until its step vanishes.
            let k = sp.sub_lengths.partition_point(|&l| l <= s) - 1;
            let h = sp.knots[seg + 1] - sp.knots[seg];
            let u0 = (k - seg * SUB) as f64 * h / SUB as f64;
            let mut exact = u;
            for _ in 0..50 {
                let err = sp.length_between(seg, u0, exact) - (s - sp.sub_lengths[k]);
                exact -= err / sp.derivs(seg, exact)[1].norm();
            }
            assert!((u - exact).abs() < 4e-16 * h, "s {s}: {u} against {exact}");
            // The scheme before: a linear start and Newton until the step vanished.
            let target = s - sp.sub_lengths[k];
            let mut v = u0 + h / SUB as f64 * target / (sp.sub_lengths[k + 1] - sp.sub_lengths[k]);
            for _ in 0..20 {
                let step = (sp.length_between(seg, u0, v) - target) / sp.derivs(seg, v)[1].norm();
                v -= step;
                before += 1;
                if step.abs() < 1e-15 * h {
                    break;
                }
            }
            sum += integrals;
            most = most.max(integrals);
            histogram[(integrals as usize).min(3)] += 1;
            n += 1;
        }
        let mean = sum as f64 / n as f64;
        println!(
            "integrals per inversion: mean {mean:.3}, most {most}, histogram {histogram:?}; before {:.3}",
            before as f64 / n as f64
        );
        assert!(most <= 3 && mean <= 1.5, "mean {mean}, most {most}");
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
    fn a_closed_spline_is_a_c2_loop() {
        // Twelve points on the unit circle: the loop is C2 across the wrap, its
        // curvature is close to the circle's, and a second lap is the first.
        let pts: Vec<_> = (0..12)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 12.0;
                Vector2::new(a.cos(), a.sin())
            })
            .collect();
        let c = Spline::closed(&pts).unwrap();
        let l = c.total();
        assert!((l - std::f64::consts::TAU).abs() < 2e-3, "{l}");
        assert!(c.span().is_none());
        let (a, b) = (c.eval(l - 1e-9), c.eval(1e-9));
        assert!((a.point - b.point).norm() < 1e-8);
        assert!((a.tangent - b.tangent).norm() < 1e-8);
        assert!(
            (a.curvature - b.curvature).norm() < 1e-6,
            "{} {}",
            a.curvature,
            b.curvature
        );
        let mut compared = 0;
        for k in 0..1000 {
            let s = l * k as f64 / 1000.0;
            let p = c.eval(s);
            // Twelve chords of 30 degrees: the cubic bends up to 2.4 % more than
            // the circle at the knots.
            assert!(
                (p.curvature.norm() - 1.0).abs() < 0.03,
                "s {s}: {}",
                p.curvature.norm()
            );
            assert!(
                (p.point.norm() - 1.0).abs() < 1e-3,
                "s {s}: {}",
                p.point.norm()
            );
            assert!((c.eval(s + l).point - p.point).norm() < 1e-12);
            compared += 1;
        }
        assert_eq!(compared, 1000);
        // By symmetry every knot of the loop is alike, the wrap included: the
        // periodic solve, not a natural one with ends.
        let at_knot = |k: usize| c.eval(l * k as f64 / 12.0);
        for (k, p) in pts.iter().enumerate() {
            assert!((at_knot(k).point - p).norm() < 1e-9);
            let d = at_knot(k).curvature.norm() - at_knot(0).curvature.norm();
            assert!(d.abs() < 1e-9, "knot {k}: {d:e}");
        }
        for s in [0.1, 1.0, 3.0, l - 0.01, l + 0.5] {
            check_differential(&c, s, 1e-6);
        }
        // The open spline through the same points has ends of zero curvature.
        let open = Spline::new(&pts).unwrap();
        assert_eq!(open.eval(0.0).curvature.norm(), 0.0);
        // A loop repeating its first point at the end is refused as a repeat.
        let mut again = pts.clone();
        again.push(pts[0]);
        assert_eq!(
            Spline::closed(&again).unwrap_err(),
            SplineError::RepeatedPoint(0)
        );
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
