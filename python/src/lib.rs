//! The Python package's extension module: a thin layer over `cobot::session`
//! and `cobot::sweep`. Arrays go out as numpy arrays; the GIL is released
//! while Rust runs (a run, a sweep, a batch of steps).

use cobot::session::{FlatCommand, Outputs, Session};
use cobot::sim::{Status, StepError};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyReadwriteArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::Mutex;

/// Raises one of the package's own exceptions (`cobot.errors`), built from `args`.
fn raise<'py, A>(py: Python<'py>, class: &str, args: A) -> PyErr
where
    A: pyo3::call::PyCallArgs<'py>,
{
    let made = py
        .import("cobot.errors")
        .and_then(|m| m.getattr(class))
        .and_then(|c| c.call1(args));
    match made {
        Ok(e) => PyErr::from_value(e),
        Err(e) => e,
    }
}

/// A numpy array Python gave that is not what the call needs (not contiguous).
fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// The lock's value. A panic inside a step would have poisoned it; the state is
/// then the run's as far as it got, and the next reset makes a new run.
fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// A world's problems as the CLI prints them, and one dict per problem.
fn world_error(py: Python<'_>, e: &cobot::world::WorldError) -> PyErr {
    let problems: Vec<String> = e
        .problems
        .iter()
        .map(|p| {
            serde_json::json!({
                "file": e.file,
                "line": p.line,
                "key": p.key,
                "message": p.message,
                "severity": p.severity,
                "set_by": p.set_by,
            })
            .to_string()
        })
        .collect();
    raise(py, "WorldError", (e.to_string(), problems))
}

fn run_error(py: Python<'_>, e: &cobot::sim::RunError, summary: Option<String>) -> PyErr {
    raise(py, "RunError", (e.to_string(), e.kind(), summary))
}

fn step_error(py: Python<'_>, e: &StepError, summary: String) -> PyErr {
    match e {
        StepError::Command(c) => raise(py, "CommandError", (c.to_string(),)),
        StepError::Run(r) => run_error(py, r, Some(summary)),
        StepError::Over => raise(py, "RunOver", (e.to_string(),)),
    }
}

/// The bundled worlds' names.
#[pyfunction]
fn worlds() -> Vec<&'static str> {
    cobot::world::bundled::WORLDS
        .iter()
        .map(|(n, _)| *n)
        .collect()
}

/// A world file, loaded and checked (a bundled name or a path), with overrides.
#[pyclass(module = "cobot._cobot", frozen)]
struct World {
    world: cobot::world::World,
    /// The name or path and the overrides it was loaded with (a sweep loads it
    /// again per case).
    name: String,
    set: Vec<(String, String)>,
}

#[pymethods]
impl World {
    #[new]
    #[pyo3(signature = (world, set = Vec::new()))]
    fn new(py: Python<'_>, world: &str, set: Vec<(String, String)>) -> PyResult<Self> {
        let loaded = cobot::world::load(world, &set).map_err(|e| world_error(py, &e))?;
        // Built once here, so that a world that cannot be built fails at load.
        loaded.build().map_err(|e| world_error(py, &e))?;
        Ok(World {
            world: loaded,
            name: world.to_string(),
            set,
        })
    }

    #[getter]
    fn file(&self) -> &str {
        &self.world.file
    }

    #[getter]
    fn text(&self) -> &str {
        &self.world.text
    }

    /// The warnings the world loaded with, as the CLI prints them.
    #[getter]
    fn warnings(&self) -> Option<String> {
        self.world.warnings_display()
    }

    /// `cobot info --json`.
    fn info_json(&self, py: Python<'_>) -> PyResult<String> {
        let scenario = self.world.build().map_err(|e| world_error(py, &e))?;
        let facts = cobot::world::info::Facts::of(&self.world, &scenario);
        serde_json::to_string(&facts).map_err(value_error)
    }

