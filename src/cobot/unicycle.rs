//! The unicycle cobot: one steered wheel carrying a point in the plane. Task,
//! joint and coupling spaces coincide (`L = identity`); the smallest architecture
//! that exercises the generic framework.

use super::{Architecture, Cvt, JointSpace};
use nalgebra::{Matrix2, SMatrix, SVector, Vector2};

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Unicycle;

impl Architecture<2, 1> for Unicycle {
    const COORDINATES: [&'static str; 2] = ["x", "y"];
    const NAME: &'static str = "unicycle";

    fn cvts(&self) -> [Cvt; 1] {
        [Cvt::Wheel]
    }

    fn coupling_point(&self, r: &SVector<f64, 2>, _i: usize) -> Vector2<f64> {
        *r
    }

    fn coupling_jacobian(&self, _r: &SVector<f64, 2>, _i: usize) -> SMatrix<f64, 2, 2> {
        Matrix2::identity()
    }

    fn coupling_quadratic(
        &self,
        _r: &SVector<f64, 2>,
        _t: &SVector<f64, 2>,
        _i: usize,
    ) -> Vector2<f64> {
        Vector2::zeros()
    }
}

impl JointSpace<2, 1, 2> for Unicycle {
    fn joints(&self, r: &SVector<f64, 2>) -> SVector<f64, 2> {
        *r
    }
    fn joint_jacobian(&self, _r: &SVector<f64, 2>) -> SMatrix<f64, 2, 2> {
        Matrix2::identity()
    }
    fn joint_quadratic(&self, _r: &SVector<f64, 2>, _t: &SVector<f64, 2>) -> SVector<f64, 2> {
        SVector::<f64, 2>::zeros()
    }
    fn transmission(&self, _i: usize) -> SMatrix<f64, 2, 2> {
        Matrix2::identity()
    }
}
