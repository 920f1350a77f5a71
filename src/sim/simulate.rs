//! The simulator: it only steps. A [`System`] is the wired diagram of one run (the
//! paper's continuous loop, or the sampled loop of Fig. 7); `simulate` owns what
//! every run shares: the step count and clock, the stop flag, the log cadence, the
//! closest point of the planned path, and the start, end and singularity events.

use super::{Event, RunError, SimSettings, Sink, StepRow};
use crate::control::{ControlError, Mode};
use crate::path::Path;
use nalgebra::SVector;
use std::sync::atomic::{AtomicBool, Ordering};

/// Where the true configuration is relative to the planned path (what the rows and
/// metrics measure).
#[derive(Clone, Copy, Debug)]
pub struct Tracking {
    /// Pathlength of the closest point.
    pub closest: f64,
    /// Distance to it, task units.
    pub distance: f64,
    /// The same in the floor plane, m.
    pub planar_distance: f64,
}

/// One run's diagram: outputs at a step, then the state advanced over one period.
pub trait System<const N: usize, const C: usize> {
    /// The true configuration now.
    fn config(&self) -> SVector<f64, N>;
    /// Evaluates the blocks at step `k` (time `t`), reports their events, and
    /// returns the row of the state at `t`.
    fn output(
        &mut self,
        k: u64,
        t: f64,
        tracking: &Tracking,
        sink: &mut dyn Sink<N, C>,
    ) -> Result<StepRow<N, C>, RunError>;
    /// Advances the state from `t` to `t + dt` with what `output` computed.
    fn advance(&mut self, t: f64, dt: f64, sink: &mut dyn Sink<N, C>) -> Result<(), RunError>;
}

/// Runs `system` for `settings.duration`, logging every `settings.log_every`-th step
/// (and the last) to `sink`. A run that stops on a singularity logs it as an event
/// before returning the error.
pub fn simulate<const N: usize, const C: usize>(
    system: &mut dyn System<N, C>,
    path: &dyn Path<N>,
    hint: Option<f64>,
    settings: &SimSettings,
    sink: &mut dyn Sink<N, C>,
    stop: Option<&AtomicBool>,
) -> Result<(), RunError> {
    let result = steps(system, path, hint, settings, sink, stop);
    if let Err(RunError::Control { time, error }) = &result {
        let s = match error {
            ControlError::Perpendicular { s, .. }
            | ControlError::Crossed { s, .. }
            | ControlError::JointSingular { s, .. } => *s,
            _ => f64::NAN,
        };
        sink.event(&Event::Singularity {
            time: *time,
            s,
            message: error.to_string(),
        })?;
    }
    result
}

fn steps<const N: usize, const C: usize>(
    system: &mut dyn System<N, C>,
    path: &dyn Path<N>,
    hint: Option<f64>,
    settings: &SimSettings,
    sink: &mut dyn Sink<N, C>,
    stop: Option<&AtomicBool>,
) -> Result<(), RunError> {
    let dt = settings.dt;
    let steps = settings.steps();
    let mut closest = path.closest(&system.config(), hint);
    let mut last_sp: Option<f64> = None;
    let end = path.span().map(|(_, end)| end);
    sink.event(&Event::Start { time: 0.0 })?;
    for k in 0..=steps {
        let t = k as f64 * dt;
        if stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
            return Err(RunError::Interrupted { time: t });
        }
        let (near, distance, planar_distance) =
            super::track_closest(path, &system.config(), closest);
        closest = near;
        let tracking = Tracking {
            closest,
            distance,
            planar_distance,
        };
        let row = system.output(k, t, &tracking, sink)?;
        if let Some(end) = end {
            // Only while following the path (mode 0) or holding (1): on a wall or
            // guide `sp` is that fixture's.
            if matches!(row.mode, Mode::Path | Mode::Hold)
                && last_sp.is_some_and(|s| s < end)
                && row.sp >= end
            {
                sink.event(&Event::PathEnd { time: t, sp: end })?;
            }
        }
        last_sp = Some(row.sp);
        sink.step(&row)?;
        if k % settings.log_every == 0 || k == steps {
            sink.row(&row)?;
        }
        if k == steps {
            break;
        }
        system.advance(t, dt, sink)?;
    }
    sink.event(&Event::End {
        time: steps as f64 * dt,
    })?;
    Ok(())
}