    /// Runs to the end as `cobot run`; returns the column names, the logged
    /// rows as an array of shape (rows, columns), the summary and events as JSON,
    /// and the files kept under `.partial` names when the run failed.
    #[pyo3(signature = (csv = None, recording = None, log_every = None))]
    fn run<'py>(
        &self,
        py: Python<'py>,
        csv: Option<PathBuf>,
        recording: Option<PathBuf>,
        log_every: Option<u64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let outputs = Outputs {
            csv,
            recording,
            keep_rows: true,
            log_every,
        };
        let world = &self.world;
        let (session, result) = py
            .detach(|| {
                let mut session = Session::new(world, outputs).map_err(|e| e.to_string())?;
                let result = session.run(None);
                Ok::<_, String>((session, result))
            })
            .map_err(|e| raise(py, "OutputError", (e,)))?;
        let mut session = session;
        let kept = session
            .close()
            .map_err(|e| raise(py, "OutputError", (e,)))?;
        let names = session.layout().columns.clone();
        let width = names.len();
        let values = session.rows();
        let table =
            PyArray1::from_slice(py, values).reshape([values.len() / width.max(1), width])?;
        let out = PyDict::new(py);
        out.set_item("names", names)?;
        out.set_item("table", table)?;
        out.set_item(
            "summary",
            serde_json::to_string(&session.summary()).unwrap_or_default(),
        )?;
        out.set_item(
            "events",
            serde_json::to_string(session.events()).unwrap_or_default(),
        )?;
        out.set_item(
            "kept",
            kept.iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>(),
        )?;
        match result {
            Ok(()) => out.set_item("error", py.None())?,
            Err(e) => out.set_item("error", (e.to_string(), e.kind()))?,
        }
        Ok(out)
    }

    /// `cobot sweep`: the header and the rows' cells, in case order.
    #[pyo3(signature = (vary, samples = None, seed = 0, design = "random", threads = 1))]
    fn sweep(
        &self,
        py: Python<'_>,
        vary: Vec<String>,
        samples: Option<u64>,
        seed: u64,
        design: &str,
        threads: usize,
    ) -> PyResult<(Vec<String>, Vec<Vec<String>>)> {
        let (name, set) = (&self.name, self.set.clone());
        py.detach(move || cobot::sweep::cells(name, set, &vary, samples, seed, design, threads))
            .map_err(|e| raise(py, "SweepError", (e,)))
    }
}

/// One simulation of a world, stepped from Python.
#[pyclass(module = "cobot._cobot", frozen)]
struct Simulation {
    session: Mutex<Session>,
    observation: usize,
    width: usize,
    /// An agent's view (a Gymnasium environment's): which observation values
    /// it sees, how its action steers, and a row of the observation kept.
    agent: Mutex<Agent>,
}

#[derive(Default)]
struct Agent {
    selection: Vec<usize>,
    direction: bool,
    scratch: Vec<f64>,
    action: Vec<f64>,
}

impl Simulation {
    fn session(&self) -> std::sync::MutexGuard<'_, Session> {
        lock(&self.session)
    }
}

/// The command's slices, from the arrays Python gave.
fn command<'a>(
    steering_rates: &'a Option<PyReadonlyArray1<'_, f64>>,
    direction: &'a Option<PyReadonlyArray1<'_, f64>>,
    curvature: &'a Option<PyReadonlyArray1<'_, f64>>,
    force: &'a Option<PyReadonlyArray1<'_, f64>>,
    speed: Option<f64>,
) -> PyResult<FlatCommand<'a>> {
    let slice = |a: &'a Option<PyReadonlyArray1<'_, f64>>| -> PyResult<Option<&'a [f64]>> {
        a.as_ref()
            .map(|a| a.as_slice().map_err(value_error))
            .transpose()
    };
    Ok(FlatCommand {
        steering_rates: slice(steering_rates)?,
        direction: slice(direction)?,
        curvature: slice(curvature)?,
        force: slice(force)?,
        speed,
    })
}

#[pymethods]
impl Simulation {
    #[new]
    #[pyo3(signature = (world, csv = None, recording = None, log_every = None))]
    fn new(
        py: Python<'_>,
        world: &World,
        csv: Option<PathBuf>,
        recording: Option<PathBuf>,
        log_every: Option<u64>,
    ) -> PyResult<Self> {
        let outputs = Outputs {
            csv,
            recording,
            keep_rows: false,
            log_every,
        };
        let session = Session::new(&world.world, outputs).map_err(|e| match e {
            cobot::session::SessionError::World(w) => world_error(py, &w),
            cobot::session::SessionError::Output(o) => raise(py, "OutputError", (o,)),
        })?;
        let layout = session.layout();
        Ok(Simulation {
            observation: layout.observation.len(),
            width: layout.columns.len(),
            session: Mutex::new(session),
            agent: Mutex::new(Agent::default()),
        })
    }

