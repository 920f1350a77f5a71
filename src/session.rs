//! A simulation of any cobot behind one face, with flat `f64` input and output:
//! what the Python package and other callers that do not know the cobot's
//! dimensions at compile time drive. It wraps the one stepper
//! ([`crate::sim::Simulation`]) and owns the outputs a run writes beside it: the
//! metrics and summary, the CSV, the recording, the rows kept in memory.
//!
//! ```
//! use cobot::session::{FlatCommand, Outputs, Session};
//! let world = cobot::world::load("jib_line", &[]).unwrap();
//! let mut session = Session::new(&world, Outputs::default()).unwrap();
//! session.reset(None).unwrap();
//! let layout = session.layout().clone();
//! let mut obs = vec![0.0; layout.observation.len()];
//! session.step(&FlatCommand::default()).unwrap();
//! session.observe(&mut obs);
//! assert_eq!(obs[layout.index("time").unwrap()], 0.001);
//! ```

use crate::control::Direction;
use crate::output::columns::Columns;
use crate::plant::Physical;
use crate::record::{RerunSink, Sinks};
use crate::sim::{
    Command, CommandError, CsvSink, Event, Metrics, Observation, PartialFile, RunError, Scenario,
    SimSettings, Simulation, Sink, Status, StepError, StepRow, Summary,
};
use crate::world::{World, WorldError};
use nalgebra::SVector;
use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Instant;

/// What a session writes as it steps: named when it is built. Each run (each
/// reset) writes its own files: the first under these names, the next with
/// `-1`, `-2`, ... before the extension (`mine.csv`, `mine-1.csv`), each
/// under a `.partial` name until its run ends, and left so when it does not.
#[derive(Clone, Debug, Default)]
pub struct Outputs {
    /// The per-step CSV.
    pub csv: Option<PathBuf>,
    /// A Rerun recording (`.rrd`).
    pub recording: Option<PathBuf>,
    /// Keep the logged rows in memory (their columns as [`Session::columns`]).
    pub keep_rows: bool,
    /// Log every n-th step (`None`: the world's `sim.log_every`).
    pub log_every: Option<u64>,
    /// Stream the recording to a Rerun viewer: one spawned (or the one already
    /// listening, for later runs), or one at this address.
    pub spawn: bool,
    pub connect: Option<String>,
    /// Go on without the recording's stream when no viewer listens.
    pub viewer_optional: bool,
    /// The number the first run's files take (0: the names themselves; `n`:
    /// `mine-n.csv`), the next runs' counting on from it.
    pub first: u64,
}

/// Where the cobot is at the current step, for drawing it over the
/// [`Scene`]: the true state, as the row has it.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Pose {
    pub time: f64,
    pub config: Vec<f64>,
    pub steering: Vec<f64>,
    /// An arm's points from the base through each joint to the end effector.
    pub links: Vec<[f64; 2]>,
    /// The person's hand on the handle: where it is, how it moves, the force
    /// on it (N), and where a person who reacts means it to be.
    pub hand: [f64; 2],
    pub hand_velocity: [f64; 2],
    pub force: [f64; 2],
    /// The speed along the allowed direction, task units/s.
    pub speed: f64,
    /// What the controller does ("free", "wall 0", ...), and how deep the
    /// cobot is inside a forbidden region, m.
    pub mode: String,
    pub penetration: f64,
    pub payload: Option<[f64; 2]>,
    pub contact: Option<[f64; 2]>,
    /// Whether the world's fixtures are on (`None`: it has none).
    pub fixtures: Option<bool>,
}

/// How the flat observation and the rows are laid out.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    /// The cobot's kind ("jib", "scooter", ...), its task coordinates' names
    /// and its number of CVTs.
    pub cobot: &'static str,
    pub coordinates: Vec<&'static str>,
    pub cvts: usize,
    /// Whether the plant is the physics plant (takes a force) or the ideal one
    /// (takes a speed).
    pub physics: bool,
    /// The observation's values, by name (`config.x`, `steering.0`, ...).
    pub observation: Vec<String>,
    /// The observation's groups: name, first index, length (`config`, 0, 2).
    pub groups: Vec<(&'static str, usize, usize)>,
    /// The CSV's columns: a row of the true state.
    pub columns: Vec<String>,
    /// Steps after the first, and the control period, s.
    pub steps: u64,
    pub dt: f64,
    /// The servos' rate limit, rad/s: what a steering command is clamped to.
    pub max_steering_rate: f64,
    pub scene: Scene,
}

