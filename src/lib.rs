//! `cobot`: a simulation testbed for cobot control.
//!
//! The crate follows the block diagram of the paper (Fig. 7):
//! [`operator`] -> [`plant`] -> sensors -> [`control`] (path follower,
//! transformations) -> actuators (steering servos) -> plant, with the kinematic
//! models of the cobots in [`cobot`], the planned paths in [`path`], the wiring and
//! stepping in [`sim`], and world files in [`world`].

pub mod actuators;
pub mod cobot;
pub mod math;
pub mod path;
pub mod control;
pub mod operator;
pub mod plant;
pub mod sim;
pub mod world;
pub mod cli;
pub mod sweep;
pub mod record;
pub mod rng;
pub mod sensors;
pub mod faults;
