//! The Python package's extension module: a thin layer over `cobot::session`
//! and `cobot::sweep`. Arrays go out as numpy arrays; the GIL is released
//! while Rust runs (a run, a sweep, a batch of steps).

use cobot::session::{FlatCommand, Layout, Outputs, Session};
use cobot::sim::{CommandError, Status, StepError};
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

/// The lock's value, taken where Python is not attached (inside `detach`, on a
/// worker). A panic inside a step would have poisoned it; the state is then the
/// run's as far as it got, and the next reset makes a new run.
fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// The same, taken while attached to Python: it lets Python go while it waits,
/// so that a thread holding the lock inside `detach` can attach again (no
/// deadlock between the interpreter and the lock).
fn held<'a, T>(py: Python<'_>, m: &'a Mutex<T>) -> std::sync::MutexGuard<'a, T> {
    use pyo3::sync::MutexExt;
    m.lock_py_attached(py).unwrap_or_else(|p| p.into_inner())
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

/// A session that could not be built: the world's problems, or an output's.
fn session_error(py: Python<'_>, e: cobot::session::SessionError) -> PyErr {
    match e {
        cobot::session::SessionError::World(w) => world_error(py, &w),
        cobot::session::SessionError::Output(o) => raise(py, "OutputError", (o,)),
    }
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
            ..Outputs::default()
        };
        let world = &self.world;
        let (mut session, result) = py
            .detach(|| {
                let mut session = Session::new(world, outputs)?;
                let result = session.run(None);
                Ok((session, result))
            })
            .map_err(|e| session_error(py, e))?;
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

/// An agent's view of a simulation (a Gymnasium environment's): which
/// observation values it sees, how its action steers, and its reward. The one
/// definition both the single and the batched environment step through.
#[derive(Clone, Debug, Default)]
struct View {
    selection: Vec<usize>,
    direction: bool,
    /// The action's length: the CVTs' count, or the task coordinates'.
    width: usize,
    reward: Reward,
}

/// Minus a weighted sum of a true row's values: the distance to the planned
/// path (per task unit), the person's effort (|(fx, fy)| per 100 N), the
/// penetration into a wall (per cm) and contact (1 per step touching).
#[derive(Clone, Copy, Debug, Default)]
struct Reward {
    distance: usize,
    force: Option<(usize, usize)>,
    penetration: Option<usize>,
    contacts: Option<usize>,
    weights: [f64; 4],
}

impl Reward {
    fn of(&self, truth: &[f64]) -> f64 {
        let w = self.weights;
        let mut r = w[0] * truth[self.distance];
        if let Some((x, y)) = self.force {
            r += w[1] * truth[x].hypot(truth[y]) / 100.0;
        }
        if let Some(p) = self.penetration {
            r += w[2] * truth[p] * 100.0;
        }
        if let Some(c) = self.contacts {
            if truth[c] > 0.0 {
                r += w[3];
            }
        }
        -r
    }
}

impl View {
    /// The command of an action (normalised in place when it is a direction; a
    /// direction of zero length leaves the step to the world's own).
    fn command<'a>(&self, action: &'a mut [f64]) -> Result<FlatCommand<'a>, CommandError> {
        self.check(action)?;
        if !self.direction {
            return Ok(FlatCommand {
                steering_rates: Some(action),
                ..FlatCommand::default()
            });
        }
        let norm = action.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm <= 1e-9 {
            return Ok(FlatCommand::default());
        }
        action.iter_mut().for_each(|x| *x /= norm);
        Ok(FlatCommand {
            direction: Some(action),
            ..FlatCommand::default()
        })
    }

    /// Refuses an action no simulation can take: the wrong length, or a value
    /// that is not finite (the agent's mistake, raised before anything steps).
    fn check(&self, action: &[f64]) -> Result<(), CommandError> {
        if action.len() != self.width {
            return Err(CommandError::Length {
                field: "action",
                expected: self.width,
                got: action.len(),
            });
        }
        match action.iter().position(|v| !v.is_finite()) {
            Some(index) => Err(CommandError::NotFinite {
                field: "action",
                index,
                value: action[index],
            }),
            None => Ok(()),
        }
    }

    /// The view's observation (float32, what is not finite as 0) and the true
    /// row, from `scratch` (one observation) into `obs` and `truth`.
    fn write(&self, s: &mut Session, scratch: &mut [f64], obs: &mut [f32], truth: &mut [f64]) {
        s.observe(scratch);
        for (o, &i) in obs.iter_mut().zip(&self.selection) {
            let v = scratch[i];
            *o = if v.is_finite() { v as f32 } else { 0.0 };
        }
        s.truth(truth);
    }
}