impl Layout {
    /// The index of a named observation value.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.observation.iter().position(|n| n == name)
    }
}

/// What stays fixed over a run, for drawing the floor plan: the same outlines
/// the recording draws (the planned path, obstacles, walls and guides) and the
/// cobot's body.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Scene {
    /// The planned path in the floor plane, 1 cm apart over the stretch a run
    /// starts on.
    pub planned: Vec<[f64; 2]>,
    pub obstacles: Vec<Vec<[f64; 2]>>,
    pub walls: Vec<Vec<[f64; 2]>>,
    pub guides: Vec<Vec<[f64; 2]>>,
    /// "chassis" (posed by the configuration: `outline` in the body frame),
    /// "boom" (from `pivot` to the end effector), "chain" or "point".
    pub body: &'static str,
    pub outline: Vec<[f64; 2]>,
    pub pivot: Option<[f64; 2]>,
    /// The task coordinate of the heading, where the body turns.
    pub heading: Option<usize>,
}

impl Scene {
    fn of<A: Physical<N, C>, const N: usize, const C: usize>(s: &Scenario<A, N, C>) -> Scene {
        let planned = s.planned().iter().map(|p| [p[0], p[1]]).collect();
        let (walls, guides) = match &s.fixtures {
            Some(f) => f.outlines(0.01, (s.state.sp - 1.0, s.state.sp + 20.0)),
            None => (Vec::new(), Vec::new()),
        };
        let (body, outline, pivot) = match s.plant.arch().body() {
            crate::cobot::Body::Chassis { outline } => ("chassis", outline, None),
            crate::cobot::Body::Boom { pivot } => ("boom", Vec::new(), Some(pivot)),
            crate::cobot::Body::Chain => ("chain", Vec::new(), None),
            crate::cobot::Body::Point => ("point", Vec::new(), None),
        };
        Scene {
            planned,
            obstacles: crate::plant::physics::Scene::outlines(s.obstacles(), 48),
            walls,
            guides,
            body,
            outline,
            pivot,
            heading: A::FRAME.heading,
        }
    }
}

/// A command with its vectors as slices, checked against the cobot's dimensions.
#[derive(Clone, Copy, Debug, Default)]
pub struct FlatCommand<'a> {
    pub steering_rates: Option<&'a [f64]>,
    /// `T`, and `T'` with it (zero when not given).
    pub direction: Option<&'a [f64]>,
    pub curvature: Option<&'a [f64]>,
    pub force: Option<&'a [f64]>,
    /// The person's force on the handle in the floor plane, N (x, y).
    pub hand: Option<[f64; 2]>,
    pub speed: Option<f64>,
}

impl FlatCommand<'_> {
    fn typed<const N: usize, const C: usize>(&self) -> Result<Command<N, C>, CommandError> {
        fn vector<const M: usize>(
            field: &'static str,
            v: Option<&[f64]>,
        ) -> Result<Option<SVector<f64, M>>, CommandError> {
            match v {
                None => Ok(None),
                Some(v) if v.len() == M => Ok(Some(SVector::from_column_slice(v))),
                Some(v) => Err(CommandError::Length {
                    field,
                    expected: M,
                    got: v.len(),
                }),
            }
        }
        if self.curvature.is_some() && self.direction.is_none() {
            return Err(CommandError::CurvatureAlone);
        }
        Ok(Command {
            steering_rates: vector("steering_rates", self.steering_rates)?,
            direction: match vector::<N>("direction", self.direction)? {
                Some(tangent) => Some(Direction {
                    tangent,
                    curvature: vector("curvature", self.curvature)?.unwrap_or_else(SVector::zeros),
                }),
                None => None,
            },
            force: vector("force", self.force)?,
            hand: self.hand,
            speed: self.speed,
        })
    }
}

/// Why a session could not be built.
#[derive(Debug)]
pub enum SessionError {
    /// The world's problems, each with its file, line and key.
    World(WorldError),
    /// An output could not be opened.
    Output(String),
}

