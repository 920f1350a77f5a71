"""cobot: a simulation testbed for cobot control.

A cobot is a passive robot: a person pushes it, and it steers its continuously
variable transmissions so that the motion follows software-defined virtual
fixtures. This package drives the Rust testbed from Python::

    import cobot
    world = cobot.load("jib_line", set={"sim.plant": "physics"})
    run = world.run()                  # as `cobot run`: columns and summary
    run["distance"][-1], run.summary["final_error"]

    sim = world.simulation()
    obs = sim.reset(seed=0)
    while not sim.done:
        obs = sim.step(direction=obs.tangent)   # your fixture: a direction

Worlds are the same TOML files ``cobot run`` reads (a bundled name or a path);
``set`` takes the overrides ``--set`` takes, as Python values.
"""

from __future__ import annotations

import json
import math
import os
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from . import _cobot
from .errors import (
    CobotError,
    CommandError,
    OutputError,
    RunError,
    RunOver,
    SweepError,
    WorldError,
)

__all__ = [
    "worlds",
    "load",
    "World",
    "Run",
    "Simulation",
    "Observation",
    "CobotError",
    "WorldError",
    "RunError",
    "CommandError",
    "RunOver",
    "OutputError",
    "SweepError",
]

__version__ = _cobot.__version__


def worlds() -> list[str]:
    """The bundled worlds' names."""
    return list(_cobot.worlds())


