"""Rollouts on the Gymnasium environment: a random policy and a scripted one.

On ``cobot/ScooterPath-v0`` with direction actions, the scripted policy
points the motion along the path's tangent, leaning back onto the path in
proportion to the error (the observation holds both); the random policy points
anywhere. Prints each policy's return and how far off the path it ends.
"""

import sys

import gymnasium
import numpy as np

import cobot.gym  # noqa: F401  (registers the environments)

LEAN = 2.0  # 1/m


def scripted(obs):
    error, tangent = obs[0:3], obs[3:6]
    across = error - tangent * float(error @ tangent)
    return (tangent - LEAN * across).astype(np.float32)


def rollout(policy, steps, seed=0):
    env = gymnasium.make("cobot/ScooterPath-v0", action="direction", max_episode_steps=steps)
    obs, _ = env.reset(seed=seed)
    total, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, _ = env.step(policy(obs, env))
        total += reward
        done = terminated or truncated
    return total, float(np.linalg.norm(obs[0:2])), terminated


if __name__ == "__main__":
    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 3000
    rng = np.random.default_rng(0)
    for name, policy in (
        ("random", lambda o, env: rng.uniform(-1, 1, 3).astype(np.float32)),
        ("scripted", lambda o, env: scripted(o)),
    ):
        total, off, failed = rollout(policy, steps)
        print(f"{name:8s} return {total:9.2f} over {steps} steps, ends {off:.3f} m off the path{' (terminated)' if failed else ''}")