impl std::fmt::Display for SessionError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SessionError::World(e) => write!(f, "{e}"),
            SessionError::Output(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for SessionError {}

/// A simulation of any cobot, with its outputs.
pub struct Session {
    inner: Box<dyn Stepping>,
}

impl Session {
    /// Builds `world` and opens `outputs`.
    pub fn new(world: &World, outputs: Outputs) -> Result<Session, SessionError> {
        let scenario = world.build().map_err(SessionError::World)?;
        let inner: Box<dyn Stepping> = crate::each_scenario!(scenario, s => {
            Box::new(Typed::new(s, world, &outputs)?)
        });
        Ok(Session { inner })
    }

    pub fn layout(&self) -> &Layout {
        self.inner.layout()
    }

    /// Starts a run (with `seed` in place of the world's `sim.seed`), with files
    /// of its own ([`Outputs`]). A run under way is ended first, its files kept
    /// under their `.partial` names as far as it got.
    pub fn reset(&mut self, seed: Option<u64>) -> Result<(), RunError> {
        self.inner.reset(seed)
    }

    /// One step under `cmd` (empty: the world's own controller and person).
    pub fn step(&mut self, cmd: &FlatCommand) -> Result<Status, StepError> {
        self.inner.step(cmd)
    }

    /// A run to the end under the world's own controller and person, as `cobot run`.
    pub fn run(&mut self, stop: Option<&AtomicBool>) -> Result<(), RunError> {
        self.inner.run(stop)
    }

    /// Writes the current observation into `out` (laid out as
    /// [`Layout::observation`]; NaN where a value does not exist at this step,
    /// such as the reference in free mode).
    ///
    /// # Panics
    /// When `out` is not the layout's observation long: a caller's mistake.
    pub fn observe(&self, out: &mut [f64]) {
        assert_eq!(
            out.len(),
            self.layout().observation.len(),
            "Session::observe: the slice must be the layout's observation long"
        );
        self.inner.observe(out)
    }

    /// Writes the current step's true row into `out` (laid out as
    /// [`Layout::columns`]).
    ///
    /// # Panics
    /// When `out` is not the layout's row long: a caller's mistake.
    pub fn truth(&mut self, out: &mut [f64]) {
        assert_eq!(
            out.len(),
            self.layout().columns.len(),
            "Session::truth: the slice must be the layout's row long"
        );
        self.inner.truth(out)
    }

    pub fn is_over(&self) -> bool {
        self.inner.is_over()
    }

    /// The steering angles the controller's model gives for the direction of
    /// motion `direction` at the sensed configuration (the tangent
    /// transformation, each angle the one nearest the sensed angle), into `out`.
    pub fn steering_for(&self, direction: &[f64], out: &mut [f64]) -> Result<(), CommandError> {
        self.inner.steering_for(direction, out)
    }

    /// The metrics of the run so far.
    pub fn summary(&self) -> Summary {
        self.inner.summary()
    }

    /// The events of the run so far.
    pub fn events(&self) -> &[Event] {
        self.inner.events()
    }

    /// The logged rows kept in memory (with [`Outputs::keep_rows`]), one after
    /// another, each [`Layout::columns`] wide.
    pub fn rows(&self) -> &[f64] {
        self.inner.rows()
    }

    /// Ends the run at the current step, as if its duration ended here (the
    /// step's row is the last, with the end event): a run of a person's own
    /// length. Its files keep their names at [`Session::close`] or the next reset.
    pub fn finish(&mut self) -> Result<(), RunError> {
        self.inner.finish()
    }

    /// Switches the fixture set off or on from the next step's decision on;
    /// returns that step's time (`None`: no fixture set, or no run under way).
    pub fn switch_fixtures(&mut self, on: bool) -> Option<f64> {
        self.inner.switch_fixtures(on)
    }

    /// The current step's pose, written into `out` (its vectors reused).
    pub fn pose(&mut self, out: &mut Pose) {
        self.inner.pose(out)
    }

    /// Ends the run's outputs: a run that reached its end renames its CSV and
    /// recording to their names; otherwise they stay under their `.partial`
    /// names. Returns the files kept under `.partial` names, this run's and
    /// earlier runs'.
    pub fn close(&mut self) -> Result<Vec<PathBuf>, String> {
        self.inner.close()
    }
}

/// The face every cobot's simulation shows the session.
trait Stepping: Send {
    fn layout(&self) -> &Layout;
    fn reset(&mut self, seed: Option<u64>) -> Result<(), RunError>;
    fn step(&mut self, cmd: &FlatCommand) -> Result<Status, StepError>;
    fn run(&mut self, stop: Option<&AtomicBool>) -> Result<(), RunError>;
    fn observe(&self, out: &mut [f64]);
    fn truth(&mut self, out: &mut [f64]);
    fn is_over(&self) -> bool;
    fn steering_for(&self, direction: &[f64], out: &mut [f64]) -> Result<(), CommandError>;
    fn summary(&self) -> Summary;
    fn events(&self) -> &[Event];
    fn rows(&self) -> &[f64];
    fn close(&mut self) -> Result<Vec<PathBuf>, String>;
    fn finish(&mut self) -> Result<(), RunError>;
    fn switch_fixtures(&mut self, on: bool) -> Option<f64>;
    fn pose(&mut self, out: &mut Pose);
}

/// What one run writes, beside the simulation.
struct Writers<const N: usize, const C: usize> {
    metrics: Metrics,
    started: Instant,
    csv: Option<(PartialFile, CsvSink<BufWriter<File>>)>,
    recording: Option<(Sinks, RerunSink<N, C>)>,
    /// The rows kept in memory, one after another, and one row's values.
    store: Option<Vec<f64>>,
    values: Vec<f64>,
    columns: Columns,
    events: Vec<Event>,
}

impl<const N: usize, const C: usize> Sink<N, C> for Writers<N, C> {
    fn row(&mut self, row: &StepRow<N, C>) -> std::io::Result<()> {
        self.metrics.row(row)?;
        if let Some((_, csv)) = &mut self.csv {
            csv.row(row)?;
        }
        if let Some((_, rec)) = &mut self.recording {
            rec.row(row)?;
        }
        if let Some(store) = &mut self.store {
            self.columns.push_values(row, store);
        }
        Ok(())
    }

    fn step(&mut self, row: &StepRow<N, C>) -> std::io::Result<()> {
        self.metrics.step(row)?;
        if let Some((_, rec)) = &mut self.recording {
            rec.step(row)?;
        }
        Ok(())
    }

    fn event(&mut self, event: &Event) -> std::io::Result<()> {
        Sink::<N, C>::event(&mut self.metrics, event)?;
        if let Some((_, rec)) = &mut self.recording {
            rec.event(event)?;
        }
        self.events.push(event.clone());
        Ok(())
    }
}

struct Typed<A: Physical<N, C>, const N: usize, const C: usize> {
    sim: Simulation<A, N, C>,
    world: World,
    outputs: Outputs,
    layout: Layout,
    writers: Writers<N, C>,
    /// Runs started, whether the last reached its end, and the files earlier
    /// runs left under `.partial` names.
    runs: u64,
    finished: bool,
    kept: Vec<PathBuf>,
}

impl<A: Physical<N, C>, const N: usize, const C: usize> Typed<A, N, C> {
    fn new(s: Scenario<A, N, C>, world: &World, outputs: &Outputs) -> Result<Self, SessionError> {
        let mut settings: SimSettings = s.settings;
        if let Some(n) = outputs.log_every {
            if n == 0 {
                return Err(SessionError::Output(
                    "log_every: must be at least 1".to_string(),
                ));
            }
            settings.log_every = n;
        }
        let columns = s.coordinates();
        let mut layout = layout::<A, N, C>(&columns, &settings);
        layout.max_steering_rate = s.supervisor.max_rate;
        layout.scene = Scene::of(&s);
        for path in outputs.csv.iter().chain(&outputs.recording) {
            writable(path).map_err(SessionError::Output)?;
        }
        let scenario = Arc::new(s);
        // The files open when a run starts; until then only the metrics.
        let writers = open_writers(&scenario, world, &settings, &Outputs::default(), 0, None)?;
        Ok(Typed {
            sim: Simulation::with_settings(scenario, settings),
            world: world.clone(),
            outputs: outputs.clone(),
            layout,
            writers,
            runs: 0,
            finished: false,
            kept: Vec::new(),
        })
    }

    /// A new run's writers (its files numbered after the first run's), the last
    /// run's closed first.
    fn renew(&mut self, seed: Option<u64>) -> Result<(), RunError> {
        let kept = self.close_run().map_err(RunError::Setup)?;
        self.kept.extend(kept);
        self.writers = open_writers(
            self.sim.scenario(),
            &self.world,
            self.sim.settings(),
            &self.outputs,
            self.outputs.first + self.runs,
            seed,
        )
        .map_err(|e| RunError::Setup(e.to_string()))?;
        self.runs += 1;
        self.finished = false;
        Ok(())
    }

    fn observation(&self) -> Option<Observation<N, C>> {
        self.sim.observe()
    }
}

/// Whether a file can be made at `path`: its folder exists and it is not a folder.
fn writable(path: &std::path::Path) -> Result<(), String> {
    let folder = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => std::path::Path::new("."),
    };
    if path.is_dir() {
        return Err(format!("{}: is a folder", path.display()));
    }
    if !folder.is_dir() {
        return Err(format!(
            "{}: no folder {}",
            path.display(),
            folder.display()
        ));
    }
    Ok(())
}