    /// The layout as a dict: cobot, coordinates, cvts, physics, observation
    /// names, groups (name, start, length), columns, steps, dt.
    fn layout<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.session();
        let l = s.layout();
        let d = PyDict::new(py);
        d.set_item("cobot", l.cobot)?;
        d.set_item("coordinates", l.coordinates.clone())?;
        d.set_item("cvts", l.cvts)?;
        d.set_item("physics", l.physics)?;
        d.set_item("observation", l.observation.clone())?;
        let scalar: Vec<bool> = cobot::session::GROUPS
            .iter()
            .map(|(_, size, _)| *size == cobot::session::Size::One)
            .collect();
        let groups: Vec<(&str, usize, usize, bool)> = l
            .groups
            .iter()
            .zip(scalar)
            .map(|(&(n, start, len), one)| (n, start, len, one))
            .collect();
        d.set_item("groups", groups)?;
        d.set_item("columns", l.columns.clone())?;
        d.set_item("steps", l.steps)?;
        d.set_item("dt", l.dt)?;
        d.set_item("max_steering_rate", l.max_steering_rate)?;
        d.set_item("scene", serde_json::to_string(&l.scene).unwrap_or_default())?;
        Ok(d)
    }

    #[pyo3(signature = (seed = None))]
    fn reset(&self, py: Python<'_>, seed: Option<u64>) -> PyResult<()> {
        let mut s = self.session();
        let session: &mut Session = &mut s;
        let r = py.detach(|| session.reset(seed));
        r.map_err(|e| run_error(py, &e, Some(summary_json(&s))))
    }

    /// The current observation and true row, as new arrays.
    fn observe<'py>(&self, py: Python<'py>) -> Observed<'py> {
        observed(py, &mut self.session(), self.observation, self.width)
    }

    /// One step; returns the new observation, the true row (new arrays) and
    /// whether the run finished.
    #[pyo3(signature = (steering_rates = None, direction = None, curvature = None, force = None, speed = None))]
    fn step<'py>(
        &self,
        py: Python<'py>,
        steering_rates: Option<PyReadonlyArray1<'py, f64>>,
        direction: Option<PyReadonlyArray1<'py, f64>>,
        curvature: Option<PyReadonlyArray1<'py, f64>>,
        force: Option<PyReadonlyArray1<'py, f64>>,
        speed: Option<f64>,
    ) -> PyResult<Stepped<'py>> {
        let cmd = command(&steering_rates, &direction, &curvature, &force, speed)?;
        let mut s = self.session();
        let status = s
            .step(&cmd)
            .map_err(|e| step_error(py, &e, summary_json(&s)))?;
        let (obs, truth) = observed(py, &mut s, self.observation, self.width);
        Ok((obs, truth, status == Status::Finished))
    }

    /// Many steps, the GIL released: each row of `rates` (steps x CVTs) is one
    /// step's steering rates (NaN rows: the world's own). Returns the steps taken
    /// (fewer when the run finished).
    fn step_many(&self, py: Python<'_>, rates: PyReadonlyArray2<'_, f64>) -> PyResult<usize> {
        let a = rates.as_array();
        let rows: Vec<Vec<f64>> = a.outer_iter().map(|r| r.to_vec()).collect();
        let mut s = self.session();
        let session: &mut Session = &mut s;
        let r = py.detach(|| {
            let mut taken = 0;
            for r in &rows {
                let own = r.iter().all(|v| v.is_nan());
                let cmd = FlatCommand {
                    steering_rates: (!own).then_some(&r[..]),
                    ..FlatCommand::default()
                };
                let status = session.step(&cmd)?;
                taken += 1;
                if status == Status::Finished {
                    break;
                }
            }
            Ok::<_, StepError>(taken)
        });
        r.map_err(|e| step_error(py, &e, summary_json(&s)))
    }

    fn is_over(&self) -> bool {
        self.session().is_over()
    }

    /// Sets the agent's view: the observation values it sees (indices into the
    /// layout's observation), and whether its action is a direction of motion
    /// (normalised here; a zero vector leaves the step to the world) or
    /// steering rates.
    fn select(&self, index: Vec<usize>, kind: &str) -> PyResult<()> {
        if let Some(i) = index.iter().find(|&&i| i >= self.observation) {
            return Err(PyValueError::new_err(format!(
                "select: index {i} past the observation's {} values",
                self.observation
            )));
        }
        let mut a = lock(&self.agent);
        a.direction = match kind {
            "steering_rates" => false,
            "direction" => true,
            _ => {
                return Err(PyValueError::new_err(format!(
                    "kind: {kind:?}, expected \"steering_rates\" or \"direction\""
                )))
            }
        };
        a.selection = index;
        a.scratch = vec![0.0; self.observation];
        Ok(())
    }

    /// The agent's observation (its selection, as float32, NaN as 0) into `obs`
    /// and the true row into `truth`.
    fn observe_agent(
        &self,
        mut obs: PyReadwriteArray1<'_, f32>,
        mut truth: PyReadwriteArray1<'_, f64>,
    ) -> PyResult<()> {
        let mut a = lock(&self.agent);
        let mut s = self.session();
        write_agent(&mut a, &mut s, &mut obs, &mut truth)
    }

    /// One step under the agent's action (float32 or float64), then its
    /// observation into `obs` and the true row into `truth`. Returns whether the
    /// run finished.
    fn step_agent(
        &self,
        py: Python<'_>,
        action: &Bound<'_, PyAny>,
        mut obs: PyReadwriteArray1<'_, f32>,
        mut truth: PyReadwriteArray1<'_, f64>,
    ) -> PyResult<bool> {
        let mut a = lock(&self.agent);
        a.action.clear();
        if let Ok(v) = action.extract::<PyReadonlyArray1<'_, f32>>() {
            a.action
                .extend(v.as_slice().map_err(value_error)?.iter().map(|&x| x as f64));
        } else {
            let v: PyReadonlyArray1<'_, f64> = action.extract()?;
            a.action
                .extend_from_slice(v.as_slice().map_err(value_error)?);
        }
        let mut s = self.session();
        let status = {
            let agent = &mut *a;
            let cmd = if agent.direction {
                let norm = agent.action.iter().map(|x| x * x).sum::<f64>().sqrt();
                if norm > 1e-9 {
                    agent.action.iter_mut().for_each(|x| *x /= norm);
                    FlatCommand {
                        direction: Some(&agent.action),
                        ..FlatCommand::default()
                    }
                } else {
                    FlatCommand::default()
                }
            } else {
                FlatCommand {
                    steering_rates: Some(&agent.action),
                    ..FlatCommand::default()
                }
            };
            s.step(&cmd)
        };
        let status = status.map_err(|e| step_error(py, &e, summary_json(&s)))?;
        write_agent(&mut a, &mut s, &mut obs, &mut truth)?;
        Ok(status == Status::Finished)
    }

    /// The steering angles the controller's model gives for `direction` at the
    /// sensed configuration (the tangent transformation).
    fn steering_for<'py>(
        &self,
        py: Python<'py>,
        direction: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let s = self.session();
        let d = direction.as_slice().map_err(value_error)?;
        let mut out = vec![0.0; s.layout().cvts];
        s.steering_for(d, &mut out)
            .map_err(|e| raise(py, "CommandError", (e.to_string(),)))?;
        Ok(PyArray1::from_vec(py, out))
    }

    fn summary_json(&self) -> String {
        summary_json(&self.session())
    }

    fn events_json(&self) -> String {
        serde_json::to_string(self.session().events()).unwrap_or_default()
    }

    /// Ends the outputs; returns the files kept under `.partial` names.
    fn close(&self, py: Python<'_>) -> PyResult<Vec<String>> {
        let kept = self
            .session()
            .close()
            .map_err(|e| raise(py, "OutputError", (e,)))?;
        Ok(kept.iter().map(|p| p.display().to_string()).collect())
    }
}

