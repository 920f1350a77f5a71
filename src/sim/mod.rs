//! The diagram and the simulator: wires operator, plant, sensors, controller and
//! actuators, steps them, and hands every step to the recording sinks.

mod kinematic_loop;
mod sampled_loop;
mod scenario;
mod stepper;
mod system;

// The sinks a run writes to live in `crate::output`, beside the simulation.
pub use crate::output::columns::{
    markdown_table as columns_table, Column, Columns, PayloadColumn, Presence, Repeat, COLUMNS,
};
pub use crate::output::{
    Background, CsvSink, EventCount, Metrics, MetricsConfig, PartialFile, Person, Summary,
};
pub use kinematic_loop::KinematicLoop;
pub use sampled_loop::{Machine, SampledLoop};
pub use scenario::{AnyScenario, Scenario};
pub use stepper::{
    simulate, Command, CommandError, Law, Observation, Sensed, Simulation, Status, StepError,
};
pub use system::{System, Tracking};

use nalgebra::SVector;
use serde::Serialize;
use std::fmt;

/// Everything known about one logged step. Fixed-size: building one allocates nothing.
#[derive(Clone, Copy, Debug)]
pub struct StepRow<const N: usize, const C: usize> {
    pub step: u64,
    pub time: f64,
    /// Pathlength travelled.
    pub s: f64,
    /// Reference pathlength `s_p` and its rate `s_p'`.
    pub sp: f64,
    pub dsp: f64,
    pub config: SVector<f64, N>,
    pub reference: SVector<f64, N>,
    pub error: SVector<f64, N>,
    /// Distance from `R` to the closest point of the planned path (task units).
    pub distance: f64,
    /// The same in the floor plane alone: metres at the chassis reference point for
    /// Scooter (whose task distance mixes metres and radians); equal to `distance`
    /// for the planar cobots.
    pub planar_distance: f64,
    pub steering: SVector<f64, C>,
    /// Commanded steering rates.
    pub steering_rate: SVector<f64, C>,
    /// Operator speed along the allowed direction (signed).
    pub speed: f64,
    /// `T . T_p`.
    pub alignment: f64,
    /// What the plant reports: the CVTs' disagreement and the servos' measured
    /// rates on both plants; slip, constraint force, skid, the human's force and
    /// kinetic energy on the physics plant (zero on the kinematic one).
    pub plant: crate::plant::PlantReport<N, C>,
    /// What the controller does: following the path, holding the steering (a
    /// detected fault), free mode, on a wall or on a guide (with its index).
    pub mode: crate::control::Mode,
    /// How deep the true configuration is inside a forbidden region, m (0 outside).
    pub penetration: f64,
    /// The person's hand and the force they give from this step on (physics plant).
    pub hand: crate::operator::Hand,
    /// The work the person has done on the cobot since the start, J, and the
    /// passivity margin: that work less the energy the cobot and what it carries
    /// or pushes have gained (docs/theory.md section 12; never below zero for a passive cobot).
    pub energy_in: f64,
    pub passivity_margin: f64,
}

impl<const N: usize, const C: usize> StepRow<N, C> {
    /// A row of zeros: the place a step's row is written into.
    pub fn zero() -> Self {
        StepRow {
            step: 0,
            time: 0.0,
            s: 0.0,
            sp: 0.0,
            dsp: 0.0,
            config: SVector::zeros(),
            reference: SVector::zeros(),
            error: SVector::zeros(),
            distance: 0.0,
            planar_distance: 0.0,
            steering: SVector::zeros(),
            steering_rate: SVector::zeros(),
            speed: 0.0,
            alignment: 0.0,
            plant: Default::default(),
            mode: crate::control::Mode::Path,
            penetration: 0.0,
            hand: Default::default(),
            energy_in: 0.0,
            passivity_margin: 0.0,
        }
    }
}

