//! The one stepper: [`Simulation`] steps a scenario's wired diagram one control
//! period at a time, under the world's own controller and person or under a
//! user's [`Command`] for that step. `cobot run`, the sweeps, the Python package
//! and the live session all drive it, so that there is one loop to trust.
//!
//! A step has two halves. The diagram's outputs at step `k` (the sensors'
//! reading, the controller's decision, the person's force) make the
//! [`Observation`]; a command may then replace, for the period that follows, the
//! steering rates, the direction of motion the steering realises, or the
//! person's push; the row of step `k` (with what was sent) goes to the sinks, and
//! the state advances to step `k + 1`.

use super::{Event, RunError, Scenario, SimSettings, Sink, StepRow, System, Tracking};
use crate::control::{ControlError, Direction, Mode, Reference, Sensors};
use crate::path::Path;
use crate::plant::Physical;
use nalgebra::SVector;
use std::fmt;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// What a user's code replaces for one step; every field `None` leaves it to the
/// world's own controller and person.
///
/// ```
/// use cobot::sim::Command;
/// use nalgebra::Vector1;
/// // The jib's one CVT steered at 0.1 rad/s, the person as the world has them.
/// let c = Command::<2, 1>::steer(Vector1::new(0.1));
/// assert!(c.check().is_ok());
/// assert!(Command::<2, 1>::NONE.is_empty());
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Command<const N: usize, const C: usize> {
    /// Steering rates, rad/s, in place of the controller's (a user's controller).
    pub steering_rates: Option<SVector<f64, C>>,
    /// The direction of motion `T` and its rate per pathlength `T'`, which the
    /// controller's model turns into steering rates (a user's fixture).
    pub direction: Option<Direction<N>>,
    /// The person's generalised force on the physics plant, N (and N m for a
    /// heading), in place of the world's person.
    pub force: Option<SVector<f64, N>>,
    /// The person's force on the handle in the floor plane, N (world frame), in
    /// place of the world's person: applied where a force operator applies its
    /// force, so that it also turns a body whose handle is off its reference
    /// point, with the world's wavering added (what a live session sends).
    pub hand: Option<[f64; 2]>,
    /// The person's speed along the allowed direction on the ideal plant, task
    /// units/s, in place of the world's speed profile.
    pub speed: Option<f64>,
}

impl<const N: usize, const C: usize> Command<N, C> {
    /// The world's own controller and person.
    pub const NONE: Self = Command {
        steering_rates: None,
        direction: None,
        force: None,
        hand: None,
        speed: None,
    };

    /// Steering rates alone.
    pub fn steer(rates: SVector<f64, C>) -> Self {
        Command {
            steering_rates: Some(rates),
            ..Self::NONE
        }
    }

    /// A direction of motion alone.
    pub fn along(direction: Direction<N>) -> Self {
        Command {
            direction: Some(direction),
            ..Self::NONE
        }
    }

    /// The person's force alone.
    pub fn push(force: SVector<f64, N>) -> Self {
        Command {
            force: Some(force),
            ..Self::NONE
        }
    }

    /// The person's hand pushing the handle with `force` (N, world frame) alone.
    pub fn hand(force: [f64; 2]) -> Self {
        Command {
            hand: Some(force),
            ..Self::NONE
        }
    }

    pub fn is_empty(&self) -> bool {
        *self == Self::NONE
    }

    /// Refuses a command no plant can take: a value that is not finite, a
    /// direction of zero length, steering rates and a direction at once.
    pub fn check(&self) -> Result<(), CommandError> {
        fn finite(field: &'static str, v: &[f64]) -> Result<(), CommandError> {
            match v.iter().position(|x| !x.is_finite()) {
                Some(index) => Err(CommandError::NotFinite {
                    field,
                    index,
                    value: v[index],
                }),
                None => Ok(()),
            }
        }
        if let Some(r) = &self.steering_rates {
            finite("steering_rates", r.as_slice())?;
        }
        if let Some(d) = &self.direction {
            finite("direction", d.tangent.as_slice())?;
            finite("curvature", d.curvature.as_slice())?;
            let norm = d.tangent.norm();
            if (norm - 1.0).abs() > 1e-6 {
                return Err(CommandError::NotUnit { norm });
            }
        }
        if let Some(f) = &self.force {
            finite("force", f.as_slice())?;
        }
        if let Some(h) = &self.hand {
            finite("hand", h)?;
        }
        if let Some(s) = self.speed {
            finite("speed", &[s])?;
        }
        if self.steering_rates.is_some() && self.direction.is_some() {
            return Err(CommandError::Both);
        }
        if self.force.is_some() && self.hand.is_some() {
            return Err(CommandError::TwoPushes);
        }
        Ok(())
    }