/// An observation and a true row.
type Observed<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);
/// The same and whether the run finished.
type Stepped<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>, bool);

/// The session's observation and true row, written into new arrays.
fn observed<'py>(
    py: Python<'py>,
    s: &mut Session,
    observation: usize,
    width: usize,
) -> Observed<'py> {
    let obs = PyArray1::<f64>::zeros(py, observation, false);
    let truth = PyArray1::<f64>::zeros(py, width, false);
    // SAFETY: both arrays were made here and no other reference to them exists yet.
    unsafe {
        s.observe(obs.as_slice_mut().expect("a new array is contiguous"));
        s.truth(truth.as_slice_mut().expect("a new array is contiguous"));
    }
    (obs, truth)
}

fn write_agent(
    a: &mut Agent,
    s: &mut Session,
    obs: &mut PyReadwriteArray1<'_, f32>,
    truth: &mut PyReadwriteArray1<'_, f64>,
) -> PyResult<()> {
    let o = obs.as_slice_mut().map_err(value_error)?;
    let t = truth.as_slice_mut().map_err(value_error)?;
    if o.len() != a.selection.len() || t.len() != s.layout().columns.len() {
        return Err(PyValueError::new_err(format!(
            "the agent's arrays: {} and {} values, its view has {} and the row {}",
            o.len(),
            t.len(),
            a.selection.len(),
            s.layout().columns.len()
        )));
    }
    s.observe(&mut a.scratch);
    for (o, &i) in o.iter_mut().zip(&a.selection) {
        let v = a.scratch[i];
        *o = if v.is_finite() { v as f32 } else { 0.0 };
    }
    s.truth(t);
    Ok(())
}

