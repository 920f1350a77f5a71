//! Cobot architectures: the kinematic model that both the controller (nominal
//! parameters) and the plant (true parameters) use, as two values of one type.
//!
//! An architecture with task dimension `N` and `C` CVTs gives, for each CVT `i`,
//! its coupling-space point `r_i(R)`, the coupling Jacobian `J_i = d r_i / dR`
//! (2 x N) and the quadratic term `T^T (dJ_i/dR) T` built from its Hessians
//! (docs/theory.md sections 3 and 7). Everything else, the tangent and curvature
//! transformations, the steering kinematics and the forward transformation, is
//! generic code in [`kinematics`].

pub mod chain;
pub mod cvt;
pub mod jib;
pub mod kinematics;
pub mod scooter;
pub mod serial;
pub mod unicycle;

pub use cvt::Cvt;
pub use jib::Jib;
pub use kinematics::{Forward, Kinematics};
pub use scooter::Scooter;
pub use serial::SerialArm;
pub use unicycle::Unicycle;

use nalgebra::{SMatrix, SVector, Vector2};

/// How a task configuration places a body in the floor plane: task coordinates 0
/// and 1 are its reference point's position, and `heading`, when the task space has
/// one, the index of its rotation about the vertical (rad).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BodyFrame {
    pub heading: Option<usize>,
}

impl BodyFrame {
    /// The reference point in the floor plane.
    #[inline]
    pub fn origin<const N: usize>(&self, r: &SVector<f64, N>) -> Vector2<f64> {
        Vector2::new(r[0], r[1])
    }

    /// The body's rotation (0 for a body that does not turn).
    #[inline]
    pub fn angle<const N: usize>(&self, r: &SVector<f64, N>) -> f64 {
        self.heading.map_or(0.0, |h| r[h])
    }

    /// A body-fixed offset `l` in world axes.
    #[inline]
    pub fn rotate<const N: usize>(&self, r: &SVector<f64, N>, l: &[f64; 2]) -> Vector2<f64> {
        self.rotate_by(self.heading.map(|h| r[h].sin_cos()), l)
    }

    /// The same with the heading's sine and cosine given (`None`: a body that
    /// does not turn), for many offsets at one configuration.
    #[inline]
    pub fn rotate_by(&self, sin_cos: Option<(f64, f64)>, l: &[f64; 2]) -> Vector2<f64> {
        match sin_cos {
            Some((s, c)) => Vector2::new(c * l[0] - s * l[1], s * l[0] + c * l[1]),
            None => Vector2::zeros(),
        }
    }

    /// The velocity of the body point at world offset `d` from the reference point,
    /// under the task velocity `v`.
    #[inline]
    pub fn point_velocity<const N: usize>(
        &self,
        v: &SVector<f64, N>,
        d: &Vector2<f64>,
    ) -> Vector2<f64> {
        let w = self.heading.map_or(0.0, |h| v[h]);
        Vector2::new(v[0] - d.y * w, v[1] + d.x * w)
    }

    /// The transpose of [`BodyFrame::point_velocity`]: the task covector `g`
    /// with `g . v = n . point_velocity(v, d)`, how fast a task motion moves
    /// the point at `d` along the floor direction `n`.
    #[inline]
    pub fn along_gradient<const N: usize>(
        &self,
        n: &Vector2<f64>,
        d: &Vector2<f64>,
    ) -> SVector<f64, N> {
        let mut g = SVector::<f64, N>::zeros();
        g[0] = n.x;
        g[1] = n.y;
        if let Some(h) = self.heading {
            g[h] = n.y * d.x - n.x * d.y;
        }
        g
    }
}

/// What the floor view draws of a cobot.
#[derive(Clone, Debug, PartialEq)]
pub enum Body {
    /// A chassis posed by the frame, outlined through these body-frame points (with a
    /// steered wheel at each).
    Chassis { outline: Vec<[f64; 2]> },
    /// A boom from a fixed pivot to the end effector.
    Boom { pivot: [f64; 2] },
    /// A serial arm: its links from the base through every joint to the end
    /// effector, posed at each configuration by [`Architecture::chain_points`].
    Chain,
    /// The end effector alone.
    Point,
}