/// Run `run`'s name for an output named `path`: the name itself for run 0,
/// `stem-run.ext` after it.
pub fn numbered(path: &std::path::Path, run: u64) -> PathBuf {
    if run == 0 {
        return path.to_path_buf();
    }
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy())
        .unwrap_or_default();
    let name = match path.extension() {
        Some(ext) => format!("{stem}-{run}.{}", ext.to_string_lossy()),
        None => format!("{stem}-{run}"),
    };
    path.with_file_name(name)
}

fn open_writers<A: Physical<N, C>, const N: usize, const C: usize>(
    s: &Scenario<A, N, C>,
    world: &World,
    settings: &SimSettings,
    outputs: &Outputs,
    run: u64,
    seed: Option<u64>,
) -> Result<Writers<N, C>, SessionError> {
    let columns = s.coordinates();
    let csv = match outputs.csv.as_ref().map(|p| numbered(p, run)) {
        Some(path) => {
            let (file, w) = PartialFile::create(&path).map_err(|e| {
                SessionError::Output(format!(
                    "csv {}: cannot create the file: {e}",
                    path.display()
                ))
            })?;
            let sink = CsvSink::new(w, &columns)
                .map_err(|e| SessionError::Output(format!("csv {}: {e}", path.display())))?;
            Some((file, sink))
        }
        None => None,
    };
    let streams = outputs.spawn || outputs.connect.is_some();
    let recording = match (
        outputs.recording.as_ref().map(|p| numbered(p, run)),
        streams,
    ) {
        (None, false) => None,
        (save, _) => {
            let sinks = Sinks {
                save,
                // A viewer already listening (the first run's) takes later runs.
                spawn: outputs.spawn,
                connect: outputs.connect.clone(),
                viewer_optional: outputs.viewer_optional,
            };
            let rec = crate::record::open_run(s, world, settings, seed, &sinks)
                .map_err(SessionError::Output)?;
            Some((sinks, rec))
        }
    };
    let width = columns.names().len();
    Ok(Writers {
        metrics: Metrics::new(s.metrics),
        started: Instant::now(),
        csv,
        recording,
        store: outputs.keep_rows.then(Vec::new),
        values: Vec::with_capacity(width),
        columns,
        events: Vec::new(),
    })
}