fn summary_json(s: &Session) -> String {
    serde_json::to_string(&s.summary()).unwrap_or_default()
}

/// Many simulations stepped together in Rust: one call steps them all, the GIL
/// released, the first share on the calling thread and each other share on a
/// worker thread of its own that keeps its simulations (so that no thread is
/// started per step).
#[pyclass(module = "cobot._cobot", frozen)]
struct Batch {
    /// The calling thread's share, and the workers (each with its share's size).
    own: Mutex<Vec<Session>>,
    workers: Vec<(Mutex<Worker>, usize)>,
    observation: usize,
    columns: usize,
}

/// What a worker is asked to do with its share, and what it answers.
enum Job {
    Reset(Vec<Option<u64>>, Vec<bool>),
    Step {
        actions: Vec<f64>,
        active: Vec<bool>,
        direction: bool,
    },
    Observe,
}

struct Done {
    obs: Vec<f64>,
    truth: Vec<f64>,
    status: Vec<u8>,
    errors: Vec<(usize, String)>,
    reset: Result<(), String>,
}

/// Per simulation 0 (running), 1 (finished) or 2 (failed), and the failures'
/// messages by simulation.
type BatchStatus = (Vec<u8>, Vec<(usize, String)>);

struct Worker {
    jobs: std::sync::mpsc::Sender<Job>,
    done: std::sync::mpsc::Receiver<Done>,
}

/// A share's part of a job, on whichever thread holds it.
fn work(sessions: &mut [Session], job: Job, observation: usize, columns: usize) -> Done {
    let n = sessions.len();
    let mut d = Done {
        obs: vec![0.0; n * observation],
        truth: vec![0.0; n * columns],
        status: vec![0; n],
        errors: Vec::new(),
        reset: Ok(()),
    };
    match job {
        Job::Reset(seeds, mask) => {
            for ((s, seed), m) in sessions.iter_mut().zip(seeds).zip(mask) {
                if m && d.reset.is_ok() {
                    d.reset = s.reset(seed).map_err(|e| e.to_string());
                }
            }
        }
        Job::Step {
            actions,
            active,
            direction,
        } => {
            let width = actions.len() / n.max(1);
            for (i, s) in sessions.iter_mut().enumerate() {
                if !active[i] {
                    continue;
                }
                let a = &actions[i * width..(i + 1) * width];
                let cmd = if a.iter().all(|v| v.is_nan()) {
                    FlatCommand::default()
                } else if direction {
                    FlatCommand {
                        direction: Some(a),
                        ..FlatCommand::default()
                    }
                } else {
                    FlatCommand {
                        steering_rates: Some(a),
                        ..FlatCommand::default()
                    }
                };
                match s.step(&cmd) {
                    Ok(Status::Running) => {}
                    Ok(Status::Finished) => d.status[i] = 1,
                    Err(e) => {
                        d.status[i] = 2;
                        d.errors.push((i, e.to_string()));
                    }
                }
            }
        }
        Job::Observe => {}
    }
    for (i, s) in sessions.iter_mut().enumerate() {
        s.observe(&mut d.obs[i * observation..(i + 1) * observation]);
        s.truth(&mut d.truth[i * columns..(i + 1) * columns]);
    }
    d
}