/// Tracks the closest point of the path from the previous one (Newton), and the
/// distances to it: in task units and in the floor plane.
#[inline]
pub(crate) fn track_closest<const N: usize>(
    path: &dyn crate::path::Path<N>,
    config: &SVector<f64, N>,
    hint: f64,
) -> (f64, f64, f64) {
    let s = path.closest(config, Some(hint));
    let d = path.eval(s).point - config;
    (s, d.norm(), (d[0] * d[0] + d[1] * d[1]).sqrt())
}

/// Things worth a line in the event log.
#[derive(Clone, Debug, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Event {
    Start {
        time: f64,
    },
    /// The rolling direction reversed.
    Reversal {
        time: f64,
        s: f64,
    },
    /// A CVT passed its steering singularity (a wheel on the centre of rotation).
    CvtSingular {
        time: f64,
        s: f64,
    },
    /// The control law could not be evaluated.
    Singularity {
        time: f64,
        s: f64,
        message: String,
    },
    /// A CVT reached its friction limit and skids.
    Skid {
        time: f64,
        cvt: usize,
    },
    /// A skidding CVT grips again.
    Grip {
        time: f64,
        cvt: usize,
    },
    /// An injected fault begins, or ends.
    FaultInjected {
        time: f64,
        what: String,
    },
    FaultEnded {
        time: f64,
        what: String,
    },
    /// The supervisor detected a fault and holds the steering (the passive response).
    Hold {
        time: f64,
        reason: String,
    },
    /// The readings are sound again; the follower re-acquires the path.
    Resume {
        time: f64,
    },
    /// The fixture set switched from one mode to another.
    Switch {
        time: f64,
        from: String,
        to: String,
        why: String,
        /// A wall's release: how long after the sensed pull first pointed back
        /// into the allowed side, s.
        #[serde(skip_serializing_if = "Option::is_none")]
        release_delay: Option<f64>,
    },
    /// The cobot touched an obstacle (`obstacles` now touching), or left the last.
    Contact {
        time: f64,
        obstacles: usize,
    },
    Release {
        time: f64,
    },
    /// The mechanism came onto an end stop or a joint limit, which holds it with
    /// `force` N.
    Stop {
        time: f64,
        force: f64,
    },
    /// A box payload slid off its deck, `slide` m from where it started on it:
    /// the run goes on, the box on the floor.
    OffDeck {
        time: f64,
        slide: f64,
    },
    /// The fixture set was switched on or off (by the world's `fixtures.switches`
    /// or a person in a live session): off, the cobot moves freely.
    Fixtures {
        time: f64,
        on: bool,
    },
    /// The reference point passed the end of an open planned path at pathlength
    /// `s_p`: past it the path continues straight along its end tangent.
    PathEnd {
        time: f64,
        sp: f64,
    },
    End {
        time: f64,
    },
}

impl Event {
    /// The kind's name, as the JSON's `kind` tag writes it.
    pub fn kind(&self) -> &'static str {
        match self {
            Event::Start { .. } => "start",
            Event::Reversal { .. } => "reversal",
            Event::CvtSingular { .. } => "cvt_singular",
            Event::Singularity { .. } => "singularity",
            Event::Skid { .. } => "skid",
            Event::Grip { .. } => "grip",
            Event::FaultInjected { .. } => "fault_injected",
            Event::FaultEnded { .. } => "fault_ended",
            Event::Hold { .. } => "hold",
            Event::Resume { .. } => "resume",
            Event::Switch { .. } => "switch",
            Event::Contact { .. } => "contact",
            Event::Release { .. } => "release",
            Event::Stop { .. } => "stop",
            Event::OffDeck { .. } => "off_deck",
            Event::Fixtures { .. } => "fixtures",
            Event::PathEnd { .. } => "path_end",
            Event::End { .. } => "end",
        }
    }

    pub fn time(&self) -> f64 {
        match self {
            Event::Start { time }
            | Event::Reversal { time, .. }
            | Event::CvtSingular { time, .. }
            | Event::Singularity { time, .. }
            | Event::Skid { time, .. }
            | Event::Grip { time, .. }
            | Event::FaultInjected { time, .. }
            | Event::FaultEnded { time, .. }
            | Event::Hold { time, .. }
            | Event::Resume { time }
            | Event::Switch { time, .. }
            | Event::Contact { time, .. }
            | Event::Release { time }
            | Event::Stop { time, .. }
            | Event::OffDeck { time, .. }
            | Event::Fixtures { time, .. }
            | Event::PathEnd { time, .. }
            | Event::End { time } => *time,
        }
    }
}

