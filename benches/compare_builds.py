#!/usr/bin/env python3
"""Whole kinematic runs of two or more `cobot` builds, timed in turns in one
session (the machine is shared: turns keep the ratios honest), medians of the
rounds. How the kinematic speed-ups in docs/performance.md were measured:

    git worktree add /tmp/old 007425e && (cd /tmp/old && cargo build --release)
    cp /tmp/old/target/release/cobot /tmp/cobot-old
    cargo build --release && cp target/release/cobot /tmp/cobot-new
    python3 benches/compare_builds.py /tmp/cobot-old /tmp/cobot-new

Each world runs 100 simulated seconds (start-up is then a few per cent of a
run); the last build named is the one the others are compared with.
"""

import statistics
import subprocess
import sys
import time

WORLDS = ["scooter_helix", "jib_line", "unicycle_waypoints"]
ROUNDS = 11


def main():
    builds = sys.argv[1:]
    if len(builds) < 2:
        sys.exit("usage: compare_builds.py OLD_COBOT... NEW_COBOT")
    times = {}
    for _ in range(ROUNDS):
        for world in WORLDS:
            for b in builds:
                start = time.perf_counter()
                subprocess.run(
                    [b, "run", world, "--set", "sim.duration=100", "--quiet"],
                    stdout=subprocess.DEVNULL,
                    check=True,
                )
                times.setdefault((world, b), []).append(time.perf_counter() - start)
    new = builds[-1]
    for world in WORLDS:
        median = {b: statistics.median(times[(world, b)]) for b in builds}
        cells = ", ".join(f"{b} {median[b] * 1e3:.0f} ms" for b in builds)
        ratios = ", ".join(
            f"{median[b] / median[new]:.2f}x faster than {b}" for b in builds[:-1]
        )
        print(f"{world}: {cells}; {new} {ratios}")


if __name__ == "__main__":
    main()
