use super::{refine_closest, Path, PathPoint};
use nalgebra::SVector;
use std::f64::consts::TAU;

/// A circle of `radius` about `center` in the first two task coordinates; for
/// `N >= 3` the third coordinate climbs by `pitch` per radian of the circle's angle
/// (the (x, y, theta) helix of the Scooter figures: `x = cos u`, `y = sin u`,
/// `theta = theta0 + pitch u`; for a SCARA arm's (x, y, z, theta) the height
/// climbs and the heading holds). With `N = 2` or `pitch = 0` it is a plain circle.
#[derive(Clone, Debug)]
pub struct Helix<const N: usize> {
    pub center: [f64; 2],
    pub radius: f64,
    /// Circle angle `u` at `s = 0`.
    pub start_angle: f64,
    /// Third coordinate at `s = 0` (ignored for N = 2).
    pub start_height: f64,
    pub pitch: f64,
    /// +1 counter-clockwise, -1 clockwise.
    pub turn: f64,
    /// Every coordinate after the third holds this value (a SCARA arm's heading,
    /// as the end effector circles and climbs in z).
    pub hold: f64,
}

impl<const N: usize> Helix<N> {
    fn speed(&self) -> f64 {
        (self.radius * self.radius + self.climb() * self.climb()).sqrt()
    }
    fn climb(&self) -> f64 {
        if N >= 3 {
            self.pitch
        } else {
            0.0
        }
    }
    fn angle(&self, s: f64) -> f64 {
        self.start_angle + self.turn * s / self.speed()
    }
    fn point_at_angle(&self, u: f64) -> SVector<f64, N> {
        let mut p = SVector::<f64, N>::zeros();
        p[0] = self.center[0] + self.radius * u.cos();
        p[1] = self.center[1] + self.radius * u.sin();
        if N >= 3 {
            p[2] = self.start_height + self.pitch * (u - self.start_angle);
        }
        for i in 3..N {
            p[i] = self.hold;
        }
        p
    }
}

impl<const N: usize> Path<N> for Helix<N> {
    fn eval(&self, s: f64) -> PathPoint<N> {
        let u = self.angle(s);
        let (su, cu) = u.sin_cos();
        let v = self.speed();
        let mut tangent = SVector::<f64, N>::zeros();
        tangent[0] = -self.turn * self.radius * su / v;
        tangent[1] = self.turn * self.radius * cu / v;
        if N >= 3 {
            tangent[2] = self.turn * self.pitch / v;
        }
        let mut curvature = SVector::<f64, N>::zeros();
        curvature[0] = -self.radius * cu / (v * v);
        curvature[1] = -self.radius * su / (v * v);
        PathPoint {
            point: self.point_at_angle(u),
            tangent,
            curvature,
        }
    }

    fn span(&self) -> Option<(f64, f64)> {
        None
    }

    /// A circle (no climb) closes after one turn; a helix never does.
    fn period(&self) -> Option<f64> {
        (self.climb() == 0.0).then(|| std::f64::consts::TAU * self.speed())
    }

    fn closest(&self, r: &SVector<f64, N>, hint: Option<f64>) -> f64 {
        if let Some(h) = hint {
            return refine_closest(self, r, h);
        }
        // The planar angle fixes u modulo 2 pi; the climbing coordinate picks the turn.
        let planar = (r[1] - self.center[1]).atan2(r[0] - self.center[0]);
        let base = planar - self.start_angle;
        let k0 = if N >= 3 && self.pitch != 0.0 {
            (((r[2] - self.start_height) / self.pitch - base) / TAU).round()
        } else {
            0.0
        };
        let to_s = |u: f64| (u - self.start_angle) * self.turn * self.speed();
        let mut best: (f64, f64) = (f64::INFINITY, 0.0);
        for dk in [-1.0, 0.0, 1.0] {
            let u = self.start_angle + base + (k0 + dk) * TAU;
            let s = refine_closest(self, r, to_s(u));
            let d = (self.eval(s).point - r).norm_squared();
            // Prefer the smallest |s| among equals (a circle's closest point is periodic).
            if d < best.0 - 1e-12 || ((d - best.0).abs() <= 1e-12 && s.abs() < best.1.abs()) {
                best = (d, s);
            }
        }
        best.1
    }

    fn max_curvature(&self) -> f64 {
        self.radius / (self.speed() * self.speed())
    }

    fn polyline(&self, step: f64, default_span: (f64, f64)) -> Vec<SVector<f64, N>> {
        // A closed circle draws one turn; a helix draws the requested span.
        let span = if N < 3 || self.pitch == 0.0 {
            (0.0, TAU * self.speed())
        } else {
            default_span
        };
        let (a, b) = span;
        let n = (((b - a) / step).ceil() as usize).clamp(2, 100_000);
        (0..=n)
            .map(|k| self.eval(a + (b - a) * k as f64 / n as f64).point)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::path::testing::check_differential;

    #[test]
    fn helix_is_arclength_parameterised_with_exact_curvature() {
        let h = Helix::<3> {
            center: [0.2, -0.1],
            radius: 1.3,
            start_angle: 0.4,
            start_height: 1.0,
            pitch: 0.7,
            turn: -1.0,
            hold: 0.0,
        };
        for k in 0..20 {
            check_differential(&h, -3.0 + 0.4 * k as f64, 1e-7);
        }
        let scara = Helix::<4> {
            center: [0.5, 0.1],
            radius: 0.25,
            start_angle: 0.4,
            start_height: 0.3,
            pitch: 0.02,
            turn: 1.0,
            hold: 0.7,
        };
        for k in 0..20 {
            check_differential(&scara, -3.0 + 0.4 * k as f64, 1e-7);
            assert_eq!(scara.eval(0.1 * k as f64).point[3], 0.7);
        }
        let c = Helix::<2> {
            center: [0.0, 0.0],
            radius: 1.0,
            start_angle: 0.0,
            start_height: 0.0,
            pitch: 0.0,
            turn: 1.0,
            hold: 0.0,
        };
        for k in 0..20 {
            check_differential(&c, -3.0 + 0.4 * k as f64, 1e-7);
        }
    }

    #[test]
    fn closest_point_is_a_stationary_point_of_distance() {
        let h = Helix::<3> {
            center: [0.0, 0.0],
            radius: 1.0,
            start_angle: 0.0,
            start_height: std::f64::consts::FRAC_PI_2,
            pitch: 1.0,
            turn: 1.0,
            hold: 0.0,
        };
        let r = SVector::<f64, 3>::new(1.5, 0.0, std::f64::consts::FRAC_PI_2);
        let s = h.closest(&r, None);
        let d = |s: f64| (h.eval(s).point - r).norm_squared();
        assert!(d(s) <= d(s + 1e-4) && d(s) <= d(s - 1e-4));
        assert!(s.abs() < 0.5, "closest pathlength {s}");
    }
}
