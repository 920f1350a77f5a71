"""The exceptions the package raises. Each carries what the command line would
print, and the details as attributes."""

from __future__ import annotations

import json
from typing import Any


class CobotError(Exception):
    """Every error of the package."""


class WorldError(CobotError, ValueError):
    """A world file (or an override) has problems: the same problems, with file,
    line and key, that ``cobot run`` prints before it exits with code 2.

    ``problems`` is a list of dicts with the keys ``file``, ``line`` (1-based, or
    None), ``key`` (dotted, ``plant.wheels.1.x``), ``message``, ``severity``
    ("error" or "warning") and ``set_by`` (the override it came from, or None).
    """

    def __init__(self, message: str, problems: list[str] | None = None):
        super().__init__(message)
        self.problems: list[dict[str, Any]] = [json.loads(p) for p in problems or []]


class RunError(CobotError, RuntimeError):
    """A run failed (a singularity, a divergence, a plant that could not step).

    ``kind`` is the failure's short name ("singular", "diverged", ...);
    ``summary`` the metrics of what the run got to; ``run`` (for
    ``World.run``) the rows logged up to the failure.
    """

    def __init__(self, message: str, kind: str = "", summary: str | None = None):
        super().__init__(message)
        self.kind = kind
        self.summary: dict[str, Any] | None = json.loads(summary) if summary else None
        self.run: Any = None


class CommandError(CobotError, ValueError):
    """A step's command was refused (a value that is not finite, a wrong length,
    a command the plant cannot take); the simulation is as it was."""


class RunOver(CobotError):
    """The run is over (finished or failed): ``reset`` starts another."""


class OutputError(CobotError, OSError):
    """An output (a CSV, a recording) could not be written."""


class SweepError(CobotError, ValueError):
    """A sweep's variables, design or world were refused."""