/// A reward as Python gives it: the distance's column, the force's two, the
/// penetration's and the contacts', and the four weights.
type RewardSpec = (
    usize,
    Option<(usize, usize)>,
    Option<usize>,
    Option<usize>,
    [f64; 4],
);

/// The view Python describes: `select(index, kind, reward)`.
fn view(index: Vec<usize>, kind: &str, reward: RewardSpec, layout: &Layout) -> PyResult<View> {
    let (observation, columns) = (layout.observation.len(), layout.columns.len());
    if let Some(i) = index.iter().find(|&&i| i >= observation) {
        return Err(PyValueError::new_err(format!(
            "select: index {i} past the observation's {observation} values"
        )));
    }
    let (distance, force, penetration, contacts, weights) = reward;
    let columns_used = [
        Some(distance),
        force.map(|f| f.0),
        force.map(|f| f.1),
        penetration,
        contacts,
    ];
    if columns_used.iter().flatten().any(|&c| c >= columns) {
        return Err(PyValueError::new_err(format!(
            "select: a reward column past the row's {columns} values"
        )));
    }
    let direction = match kind {
        "steering_rates" => false,
        "direction" => true,
        _ => {
            return Err(PyValueError::new_err(format!(
                "kind: {kind:?}, expected \"steering_rates\" or \"direction\""
            )))
        }
    };
    Ok(View {
        selection: index,
        direction,
        width: if direction {
            layout.coordinates.len()
        } else {
            layout.cvts
        },
        reward: Reward {
            distance,
            force,
            penetration,
            contacts,
            weights,
        },
    })
}

/// A simulation's agent: its view and the buffers a step reuses.
#[derive(Default)]
struct Agent {
    view: View,
    scratch: Vec<f64>,
    action: Vec<f64>,
}

