//! Plants: what the controller drives. The kinematic plant is the paper's own
//! simulation; it shares the cobot model type with the controller (the true
//! parameters here, the nominal ones there).

pub mod kinematic;
pub mod physics;

pub use kinematic::KinematicPlant;
