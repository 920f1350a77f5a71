"""Gymnasium environments on the physics Scooter: an agent steers while the
world's simulated person pushes.

``cobot/ScooterPath-v0``
    Follow the world's planned path (the paper's helix by default). The agent's
    action replaces the path follower for the step.
``cobot/ScooterWall-v0``
    Keep Scooter out of a virtual wall while the person pushes into it. The
    agent's action replaces the fixture's steering.

The action is either the CVTs' steering rates (``action="steering_rates"``,
rad/s, within the servos' limit) or a desired direction of motion in task
space (``action="direction"``: normalised by the environment, which the
framework's transformations turn into steering; a zero vector leaves the step
to the world's own controller).

The observation (float32) is what a controller may sense, NaN replaced by 0:
the path error ``R - R_p`` and the path's tangent ``T_p`` (path env only), the
configuration (wall env only), the velocity, the steering angles and the
sensed handle force. The reward is minus a weighted sum of the distance to the
planned path (m), the person's effort (|force| / 100 N), the penetration into a
wall (cm) and contact with an obstacle; a failed run (a singularity, a
divergence) terminates the episode with a penalty of 10.

One environment step is one control period of the physics plant (1 ms).
``import cobot.gym`` registers the environments with ``gymnasium.make``; a
vectorised version steps N worlds in Rust in one call
(``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``).
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _cobot, load
from .errors import RunError, RunOver

__all__ = ["CobotEnv", "PathEnv", "WallEnv", "CobotVectorEnv", "PathVectorEnv", "WallVectorEnv", "render_scene", "save_png"]

#: Reward weights: distance (per m), effort (per 100 N), penetration (per cm),
#: contact (per step touching), failure (once).
WEIGHTS = {"distance": 1.0, "effort": 0.1, "penetration": 1.0, "contact": 1.0, "failure": 10.0}


class _Spec:
    """What both the single and the vectorised environment derive from one world."""

    def __init__(self, world: str, set: dict[str, Any] | None, action: str, groups: list[str], leave: float | None):
        if action not in ("steering_rates", "direction"):
            raise ValueError(f"action: {action!r}, expected 'steering_rates' or 'direction'")
        overrides = {"sim.plant": "physics", **(set or {})}
        self.world = load(world, set=overrides)
        self.action = action
        self.leave = leave
        sim = _cobot.Simulation(self.world._inner, None, None, None)
        from . import _Layout

        self.layout = _Layout(sim.layout())
        lay = self.layout
        idx: list[int] = []
        for g in groups:
            start, length, _ = lay.groups[g]
            idx.extend(range(start, start + length))
        self.index = np.array(idx, dtype=np.intp)
        n, c = len(lay.coordinates), lay.cvts
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(len(idx),), dtype=np.float32)
        if action == "steering_rates":
            r = np.float32(lay.max_steering_rate)
            self.action_space = spaces.Box(-r, r, shape=(c,), dtype=np.float32)
        else:
            self.action_space = spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)
        col = lay.column
        self.c_distance = col.get("planar_distance", col.get("distance"))
        self.c_penetration = col.get("penetration")
        self.c_contacts = col.get("contacts")
        self.c_force = [col[k] for k in ("fx", "fy") if k in col]

    def reward_spec(self) -> tuple:
        """The reward's columns and weights, as the Rust side computes it (one
        definition for the single and the vectorised environment)."""
        force = tuple(self.c_force) if len(self.c_force) == 2 else None
        w = WEIGHTS
        weights = [w["distance"], w["effort"], w["penetration"], w["contact"]]
        return (self.c_distance, force, self.c_penetration, self.c_contacts, weights)

    def left(self, truth: np.ndarray, start: float) -> bool:
        """Whether the cobot is more than ``leave`` m further off the path than
        it started."""
        return self.leave is not None and truth[self.c_distance] > start + self.leave


class CobotEnv(gymnasium.Env):
    """A world on the physics plant, an agent steering it. See the module's text."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        world: str,
        set: dict[str, Any] | None = None,
        action: str = "steering_rates",
        groups: list[str] | None = None,
        leave: float | None = None,
        render_mode: str | None = None,
    ):
        self._spec = _Spec(world, set, action, groups or ["velocity", "steering", "force"], leave)
        self.observation_space = self._spec.observation_space
        self.action_space = self._spec.action_space
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: {render_mode!r}")
        self.render_mode = render_mode
        self._sim = _cobot.Simulation(self._spec.world._inner, None, None, None)
        self._sim.select(self._spec.index.tolist(), action, self._spec.reward_spec())
        lay = self._spec.layout
        self._obs = np.zeros(len(self._spec.index), dtype=np.float32)
        self._truth = np.zeros(len(lay.columns))
        self._x = lay.column[lay.coordinates[0]]
        self._trace: list[tuple[float, float]] = []
        self._started = False

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        # The world's noise seeded from the environment's generator: a seeded
        # reset gives the same episode.
        self._sim.reset(int(self.np_random.integers(0, 2**63 - 1)))
        self._sim.observe_agent(self._obs, self._truth)
        self._trace = [self._point()]
        self._start = float(self._truth[self._spec.c_distance])
        self._started = True
        return self._obs.copy(), {}

    def step(self, action):
        if not self._started:
            raise RunOver("reset the environment before stepping it")
        try:
            status, reward, refused = self._sim.step_agent(action, self._obs, self._truth)
        except RunError as e:
            self._started = False
            return self._obs.copy(), -WEIGHTS["failure"], True, False, {"failure": str(e)}
        if status == 3:
            # The simulation refused the command (a faulted servo): a failure.
            self._started = False
            return self._obs.copy(), -WEIGHTS["failure"], True, False, {"failure": refused}
        finished = status == 1
        if self.render_mode is not None:
            self._trace.append(self._point())
        terminated = self._spec.left(self._truth, self._start)
        if finished or terminated:
            self._started = False
        info = {"left_path": True} if terminated else {}
        return self._obs.copy(), reward, terminated, bool(finished), info

    def _point(self) -> tuple[float, float]:
        return (float(self._truth[self._x]), float(self._truth[self._x + 1]))

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        lay = self._spec.layout
        config = np.array([self._truth[lay.column[c]] for c in lay.coordinates])
        return render_scene(lay.scene, config, self._trace)