    /// Refuses the person's push a plant cannot take: a force on the ideal
    /// plant (moved at a speed), a speed on the physics plant (moved by a force).
    pub fn check_plant(&self, takes_speed: bool) -> Result<(), CommandError> {
        for (field, given) in [
            ("force", self.force.is_some()),
            ("hand", self.hand.is_some()),
        ] {
            if given && takes_speed {
                return Err(CommandError::WrongPlant {
                    field,
                    why: "the ideal plant moves at the person's speed, whatever the force: give speed",
                });
            }
        }
        if self.speed.is_some() && !takes_speed {
            return Err(CommandError::WrongPlant {
                field: "speed",
                why: "the physics plant moves under the person's force: give force",
            });
        }
        Ok(())
    }
}

/// Why a command was refused. The step did not happen; the simulation is as it
/// was, and may be stepped again.
#[derive(Clone, Debug, PartialEq)]
pub enum CommandError {
    /// `field[index]` is NaN or infinite.
    NotFinite {
        field: &'static str,
        index: usize,
        value: f64,
    },
    /// `field` has `got` values where the cobot has `expected`.
    Length {
        field: &'static str,
        expected: usize,
        got: usize,
    },
    /// The direction is not a unit vector.
    NotUnit { norm: f64 },
    /// Steering rates and a direction at once: they are two ways to steer.
    Both,
    /// A generalised force and a hand's force at once: they are two pushes.
    TwoPushes,
    /// CVT `cvt`'s servo is faulted this step: it takes no command.
    ServoFaulted { cvt: usize },
    /// This plant cannot take `field`.
    WrongPlant {
        field: &'static str,
        why: &'static str,
    },
    /// A direction needs a reading to steer from, and none was taken yet.
    NoReading,
    /// A curvature was given without the direction it goes with.
    CurvatureAlone,
    /// The controller's law cannot be evaluated under `field` (the command
    /// would turn the motion across the path).
    Unsteerable { field: &'static str, why: String },
}

impl fmt::Display for CommandError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CommandError::NotFinite {
                field,
                index,
                value,
            } => write!(f, "{field}[{index}] = {value}: must be finite"),
            CommandError::Length {
                field,
                expected,
                got,
            } => write!(f, "{field}: {got} values, the cobot takes {expected}"),
            CommandError::NotUnit { norm } => write!(
                f,
                "direction: its length is {norm}, a direction of motion is a unit vector"
            ),
            CommandError::Both => write!(
                f,
                "steering_rates and direction: give one (both steer the CVTs)"
            ),
            CommandError::TwoPushes => {
                write!(f, "force and hand: give one (both are the person's push)")
            }
            CommandError::ServoFaulted { cvt } => write!(
                f,
                "steering_rates: the servo of CVT {cvt} is faulted this step and takes no command"
            ),
            CommandError::WrongPlant { field, why } => write!(f, "{field}: {why}"),
            CommandError::NoReading => write!(
                f,
                "direction: the controller has taken no reading to steer from yet"
            ),
            CommandError::CurvatureAlone => {
                write!(f, "curvature: it goes with a direction: give both")
            }
            CommandError::Unsteerable { field, why } => write!(f, "{field}: {why}"),
        }
    }
}

impl std::error::Error for CommandError {}

/// Why a step did not happen.
#[derive(Debug)]
pub enum StepError {
    /// The command was refused; nothing changed.
    Command(CommandError),
    /// The run failed on this step (a singularity, divergence, a plant that could
    /// not step): what it recorded up to here stays with the sinks.
    Run(RunError),
    /// The run is over (its duration reached, or failed before): `reset` starts
    /// another.
    Over,
}

