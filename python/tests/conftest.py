"""Shared helpers: the `cobot` command the Rust tests built (COBOT_BIN), and a
scratch folder per test."""

import os
import subprocess

import numpy as np
import pytest


@pytest.fixture(scope="session")
def cli():
    exe = os.environ.get("COBOT_BIN")
    assert exe and os.path.exists(exe), "COBOT_BIN must name the cobot binary (the Rust test harness sets it)"

    def run(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([exe, *args], capture_output=True, text=True)

    return run


def read_csv(path) -> tuple[list[str], np.ndarray]:
    """A run's CSV: its header and its numbers (rows x columns), parsed."""
    with open(path) as f:
        header = f.readline().strip().split(",")
    table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return header, table


def same(a: np.ndarray, b: np.ndarray) -> bool:
    """Bit for bit, NaN equal to NaN."""
    return a.shape == b.shape and bool(np.all((a == b) | (np.isnan(a) & np.isnan(b))))