class PathEnv(CobotEnv):
    """Follow the planned path of a physics Scooter world (``scooter_helix`` by
    default) while its person pushes. Observation: error, path tangent,
    velocity, steering, force. An episode ends when the run does, or when the
    cobot is more than ``leave`` m off the path."""

    def __init__(self, world: str = "scooter_helix", set: dict[str, Any] | None = None, action: str = "steering_rates", leave: float = 0.5, render_mode: str | None = None):
        super().__init__(world, set, action, ["error", "tangent", "velocity", "steering", "force"], leave, render_mode)


class WallEnv(CobotEnv):
    """Keep a physics Scooter (``scooter_wall`` by default) out of its virtual
    wall while the person pushes into it. Observation: configuration, velocity,
    steering, force."""

    def __init__(self, world: str = "scooter_wall", set: dict[str, Any] | None = None, action: str = "steering_rates", render_mode: str | None = None):
        super().__init__(world, set, action, ["config", "velocity", "steering", "force"], None, render_mode)


class CobotVectorEnv(VectorEnv):
    """``num_envs`` copies of a world stepped in Rust in one call, on ``threads``
    threads, the GIL released. Finished or failed copies reset at the next step
    (Gymnasium's next-step autoreset)."""

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, world: str, set: dict[str, Any] | None = None, action: str = "steering_rates", groups: list[str] | None = None, leave: float | None = None, threads: int = 2, max_episode_steps: int | None = None):
        self._spec = _Spec(world, set, action, groups or ["velocity", "steering", "force"], leave)
        self._limit = max_episode_steps
        self._steps = np.zeros(num_envs, dtype=np.int64)
        self.num_envs = num_envs
        self.single_observation_space = self._spec.observation_space
        self.single_action_space = self._spec.action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._batch = _cobot.Batch([self._spec.world._inner] * num_envs, threads)
        self._batch.select(self._spec.index.tolist(), action, self._spec.reward_spec())
        lay = self._spec.layout
        self._obs = np.zeros((num_envs, len(self._spec.index)), dtype=np.float32)
        self._truth = np.zeros((num_envs, len(lay.columns)))
        self._rewards = np.zeros(num_envs)
        self._done = np.zeros(num_envs, dtype=bool)
        self._start = np.zeros(num_envs)

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            seeds = seed if isinstance(seed, list) else [seed + i for i in range(self.num_envs)]
            # Each copy seeded as the single environment with that seed is.
            self._rngs = [gymnasium.utils.seeding.np_random(s)[0] for s in seeds]
        elif not hasattr(self, "_rngs"):
            self._rngs = [gymnasium.utils.seeding.np_random()[0] for _ in range(self.num_envs)]
        mask = list((options or {}).get("reset_mask", [True] * self.num_envs))
        self._reset(mask)
        return self._obs.copy(), {}

    def _reset(self, mask: list[bool]) -> None:
        seeds = [int(r.integers(0, 2**63 - 1)) if m else None for r, m in zip(self._rngs, mask)]
        self._batch.reset(seeds, mask, self._obs, self._truth, self._rewards)
        m = np.asarray(mask, dtype=bool)
        self._done[m] = False
        self._steps[m] = 0
        self._start[m] = self._truth[m, self._spec.c_distance]

    def step(self, actions):
        a = np.ascontiguousarray(actions, dtype=np.float64).reshape(self.num_envs, -1)
        # Next-step autoreset: the copies that ended last step start again now,
        # their actions ignored.
        was_done = self._done.copy()
        if was_done.any():
            self._reset(list(was_done))
        status, errors = self._batch.step(a, self._obs, self._truth, self._rewards, list(~was_done))
        status = np.frombuffer(bytes(status), dtype=np.uint8)
        rewards = self._rewards.copy()
        # A failed run, or a command its simulation refused (a faulted servo).
        failed = status >= 2
        left = np.zeros(self.num_envs, dtype=bool)
        if self._spec.leave is not None:
            left = self._truth[:, self._spec.c_distance] > self._start + self._spec.leave
        terminated = failed | left
        # The copies reset this step took no action: their steps start after it.
        self._steps[~was_done] += 1
        truncated = status == 1
        if self._limit is not None:
            truncated |= self._steps >= self._limit
        truncated &= ~failed
        rewards[failed] = -WEIGHTS["failure"]
        rewards[was_done] = 0.0
        terminated[was_done] = False
        truncated[was_done] = False
        self._done = terminated | truncated
        infos: dict[str, Any] = {}
        if (left & ~failed & ~was_done).any():
            infos["left_path"] = left & ~failed & ~was_done
        if errors:
            failure = np.full(self.num_envs, "", dtype=object)
            for i, message in errors:
                failure[i] = message
            infos["failure"] = failure
        return self._obs.copy(), rewards, terminated, truncated, infos