def _toml(value: Any) -> str:
    """A Python value as the TOML literal ``--set`` takes."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + "}"
    if isinstance(value, (Sequence, np.ndarray)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    raise TypeError(f"set: {value!r} has no TOML form")


def _overrides(set: Mapping[str, Any] | Iterable[tuple[str, Any]] | None) -> list[tuple[str, str]]:
    pairs = set.items() if isinstance(set, Mapping) else (set or [])
    return [(k, _toml(v)) for k, v in pairs]


def load(
    world: str | os.PathLike[str], set: Mapping[str, Any] | Iterable[tuple[str, Any]] | None = None
) -> "World":
    """Loads a world: a bundled name (``cobot.worlds()``) or a path to a world file,
    with ``set`` overriding keys as ``--set`` does (``{"controller.lambda": 3}``).

    Raises :class:`WorldError` with every problem (file, line, key, message).
    """
    name = os.fspath(world)
    pairs = _overrides(set)
    return World(_cobot.World(name, pairs), name, dict(set.items() if isinstance(set, Mapping) else set or []))


def _vector(x: Any) -> np.ndarray | None:
    if x is None:
        return None
    return np.ascontiguousarray(x, dtype=np.float64).reshape(-1)


class Run:
    """A finished (or failed) run: the CSV's columns as numpy arrays, the summary
    and the events. ``run["distance"]`` is a column; ``run.names`` their order;
    ``run.table`` the rows (rows x columns, the CSV's numbers)."""

    def __init__(self, out: dict[str, Any]):
        self.names: list[str] = list(out["names"])
        self.table: np.ndarray = out["table"]
        self.columns: dict[str, np.ndarray] = {n: self.table[:, i] for i, n in enumerate(self.names)}
        self.summary: dict[str, Any] = json.loads(out["summary"])
        self.events: list[dict[str, Any]] = json.loads(out["events"])
        #: The files kept under ``.partial`` names, when the run failed.
        self.kept: list[str] = list(out["kept"])

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def __len__(self) -> int:
        return self.table.shape[0]

    def __repr__(self) -> str:
        return f"Run({len(self)} rows x {len(self.names)} columns)"


class World:
    """A loaded, checked world. Build runs, sweeps and simulations from it."""

    def __init__(self, inner: Any, name: str, set: dict[str, Any]):
        self._inner = inner
        self.name = name
        self.set = set

    @property
    def file(self) -> str:
        return self._inner.file

    @property
    def text(self) -> str:
        """The world file's text."""
        return self._inner.text

    @property
    def warnings(self) -> str | None:
        return self._inner.warnings

    def info(self) -> dict[str, Any]:
        """What ``cobot info --json`` reports: path length, tightest radius, the
        steering it needs, the grip, the fixtures, obstacles and payload."""
        return json.loads(self._inner.info_json())

    def run(
        self,
        csv: str | os.PathLike[str] | None = None,
        recording: str | os.PathLike[str] | None = None,
        log_every: int | None = None,
    ) -> Run:
        """Runs to the end as ``cobot run`` does (the GIL released), writing the
        CSV and the Rerun recording when named. Raises :class:`RunError` (with
        ``.run`` holding the rows up to the failure) when the run fails."""
        out = self._inner.run(
            None if csv is None else os.fspath(csv),
            None if recording is None else os.fspath(recording),
            log_every,
        )
        run = Run(out)
        if out["error"] is not None:
            message, kind = out["error"]
            e = RunError(message, kind, out["summary"])
            e.run = run
            raise e
        return run

    def sweep(
        self,
        vary: Mapping[str, Any] | Iterable[str],
        samples: int | None = None,
        seed: int = 0,
        design: str = "random",
        threads: int = 1,
    ) -> dict[str, np.ndarray | list[str]]:
        """``cobot sweep``: every case of the design, run on ``threads`` threads.

        ``vary`` maps keys to ``--vary`` specs (``"0.9:1.1:5"``,
        ``"log:0.5:8:9"``, ``"uniform:0.9:1.1"``, ``"normal:1:0.05"``) or to a
        list of values. Returns the sweep table's columns: numbers as float
        arrays, text (status, messages) as lists.
        """
        if isinstance(vary, Mapping):
            specs = [
                f"{k}={_toml(v) if isinstance(v, (list, tuple, np.ndarray)) else v}"
                for k, v in vary.items()
            ]
        else:
            specs = list(vary)
        header, rows = self._inner.sweep(specs, samples, seed, design, threads)
        columns: dict[str, np.ndarray | list[str]] = {}
        for i, name in enumerate(header):
            cells = [r[i] for r in rows]
            try:
                columns[name] = np.array([int(c) for c in cells], dtype=np.int64)
                continue
            except ValueError:
                pass
            try:
                columns[name] = np.array([float(c) if c != "" else np.nan for c in cells])
            except ValueError:
                columns[name] = cells
        return columns

    def simulation(
        self,
        csv: str | os.PathLike[str] | None = None,
        recording: str | os.PathLike[str] | None = None,
        log_every: int | None = None,
    ) -> "Simulation":
        """A simulation to step from Python; the CSV and recording named here are
        written as it steps."""
        return Simulation(self, csv=csv, recording=recording, log_every=log_every)

    def __repr__(self) -> str:
        return f"cobot.load({self.name!r}, set={self.set!r})"


class Observation:
    """One step's observation. What a controller may sense: ``time``,
    ``config``, ``velocity``, ``steering``, ``force`` (the sensed handle force),
    the reference the world's controller follows (``sp``, ``dsp``,
    ``reference`` = R_p, ``tangent`` = T_p, ``error`` = R - R_p), the direction
    it chose (``direction`` = T_c, ``curvature`` = T_c'), ``mode``,
    ``fixture``, ``contacts``, the person's ``hand`` and ``intent``. NaN where a
    value does not exist at this step (no reference in free mode).

    ``truth`` is the true state for evaluation: the CSV row of this step.
    ``flat`` and ``truth_flat`` are the arrays behind them.
    """

    __slots__ = ("flat", "truth_flat", "_layout")

    def __init__(self, flat: np.ndarray, truth_flat: np.ndarray, layout: "_Layout"):
        self.flat = flat
        self.truth_flat = truth_flat
        self._layout = layout

    def __getattr__(self, name: str) -> Any:
        try:
            start, length, scalar = self._layout.groups[name]
        except KeyError:
            raise AttributeError(name) from None
        if scalar:
            return float(self.flat[start])
        return self.flat[start : start + length]

    @property
    def truth(self) -> dict[str, float]:
        return dict(zip(self._layout.columns, self.truth_flat.tolist()))

    def __dir__(self) -> list[str]:
        return list(self._layout.groups) + ["flat", "truth", "truth_flat"]

    def __repr__(self) -> str:
        return f"Observation(time={self.time:.4f}, config={self.config}, mode={self.mode:g})"


class _Layout:
    def __init__(self, d: dict[str, Any]):
        self.cobot: str = d["cobot"]
        self.coordinates: list[str] = list(d["coordinates"])
        self.cvts: int = d["cvts"]
        self.physics: bool = d["physics"]
        self.observation: list[str] = list(d["observation"])
        self.columns: list[str] = list(d["columns"])
        self.steps: int = d["steps"]
        self.dt: float = d["dt"]
        self.max_steering_rate: float = d["max_steering_rate"]
        self.scene: dict[str, Any] = json.loads(d["scene"])
        self.groups = {n: (s, l, one) for n, s, l, one in d["groups"]}
        self.column = {n: i for i, n in enumerate(self.columns)}


class Simulation:
    """A world stepped from Python, one control period per :meth:`step`.

    Each step may replace, for that step, the steering rates (your controller),
    the direction of motion with its rate (your fixture, which the framework's
    transformations turn into steering), or the person's push (``force`` on the
    physics plant, ``speed`` on the ideal one). Without arguments the world's own
    controller and person act, and the CSV is byte for byte ``cobot run``'s.
    """

    def __init__(
        self,
        world: World,
        csv: str | os.PathLike[str] | None = None,
        recording: str | os.PathLike[str] | None = None,
        log_every: int | None = None,
    ):
        self._inner = _cobot.Simulation(
            world._inner,
            None if csv is None else os.fspath(csv),
            None if recording is None else os.fspath(recording),
            log_every,
        )
        self.world = world
        self.layout = _Layout(self._inner.layout())
        self.done = True

    def reset(self, seed: int | None = None) -> Observation:
        """Starts a run (``seed`` in place of the world's ``sim.seed``): the
        observation of its first step."""
        self._inner.reset(seed)
        self.done = False
        return self.observe()

    def observe(self) -> Observation:
        """The current step's observation."""
        obs, truth = self._inner.observe()
        return Observation(obs, truth, self.layout)

    def step(
        self,
        steering_rates: Any = None,
        direction: Any = None,
        curvature: Any = None,
        force: Any = None,
        speed: float | None = None,
        hand: Any = None,
    ) -> Observation:
        """Sends this step's command, advances one control period, and returns
        the next step's observation. ``hand`` is the person's force on the
        handle in the floor plane (N, world frame), applied where the world's
        person applies theirs; ``force`` the generalised force itself. Raises :class:`CommandError` for a refused
        command (nothing changed), :class:`RunError` when the run fails and
        :class:`RunOver` past its end."""
        try:
            if all(v is None for v in (steering_rates, direction, curvature, force, speed, hand)):
                obs, truth, self.done = self._inner.step()
            else:
                pushes = [
                    (kind, value)
                    for kind, value in (
                        ("force", _vector(force)),
                        ("speed", None if speed is None else float(speed)),
                        ("hand", None if hand is None else [float(v) for v in hand]),
                    )
                    if value is not None
                ]
                obs, truth, self.done = self._inner.step(
                    _vector(steering_rates),
                    _vector(direction),
                    _vector(curvature),
                    pushes,
                )
        except RunError:
            # The run failed on this step: it is over, its outputs kept.
            self.done = True
            raise
        return Observation(obs, truth, self.layout)

    def steering_for(self, direction: Any) -> np.ndarray:
        """The steering angles (rad) the controller's model gives for a direction
        of motion at the sensed configuration: the framework's tangent
        transformation, each angle nearest the sensed one."""
        return self._inner.steering_for(_vector(direction))

    def run_steering(self, rates: np.ndarray) -> int:
        """Steps once per row of ``rates`` (steps x CVTs; a row of NaN leaves the
        step to the world's controller), the GIL released. Returns the steps
        taken."""
        try:
            return self._inner.step_many(np.ascontiguousarray(rates, dtype=np.float64))
        finally:
            self.done = self._inner.is_over()

    def summary(self) -> dict[str, Any]:
        """The metrics of the run so far, as ``cobot run --json`` reports them."""
        return json.loads(self._inner.summary_json())

    def events(self) -> list[dict[str, Any]]:
        return json.loads(self._inner.events_json())

    def close(self) -> list[str]:
        """Ends the outputs (a run that reached its end gets its file names;
        otherwise they stay under ``.partial`` names, which are returned)."""
        return list(self._inner.close())

    def __enter__(self) -> "Simulation":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