impl Simulation {
    fn session(&self, py: Python<'_>) -> std::sync::MutexGuard<'_, Session> {
        held(py, &self.session)
    }
}

/// The command's slices, from the arrays Python gave.
fn command<'a>(
    steering_rates: &'a Option<PyReadonlyArray1<'_, f64>>,
    direction: &'a Option<PyReadonlyArray1<'_, f64>>,
    curvature: &'a Option<PyReadonlyArray1<'_, f64>>,
    force: &'a Option<PyReadonlyArray1<'_, f64>>,
    hand: Option<[f64; 2]>,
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
        hand,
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
            ..Outputs::default()
        };
        let session = Session::new(&world.world, outputs).map_err(|e| session_error(py, e))?;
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
        let s = self.session(py);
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
        let mut s = self.session(py);
        let session: &mut Session = &mut s;
        let r = py.detach(|| session.reset(seed));
        r.map_err(|e| run_error(py, &e, Some(summary_json(&s))))
    }

    /// The current observation and true row, as new arrays.
    fn observe<'py>(&self, py: Python<'py>) -> Observed<'py> {
        observed(py, &mut self.session(py), self.observation, self.width)
    }

    /// One step; returns the new observation, the true row (new arrays) and
    /// whether the run finished.
    #[pyo3(signature = (steering_rates = None, direction = None, curvature = None, pushes = Vec::new()))]
    fn step<'py>(
        &self,
        py: Python<'py>,
        steering_rates: Option<PyReadonlyArray1<'py, f64>>,
        direction: Option<PyReadonlyArray1<'py, f64>>,
        curvature: Option<PyReadonlyArray1<'py, f64>>,
        pushes: Vec<(String, Bound<'py, PyAny>)>,
    ) -> PyResult<Stepped<'py>> {
        // The person's push, named: `("force", array)`, `("speed", x)`,
        // `("hand", [fx, fy])`; more than one is the command's to refuse.
        let (mut force, mut speed, mut hand) = (None, None, None);
        for (kind, value) in &pushes {
            match kind.as_str() {
                "force" => force = Some(value.extract::<PyReadonlyArray1<'py, f64>>()?),
                "speed" => speed = Some(value.extract::<f64>()?),
                "hand" => {
                    let h: Vec<f64> = value.extract()?;
                    let &[x, y] = h.as_slice() else {
                        let e = cobot::sim::CommandError::Length {
                            field: "hand",
                            expected: 2,
                            got: h.len(),
                        };
                        return Err(step_error(py, &StepError::Command(e), String::new()));
                    };
                    hand = Some([x, y]);
                }
                other => {
                    return Err(PyValueError::new_err(format!(
                        "step: a push is force, speed or hand, not {other}"
                    )))
                }
            }
        }
        let cmd = command(&steering_rates, &direction, &curvature, &force, hand, speed)?;
        let mut s = self.session(py);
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
        let mut s = self.session(py);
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

    fn is_over(&self, py: Python<'_>) -> bool {
        self.session(py).is_over()
    }

    /// Sets the agent's view: the observation values it sees (indices into the
    /// layout's observation), whether its action is a direction of motion
    /// (normalised here; a zero vector leaves the step to the world) or
    /// steering rates, and its reward's columns and weights.
    fn select(
        &self,
        py: Python<'_>,
        index: Vec<usize>,
        kind: &str,
        reward: RewardSpec,
    ) -> PyResult<()> {
        let v = view(index, kind, reward, self.session(py).layout())?;
        let mut a = held(py, &self.agent);
        a.view = v;
        a.scratch = vec![0.0; self.observation];
        Ok(())
    }

    /// The agent's observation into `obs` (float32) and the true row into `truth`.
    fn observe_agent(
        &self,
        py: Python<'_>,
        mut obs: PyReadwriteArray1<'_, f32>,
        mut truth: PyReadwriteArray1<'_, f64>,
    ) -> PyResult<()> {
        let mut a = held(py, &self.agent);
        if a.scratch.is_empty() {
            return Err(PyValueError::new_err("observe_agent: select a view first"));
        }
        let mut s = self.session(py);
        let (o, t) = agent_arrays(&a, &s, &mut obs, &mut truth)?;
        let a = &mut *a;
        a.view.write(&mut s, &mut a.scratch, o, t);
        Ok(())
    }

    /// One step under the agent's action (float32 or float64), then its
    /// observation into `obs` and the true row into `truth`. Returns 0
    /// (running), 1 (finished) or 3 (the simulation refused the command: a
    /// faulted servo; nothing stepped), the reward, and the refusal's message.
    /// An action no simulation takes raises `CommandError`; a failed run
    /// `RunError`.
    fn step_agent(
        &self,
        py: Python<'_>,
        action: &Bound<'_, PyAny>,
        mut obs: PyReadwriteArray1<'_, f32>,
        mut truth: PyReadwriteArray1<'_, f64>,
    ) -> PyResult<(u8, f64, Option<String>)> {
        let mut a = held(py, &self.agent);
        let a = &mut *a;
        if a.scratch.is_empty() {
            return Err(PyValueError::new_err("step_agent: select a view first"));
        }
        a.action.clear();
        if let Ok(v) = action.extract::<PyReadonlyArray1<'_, f32>>() {
            a.action
                .extend(v.as_slice().map_err(value_error)?.iter().map(|&x| x as f64));
        } else {
            let v: PyReadonlyArray1<'_, f64> = action.extract()?;
            a.action
                .extend_from_slice(v.as_slice().map_err(value_error)?);
        }
        let mut s = self.session(py);
        let (o, t) = agent_arrays(a, &s, &mut obs, &mut truth)?;
        let cmd = a
            .view
            .command(&mut a.action)
            .map_err(|e| raise(py, "CommandError", (e.to_string(),)))?;
        let (status, message) = match s.step(&cmd) {
            Ok(Status::Running) => (0, None),
            Ok(Status::Finished) => (1, None),
            Err(StepError::Command(e)) => (3, Some(format!("command refused: {e}"))),
            Err(e) => return Err(step_error(py, &e, summary_json(&s))),
        };
        a.view.write(&mut s, &mut a.scratch, o, t);
        Ok((status, a.view.reward.of(t), message))
    }

    /// The steering angles the controller's model gives for `direction` at the
    /// sensed configuration (the tangent transformation).
    fn steering_for<'py>(
        &self,
        py: Python<'py>,
        direction: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let s = self.session(py);
        let d = direction.as_slice().map_err(value_error)?;
        let mut out = vec![0.0; s.layout().cvts];
        s.steering_for(d, &mut out)
            .map_err(|e| raise(py, "CommandError", (e.to_string(),)))?;
        Ok(PyArray1::from_vec(py, out))
    }

    fn summary_json(&self, py: Python<'_>) -> String {
        summary_json(&self.session(py))
    }

    fn events_json(&self, py: Python<'_>) -> String {
        serde_json::to_string(self.session(py).events()).unwrap_or_default()
    }

    /// Ends the outputs; returns the files kept under `.partial` names.
    fn close(&self, py: Python<'_>) -> PyResult<Vec<String>> {
        let kept = self
            .session(py)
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

/// The agent's arrays as slices, checked against its view and the row.
fn agent_arrays<'a>(
    a: &Agent,
    s: &Session,
    obs: &'a mut PyReadwriteArray1<'_, f32>,
    truth: &'a mut PyReadwriteArray1<'_, f64>,
) -> PyResult<(&'a mut [f32], &'a mut [f64])> {
    let o = obs.as_slice_mut().map_err(value_error)?;
    let t = truth.as_slice_mut().map_err(value_error)?;
    if o.len() != a.view.selection.len() || t.len() != s.layout().columns.len() {
        return Err(PyValueError::new_err(format!(
            "the agent's arrays: {} and {} values, its view has {} and the row {}",
            o.len(),
            t.len(),
            a.view.selection.len(),
            s.layout().columns.len()
        )));
    }
    Ok((o, t))
}