impl Batch {
    /// Runs `job` (split by `split` into each share's part) on every share and
    /// gathers the answers in simulation order.
    fn each(&self, split: impl Fn(usize, usize) -> Job) -> Vec<Done> {
        let mut own = lock(&self.own);
        let mut start = own.len();
        for (w, len) in &self.workers {
            let _ = lock(w).jobs.send(split(start, *len));
            start += len;
        }
        let mine = split(0, own.len());
        let mut done = vec![work(&mut own, mine, self.observation, self.columns)];
        for (w, len) in &self.workers {
            done.push(lock(w).done.recv().unwrap_or_else(|_| {
                Done {
                    obs: vec![f64::NAN; len * self.observation],
                    truth: vec![f64::NAN; len * self.columns],
                    status: vec![2; *len],
                    errors: (0..*len)
                        .map(|i| (i, "the worker thread stopped".to_string()))
                        .collect(),
                    reset: Err("the worker thread stopped".to_string()),
                }
            }));
        }
        done
    }

    fn len(&self) -> usize {
        lock(&self.own).len() + self.workers.iter().map(|(_, n)| n).sum::<usize>()
    }

    /// The answers' observations and rows into the arrays Python gave.
    fn gather(&self, done: &[Done], obs: &mut [f64], truth: &mut [f64]) {
        let (mut o, mut t) = (0, 0);
        for d in done {
            obs[o..o + d.obs.len()].copy_from_slice(&d.obs);
            truth[t..t + d.truth.len()].copy_from_slice(&d.truth);
            o += d.obs.len();
            t += d.truth.len();
        }
    }
}

#[pymethods]
impl Batch {
    #[new]
    #[pyo3(signature = (worlds, threads = 1))]
    fn new(py: Python<'_>, worlds: Vec<PyRef<'_, World>>, threads: usize) -> PyResult<Self> {
        let mut sessions = Vec::with_capacity(worlds.len());
        for w in &worlds {
            let s = Session::new(&w.world, Outputs::default()).map_err(|e| match e {
                cobot::session::SessionError::World(w) => world_error(py, &w),
                cobot::session::SessionError::Output(o) => raise(py, "OutputError", (o,)),
            })?;
            sessions.push(s);
        }
        let Some(first) = sessions.first() else {
            return Err(PyValueError::new_err("Batch: no worlds"));
        };
        let (observation, columns) = (
            first.layout().observation.clone(),
            first.layout().columns.clone(),
        );
        if sessions
            .iter()
            .any(|s| s.layout().observation != observation || s.layout().columns != columns)
        {
            return Err(PyValueError::new_err(
                "Batch: every world must have one layout (the same cobot, plant and columns)",
            ));
        }
        let (observation, columns) = (observation.len(), columns.len());
        let chunk = sessions.len().div_ceil(threads.max(1));
        let mut shares: Vec<Vec<Session>> = Vec::new();
        while !sessions.is_empty() {
            let rest = sessions.split_off(chunk.min(sessions.len()));
            shares.push(std::mem::replace(&mut sessions, rest));
        }
        let own = shares.remove(0);
        let workers = shares
            .into_iter()
            .map(|mut share| {
                let len = share.len();
                let (jobs, inbox) = std::sync::mpsc::channel::<Job>();
                let (outbox, done) = std::sync::mpsc::channel::<Done>();
                std::thread::spawn(move || {
                    // Ends when the batch (the jobs' sender) is dropped.
                    for job in inbox {
                        if outbox
                            .send(work(&mut share, job, observation, columns))
                            .is_err()
                        {
                            break;
                        }
                    }
                });
                (Mutex::new(Worker { jobs, done }), len)
            })
            .collect();
        Ok(Batch {
            own: Mutex::new(own),
            workers,
            observation,
            columns,
        })
    }