impl fmt::Display for Event {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Event::Start { time } => write!(f, "t={time:.3}s start"),
            Event::Reversal { time, s } => {
                write!(f, "t={time:.3}s rolling direction reversed at s={s:.4}")
            }
            Event::CvtSingular { time, s } => write!(
                f,
                "t={time:.3}s a CVT is at its steering singularity at s={s:.4}"
            ),
            Event::Singularity { time, message, .. } => write!(f, "t={time:.3}s {message}"),
            Event::Skid { time, cvt } => {
                write!(f, "t={time:.3}s CVT {cvt} skids (friction limit reached)")
            }
            Event::Grip { time, cvt } => write!(f, "t={time:.3}s CVT {cvt} grips again"),
            Event::FaultInjected { time, what } => write!(f, "t={time:.3}s fault injected: {what}"),
            Event::FaultEnded { time, what } => write!(f, "t={time:.3}s fault over: {what}"),
            Event::Hold { time, reason } => {
                write!(f, "t={time:.3}s holding the steering: {reason}")
            }
            Event::Resume { time } => {
                write!(f, "t={time:.3}s readings sound again: following the path")
            }
            Event::Switch {
                time,
                from,
                to,
                why,
                ..
            } => write!(f, "t={time:.3}s {from} -> {to}: {why}"),
            Event::Contact { time, obstacles } => {
                write!(
                    f,
                    "t={time:.3}s contact with an obstacle ({obstacles} touching)"
                )
            }
            Event::Release { time } => write!(f, "t={time:.3}s clear of every obstacle"),
            Event::Stop { time, force } => write!(
                f,
                "t={time:.3}s onto an end stop or a joint limit, which holds it ({force:.2} N)"
            ),
            Event::OffDeck { time, slide } => write!(
                f,
                "t={time:.3}s the payload slid off the deck ({slide:.3} m from where it started); it goes on, on the floor"
            ),
            Event::Fixtures { time, on } => write!(
                f,
                "t={time:.3}s fixtures {}",
                if *on { "on" } else { "off: free motion" }
            ),
            Event::PathEnd { time, sp } => write!(
                f,
                "t={time:.3}s passed the end of the planned path (s_p = {sp:.4}); it goes on straight along its end tangent"
            ),
            Event::End { time } => write!(f, "t={time:.3}s end"),
        }
    }
}

/// A consumer of a run's steps: CSV, metrics, recordings, tests.
pub trait Sink<const N: usize, const C: usize> {
    /// A logged step (every `log_every`-th, and the last).
    fn row(&mut self, row: &StepRow<N, C>) -> std::io::Result<()>;
    /// Every step, logged or not: what metrics need (default: nothing).
    fn step(&mut self, _row: &StepRow<N, C>) -> std::io::Result<()> {
        Ok(())
    }
    fn event(&mut self, _event: &Event) -> std::io::Result<()> {
        Ok(())
    }
}

/// Fans a step out to several sinks.
pub struct Fanout<'a, const N: usize, const C: usize>(pub Vec<&'a mut dyn Sink<N, C>>);

