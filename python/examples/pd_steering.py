"""A steering controller written in Python follows the jib's line (Fig. 8).

Each step it leans the wanted direction of motion back onto the line in
proportion to the error across it, turns that direction into the CVT's
steering angle through the model's tangent transformation, and steers the
angle there with a proportional loop. It replaces the testbed's path follower
for every step; the world's person pushes as in ``cobot run jib_line``.
"""

import sys

import numpy as np

import cobot

LEAN = 4.0  # 1/m: how hard the wanted direction leans back onto the line
GAIN = 20.0  # 1/s: the steering loop


def wrap(a):
    """An angle difference within +-pi/2 (a CVT's steering is a line, not a ray)."""
    return (a + np.pi / 2) % np.pi - np.pi / 2


def follow(plant="physics"):
    sim = cobot.load("jib_line", set={"sim.plant": plant}).simulation()
    obs = sim.reset()
    start = obs.truth["distance"]
    while not sim.done:
        across = obs.error - obs.tangent * (obs.error @ obs.tangent)
        want = obs.tangent - LEAN * across
        angle = sim.steering_for(want / np.linalg.norm(want))
        obs = sim.step(steering_rates=GAIN * wrap(angle - obs.steering))
    return start, obs.truth["distance"]


if __name__ == "__main__":
    for plant in sys.argv[1:] or ["kinematic", "physics"]:
        start, end = follow(plant)
        print(f"{plant:9s} from {start:.3f} m to {end:.2e} m off the line")