class PathVectorEnv(CobotVectorEnv):
    """:class:`PathEnv` times ``num_envs``, stepped in Rust."""

    def __init__(self, num_envs: int, world: str = "scooter_helix", set: dict[str, Any] | None = None, action: str = "steering_rates", leave: float = 0.5, threads: int = 2, max_episode_steps: int | None = None):
        super().__init__(num_envs, world, set, action, ["error", "tangent", "velocity", "steering", "force"], leave, threads, max_episode_steps)


class WallVectorEnv(CobotVectorEnv):
    """:class:`WallEnv` times ``num_envs``, stepped in Rust."""

    def __init__(self, num_envs: int, world: str = "scooter_wall", set: dict[str, Any] | None = None, action: str = "steering_rates", threads: int = 2, max_episode_steps: int | None = None):
        super().__init__(num_envs, world, set, action, ["config", "velocity", "steering", "force"], None, threads, max_episode_steps)


def render_scene(
    scene: dict[str, Any],
    config: np.ndarray,
    trace: list[tuple[float, float]],
    size: int = 400,
    others: list[tuple[Any, tuple[int, int, int]]] = (),
) -> np.ndarray:
    """The floor plan as an RGB array (size x size x 3, uint8): the planned path
    (grey), walls (red), guides (green), obstacles (dark), the traced path
    (blue), ``others`` (more traces, each with its colour) and the cobot
    (black), from the session's scene description."""
    image = np.full((size, size, 3), 255, dtype=np.uint8)
    heading = scene.get("heading")
    theta = float(config[heading]) if heading is not None else 0.0
    body = []
    if scene["body"] == "chassis":
        c, s = math.cos(theta), math.sin(theta)
        pts = [(config[0] + c * x - s * y, config[1] + s * x + c * y) for x, y in scene["outline"]]
        body = pts + pts[:1]
    elif scene["body"] == "boom" and scene.get("pivot") is not None:
        body = [tuple(scene["pivot"]), (config[0], config[1])]
    # The view frames what the cobot does: its trace, its body, the obstacles
    # and fixtures (the planned path is drawn where it passes, as long as it is).
    everything = [p for line in (*scene["obstacles"], *scene["walls"], *scene["guides"]) for p in line]
    everything += list(trace) + body + [(config[0], config[1])]
    for points, _ in others:
        everything += [tuple(p) for p in points]
    xs = np.array([p[0] for p in everything])
    ys = np.array([p[1] for p in everything])
    if max(xs.max() - xs.min(), ys.max() - ys.min()) < 0.5:
        near = [p for p in scene["planned"]]
        xs = np.concatenate([xs, [p[0] for p in near]])
        ys = np.concatenate([ys, [p[1] for p in near]])
    lo_x, hi_x, lo_y, hi_y = xs.min(), xs.max(), ys.min(), ys.max()
    span = max(hi_x - lo_x, hi_y - lo_y, 0.5) * 1.15
    cx, cy = (lo_x + hi_x) / 2, (lo_y + hi_y) / 2
    scale = (size - 1) / span

    def draw(points, color, closed=False, width=1):
        if len(points) < 1:
            return
        p = np.asarray(points, dtype=np.float64)
        if closed:
            p = np.vstack([p, p[:1]])
        if len(p) == 1:
            p = np.vstack([p, p])
        seg = np.diff(p, axis=0)
        n = np.maximum(2, (np.hypot(seg[:, 0], seg[:, 1]) * scale * 1.5).astype(int) + 2)
        for (a, d, k) in zip(p[:-1], seg, n):
            t = np.linspace(0.0, 1.0, k)[:, None]
            q = a + t * d
            u = ((q[:, 0] - cx) * scale + size / 2).astype(int)
            v = (size / 2 - (q[:, 1] - cy) * scale).astype(int)
            for du in range(-(width // 2), width // 2 + 1):
                for dv in range(-(width // 2), width // 2 + 1):
                    uu, vv = u + du, v + dv
                    ok = (uu >= 0) & (uu < size) & (vv >= 0) & (vv < size)
                    image[vv[ok], uu[ok]] = color

    draw(scene["planned"], (170, 170, 170))
    for o in scene["obstacles"]:
        draw(o, (60, 60, 60), closed=True)
    for w in scene["walls"]:
        draw(w, (210, 40, 40))
    for g in scene["guides"]:
        draw(g, (40, 160, 60))
    draw(trace, (40, 90, 220), width=3)
    for points, color in others:
        draw(points, color, width=3)
    draw(body if body else [(config[0], config[1])], (0, 0, 0), width=3)
    return image


def _register() -> None:
    for name, single, vector, steps in (
        ("cobot/ScooterPath-v0", "cobot.gym:PathEnv", "cobot.gym:PathVectorEnv", 5000),
        ("cobot/ScooterWall-v0", "cobot.gym:WallEnv", "cobot.gym:WallVectorEnv", 5000),
    ):
        if name not in gymnasium.registry:
            gymnasium.register(id=name, entry_point=single, vector_entry_point=vector, max_episode_steps=steps)


_register()


def save_png(path: str, rgb: np.ndarray) -> None:
    """Writes an RGB array (height x width x 3, uint8) as a PNG file."""
    import struct
    import zlib

    h, w, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[y].astype(np.uint8).tobytes() for y in range(h))

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n")
        f.write(chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)))
        f.write(chunk(b"IDAT", zlib.compress(raw, 6)))
        f.write(chunk(b"IEND", b""))