/// How many values an observation group has.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Size {
    /// One number.
    One,
    /// One per task coordinate.
    Task,
    /// One per CVT.
    Cvts,
    /// A point in the floor plane (x, y).
    Plane,
}

/// The observation's groups in their order: name, size, meaning. The layout,
/// the Python package's attributes and docs/api.md's table all come from it.
pub const GROUPS: &[(&str, Size, &str)] = &[
    ("time", Size::One, "the step's time, s"),
    ("config", Size::Task, "the sensed configuration `R`"),
    ("velocity", Size::Task, "the sensed velocity `R'`"),
    ("steering", Size::Cvts, "the sensed steering angles, rad"),
    (
        "force",
        Size::Task,
        "the sensed handle force (N, and N m for a heading)",
    ),
    (
        "sp",
        Size::One,
        "the reference pathlength `s_p` of the path the world's controller follows",
    ),
    ("dsp", Size::One, "its rate per pathlength `s_p'`"),
    ("reference", Size::Task, "the reference point `R_p(s_p)`"),
    (
        "tangent",
        Size::Task,
        "the path's unit tangent there, `T_p`",
    ),
    (
        "error",
        Size::Task,
        "the sensed configuration less the reference, `R - R_p`",
    ),
    (
        "direction",
        Size::Task,
        "the direction of motion the world's controller chose, `T_c`",
    ),
    ("curvature", Size::Task, "its rate per pathlength, `T_c'`"),
    (
        "mode",
        Size::One,
        "what the controller does: 0 path, 1 hold, 2 free, 3 wall, 4 guide",
    ),
    (
        "fixture",
        Size::One,
        "the active wall's or guide's index, -1 for none",
    ),
    ("contacts", Size::One, "obstacles touching the cobot"),
    ("hand", Size::Plane, "the person's hand on the handle, m"),
    (
        "intent",
        Size::Plane,
        "where the person means the hand to be, m",
    ),
];

