use nalgebra::SMatrix;

/// Linear outer-loop gains in the pathlength domain: `v = -K_p dR - K_d dR'`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains<const N: usize> {
    pub kp: SMatrix<f64, N, N>,
    pub kd: SMatrix<f64, N, N>,
}

impl<const N: usize> Gains<N> {
    /// A double pole at `-lambda` per unit pathlength in every component:
    /// `K_p = lambda^2 I`, `K_d = 2 lambda I`.
    pub fn double_pole(lambda: f64) -> Self {
        Gains {
            kp: SMatrix::identity() * (lambda * lambda),
            kd: SMatrix::identity() * (2.0 * lambda),
        }
    }

    /// Poles `p1, p2` (negative reals, per unit pathlength) in every component:
    /// `K_p = p1 p2`, `K_d = -(p1 + p2)`.
    pub fn poles(p1: f64, p2: f64) -> Self {
        Gains {
            kp: SMatrix::identity() * (p1 * p2),
            kd: SMatrix::identity() * (-(p1 + p2)),
        }
    }
}