impl fmt::Display for StepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StepError::Command(e) => write!(f, "command refused: {e}"),
            StepError::Run(e) => write!(f, "run failed: {e}"),
            StepError::Over => write!(
                f,
                "no run under way (before the first reset, or after the run ended): reset starts one"
            ),
        }
    }
}

impl std::error::Error for StepError {}

impl From<RunError> for StepError {
    fn from(e: RunError) -> Self {
        StepError::Run(e)
    }
}

/// What the controller block sensed at a step, and what it made of it.
#[derive(Clone, Copy, Debug)]
pub struct Sensed<const N: usize, const C: usize> {
    /// The sensors' reading (noise, delay, calibration and faults included);
    /// `None` at a step the controller skipped before any reading.
    pub sensors: Option<Sensors<N, C>>,
    /// The reference it follows: `s_p`, `s_p'` and `R_p`, `T_p`, `kN_p`.
    pub reference: Option<Reference<N>>,
    /// The direction its update chose (`T_c`, `T_c'`), where it chose one.
    pub direction: Option<Direction<N>>,
    pub mode: Mode,
}

/// One step's observation: what a controller may sense, and, apart, the true
/// state for evaluation (the CSV row of the step, before a command changes what
/// is sent).
#[derive(Clone, Copy, Debug)]
pub struct Observation<const N: usize, const C: usize> {
    pub sensed: Sensed<N, C>,
    /// The true state: the row the CSV writes for this step.
    pub truth: StepRow<N, C>,
}

/// A user's block in the diagram: it reads each step's observation and gives
/// the step's command, replacing the world's controller, fixture or person for
/// that step (or nothing, with [`Command::NONE`]). A closure is one.
///
/// ```
/// use cobot::sim::{Command, MemorySink, Observation, Simulation};
/// let world = cobot::world::load("jib_line", &[("sim.plant".into(), "\"physics\"".into())]).unwrap();
/// let cobot::sim::AnyScenario::Jib(scenario) = world.build().unwrap() else {
///     unreachable!()
/// };
/// // A fixture that asks for the path's own tangent: the line, no error feedback.
/// let mut along = |o: &Observation<2, 1>| match o.sensed.reference {
///     Some(r) => Command::along(cobot::control::Direction {
///         tangent: r.point.tangent,
///         curvature: nalgebra::Vector2::zeros(),
///     }),
///     None => Command::NONE,
/// };
/// let mut sink = MemorySink::default();
/// Simulation::new(std::sync::Arc::new(scenario))
///     .run_with(&mut along, &mut sink, None)
///     .unwrap();
/// assert!(sink.rows.len() > 100);
/// ```
pub trait Law<const N: usize, const C: usize>: Send {
    /// The command for the step `obs` observes.
    fn command(&mut self, obs: &Observation<N, C>) -> Command<N, C>;
}

impl<F, const N: usize, const C: usize> Law<N, C> for F
where
    F: FnMut(&Observation<N, C>) -> Command<N, C> + Send,
{
    fn command(&mut self, obs: &Observation<N, C>) -> Command<N, C> {
        self(obs)
    }
}

/// Whether the run goes on after a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    Running,
    /// The duration is reached: the last row and the end event went out.
    Finished,
}

/// The step count, the clock, the log cadence and the closest point of the
/// planned path: what every run shares, whoever steps it.
struct Clock {
    k: u64,
    steps: u64,
    dt: f64,
    log_every: u64,
    closest: f64,
    last_sp: Option<f64>,
    end: Option<f64>,
}

impl Clock {
    fn new<const N: usize, const C: usize>(
        system: &dyn System<N, C>,
        path: &dyn Path<N>,
        hint: Option<f64>,
        settings: &SimSettings,
    ) -> Self {
        Clock {
            k: 0,
            steps: settings.steps(),
            dt: settings.dt,
            log_every: settings.log_every,
            closest: path.closest(&system.config(), hint),
            last_sp: None,
            end: path.span().map(|(_, end)| end),
        }
    }

    fn time(&self) -> f64 {
        self.k as f64 * self.dt
    }