/// docs/api.md's table of the observation's groups.
pub fn observation_table() -> String {
    let mut t = String::from("| group | values | meaning |\n|---|---|---|\n");
    for (name, size, meaning) in GROUPS {
        let values = match size {
            Size::One => "1",
            Size::Task => "one per task coordinate",
            Size::Cvts => "one per CVT",
            Size::Plane => "x, y",
        };
        t.push_str(&format!("| `{name}` | {values} | {meaning} |\n"));
    }
    t
}

/// The observation's names and groups for a cobot.
fn layout<A: Physical<N, C>, const N: usize, const C: usize>(
    columns: &Columns,
    settings: &SimSettings,
) -> Layout {
    let mut names = Vec::new();
    let mut groups = Vec::new();
    for (name, size, _) in GROUPS {
        let parts: Vec<String> = match size {
            Size::One => vec![String::new()],
            Size::Task => A::COORDINATES.iter().map(|c| c.to_string()).collect(),
            Size::Cvts => (0..C).map(|i| i.to_string()).collect(),
            Size::Plane => vec!["x".into(), "y".into()],
        };
        groups.push((*name, names.len(), parts.len()));
        names.extend(parts.into_iter().map(|p| {
            if p.is_empty() {
                name.to_string()
            } else {
                format!("{name}.{p}")
            }
        }));
    }
    Layout {
        cobot: A::NAME,
        coordinates: A::COORDINATES.to_vec(),
        cvts: C,
        physics: columns.physics,
        observation: names,
        groups,
        columns: columns.names(),
        steps: settings.steps(),
        dt: settings.dt,
        max_steering_rate: f64::INFINITY,
        scene: Scene::default(),
    }
}

impl<A: Physical<N, C>, const N: usize, const C: usize> Stepping for Typed<A, N, C> {
    fn layout(&self) -> &Layout {
        &self.layout
    }

    fn reset(&mut self, seed: Option<u64>) -> Result<(), RunError> {
        self.renew(seed)?;
        self.sim.reset(seed, &mut self.writers)
    }

    fn step(&mut self, cmd: &FlatCommand) -> Result<Status, StepError> {
        let cmd = cmd.typed::<N, C>().map_err(StepError::Command)?;
        let status = self.sim.step(&cmd, &mut self.writers)?;
        self.finished = status == Status::Finished;
        Ok(status)
    }

    fn run(&mut self, stop: Option<&AtomicBool>) -> Result<(), RunError> {
        self.renew(None)?;
        self.sim.run(&mut self.writers, stop)?;
        self.finished = true;
        Ok(())
    }

    fn observe(&self, out: &mut [f64]) {
        out.fill(f64::NAN);
        let Some(o) = self.observation() else {
            return;
        };
        let sensors = o.sensed.sensors.as_ref();
        let reference = o.sensed.reference.as_ref();
        let direction = o.sensed.direction.as_ref();
        // Each group by its name, where the layout puts it; what does not exist
        // at this step stays NaN.
        for &(name, start, len) in &self.layout.groups {
            let slot = &mut out[start..start + len];
            let one = |v: f64| [v];
            let values: Option<&[f64]> = match name {
                "config" => sensors.map(|s| s.config.as_slice()),
                "velocity" => sensors.map(|s| s.velocity.as_slice()),
                "steering" => sensors.map(|s| s.steering.as_slice()),
                "force" => sensors.map(|s| s.force.as_slice()),
                "reference" => reference.map(|r| r.point.point.as_slice()),
                "tangent" => reference.map(|r| r.point.tangent.as_slice()),
                "direction" => direction.map(|d| d.tangent.as_slice()),
                "curvature" => direction.map(|d| d.curvature.as_slice()),
                // The ideal plant is moved at a speed: no hand holds it.
                "hand" => self.layout.physics.then_some(&o.truth.hand.point[..]),
                "intent" => Some(&o.truth.hand.intent[..]),
                "error" => {
                    if let (Some(s), Some(r)) = (sensors, reference) {
                        slot.copy_from_slice((s.config - r.point.point).as_slice());
                    }
                    None
                }
                _ => {
                    let v = match name {
                        "time" => Some(o.truth.time),
                        "sp" => reference.map(|r| r.sp),
                        "dsp" => reference.map(|r| r.dsp),
                        "mode" => Some(o.sensed.mode.code()),
                        "fixture" => Some(o.sensed.mode.fixture()),
                        "contacts" => Some(o.truth.plant.contacts),
                        _ => None,
                    };
                    if let Some(v) = v {
                        slot.copy_from_slice(&one(v));
                    }
                    None
                }
            };
            if let Some(values) = values {
                slot.copy_from_slice(values);
            }
        }
    }

