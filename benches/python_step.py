"""The Python package's speed, beside the Rust benches.

    python benches/python_step.py [--rounds R] [--cobot PATH]

(with the package installed: the test environment's Python,
``$CARGO_TARGET_DIR/tmp/py-env/bin/python``, has it). Every figure is timed in
turns with what it is compared to, R rounds (default 15); each line gives the
median and the spread (min to max) over the rounds.

1. ``sim.step()`` from Python, returning its observation, against the same
   steps inside Rust (``run_steering``: many steps in one call, the world's own
   controller), on the physics Scooter (``scooter_helix``).
2. ``world.run()`` against ``cobot run`` (a process, so its start-up is in it)
   on the same world.
3. The Gymnasium environment through ``gymnasium.make`` (its default wrappers),
   one environment step one physics step, a trivial policy (zero steering).
4. The vectorised environment over 64 worlds on the machine's two cores,
   against the single environment.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import time

import gymnasium
import numpy as np

import cobot
import cobot.gym


def spread(xs: list[float], scale: float = 1.0, unit: str = "") -> str:
    xs = [x * scale for x in xs]
    return f"{statistics.median(xs):.3g}{unit} ({min(xs):.3g} to {max(xs):.3g})"


def step_overhead(rounds: int, n: int = 5000) -> None:
    world = cobot.load("scooter_helix", set={"sim.plant": "physics"})
    sim = world.simulation()
    py, rust = [], []
    for _ in range(rounds):
        sim.reset()
        t = time.perf_counter()
        for _ in range(n):
            sim.step()
        py.append((time.perf_counter() - t) / n)
        sim.reset()
        rates = np.full((n, 3), np.nan)
        t = time.perf_counter()
        sim.run_steering(rates)
        rust.append((time.perf_counter() - t) / n)
    diff = [a - b for a, b in zip(py, rust)]
    print(f"scooter_helix physics, a step: from Python {spread(py, 1e6, ' us')}, in Rust {spread(rust, 1e6, ' us')}")
    print(f"  Python's cost per step: {spread(diff, 1e6, ' us')} (target: at most 2 us)")


def run_against_cli(rounds: int, exe: str) -> None:
    import tempfile

    csv = os.path.join(tempfile.mkdtemp(), "run.csv")
    for name in ("scooter_helix", "scooter_push"):
        world = cobot.load(name, set={"sim.plant": "physics"})
        py, cli, cli_csv = [], [], []
        for _ in range(rounds):
            t = time.perf_counter()
            world.run()
            py.append(time.perf_counter() - t)
            t = time.perf_counter()
            subprocess.run([exe, "run", name, "--plant", "physics", "--quiet"], check=True)
            cli.append(time.perf_counter() - t)
            t = time.perf_counter()
            subprocess.run([exe, "run", name, "--plant", "physics", "--quiet", "--csv", csv], check=True)
            cli_csv.append(time.perf_counter() - t)
        ratio = [a / b for a, b in zip(py, cli)]
        ratio_csv = [a / b for a, b in zip(py, cli_csv)]
        print(
            f"{name} physics: world.run() {spread(py, 1e3, ' ms')}, cobot run {spread(cli, 1e3, ' ms')},"
            f" with --csv {spread(cli_csv, 1e3, ' ms')}; world.run() over cobot run {spread(ratio)},"
            f" over cobot run --csv {spread(ratio_csv)} (target: within 1.1)"
        )


def gym_rate(rounds: int, n: int = 20000) -> None:
    env = gymnasium.make("cobot/ScooterPath-v0")
    action = np.zeros(3, dtype=np.float32)
    rates, ends = [], 0
    for r in range(rounds):
        env.reset(seed=r)
        t = time.perf_counter()
        for _ in range(n):
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                ends += 1
                env.reset()
        rates.append(n / (time.perf_counter() - t))
    print(f"gymnasium.make('cobot/ScooterPath-v0'), zero steering: {spread(rates, 1e-3, 'k')} steps/s ({ends} episodes ended and reset in the timing; target 50k)")
    return statistics.median(rates)


def vector_rate(rounds: int, single: float, num_envs: int = 64, n: int = 500) -> None:
    vec = cobot.gym.PathVectorEnv(num_envs, threads=2)
    actions = np.zeros((num_envs, 3), dtype=np.float32)
    rates = []
    for r in range(rounds):
        vec.reset(seed=r)
        t = time.perf_counter()
        for _ in range(n):
            vec.step(actions)
        rates.append(num_envs * n / (time.perf_counter() - t))
    times = [x / single for x in rates]
    print(f"vectorised, {num_envs} worlds on 2 threads: {spread(rates, 1e-3, 'k')} steps/s, {spread(times)} times the single environment (target 3)")


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--rounds", type=int, default=15)
    p.add_argument("--cobot", default=os.path.join(os.environ.get("CARGO_TARGET_DIR", "target"), "release", "cobot"))
    args = p.parse_args()
    step_overhead(args.rounds)
    run_against_cli(max(3, args.rounds // 3), args.cobot)
    single = gym_rate(args.rounds)
    vector_rate(max(3, args.rounds // 3), single)


if __name__ == "__main__":
    main()
