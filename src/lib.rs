//! `cobot`: a simulation testbed for cobot control.
//!
//! The crate follows the block diagram of the paper (Fig. 7):
//! [`operator`] -> [`plant`] -> sensors -> [`control`] (path follower,
//! transformations) -> actuators (steering servos) -> plant, with the kinematic
//! models of the cobots in [`cobot`], the planned paths in [`path`], the wiring and
//! stepping in [`sim`], and world files in [`world`].

// `!(x > 0.0)` is how the checks of user input refuse NaN along with the
// non-positive numbers; `partial_cmp` would hide that.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod actuators;
pub mod cobot;
pub mod control;
pub mod faults;
pub mod figures;
pub mod live;
pub mod math;
pub mod operator;
pub mod output;
pub mod path;
pub mod plant;
pub mod record;
pub mod rng;
pub mod sensors;
pub mod session;
pub mod sim;
pub mod sweep;
pub mod world;

/// The linear algebra the API speaks (`SVector`, `Vector2`, ...), so that a
/// crate using `cobot` needs no version of its own.
pub use nalgebra;