    fn truth(&mut self, out: &mut [f64]) {
        out.fill(f64::NAN);
        if let Some(row) = self.sim.row() {
            let w = &mut self.writers;
            w.values.clear();
            w.columns.push_values(row, &mut w.values);
            for (o, v) in out.iter_mut().zip(&w.values) {
                *o = *v;
            }
        }
    }

    fn is_over(&self) -> bool {
        self.sim.is_over()
    }

    fn steering_for(&self, direction: &[f64], out: &mut [f64]) -> Result<(), CommandError> {
        use crate::cobot::Kinematics;
        let length = |field, expected, got| CommandError::Length {
            field,
            expected,
            got,
        };
        if direction.len() != N {
            return Err(length("direction", N, direction.len()));
        }
        if out.len() != C {
            return Err(length("out", C, out.len()));
        }
        let t = SVector::<f64, N>::from_column_slice(direction);
        if let Some(index) = t.iter().position(|v| !v.is_finite()) {
            return Err(CommandError::NotFinite {
                field: "direction",
                index,
                value: t[index],
            });
        }
        let sensors = self
            .observation()
            .and_then(|o| o.sensed.sensors)
            .ok_or(CommandError::NoReading)?;
        let model = &self.sim.scenario().follower.model;
        let angles = model.steering_for(&sensors.config, &t, &sensors.steering);
        out.copy_from_slice(angles.as_slice());
        Ok(())
    }

    fn summary(&self) -> Summary {
        self.writers
            .metrics
            .summary(self.writers.started.elapsed().as_secs_f64())
    }

    fn events(&self) -> &[Event] {
        &self.writers.events
    }

    fn rows(&self) -> &[f64] {
        self.writers.store.as_deref().unwrap_or(&[])
    }

    fn close(&mut self) -> Result<Vec<PathBuf>, String> {
        let mut kept = std::mem::take(&mut self.kept);
        kept.extend(self.close_run()?);
        Ok(kept)
    }

    fn finish(&mut self) -> Result<(), RunError> {
        if self.sim.is_over() {
            return Ok(());
        }
        self.sim.finish(&mut self.writers)?;
        self.finished = true;
        Ok(())
    }

    fn switch_fixtures(&mut self, on: bool) -> Option<f64> {
        self.sim.switch_fixtures(on)
    }

    fn pose(&mut self, out: &mut Pose) {
        let Some(row) = self.sim.row() else { return };
        out.time = row.time;
        out.config.clear();
        out.config.extend_from_slice(row.config.as_slice());
        out.steering.clear();
        out.steering.extend_from_slice(row.steering.as_slice());
        out.links.clear();
        self.sim
            .scenario()
            .plant
            .arch()
            .chain_points(&row.config, &mut out.links);
        out.hand = row.hand.point;
        out.hand_velocity = row.hand.velocity;
        out.force = row.hand.force;
        out.speed = row.speed;
        out.mode.clear();
        {
            use std::fmt::Write;
            let _ = write!(out.mode, "{}", row.mode);
        }
        out.penetration = row.penetration;
        out.payload = row.plant.payload_position.map(|p| [p[0], p[1]]);
        out.contact = row.plant.contact_point;
        out.fixtures = self.sim.fixtures_on();
    }
}