/// A cobot architecture: task dimension `N`, `C` continuously variable transmissions.
///
/// `PartialEq` lets a loop tell the controller's model from the true cobot: where
/// they are equal, work at one state is shared between them.
pub trait Architecture<const N: usize, const C: usize>:
    Clone + PartialEq + Send + Sync + 'static
{
    /// Names of the task coordinates, used for CSV columns and plots.
    const COORDINATES: [&'static str; N];
    /// Short name ("jib", "scooter", "unicycle").
    const NAME: &'static str;
    /// How a configuration places the moving body in the floor plane (by default a
    /// point at task coordinates 0 and 1 that does not turn).
    const FRAME: BodyFrame = BodyFrame { heading: None };

    /// How to draw the cobot on the floor.
    fn body(&self) -> Body {
        Body::Point
    }

    /// Body-frame points of the moving body's outline (a wall guards them): the
    /// chassis's corners, or none for a point.
    fn outline(&self) -> Vec<[f64; 2]> {
        match self.body() {
            Body::Chassis { outline } => outline,
            _ => Vec::new(),
        }
    }

    /// How many joints it has (0 for a cobot without a joint space of its own).
    fn joint_count(&self) -> usize {
        0
    }

    /// Its joint angles at `r`, appended to `out` (nothing where it has none).
    fn joint_angles(&self, _r: &SVector<f64, N>, _out: &mut Vec<f64>) {}

    /// For a body drawn as a [`Body::Chain`]: its points in the floor plane at
    /// `r`, from the base through each joint to the end effector, written to
    /// `out` (cleared first).
    fn chain_points(&self, _r: &SVector<f64, N>, out: &mut Vec<[f64; 2]>) {
        out.clear();
    }

    /// The kind of each CVT.
    fn cvts(&self) -> [Cvt; C];

    /// Coupling-space point `r_i(R)` of CVT `i`.
    fn coupling_point(&self, r: &SVector<f64, N>, i: usize) -> Vector2<f64>;

    /// Coupling Jacobian `J_i(R) = D_i J(R)`, 2 x N.
    fn coupling_jacobian(&self, r: &SVector<f64, N>, i: usize) -> SMatrix<f64, 2, N>;

    /// `T^T (dJ_i/dR) T`: the component-wise quadratic forms `T^T H T` of the Hessians
    /// of `r_i(R)`.
    fn coupling_quadratic(
        &self,
        r: &SVector<f64, N>,
        t: &SVector<f64, N>,
        i: usize,
    ) -> Vector2<f64>;

    /// Every CVT's coupling Jacobian at `r`. An architecture whose CVTs share work
    /// at one configuration (Scooter's `sin theta`, `cos theta`) does it once here.
    #[inline]
    fn coupling_jacobians(&self, r: &SVector<f64, N>) -> [SMatrix<f64, 2, N>; C] {
        std::array::from_fn(|i| self.coupling_jacobian(r, i))
    }

    /// How far `r` is from a singularity of the route through joint space: the
    /// reciprocal condition of `df/dq` for an arm (0 out of its reach), 1 for a
    /// cobot whose route has none there. The follower refuses to steer below
    /// [`serial::MIN_JOINT_CONDITIONING`].
    #[inline]
    fn joint_conditioning(&self, _r: &SVector<f64, N>) -> f64 {
        1.0
    }

    /// Every CVT's quadratic term at `(r, t)`, as [`Architecture::coupling_jacobians`].
    #[inline]
    fn coupling_quadratics(&self, r: &SVector<f64, N>, t: &SVector<f64, N>) -> [Vector2<f64>; C] {
        std::array::from_fn(|i| self.coupling_quadratic(r, t, i))
    }
}

/// An architecture that also defines a joint space of dimension `J`: `q = L(R)`, and
/// coupling spaces `r_i = D_i q` with constant transmission matrices `D_i`.
pub trait JointSpace<const N: usize, const C: usize, const J: usize>: Architecture<N, C> {
    /// Inverse kinematics `q = L(R)`.
    fn joints(&self, r: &SVector<f64, N>) -> SVector<f64, J>;
    /// `J(R) = dL/dR`, J x N.
    fn joint_jacobian(&self, r: &SVector<f64, N>) -> SMatrix<f64, J, N>;
    /// `T^T (dJ/dR) T`, one quadratic form per joint coordinate.
    fn joint_quadratic(&self, r: &SVector<f64, N>, t: &SVector<f64, N>) -> SVector<f64, J>;
    /// Transmission matrix `D_i`, 2 x J.
    fn transmission(&self, i: usize) -> SMatrix<f64, 2, J>;
}
