//! The sensor block between plant and controller (Fig. 7): what the plant's true
//! state looks like to the controller. The true steering-angle offsets (a
//! calibration error), Gaussian noise on configuration, steering angles and handle
//! force, and a delay of whole control steps are applied here; the controller's own
//! belief about the offsets is subtracted here too, so that the controller itself
//! has no special cases.

use crate::control::Sensors;
use crate::rng::SplitMix;
use nalgebra::SVector;
use std::collections::VecDeque;

#[derive(Clone, Debug, PartialEq)]
pub struct SensorSpec<const C: usize> {
    /// The sensors' true steering offsets: measured = true + offset, rad.
    pub steering_offset: SVector<f64, C>,
    /// The controller's belief about those offsets, subtracted from the readings.
    pub model_offset: SVector<f64, C>,
    /// Standard deviations: each configuration coordinate (task units), each
    /// steering angle (rad), each handle-force component (N).
    pub config_noise: f64,
    pub steering_noise: f64,
    pub force_noise: f64,
    /// Control delay in whole steps: the controller sees readings this old.
    pub delay: usize,
    pub seed: u64,
}

impl<const C: usize> SensorSpec<C> {
    pub fn ideal() -> Self {
        SensorSpec {
            steering_offset: SVector::zeros(),
            model_offset: SVector::zeros(),
            config_noise: 0.0,
            steering_noise: 0.0,
            force_noise: 0.0,
            delay: 0,
            seed: 0,
        }
    }

    /// Only constant offsets: what the continuous (kinematic) loop can apply.
    pub fn is_static(&self) -> bool {
        self.config_noise == 0.0
            && self.steering_noise == 0.0
            && self.force_noise == 0.0
            && self.delay == 0
    }
}

/// Which sensor a fault hits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    Config,
    Steering,
    Force,
}

/// A sensor fault (injected by the fault schedule).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SensorFault {
    /// The channel stops updating: the controller keeps getting its last value.
    Dropout(Channel),
    /// A value is added to every component of the channel.
    Spike(Channel, f64),
    /// The channel reads NaN.
    NotANumber(Channel),
}

pub struct SensorModel<const N: usize, const C: usize> {
    spec: SensorSpec<C>,
    rng: SplitMix,
    history: VecDeque<Sensors<N, C>>,
    last: Option<Sensors<N, C>>,
    pub fault: Option<SensorFault>,
}

impl<const N: usize, const C: usize> SensorModel<N, C> {
    pub fn new(spec: SensorSpec<C>) -> Self {
        let rng = SplitMix::stream(spec.seed, 1);
        let cap = spec.delay + 1;
        SensorModel {
            spec,
            rng,
            history: VecDeque::with_capacity(cap),
            last: None,
            fault: None,
        }
    }

    pub fn seed(&self) -> u64 {
        self.spec.seed
    }

    /// Calibration only (offsets), no noise or delay.
    #[inline]
    pub fn calibrate(spec: &SensorSpec<C>, s: &Sensors<N, C>) -> Sensors<N, C> {
        let mut out = *s;
        out.steering += spec.steering_offset - spec.model_offset;
        out
    }

    /// The controller's reading of the plant's true sensors at this step.
    pub fn read(&mut self, truth: &Sensors<N, C>) -> Sensors<N, C> {
        let mut s = Self::calibrate(&self.spec, truth);
        let sp = &self.spec;
        if sp.config_noise > 0.0 {
            for v in s.config.iter_mut() {
                *v += sp.config_noise * self.rng.normal();
            }
        }
        if sp.steering_noise > 0.0 {
            for v in s.steering.iter_mut() {
                *v += sp.steering_noise * self.rng.normal();
            }
        }
        if sp.force_noise > 0.0 {
            for v in s.force.iter_mut() {
                *v += sp.force_noise * self.rng.normal();
            }
        }
        if let Some(f) = self.fault {
            let apply = |s: &mut Sensors<N, C>, ch: Channel, g: &dyn Fn(&mut f64)| match ch {
                Channel::Config => s.config.iter_mut().for_each(g),
                Channel::Steering => s.steering.iter_mut().for_each(g),
                Channel::Force => s.force.iter_mut().for_each(g),
            };
            match f {
                SensorFault::Dropout(ch) => {
                    if let Some(last) = self.last {
                        match ch {
                            Channel::Config => {
                                s.config = last.config;
                                s.velocity = last.velocity;
                            }
                            Channel::Steering => s.steering = last.steering,
                            Channel::Force => s.force = last.force,
                        }
                    }
                }
                SensorFault::Spike(ch, v) => apply(&mut s, ch, &|x| *x += v),
                SensorFault::NotANumber(ch) => apply(&mut s, ch, &|x| *x = f64::NAN),
            }
        }
        self.last = Some(s);
        // A ring of the last delay + 1 readings, allocated once.
        if self.history.len() == self.spec.delay + 1 {
            self.history.pop_front();
        }
        self.history.push_back(s);
        self.history[0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(t: f64) -> Sensors<2, 1> {
        Sensors {
            time: t,
            config: SVector::<f64, 2>::new(t, 0.0),
            velocity: SVector::zeros(),
            steering: SVector::<f64, 1>::new(1.0),
            force: SVector::zeros(),
        }
    }

    #[test]
    fn delay_offsets_and_seeded_noise() {
        let mut spec = SensorSpec::<1>::ideal();
        spec.delay = 3;
        spec.steering_offset[0] = 0.02;
        spec.model_offset[0] = 0.005;
        let mut m = SensorModel::<2, 1>::new(spec.clone());
        let seen: Vec<f64> = (0..10).map(|k| m.read(&at(k as f64)).time).collect();
        assert_eq!(seen, vec![0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        assert!((m.read(&at(10.0)).steering[0] - 1.015).abs() < 1e-15);
        spec.delay = 0;
        spec.config_noise = 0.01;
        let draws = |seed| {
            let mut s = spec.clone();
            s.seed = seed;
            let mut m = SensorModel::<2, 1>::new(s);
            (0..5)
                .map(|k| m.read(&at(k as f64)).config[1])
                .collect::<Vec<_>>()
        };
        assert_eq!(draws(1), draws(1));
        assert_ne!(draws(1), draws(2));
        assert!(draws(1).iter().all(|v| v.abs() < 0.06));
    }
}