impl<A: Physical<N, C>, const N: usize, const C: usize> Typed<A, N, C> {
    /// Ends the current run's files: renamed when it finished, else kept under
    /// their `.partial` names (returned).
    fn close_run(&mut self) -> Result<Vec<PathBuf>, String> {
        let mut kept = Vec::new();
        if let Some((file, csv)) = self.writers.csv.take() {
            let w = csv.into_inner();
            if self.finished {
                file.commit(w)
                    .map_err(|e| format!("csv {}: {e}", file.target.display()))?;
            } else {
                let _ = std::io::Write::flush(&mut { w });
                kept.push(file.partial.clone());
            }
        }
        if let Some((sinks, mut rec)) = self.writers.recording.take() {
            let flushed = rec.finish();
            if let (Some(partial), Some(target)) = (sinks.partial_path(), sinks.save.as_ref()) {
                if self.finished && flushed.is_ok() {
                    std::fs::rename(&partial, target)
                        .map_err(|e| format!("recording {}: {e}", target.display()))?;
                } else {
                    kept.push(partial);
                }
            }
        }
        Ok(kept)
    }
}

impl Drop for Session {
    fn drop(&mut self) {
        let _ = self.inner.close();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// docs/api.md shows the observation's groups between its markers
    /// (`COBOT_BLESS=1` rewrites them there).
    #[test]
    fn the_docs_table_is_the_groups() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/api.md");
        let doc = std::fs::read_to_string(path).unwrap();
        let (start, end) = (
            "<!-- observation: generated from cobot::session::GROUPS -->\n",
            "<!-- end of observation -->",
        );
        let a = doc.find(start).expect("the start marker") + start.len();
        let b = doc.find(end).expect("the end marker");
        let table = observation_table();
        if std::env::var_os("COBOT_BLESS").is_some() {
            std::fs::write(path, format!("{}{table}{}", &doc[..a], &doc[b..])).unwrap();
            return;
        }
        assert_eq!(doc[a..b], table, "docs/api.md is not GROUPS' table");
    }

    /// Every observation value is written, in the layout's order, on every cobot.
    #[test]
    fn the_observation_fills_its_layout() {
        for name in ["jib_line", "scooter_helix", "arm4_paper", "scooter_wall"] {
            let world = crate::world::load(name, &[]).unwrap();
            let mut s = Session::new(&world, Outputs::default()).unwrap();
            s.reset(None).unwrap();
            s.step(&FlatCommand::default()).unwrap();
            let layout = s.layout().clone();
            let mut obs = vec![f64::NAN; layout.observation.len()];
            s.observe(&mut obs);
            let (config, n) = (layout.index("config.x").unwrap(), layout.coordinates.len());
            assert_eq!(layout.index("time"), Some(0));
            assert!(obs[0] > 0.0, "{name}");
            assert!(
                obs[config..config + n].iter().all(|v| v.is_finite()),
                "{name}"
            );
            let last = layout.groups.last().unwrap();
            assert_eq!(last.1 + last.2, obs.len(), "{name}");
            let mut truth = vec![f64::NAN; layout.columns.len()];
            s.truth(&mut truth);
            assert!(truth.iter().all(|v| v.is_finite()), "{name}");
            // Each group holds its own field (noise-free sensors: the truth's).
            let group = |g: &str| {
                let &(_, start, len) = layout.groups.iter().find(|(n, ..)| *n == g).unwrap();
                obs[start..start + len].to_vec()
            };
            let column = |c: &str| truth[layout.columns.iter().position(|n| n == c).unwrap()];
            assert_eq!(group("time"), vec![column("t")], "{name}");
            let coords: Vec<f64> = layout.coordinates.iter().map(|c| column(c)).collect();
            assert_eq!(group("config"), coords, "{name}");
            assert_eq!(group("mode"), vec![column("mode")], "{name}");
            if name != "scooter_wall" {
                // Following the path: the reference and the error are the row's.
                let refs: Vec<f64> = layout
                    .coordinates
                    .iter()
                    .map(|c| column(&format!("ref_{c}")))
                    .collect();
                assert_eq!(group("reference"), refs, "{name}");
                let err: Vec<f64> = layout
                    .coordinates
                    .iter()
                    .map(|c| column(&format!("err_{c}")))
                    .collect();
                let e = group("error");
                assert!(
                    e.iter().zip(&err).all(|(a, b)| (a - b).abs() < 1e-12),
                    "{name}: {e:?} {err:?}"
                );
                let norm = group("tangent").iter().map(|t| t * t).sum::<f64>().sqrt();
                assert!((norm - 1.0).abs() < 1e-12, "{name}: {norm}");
            }
        }
    }
}