impl<const N: usize, const C: usize> Sink<N, C> for Fanout<'_, N, C> {
    fn row(&mut self, row: &StepRow<N, C>) -> std::io::Result<()> {
        for s in self.0.iter_mut() {
            s.row(row)?;
        }
        Ok(())
    }
    fn step(&mut self, row: &StepRow<N, C>) -> std::io::Result<()> {
        for s in self.0.iter_mut() {
            s.step(row)?;
        }
        Ok(())
    }
    fn event(&mut self, event: &Event) -> std::io::Result<()> {
        for s in self.0.iter_mut() {
            s.event(event)?;
        }
        Ok(())
    }
}

/// Keeps every row in memory (tests, sweeps).
#[derive(Default, Debug)]
pub struct MemorySink<const N: usize, const C: usize> {
    pub rows: Vec<StepRow<N, C>>,
    pub events: Vec<Event>,
}

impl<const N: usize, const C: usize> Sink<N, C> for MemorySink<N, C> {
    fn row(&mut self, row: &StepRow<N, C>) -> std::io::Result<()> {
        self.rows.push(*row);
        Ok(())
    }
    fn event(&mut self, event: &Event) -> std::io::Result<()> {
        self.events.push(event.clone());
        Ok(())
    }
}

/// Simulation settings.
#[derive(Clone, Copy, Debug)]
pub struct SimSettings {
    /// Step, s.
    pub dt: f64,
    /// Simulated time, s.
    pub duration: f64,
    /// Log every n-th step to the sinks (the first and last are always logged).
    pub log_every: u64,
}

impl SimSettings {
    /// Steps after the initial one.
    pub fn steps(&self) -> u64 {
        (self.duration / self.dt).round() as u64
    }
}

/// Why a run stopped early.
#[derive(Debug)]
pub enum RunError {
    Control {
        time: f64,
        error: crate::control::ControlError,
    },
    NonFinite {
        time: f64,
        what: &'static str,
    },
    Io(std::io::Error),
    Interrupted {
        time: f64,
    },
    /// The plant could not be built.
    Setup(String),
    /// The plant could not take a step (a singular mechanism).
    Plant {
        time: f64,
        error: crate::plant::StepError,
    },
    /// The cobot and what it carries gained more energy than the person's work
    /// by more than the divergence threshold (a passive cobot cannot).
    EnergyDiverged {
        time: f64,
        gained: f64,
        work: f64,
    },
}

impl fmt::Display for RunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RunError::Control { time, error } => write!(f, "at t = {time:.4} s: {error}"),
            RunError::NonFinite { time, what } => write!(
                f,
                "at t = {time:.4} s: the {what} became NaN or infinite (the run diverged)"
            ),
            RunError::Io(e) => write!(f, "writing output: {e}"),
            RunError::Interrupted { time } => write!(f, "interrupted at t = {time:.4} s"),
            RunError::Setup(e) => write!(f, "building the plant: {e}"),
            RunError::Plant { time, error } => write!(f, "at t = {time:.4} s: {error}"),
            RunError::EnergyDiverged { time, gained, work } => write!(
                f,
                "at t = {time:.4} s: the cobot gained {gained:.4} J from {work:.4} J of the person's work, {:.3e} J more than it was given (the energy balance broke: the run diverged)",
                gained - work
            ),
        }
    }
}

impl std::error::Error for RunError {}

impl RunError {
    /// A short name of the failure's kind, for grouping many runs' failures.
    pub fn kind(&self) -> &'static str {
        match self {
            RunError::Control {
                error:
                    crate::control::ControlError::Perpendicular { .. }
                    | crate::control::ControlError::Crossed { .. }
                    | crate::control::ControlError::JointSingular { .. },
                ..
            } => "singular",
            RunError::Control { .. } => "sensed_non_finite",
            RunError::NonFinite { .. } | RunError::EnergyDiverged { .. } => "diverged",
            RunError::Io(_) => "io",
            RunError::Interrupted { .. } => "interrupted",
            RunError::Setup(_) => "setup",
            RunError::Plant { .. } => "plant",
        }
    }
}

impl From<std::io::Error> for RunError {
    fn from(e: std::io::Error) -> Self {
        RunError::Io(e)
    }
}