fn summary_json(s: &Session) -> String {
    serde_json::to_string(&s.summary()).unwrap_or_default()
}

/// Many simulations stepped together in Rust: one call steps them all, the GIL
/// released, the first share on the calling thread and each other share on a
/// worker thread of its own that keeps its simulations (so that no thread is
/// started per step). Every simulation is seen through one agent's view.
#[pyclass(module = "cobot._cobot", frozen)]
struct Batch {
    /// The simulations' one layout.
    layout: Layout,
    /// The calling thread's share, and the workers (each with its share's size).
    own: Mutex<Share>,
    workers: Vec<(Mutex<Worker>, usize)>,
    /// The buffers the shares' answers come in, and the actions' copy, kept
    /// between calls.
    spare: Mutex<Vec<Done>>,
    actions: Mutex<Vec<f64>>,
    columns: usize,
    len: usize,
}

/// A share of the simulations, the view they are seen through, and a scratch
/// observation.
struct Share {
    sessions: Vec<Session>,
    view: View,
    scratch: Vec<f64>,
}

/// What a worker is asked to do with its share, with the buffer to answer in.
enum Job {
    Select(View),
    Reset(Vec<Option<u64>>, Vec<bool>),
    /// Which simulations step (their actions in the answer's buffer).
    Step(Vec<bool>),
}

/// A share's answer: its simulations' observations (the view's, float32), true
/// rows, rewards, statuses (0 running, 1 finished, 2 failed, 3 command
/// refused) and messages, and the actions it was given.
#[derive(Default)]
struct Done {
    actions: Vec<f64>,
    obs: Vec<f32>,
    truth: Vec<f64>,
    rewards: Vec<f64>,
    status: Vec<u8>,
    errors: Vec<(usize, String)>,
}

struct Worker {
    jobs: std::sync::mpsc::Sender<(Job, Done)>,
    done: std::sync::mpsc::Receiver<Done>,
}

/// Per simulation its status, and the failures' messages by simulation.
type BatchStatus = (Vec<u8>, Vec<(usize, String)>);

