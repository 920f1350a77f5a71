#!/usr/bin/env python3
"""Whole runs of two or more `cobot` builds, timed in turns in one session (the
machine is shared: turns keep the ratios honest), best and median of the
rounds. How the speed-ups in docs/performance.md were measured:

    git worktree add /tmp/old OLD_COMMIT && (cd /tmp/old && cargo build --release)
    cp "$CARGO_TARGET_DIR"/release/cobot /tmp/cobot-old
    cargo build --release && cp "$CARGO_TARGET_DIR"/release/cobot /tmp/cobot-new
    python3 benches/compare_builds.py /tmp/cobot-old /tmp/cobot-new
    python3 benches/compare_builds.py --physics /tmp/cobot-old /tmp/cobot-new
    python3 benches/compare_builds.py --physics --worlds arm3_line,arm4_paper \
        --rounds 12 /tmp/cobot-old /tmp/cobot-new

Kinematic worlds run 100 simulated seconds (start-up is then a few per cent of
a run); `--physics` runs the bundled physics worlds of the speed targets as
they are, on the physics plant, timed by the run itself (`wall_time /
simulated_time` of `--json`). The last build named is the one the others are
compared with. `--worlds A,B` runs those worlds only and `--rounds K` sets the
rounds; each round runs the builds in turn, in reverse order every other round.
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


def option(args, name):
    """The value after `name` in `args`, both taken out of `args`; None without it."""
    if name not in args:
        return None
    i = args.index(name)
    if i + 1 >= len(args):
        sys.exit(f"{name} needs a value")
    value = args[i + 1]
    del args[i : i + 2]
    return value


def main():
    args = sys.argv[1:]
    on_physics = "--physics" in args
    args = [a for a in args if a != "--physics"]
    chosen = option(args, "--worlds")
    rounds = option(args, "--rounds")
    builds = args
    if len(builds) < 2:
        sys.exit(
            "usage: compare_builds.py [--physics] [--worlds A,B] [--rounds K] OLD_COBOT... NEW_COBOT"
        )
    worlds, measure = (PHYSICS, physics) if on_physics else (WORLDS, kinematic)
    if chosen:
        worlds = chosen.split(",")
    rounds = int(rounds) if rounds else (7 if on_physics else ROUNDS)
    times = {}
    for r in range(rounds):
        for world in worlds:
            for b in builds if r % 2 == 0 else builds[::-1]:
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
