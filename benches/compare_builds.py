#!/usr/bin/env python3
"""Whole runs of two or more `cobot` builds, timed in turns in one session (the
machine is shared: turns keep the ratios honest), best and median of the
rounds. How the speed-ups in docs/performance.md were measured:

    git worktree add /tmp/old OLD_COMMIT && (cd /tmp/old && cargo build --release)
    cp "$CARGO_TARGET_DIR"/release/cobot /tmp/cobot-old
    cargo build --release && cp "$CARGO_TARGET_DIR"/release/cobot /tmp/cobot-new
    python3 benches/compare_builds.py /tmp/cobot-old /tmp/cobot-new
    python3 benches/compare_builds.py --physics /tmp/cobot-old /tmp/cobot-new

Kinematic worlds run 100 simulated seconds (start-up is then a few per cent of
a run); `--physics` runs the bundled physics worlds of the speed targets as
they are, on the physics plant, timed by the run itself (`wall_time /
simulated_time` of `--json`). The last build named is the one the others are
compared with.
"""

import json
import statistics
import subprocess
import sys
import time

WORLDS = ["scooter_helix", "jib_line", "unicycle_waypoints"]
PHYSICS = [
    "scooter_push",
    "scooter_shove",
    "jib_circle",
    "scooter_obstacle",
    "scooter_payload",
    "jib_load",
    "arm3_line",
    "arm4_paper",
]
ROUNDS = 11


def kinematic(build, world):
    """Seconds of wall time for 100 simulated seconds."""
    start = time.perf_counter()
    subprocess.run(
        [build, "run", world, "--set", "sim.duration=100", "--quiet"],
        stdout=subprocess.DEVNULL,
        check=True,
    )
    return time.perf_counter() - start


def physics(build, world):
    """Milliseconds of wall time per simulated second, as the run measured it."""
    out = subprocess.run(
        [build, "run", world, "--plant", "physics", "--json"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    d = json.loads(out)
    return 1e3 * d["wall_time"] / d["simulated_time"]


def main():
    args = sys.argv[1:]
    on_physics = "--physics" in args
    builds = [a for a in args if a != "--physics"]
    if len(builds) < 2:
        sys.exit("usage: compare_builds.py [--physics] OLD_COBOT... NEW_COBOT")
    worlds, measure = (PHYSICS, physics) if on_physics else (WORLDS, kinematic)
    rounds = 7 if on_physics else ROUNDS
    times = {}
    for _ in range(rounds):
        for world in worlds:
            for b in builds:
                times.setdefault((world, b), []).append(measure(b, world))
    new = builds[-1]
    for world in worlds:
        cells = ", ".join(
            f"{b} best {min(times[(world, b)]):.3g} / median {statistics.median(times[(world, b)]):.3g}"
            for b in builds
        )
        ratios = ", ".join(
            f"{min(times[(world, b)]) / min(times[(world, new)]):.2f}x faster than {b} (best)"
            for b in builds[:-1]
        )
        print(f"{world}: {cells}; {new} {ratios}")


if __name__ == "__main__":
    main()
