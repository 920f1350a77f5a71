"""A virtual wall written in Python keeps Scooter off a real box, beside the
testbed's own wall around the same box.

The person pushes Scooter up and to the right, toward the box's lower face. The
Python wall watches the chassis's corners: within a band of the wall (the box
grown by the margin) and moving into it, it commands the direction along the
face, which the framework's transformations turn into steering, until the
person pulls away from the box; elsewhere the world's own free mode steers. The built-in wall does the same in Rust.

Prints the closest approach to the box and the person's force across the motion
for both, and writes the traced paths as a figure (wall_law.png, or the path
given as the first argument).
"""

import math
import sys

import numpy as np

import cobot
from cobot.gym import render_scene, save_png

MARGIN = 0.02  # m, as the world's wall
TURN = 0.1  # s: how far ahead the wall looks (the steering's time to turn)
BOX_FACE_Y = 0.5  # the box's lower face (center y 1.0, half height 0.5)


def clearance(config, outline):
    """The chassis's distance to the box's lower face (the box spans the run)."""
    c, s = math.cos(config[2]), math.sin(config[2])
    top = max(config[1] + s * x + c * y for x, y in outline)
    return BOX_FACE_Y - top


def across(run):
    """The mean force across the motion, N: what the person feels the wall take."""
    fx, fy = run["fx"], run["fy"]
    vx, vy = np.gradient(run["x"], run["t"]), np.gradient(run["y"], run["t"])
    speed = np.hypot(vx, vy)
    moving = speed > 1e-3
    return float(np.mean(np.abs(fx * vy - fy * vx)[moving] / speed[moving]))


def python_wall(csv=None):
    world = cobot.load("scooter_obstacle", set={"fixtures.walls": []})
    sim = world.simulation(csv=csv)
    outline = sim.layout.scene["outline"]
    obs = sim.reset()
    on_wall = False
    while not sim.done:
        v = obs.velocity
        # Onto the wall when the motion would cross the margin within TURN; off
        # it when the person pulls away from the box.
        if v[1] > 0.0 and clearance(obs.config, outline) - v[1] * TURN < MARGIN:
            on_wall = True
        elif on_wall and obs.force[1] < 0.0:
            on_wall = False
        if on_wall:
            obs = sim.step(direction=[1.0 if v[0] >= 0 else -1.0, 0.0, 0.0])
        else:
            obs = sim.step()
    sim.close()
    return sim


def read_csv(path):
    rows = np.loadtxt(path, delimiter=",", skiprows=1)
    with open(path) as f:
        names = f.readline().strip().split(",")
    return {n: rows[:, i] for i, n in enumerate(names)}


def main(figure="wall_law.png"):
    builtin = cobot.load("scooter_obstacle").run()
    scene = python_wall(csv="python_wall.csv").layout.scene
    mine = read_csv("python_wall.csv")
    for name, run in (("built-in wall", builtin), ("python wall", mine)):
        print(
            f"{name:14s} closest to the box {min(run['clearance']) * 1e3:6.1f} mm,"
            f" force across the motion {across(run):5.2f} N,"
            f" travelled {run['x'][-1] - run['x'][0]:.2f} m along x"
        )
    # The built-in wall's world draws the wall; both traces over it.
    scene = cobot.load("scooter_obstacle").simulation().layout.scene
    end = np.array([mine["x"][-1], mine["y"][-1], mine["theta"][-1]])
    trace = list(zip(builtin["x"], builtin["y"]))
    image = render_scene(scene, end, trace, others=[(list(zip(mine["x"], mine["y"])), (230, 140, 20))])
    save_png(figure, image)
    print(f"figure: {figure} (blue: built-in wall, orange: python wall)")
    return builtin, mine


if __name__ == "__main__":
    main(*sys.argv[1:2])
