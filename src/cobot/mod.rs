//! Cobot architectures: the kinematic model that both the controller (nominal
//! parameters) and the plant (true parameters) use, as two values of one type.
//!
//! An architecture with task dimension `N` and `C` CVTs gives, for each CVT `i`,
//! its coupling-space point `r_i(R)`, the coupling Jacobian `J_i = d r_i / dR`
//! (2 x N) and the quadratic term `T^T (dJ_i/dR) T` built from its Hessians
//! (SPEC sections 3 and 7). Everything else, the tangent and curvature
//! transformations, the steering kinematics and the forward transformation, is
//! generic code in [`kinematics`].

pub mod cvt;
pub mod jib;
pub mod kinematics;
pub mod scooter;
pub mod unicycle;

pub use cvt::Cvt;
pub use jib::Jib;
pub use kinematics::{Forward, Kinematics};
pub use scooter::Scooter;
pub use unicycle::Unicycle;

use nalgebra::{SMatrix, SVector, Vector2};

/// A cobot architecture: task dimension `N`, `C` continuously variable transmissions.
pub trait Architecture<const N: usize, const C: usize>: Clone + Send + Sync + 'static {
    /// Names of the task coordinates, used for CSV columns and plots.
    const COORDINATES: [&'static str; N];
    /// Short name ("jib", "scooter", "unicycle").
    const NAME: &'static str;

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
