//! Steering space: how a CVT's steering angle sets the direction of motion in its
//! coupling space (docs/theory.md section 4, equations (22)-(26)).
//!
//! Both kinds map a steering angle `phi` onto a *line* of allowed motion in the
//! coupling plane: `tangent(phi + pi) = -tangent(phi)`, so the CVT may roll either
//! way along it. `beta(phi)`, the angle of `tangent(phi)`, is continuous and strictly
//! increasing, which is what lets the steering rate follow from the curvature:
//! `phi_dot = (d beta/dt) / (d beta/d phi)`.

use nalgebra::Vector2;
use serde::Serialize;
use std::f64::consts::SQRT_2;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Cvt {
    /// A steered rolling wheel: the heading is the direction of motion (22).
    Wheel,
    /// The tetrahedral (spherical) CVT of the jib: roller speed ratio (23)-(26).
    Tetrahedral,
}

impl Cvt {
    /// Unit tangent `t(phi)` of the allowed line in the coupling plane (25).
    #[inline]
    pub fn tangent(self, phi: f64) -> Vector2<f64> {
        let (s, c) = phi.sin_cos();
        match self {
            Cvt::Wheel => Vector2::new(c, s),
            Cvt::Tetrahedral => {
                let norm = (2.0 + 2.0 * c * c).sqrt();
                Vector2::new((s + SQRT_2 * c) / norm, (s - SQRT_2 * c) / norm)
            }
        }
    }

    /// `d beta / d phi`, the rate at which the line turns with the steering angle
    /// (1 for the wheel; `sqrt2 / (1 + cos^2 phi)` for the tetrahedral CVT, (26)).
    #[inline]
    pub fn dbeta_dphi(self, phi: f64) -> f64 {
        match self {
            Cvt::Wheel => 1.0,
            Cvt::Tetrahedral => {
                let c = phi.cos();
                SQRT_2 / (1.0 + c * c)
            }
        }
    }

    /// The steering angle whose tangent points along `t` (any non-zero vector), in
    /// (-pi, pi]. The inverse of [`Cvt::tangent`].
    #[inline]
    pub fn angle_of(self, t: &Vector2<f64>) -> f64 {
        match self {
            Cvt::Wheel => t.y.atan2(t.x),
            // From (25): sin phi = k (t1 + t2) / 2, cos phi = k (t1 - t2) / (2 sqrt2), k > 0.
            Cvt::Tetrahedral => (0.5 * (t.x + t.y)).atan2((t.x - t.y) / (2.0 * SQRT_2)),
        }
    }

    /// The angle of the allowed line closest to `current` (the CVT may roll either
    /// way, so targets are taken modulo pi): what a servo should steer to.
    #[inline]
    pub fn nearest_angle_of(self, t: &Vector2<f64>, current: f64) -> f64 {
        current + crate::math::wrap_half_pi(self.angle_of(t) - current)
    }

    /// The drive-roller speed ratio `w2 / w1 = M(phi)` of the tetrahedral CVT (23);
    /// for a wheel, the slope of its heading.
    pub fn ratio(self, phi: f64) -> f64 {
        let t = self.tangent(phi);
        t.y / t.x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tetrahedral_ratio_is_equation_23() {
        for i in 0..50 {
            let phi = -1.5 + 0.06 * i as f64;
            let (s, c) = phi.sin_cos();
            let m = (s - SQRT_2 * c) / (s + SQRT_2 * c);
            let got = Cvt::Tetrahedral.ratio(phi);
            assert!(
                (got - m).abs() <= 1e-12 * m.abs().max(1.0),
                "phi {phi}: {got} vs {m}"
            );
        }
        // Locked rollers (M = 0) at phi = atan(sqrt2).
        assert!(Cvt::Tetrahedral.ratio(SQRT_2.atan()).abs() < 1e-15);
    }

    #[test]
    fn angle_of_inverts_tangent() {
        for cvt in [Cvt::Wheel, Cvt::Tetrahedral] {
            for i in 0..100 {
                let phi = -3.1 + 0.062 * i as f64;
                let back = cvt.angle_of(&(3.7 * cvt.tangent(phi)));
                assert!(
                    crate::math::wrap_pi(back - phi).abs() < 1e-12,
                    "{cvt:?} {phi} -> {back}"
                );
            }
        }
    }

    #[test]
    fn tangent_is_unit_and_antiperiodic() {
        for cvt in [Cvt::Wheel, Cvt::Tetrahedral] {
            for i in 0..40 {
                let phi = -3.0 + 0.15 * i as f64;
                let t = cvt.tangent(phi);
                assert!((t.norm() - 1.0).abs() < 1e-15);
                assert!((cvt.tangent(phi + std::f64::consts::PI) + t).norm() < 1e-14);
            }
        }
    }
}