    /// Resets simulation `i` with `seeds[i]` where `mask[i]`.
    fn reset(&self, py: Python<'_>, seeds: Vec<Option<u64>>, mask: Vec<bool>) -> PyResult<()> {
        if seeds.len() != self.len() || mask.len() != self.len() {
            return Err(PyValueError::new_err(
                "Batch.reset: one seed and one mask value per simulation",
            ));
        }
        let done = py.detach(|| {
            self.each(|start, len| {
                Job::Reset(
                    seeds[start..start + len].to_vec(),
                    mask[start..start + len].to_vec(),
                )
            })
        });
        match done.iter().find_map(|d| d.reset.clone().err()) {
            Some(e) => Err(raise(py, "RunError", (e, "setup", py.None()))),
            None => Ok(()),
        }
    }

    /// One step of every simulation where `active`: row `i` of `actions` is
    /// simulation `i`'s steering rates (`kind` "steering_rates") or direction of
    /// motion ("direction"), a row of NaN the world's own. Writes the
    /// observations into `obs` (simulations x values) and the true rows into
    /// `truth`, and returns, per simulation, 0 (running), 1 (finished) or 2
    /// (failed), and the failures' messages by simulation.
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f64>,
        kind: &str,
        mut obs: numpy::PyReadwriteArray2<'py, f64>,
        mut truth: numpy::PyReadwriteArray2<'py, f64>,
        active: Vec<bool>,
    ) -> PyResult<BatchStatus> {
        let direction = match kind {
            "steering_rates" => false,
            "direction" => true,
            _ => {
                return Err(PyValueError::new_err(format!(
                    "kind: {kind:?}, expected \"steering_rates\" or \"direction\""
                )))
            }
        };
        let actions = actions.as_slice().map_err(value_error)?;
        let out = obs.as_slice_mut().map_err(value_error)?;
        let rows = truth.as_slice_mut().map_err(value_error)?;
        let n = self.len();
        let width = actions.len() / n.max(1);
        if actions.len() != n * width
            || out.len() != n * self.observation
            || rows.len() != n * self.columns
            || active.len() != n
        {
            return Err(PyValueError::new_err(format!(
                "Batch.step: {} actions and {} observation values for {n} simulations",
                actions.len(),
                out.len()
            )));
        }
        let done = py.detach(|| {
            self.each(|start, len| Job::Step {
                actions: actions[start * width..(start + len) * width].to_vec(),
                active: active[start..start + len].to_vec(),
                direction,
            })
        });
        self.gather(&done, out, rows);
        let mut status = Vec::with_capacity(n);
        let mut errors = Vec::new();
        let mut start = 0;
        for d in done {
            errors.extend(d.errors.into_iter().map(|(i, e)| (start + i, e)));
            start += d.status.len();
            status.extend(d.status);
        }
        Ok((status, errors))
    }

    /// Writes every simulation's observation into `obs` and true row into `truth`.
    fn observe_into(
        &self,
        py: Python<'_>,
        mut obs: numpy::PyReadwriteArray2<'_, f64>,
        mut truth: numpy::PyReadwriteArray2<'_, f64>,
    ) -> PyResult<()> {
        let out = obs.as_slice_mut().map_err(value_error)?;
        let rows = truth.as_slice_mut().map_err(value_error)?;
        if out.len() != self.len() * self.observation || rows.len() != self.len() * self.columns {
            return Err(PyValueError::new_err("observe_into: wrong shape"));
        }
        let done = py.detach(|| self.each(|_, _| Job::Observe));
        self.gather(&done, out, rows);
        Ok(())
    }
}

#[pymodule]
fn _cobot(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(worlds, m)?)?;
    m.add_class::<World>()?;
    m.add_class::<Simulation>()?;
    m.add_class::<Batch>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
