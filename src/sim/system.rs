//! A [`System`] is the wired diagram of one run (the paper's continuous loop, or
//! the sampled loop of Fig. 7), with explicit outputs, a command input and its
//! state inside; the stepper (`super::stepper`) owns what every run shares: the
//! step count and clock, the stop flag, the log cadence, the closest point of the
//! planned path, and the start, end and singularity events.

use super::{Command, CommandError, RunError, Sensed, Sink, StepRow};
use nalgebra::SVector;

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
    /// writes the row of the state at `t` into `row` (in place: a row is large,
    /// and a step would otherwise move it several times).
    fn output(
        &mut self,
        k: u64,
        t: f64,
        tracking: &Tracking,
        sink: &mut dyn Sink<N, C>,
        row: &mut StepRow<N, C>,
    ) -> Result<(), RunError>;
    /// Replaces, for the period after the last `output`, what `cmd` gives (the
    /// steering, the person's push), and writes what will be sent into `row`, the
    /// last output's row. A refused command changes nothing.
    fn command(&mut self, cmd: &Command<N, C>, row: &mut StepRow<N, C>)
        -> Result<(), CommandError>;
    /// Whether the plant is moved at the person's speed (the ideal plant) rather
    /// than by their force.
    fn takes_speed(&self) -> bool;
    /// What the controller sensed at the last `output` and made of it.
    fn sensed(&self) -> Sensed<N, C>;
    /// Advances the state from `t` to `t + dt` with what `output` computed (and a
    /// command replaced).
    fn advance(&mut self, t: f64, dt: f64, sink: &mut dyn Sink<N, C>) -> Result<(), RunError>;
    /// Switches the fixture set off or on from the first `output` at or after
    /// time `at`, as a world's `fixtures.switches` do; `false` (and nothing
    /// scheduled) when the controller has no fixture set.
    fn schedule_fixtures(&mut self, _at: f64, _on: bool) -> bool {
        false
    }
    /// Whether the fixture set is on now (`None`: there is none).
    fn fixtures_on(&self) -> Option<bool> {
        None
    }
}