    /// The diagram's outputs at the current step, its row written into `row`.
    fn output<const N: usize, const C: usize>(
        &mut self,
        system: &mut dyn System<N, C>,
        path: &dyn Path<N>,
        sink: &mut dyn Sink<N, C>,
        stop: Option<&AtomicBool>,
        row: &mut StepRow<N, C>,
    ) -> Result<(), RunError> {
        let t = self.time();
        if stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
            return Err(RunError::Interrupted { time: t });
        }
        let (near, distance, planar_distance) =
            super::track_closest(path, &system.config(), self.closest);
        self.closest = near;
        let tracking = Tracking {
            closest: near,
            distance,
            planar_distance,
        };
        system.output(self.k, t, &tracking, sink, row)?;
        if let Some(end) = self.end {
            // Only while following the path or holding: on a wall or guide `sp` is
            // that fixture's.
            if matches!(row.mode, Mode::Path | Mode::Hold)
                && self.last_sp.is_some_and(|s| s < end)
                && row.sp >= end
            {
                sink.event(&Event::PathEnd { time: t, sp: end })?;
            }
        }
        self.last_sp = Some(row.sp);
        Ok(())
    }

    /// Hands the current step's row to the sinks and advances the state over one
    /// period; at the last step, ends the run instead.
    fn finish_step<const N: usize, const C: usize>(
        &mut self,
        system: &mut dyn System<N, C>,
        row: &StepRow<N, C>,
        sink: &mut dyn Sink<N, C>,
    ) -> Result<Status, RunError> {
        sink.step(row)?;
        if self.k.is_multiple_of(self.log_every) || self.k == self.steps {
            sink.row(row)?;
        }
        if self.k == self.steps {
            sink.event(&Event::End {
                time: self.steps as f64 * self.dt,
            })?;
            return Ok(Status::Finished);
        }
        system.advance(self.time(), self.dt, sink)?;
        self.k += 1;
        Ok(Status::Running)
    }
}

/// A run that stops on a singularity logs it as an event before it returns.
fn failed<const N: usize, const C: usize>(error: RunError, sink: &mut dyn Sink<N, C>) -> RunError {
    if let RunError::Control { time, error: e } = &error {
        let s = match e {
            ControlError::Perpendicular { s, .. }
            | ControlError::Crossed { s, .. }
            | ControlError::JointSingular { s, .. } => *s,
            _ => f64::NAN,
        };
        let logged = sink.event(&Event::Singularity {
            time: *time,
            s,
            message: e.to_string(),
        });
        if let Err(io) = logged {
            return RunError::Io(io);
        }
    }
    error
}

/// Runs `system` for `settings.duration` under the world's own controller and
/// person, logging every `settings.log_every`-th step (and the last) to `sink`:
/// the loop [`Simulation`] steps, over a diagram the caller owns.
pub fn simulate<const N: usize, const C: usize>(
    system: &mut dyn System<N, C>,
    path: &dyn Path<N>,
    hint: Option<f64>,
    settings: &SimSettings,
    sink: &mut dyn Sink<N, C>,
    stop: Option<&AtomicBool>,
) -> Result<(), RunError> {
    let mut clock = Clock::new(system, path, hint, settings);
    let mut run = |clock: &mut Clock, sink: &mut dyn Sink<N, C>| -> Result<(), RunError> {
        sink.event(&Event::Start { time: 0.0 })?;
        let mut row = StepRow::zero();
        loop {
            clock.output(system, path, sink, stop, &mut row)?;
            if clock.finish_step(system, &row, sink)? == Status::Finished {
                return Ok(());
            }
        }
    };
    run(&mut clock, sink).map_err(|e| failed(e, sink))
}

