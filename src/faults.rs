//! Fault injection: a schedule of faults, each applied where it happens in the
//! machine (the servos, the sensors, the human's force, the controller's clock),
//! never in the controller's logic.

use crate::actuators::ServoFault;
use crate::sensors::SensorFault;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FaultKind {
    Servo {
        cvt: usize,
        fault: ServoFault,
    },
    Sensor(SensorFault),
    /// A sudden push: added to the human's generalised force.
    ForceSpike([f64; 3]),
    /// The controller misses its updates: the servos keep the last command.
    SkipUpdate,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fault {
    pub kind: FaultKind,
    pub start: f64,
    pub duration: f64,
}

impl Fault {
    pub fn active(&self, t: f64) -> bool {
        t >= self.start && t < self.start + self.duration
    }

    pub fn describe(&self) -> String {
        match self.kind {
            FaultKind::Servo {
                cvt,
                fault: ServoFault::Stuck,
            } => format!("servo {cvt} stuck"),
            FaultKind::Servo {
                cvt,
                fault: ServoFault::Slow(f),
            } => format!("servo {cvt} slowed to {:.0}% of its rate limit", 100.0 * f),
            FaultKind::Sensor(SensorFault::Dropout(ch)) => {
                format!("{ch:?} sensor drops out (stale values)").to_lowercase()
            }
            FaultKind::Sensor(SensorFault::Spike(ch, v)) => {
                format!("{ch:?} sensor spikes by {v}").to_lowercase()
            }
            FaultKind::Sensor(SensorFault::NotANumber(ch)) => {
                format!("{ch:?} sensor reads NaN").to_lowercase()
            }
            FaultKind::ForceSpike(f) => {
                format!("handle force spike ({}, {}, {})", f[0], f[1], f[2])
            }
            FaultKind::SkipUpdate => "controller updates skipped".to_string(),
        }
    }
}

/// The faults of a run, applied by the sampled loop at each control step.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FaultSchedule {
    pub faults: Vec<Fault>,
}

impl FaultSchedule {
    pub fn is_empty(&self) -> bool {
        self.faults.is_empty()
    }
}
