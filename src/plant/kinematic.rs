//! The ideal kinematic plant (paper section IV): the steering angles are its
//! state, the allowed direction `T` follows from them by the forward
//! transformation, the human sets the speed along it, and ideal servos turn at the
//! commanded rates.

use crate::cobot::{Architecture, Kinematics};
use nalgebra::SVector;

#[derive(Clone, Debug)]
pub struct KinematicPlant<A, const N: usize, const C: usize> {
    /// The true cobot.
    pub arch: A,
    pub config: SVector<f64, N>,
    pub steering: SVector<f64, C>,
    /// Pathlength travelled.
    pub travelled: f64,
    /// The allowed direction at the last step, to keep its sign continuous.
    pub direction: SVector<f64, N>,
    pub disagreement: f64,
}

impl<A: Architecture<N, C>, const N: usize, const C: usize> KinematicPlant<A, N, C> {
    pub fn new(
        arch: A,
        config: SVector<f64, N>,
        steering: SVector<f64, C>,
        direction: SVector<f64, N>,
    ) -> Self {
        let mut p = KinematicPlant {
            arch,
            config,
            steering,
            travelled: 0.0,
            direction,
            disagreement: 0.0,
        };
        p.direction = p.allowed_direction(&config, &steering);
        p
    }

    /// The allowed direction at `(config, steering)`, signed like the remembered one.
    #[inline]
    pub fn allowed_direction(
        &self,
        config: &SVector<f64, N>,
        steering: &SVector<f64, C>,
    ) -> SVector<f64, N> {
        self.signed(self.arch.forward(config, steering).direction)
    }

    #[inline]
    fn signed(&self, d: SVector<f64, N>) -> SVector<f64, N> {
        if d.dot(&self.direction) < 0.0 {
            -d
        } else {
            d
        }
    }

    /// Ends a step: remembers the new direction and the CVTs' disagreement.
    pub fn settle(&mut self) {
        let fwd = self.arch.forward(&self.config, &self.steering);
        self.direction = self.signed(fwd.direction);
        self.disagreement = fwd.disagreement;
    }
}