/// A scenario stepped one control period at a time: the world's blocks wired as
/// `cobot run` wires them, with a user's [`Command`] in place of the controller
/// or the person where one is given.
///
/// The sinks (CSV, metrics, recording) are passed to each call, so that the
/// simulation only steps and its outputs stay beside it.
///
/// ```
/// use cobot::sim::{Command, MemorySink, Simulation};
/// let world = cobot::world::load("jib_line", &[]).unwrap();
/// let cobot::sim::AnyScenario::Jib(scenario) = world.build().unwrap() else {
///     unreachable!()
/// };
/// let mut sink = MemorySink::default();
/// let mut sim = Simulation::new(std::sync::Arc::new(scenario));
/// sim.reset(None, &mut sink).unwrap();
/// // The world's own controller and person for 100 control periods.
/// for _ in 0..100 {
///     sim.step(&Command::NONE, &mut sink).unwrap();
/// }
/// let obs = sim.observe().unwrap();
/// assert_eq!(obs.truth.step, 100);
/// assert!((obs.truth.time - 100.0 * sim.settings().dt).abs() < 1e-12);
/// // The rows handed out so far: every logged step before this one.
/// assert!(!sink.rows.is_empty() && sink.rows.last().unwrap().step < 100);
/// ```
pub struct Simulation<A: Physical<N, C>, const N: usize, const C: usize> {
    scenario: Arc<Scenario<A, N, C>>,
    settings: SimSettings,
    /// The run under way (`None` before the first reset).
    run: Option<Run<N, C>>,
}

/// One run's diagram, clock and current row (not yet handed to the sinks).
struct Run<const N: usize, const C: usize> {
    system: Box<dyn System<N, C> + Send>,
    clock: Clock,
    row: StepRow<N, C>,
    over: bool,
}

impl<A: Physical<N, C>, const N: usize, const C: usize> Simulation<A, N, C> {
    /// A simulation of `scenario` with its own settings; [`Simulation::reset`]
    /// starts it.
    pub fn new(scenario: Arc<Scenario<A, N, C>>) -> Self {
        let settings = scenario.settings;
        Self::with_settings(scenario, settings)
    }

    /// The same with other settings (a log cadence or duration of the caller's).
    pub fn with_settings(scenario: Arc<Scenario<A, N, C>>, settings: SimSettings) -> Self {
        Simulation {
            scenario,
            settings,
            run: None,
        }
    }

    pub fn scenario(&self) -> &Scenario<A, N, C> {
        &self.scenario
    }

    pub fn settings(&self) -> &SimSettings {
        &self.settings
    }

    /// Wires the scenario afresh (with `seed` in place of the world's `sim.seed`
    /// when given), emits the start event and computes the first step's outputs.
    pub fn reset(&mut self, seed: Option<u64>, sink: &mut dyn Sink<N, C>) -> Result<(), RunError> {
        self.reset_until(seed, sink, None)
    }

    fn reset_until(
        &mut self,
        seed: Option<u64>,
        sink: &mut dyn Sink<N, C>,
        stop: Option<&AtomicBool>,
    ) -> Result<(), RunError> {
        self.run = None;
        let (mut system, hint) = self.scenario.system(seed)?;
        let path = &*self.scenario.follower.path;
        let mut clock = Clock::new(system.as_ref(), path, hint, &self.settings);
        let mut row = StepRow::zero();
        sink.event(&Event::Start { time: 0.0 })
            .map_err(RunError::Io)
            .and_then(|_| clock.output(system.as_mut(), path, sink, stop, &mut row))
            .map_err(|e| failed(e, sink))?;
        self.run = Some(Run {
            system,
            clock,
            row,
            over: false,
        });
        Ok(())
    }

    /// The current step's observation (`None` before the first reset).
    pub fn observe(&self) -> Option<Observation<N, C>> {
        self.run.as_ref().map(|r| Observation {
            sensed: r.system.sensed(),
            truth: r.row,
        })
    }

    /// The current step's true row (the observation's `truth`).
    pub fn row(&self) -> Option<&StepRow<N, C>> {
        self.run.as_ref().map(|r| &r.row)
    }

    /// Whether there is no run to step: before the first reset, or after the run
    /// finished or failed.
    pub fn is_over(&self) -> bool {
        self.run.as_ref().is_none_or(|r| r.over)
    }

    /// Sends the current step's command (`cmd` where it replaces the world's
    /// own), hands the step's row to `sink`, and advances to the next step. The
    /// step that reaches the duration also hands out the last row and ends the
    /// run ([`Status::Finished`]): a run of `n` steps takes `n` calls.
    pub fn step(
        &mut self,
        cmd: &Command<N, C>,
        sink: &mut dyn Sink<N, C>,
    ) -> Result<Status, StepError> {
        self.step_until(cmd, sink, None)
    }

