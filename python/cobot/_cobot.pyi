"""Type stubs of the extension module (the Rust core). Use the package's
`cobot.load`, `cobot.World`, `cobot.Simulation` and `cobot.gym` instead."""

from typing import Any

import numpy as np
import numpy.typing as npt

__version__: str

def worlds() -> list[str]: ...

class World:
    def __init__(self, world: str, set: list[tuple[str, str]] = ...) -> None: ...
    @property
    def file(self) -> str: ...
    @property
    def text(self) -> str: ...
    @property
    def warnings(self) -> str | None: ...
    def info_json(self) -> str: ...
    def run(
        self, csv: str | None = None, recording: str | None = None, log_every: int | None = None
    ) -> dict[str, Any]: ...
    def sweep(
        self,
        vary: list[str],
        samples: int | None = None,
        seed: int = 0,
        design: str = "random",
        threads: int = 1,
    ) -> tuple[list[str], list[list[str]]]: ...

class Simulation:
    def __init__(
        self, world: World, csv: str | None = None, recording: str | None = None, log_every: int | None = None
    ) -> None: ...
    def layout(self) -> dict[str, Any]: ...
    def reset(self, seed: int | None = None) -> None: ...
    def observe(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    def step(
        self,
        steering_rates: npt.NDArray[np.float64] | None = None,
        direction: npt.NDArray[np.float64] | None = None,
        curvature: npt.NDArray[np.float64] | None = None,
        pushes: list[tuple[str, Any]] = ...,
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], bool]: ...
    def step_many(self, rates: npt.NDArray[np.float64]) -> int: ...
    def is_over(self) -> bool: ...
    def steering_for(self, direction: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]: ...
    def select(
        self,
        index: list[int],
        kind: str,
        reward: tuple[int, tuple[int, int] | None, int | None, int | None, list[float]],
    ) -> None: ...
    def observe_agent(self, obs: npt.NDArray[np.float32], truth: npt.NDArray[np.float64]) -> None: ...
    def step_agent(
        self,
        action: npt.NDArray[np.float32] | npt.NDArray[np.float64],
        obs: npt.NDArray[np.float32],
        truth: npt.NDArray[np.float64],
    ) -> tuple[int, float, str | None]: ...
    def summary_json(self) -> str: ...
    def events_json(self) -> str: ...
    def close(self) -> list[str]: ...

class Batch:
    def __init__(self, worlds: list[World], threads: int = 1) -> None: ...
    def select(
        self,
        index: list[int],
        kind: str,
        reward: tuple[int, tuple[int, int] | None, int | None, int | None, list[float]],
    ) -> None: ...
    def reset(
        self,
        seeds: list[int | None],
        mask: list[bool],
        obs: npt.NDArray[np.float32],
        truth: npt.NDArray[np.float64],
        rewards: npt.NDArray[np.float64],
    ) -> None: ...
    def step(
        self,
        actions: npt.NDArray[np.float64],
        obs: npt.NDArray[np.float32],
        truth: npt.NDArray[np.float64],
        rewards: npt.NDArray[np.float64],
        active: list[bool],
    ) -> tuple[bytes, list[tuple[int, str]]]: ...