/// A share's part of a job, on whichever thread holds it.
fn work(share: &mut Share, job: Job, mut d: Done, columns: usize) -> Done {
    let n = share.sessions.len();
    let k = share.view.selection.len();
    d.obs.resize(n * k, 0.0);
    d.truth.resize(n * columns, 0.0);
    d.rewards.resize(n, 0.0);
    d.status.clear();
    d.status.resize(n, 0);
    d.errors.clear();
    match job {
        Job::Select(view) => share.view = view,
        Job::Reset(seeds, mask) => {
            for (i, ((s, seed), m)) in share.sessions.iter_mut().zip(seeds).zip(mask).enumerate() {
                if m {
                    if let Err(e) = s.reset(seed) {
                        d.status[i] = 2;
                        d.errors.push((i, e.to_string()));
                    }
                }
            }
        }
        Job::Step(active) => {
            let width = d.actions.len() / n.max(1);
            for (i, s) in share.sessions.iter_mut().enumerate() {
                if !active[i] {
                    continue;
                }
                let a = &mut d.actions[i * width..(i + 1) * width];
                match share.view.command(a) {
                    Ok(cmd) => match s.step(&cmd) {
                        Ok(Status::Running) => {}
                        Ok(Status::Finished) => d.status[i] = 1,
                        Err(StepError::Command(e)) => {
                            d.status[i] = 3;
                            d.errors.push((i, format!("command refused: {e}")));
                        }
                        Err(e) => {
                            d.status[i] = 2;
                            d.errors.push((i, e.to_string()));
                        }
                    },
                    Err(e) => {
                        d.status[i] = 3;
                        d.errors.push((i, format!("command refused: {e}")));
                    }
                }
            }
        }
    }
    let k = share.view.selection.len();
    d.obs.resize(n * k, 0.0);
    for (i, s) in share.sessions.iter_mut().enumerate() {
        let t = &mut d.truth[i * columns..(i + 1) * columns];
        share
            .view
            .write(s, &mut share.scratch, &mut d.obs[i * k..(i + 1) * k], t);
        d.rewards[i] = share.view.reward.of(t);
    }
    d
}

impl Batch {
    /// Runs `job` (split by `split` into each share's part, the share's actions
    /// from `actions`) on every share and gathers the answers in simulation
    /// order. A worker that stopped answers with every simulation failed.
    fn each(&self, actions: &[f64], split: impl Fn(usize, usize) -> Job) -> Vec<Done> {
        let width = actions.len() / self.len.max(1);
        let mut spare = std::mem::take(&mut *lock(&self.spare));
        let mut buffer = |start: usize, len: usize| {
            let mut d = spare.pop().unwrap_or_default();
            d.actions.clear();
            d.actions
                .extend_from_slice(&actions[start * width..(start + len) * width]);
            d
        };
        let mut own = lock(&self.own);
        let mut start = own.sessions.len();
        let mut sent = Vec::with_capacity(self.workers.len());
        for (w, len) in &self.workers {
            let job = (split(start, *len), buffer(start, *len));
            sent.push(lock(w).jobs.send(job).is_ok());
            start += len;
        }
        let n = own.sessions.len();
        let mine = (split(0, n), buffer(0, n));
        // Every worker's answer is taken before a panic here goes on, so that
        // no answer is left for the next call to read.
        let first = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            work(&mut own, mine.0, mine.1, self.columns)
        }));
        let k = own.view.selection.len();
        let mut done = Vec::with_capacity(self.workers.len() + 1);
        for ((w, len), sent) in self.workers.iter().zip(sent) {
            let answer = if sent { lock(w).done.recv().ok() } else { None };
            done.push(answer.unwrap_or_else(|| {
                Done {
                    obs: vec![0.0; len * k],
                    truth: vec![f64::NAN; len * self.columns],
                    rewards: vec![f64::NAN; *len],
                    status: vec![2; *len],
                    errors: (0..*len)
                        .map(|i| (i, "the worker thread stopped".to_string()))
                        .collect(),
                    ..Done::default()
                }
            }));
        }
        match first {
            Ok(d) => done.insert(0, d),
            Err(panic) => std::panic::resume_unwind(panic),
        }
        done
    }

    /// The answers into the arrays Python gave, the statuses and messages
    /// returned; the buffers kept for the next call.
    fn gather(
        &self,
        py: Python<'_>,
        done: Vec<Done>,
        obs: &mut [f32],
        truth: &mut [f64],
        rewards: &mut [f64],
    ) -> PyResult<BatchStatus> {
        let total = |f: fn(&Done) -> usize| done.iter().map(f).sum::<usize>();
        if total(|d| d.obs.len()) != obs.len()
            || total(|d| d.truth.len()) != truth.len()
            || total(|d| d.rewards.len()) != rewards.len()
        {
            return Err(PyValueError::new_err(
                "Batch: the view changed while it stepped (select from one thread at a time)",
            ));
        }
        let (mut o, mut t, mut r) = (0, 0, 0);
        let mut status = Vec::with_capacity(self.len);
        let mut errors = Vec::new();
        let mut spare = held(py, &self.spare);
        for mut d in done {
            obs[o..o + d.obs.len()].copy_from_slice(&d.obs);
            truth[t..t + d.truth.len()].copy_from_slice(&d.truth);
            rewards[r..r + d.rewards.len()].copy_from_slice(&d.rewards);
            errors.extend(d.errors.drain(..).map(|(i, e)| (r + i, e)));
            status.extend_from_slice(&d.status);
            o += d.obs.len();
            t += d.truth.len();
            r += d.rewards.len();
            spare.push(d);
        }
        Ok((status, errors))
    }
}

