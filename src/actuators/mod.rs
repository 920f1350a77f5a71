//! Actuators: the steering servos that turn each CVT. The controller commands a
//! rate; the servo follows it through its bandwidth (a first-order lag), its
//! acceleration limit and its rate limit, and the controller reads back the
//! servo's angle, never its own command.

use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ServoSpec {
    /// Largest steering rate, rad/s.
    #[serde(default = "default_rate")]
    pub rate_limit: f64,
    /// Largest steering acceleration, rad/s^2.
    #[serde(default = "default_accel")]
    pub accel_limit: f64,
    /// Bandwidth of the rate loop, rad/s (the lag's time constant is 1 / bandwidth).
    #[serde(default = "default_bandwidth")]
    pub bandwidth: f64,
}

fn default_rate() -> f64 {
    20.0
}
fn default_accel() -> f64 {
    2000.0
}
fn default_bandwidth() -> f64 {
    200.0
}

impl Default for ServoSpec {
    fn default() -> Self {
        ServoSpec {
            rate_limit: default_rate(),
            accel_limit: default_accel(),
            bandwidth: default_bandwidth(),
        }
    }
}

/// A servo fault (injected by the fault schedule; the controller is not told).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ServoFault {
    /// The servo does not move.
    Stuck,
    /// Its rate limit is scaled by this factor (0..1).
    Slow(f64),
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Servo {
    pub spec: ServoSpec,
    pub angle: f64,
    pub rate: f64,
    /// The commanded rate exceeded the rate limit on the last step.
    pub saturated: bool,
    pub fault: Option<ServoFault>,
}

impl Servo {
    pub fn new(spec: ServoSpec, angle: f64) -> Self {
        Servo {
            spec,
            angle,
            rate: 0.0,
            saturated: false,
            fault: None,
        }
    }

    /// Follows the commanded rate for `dt`: exact first-order lag toward the
    /// rate-limited command, then the acceleration limit. The angle integrates the
    /// average rate over the step (trapezoid), so a steady rate is exact.
    #[inline]
    pub fn step(&mut self, commanded_rate: f64, dt: f64) {
        let limit = match self.fault {
            Some(ServoFault::Stuck) => {
                self.rate = 0.0;
                return;
            }
            Some(ServoFault::Slow(f)) => self.spec.rate_limit * f,
            None => self.spec.rate_limit,
        };
        self.saturated = commanded_rate.abs() > limit;
        let target = commanded_rate.clamp(-limit, limit);
        let alpha = 1.0 - (-self.spec.bandwidth * dt).exp();
        let max_change = self.spec.accel_limit * dt;
        let change = ((target - self.rate) * alpha).clamp(-max_change, max_change);
        let before = self.rate;
        self.rate += change;
        self.angle += 0.5 * (before + self.rate) * dt;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn servo_lag_is_first_order_and_limits_hold() {
        let spec = ServoSpec {
            rate_limit: 5.0,
            accel_limit: 1e9,
            bandwidth: 50.0,
        };
        let mut s = Servo::new(spec, 0.0);
        let dt = 1e-3;
        for _ in 0..20 {
            s.step(1.0, dt);
        }
        // Exact discrete lag: 1 - e^{-bandwidth t} at t = 20 ms.
        assert!((s.rate - (1.0 - (-50.0f64 * 0.02).exp())).abs() < 1e-12);
        for _ in 0..1000 {
            s.step(100.0, dt);
        }
        assert!(s.rate <= 5.0 + 1e-12 && s.saturated);
        let mut a = Servo::new(
            ServoSpec {
                rate_limit: 100.0,
                accel_limit: 10.0,
                bandwidth: 1e6,
            },
            0.0,
        );
        a.step(50.0, dt);
        assert!(
            (a.rate - 0.01).abs() < 1e-12,
            "acceleration limit: {}",
            a.rate
        );
    }
}