    fn step_until(
        &mut self,
        cmd: &Command<N, C>,
        sink: &mut dyn Sink<N, C>,
        stop: Option<&AtomicBool>,
    ) -> Result<Status, StepError> {
        let Some(run) = self.run.as_mut().filter(|r| !r.over) else {
            return Err(StepError::Over);
        };
        if !cmd.is_empty() {
            cmd.check()
                .and_then(|_| cmd.check_plant(run.system.takes_speed()))
                .map_err(StepError::Command)?;
            let mut row = run.row;
            run.system
                .command(cmd, &mut row)
                .map_err(StepError::Command)?;
            run.row = row;
        }
        let path = &*self.scenario.follower.path;
        let stepped = run
            .clock
            .finish_step(run.system.as_mut(), &run.row, sink)
            .and_then(|status| {
                if status == Status::Finished {
                    return Ok(status);
                }
                run.clock
                    .output(run.system.as_mut(), path, sink, stop, &mut run.row)?;
                // The last step's row ends the run: no command follows it, as
                // nothing moves after it.
                if run.clock.k == run.clock.steps {
                    return run.clock.finish_step(run.system.as_mut(), &run.row, sink);
                }
                Ok(Status::Running)
            });
        match stepped {
            Ok(Status::Running) => Ok(Status::Running),
            Ok(Status::Finished) => {
                run.over = true;
                Ok(Status::Finished)
            }
            Err(e) => {
                run.over = true;
                Err(StepError::Run(failed(e, sink)))
            }
        }
    }

    /// Switches the fixture set off or on from the next step's decision on (the
    /// current step's was made): returns that step's time, where a world's
    /// `fixtures.switches` entry does the same; `None` when the controller has no
    /// fixture set or no run is under way.
    pub fn switch_fixtures(&mut self, on: bool) -> Option<f64> {
        let run = self.run.as_mut().filter(|r| !r.over)?;
        let at = (run.clock.k + 1) as f64 * run.clock.dt;
        run.system.schedule_fixtures(at, on).then_some(at)
    }

    /// Whether the fixture set is on at the current step (`None`: none, or no
    /// run under way).
    pub fn fixtures_on(&self) -> Option<bool> {
        self.run.as_ref().and_then(|r| r.system.fixtures_on())
    }

    /// Ends the run at the current step, as if its duration ended here: the
    /// step's row is the last one handed out, with the end event (what a world
    /// whose `sim.duration` is this step's time writes).
    pub fn finish(&mut self, sink: &mut dyn Sink<N, C>) -> Result<(), RunError> {
        let Some(run) = self.run.as_mut().filter(|r| !r.over) else {
            return Ok(());
        };
        run.over = true;
        run.clock.steps = run.clock.k;
        run.clock
            .finish_step(run.system.as_mut(), &run.row, sink)
            .map(|_| ())
    }

    /// Resets with the world's seed and steps to the end, each step's command
    /// from `law`.
    pub fn run_with(
        &mut self,
        law: &mut dyn Law<N, C>,
        sink: &mut dyn Sink<N, C>,
        stop: Option<&AtomicBool>,
    ) -> Result<(), StepError> {
        self.reset_until(None, sink, stop)?;
        loop {
            let Some(obs) = self.observe() else {
                return Err(StepError::Over);
            };
            let cmd = law.command(&obs);
            if self.step_until(&cmd, sink, stop)? == Status::Finished {
                return Ok(());
            }
        }
    }

    /// Resets with the world's seed and steps to the end under the world's own
    /// controller and person: what `cobot run` does. `stop` interrupts it.
    pub fn run(
        &mut self,
        sink: &mut dyn Sink<N, C>,
        stop: Option<&AtomicBool>,
    ) -> Result<(), RunError> {
        self.reset_until(None, sink, stop)?;
        loop {
            match self.step_until(&Command::NONE, sink, stop) {
                Ok(Status::Running) => {}
                Ok(Status::Finished) => return Ok(()),
                Err(StepError::Run(e)) => return Err(e),
                // An empty command is never refused, and the run was just reset.
                Err(e @ (StepError::Command(_) | StepError::Over)) => unreachable!("{e}"),
            }
        }
    }
}