/// A 2-D array Python gave, as one slice of `rows` x `width` values.
fn rows_of<'a, T: numpy::Element>(
    a: &'a mut numpy::PyReadwriteArray2<'_, T>,
    what: &str,
    rows: usize,
    width: usize,
) -> PyResult<&'a mut [T]> {
    let s = a.as_slice_mut().map_err(value_error)?;
    if s.len() != rows * width {
        return Err(PyValueError::new_err(format!(
            "Batch: {what} has {} values, {rows} simulations need {}",
            s.len(),
            rows * width
        )));
    }
    Ok(s)
}

#[pymethods]
impl Batch {
    #[new]
    #[pyo3(signature = (worlds, threads = 1))]
    fn new(py: Python<'_>, worlds: Vec<PyRef<'_, World>>, threads: usize) -> PyResult<Self> {
        let mut sessions = Vec::with_capacity(worlds.len());
        for w in &worlds {
            let s = Session::new(&w.world, Outputs::default()).map_err(|e| session_error(py, e))?;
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
        let layout = first.layout().clone();
        let (observation, columns, len) = (observation.len(), columns.len(), sessions.len());
        let chunk = len.div_ceil(threads.max(1));
        let mut shares: Vec<Share> = Vec::new();
        while !sessions.is_empty() {
            let rest = sessions.split_off(chunk.min(sessions.len()));
            shares.push(Share {
                sessions: std::mem::replace(&mut sessions, rest),
                view: View::default(),
                scratch: vec![0.0; observation],
            });
        }
        let own = shares.remove(0);
        let workers = shares
            .into_iter()
            .map(|mut share| {
                let n = share.sessions.len();
                let (jobs, inbox) = std::sync::mpsc::channel::<(Job, Done)>();
                let (outbox, done) = std::sync::mpsc::channel::<Done>();
                std::thread::spawn(move || {
                    // Ends when the batch (the jobs' sender) is dropped.
                    for (job, buffer) in inbox {
                        if outbox.send(work(&mut share, job, buffer, columns)).is_err() {
                            break;
                        }
                    }
                });
                (Mutex::new(Worker { jobs, done }), n)
            })
            .collect();
        Ok(Batch {
            layout,
            own: Mutex::new(own),
            workers,
            spare: Mutex::new(Vec::new()),
            actions: Mutex::new(Vec::new()),
            columns,
            len,
        })
    }

    /// Sets the agent's view every simulation is seen through (as
    /// `Simulation.select`).
    fn select(
        &self,
        py: Python<'_>,
        index: Vec<usize>,
        kind: &str,
        reward: RewardSpec,
    ) -> PyResult<()> {
        let v = view(index, kind, reward, &self.layout)?;
        py.detach(|| self.each(&[], |_, _| Job::Select(v.clone())));
        Ok(())
    }

    /// Resets simulation `i` with `seeds[i]` where `mask[i]`; then every
    /// observation into `obs`, true row into `truth` and reward into `rewards`.
    fn reset(
        &self,
        py: Python<'_>,
        seeds: Vec<Option<u64>>,
        mask: Vec<bool>,
        mut obs: numpy::PyReadwriteArray2<'_, f32>,
        mut truth: numpy::PyReadwriteArray2<'_, f64>,
        mut rewards: PyReadwriteArray1<'_, f64>,
    ) -> PyResult<()> {
        if seeds.len() != self.len || mask.len() != self.len {
            return Err(PyValueError::new_err(
                "Batch.reset: one seed and one mask value per simulation",
            ));
        }
        let k = held(py, &self.own).view.selection.len();
        let o = rows_of(&mut obs, "obs", self.len, k)?;
        let t = rows_of(&mut truth, "truth", self.len, self.columns)?;
        let r = rewards.as_slice_mut().map_err(value_error)?;
        if r.len() != self.len {
            return Err(PyValueError::new_err(
                "Batch.reset: one reward per simulation",
            ));
        }
        let done = py.detach(|| {
            self.each(&[], |start, len| {
                Job::Reset(
                    seeds[start..start + len].to_vec(),
                    mask[start..start + len].to_vec(),
                )
            })
        });
        let (_, errors) = self.gather(py, done, o, t, r)?;
        match errors.first() {
            Some((i, e)) => Err(raise(
                py,
                "RunError",
                (format!("simulation {i}: {e}"), "setup", py.None()),
            )),
            None => Ok(()),
        }
    }

    /// One step of every simulation where `active`, row `i` of `actions` its
    /// action through the view; then every observation into `obs`, true row into
    /// `truth` and reward into `rewards`. Returns, per simulation, 0 (running),
    /// 1 (finished), 2 (failed) or 3 (its simulation refused the command, a
    /// faulted servo: it did not step), and the messages. An action no
    /// simulation takes (the wrong length, not finite) raises `CommandError`
    /// before anything steps.
    fn step(
        &self,
        py: Python<'_>,
        actions: PyReadonlyArray2<'_, f64>,
        mut obs: numpy::PyReadwriteArray2<'_, f32>,
        mut truth: numpy::PyReadwriteArray2<'_, f64>,
        mut rewards: PyReadwriteArray1<'_, f64>,
        active: Vec<bool>,
    ) -> PyResult<BatchStatus> {
        let k = held(py, &self.own).view.selection.len();
        let a = actions.as_slice().map_err(value_error)?;
        let o = rows_of(&mut obs, "obs", self.len, k)?;
        let t = rows_of(&mut truth, "truth", self.len, self.columns)?;
        let r = rewards.as_slice_mut().map_err(value_error)?;
        if a.len() % self.len.max(1) != 0 || r.len() != self.len || active.len() != self.len {
            return Err(PyValueError::new_err(format!(
                "Batch.step: {} actions, {} rewards and {} flags for {} simulations",
                a.len(),
                r.len(),
                active.len(),
                self.len
            )));
        }
        // An action no simulation takes is refused before anything steps.
        {
            let own = held(py, &self.own);
            let width = a.len() / self.len.max(1);
            for (i, row) in a
                .chunks(width.max(1))
                .enumerate()
                .filter(|(i, _)| active[*i])
            {
                own.view
                    .check(row)
                    .map_err(|e| raise(py, "CommandError", (format!("environment {i}: {e}"),)))?;
            }
        }
        // The actions are copied before Python is let go (another Python thread
        // may write to the array once it is).
        let mut copied = held(py, &self.actions);
        copied.clear();
        copied.extend_from_slice(a);
        let copied: &[f64] = &copied;
        let done = py.detach(|| {
            self.each(copied, |start, len| {
                Job::Step(active[start..start + len].to_vec())
            })
        });
        self.gather(py, done, o, t, r)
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
