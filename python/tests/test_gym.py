"""The Gymnasium environments: the checker, seeding, rendering, and the
vectorised environment against single ones."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import cobot
import cobot.gym
from cobot.gym import PathEnv, PathVectorEnv, WallEnv


@pytest.mark.parametrize("env", ["cobot/ScooterPath-v0", "cobot/ScooterWall-v0"])
@pytest.mark.parametrize("action", ["steering_rates", "direction"])
def test_the_environments_pass_the_checker(env, action):
    e = gymnasium.make(env, action=action)
    check_env(e.unwrapped, skip_render_check=True)
    obs, _ = e.reset(seed=1)
    assert e.observation_space.contains(obs)
    for _ in range(50):
        obs, reward, terminated, truncated, _ = e.step(e.action_space.sample())
        assert np.isfinite(reward) and e.observation_space.contains(obs)


def test_a_seed_repeats_an_episode():
    def episode(seed):
        e = gymnasium.make("cobot/ScooterPath-v0", set={"noise.force": 0.5})
        e.action_space.seed(seed)
        obs, _ = e.reset(seed=seed)
        out = [obs]
        for _ in range(200):
            out.append(e.step(e.action_space.sample())[0])
        return np.array(out)

    assert np.array_equal(episode(5), episode(5))
    assert not np.array_equal(episode(5), episode(6))


def test_the_episode_ends_with_the_run_or_off_the_path():
    # Fed the world's own direction, the cobot stays on the path: truncated at
    # the run's end (500 steps of 1 ms).
    e = PathEnv(set={"sim.duration": 0.5}, action="direction")
    e.reset(seed=0)
    steps, done = 0, False
    while not done:
        own = e._sim.observe()[0]
        start, length, _ = e._spec.layout.groups["direction"]
        _, _, terminated, truncated, info = e.step(own[start : start + length])
        steps += 1
        done = terminated or truncated
    assert truncated and not terminated and steps == 500
    # Moving along the path at 45 degrees away from it leaves it and terminates.
    e = PathEnv(leave=0.05, action="direction")
    obs, _ = e.reset(seed=0)
    for steps in range(1, 20000):
        error, tangent = obs[0:3], obs[3:6]
        across = error - tangent * float(error @ tangent)
        away = tangent + across / max(float(np.linalg.norm(across)), 1e-9)
        obs, _, terminated, truncated, info = e.step(away.astype(np.float32))
        if terminated or truncated:
            break
    assert terminated and not truncated and info == {"left_path": True}, info


def test_render_draws_the_floor_plan():
    e = WallEnv(render_mode="rgb_array")
    e.reset(seed=0)
    for _ in range(300):
        e.step(np.zeros(3, dtype=np.float32))
    image = e.render()
    assert image.shape == (400, 400, 3) and image.dtype == np.uint8
    colours = {tuple(c) for c in image.reshape(-1, 3)}
    assert (210, 40, 40) in colours, "the wall"
    assert (0, 0, 0) in colours, "the chassis"
    assert (40, 90, 220) in colours, "the trace"


@pytest.mark.parametrize("action", ["steering_rates", "direction"])
def test_the_vectorised_environment_equals_single_ones(action):
    n, steps = 4, 400
    vec = PathVectorEnv(n, set={"sim.duration": 0.3}, action=action, threads=2)
    singles = [PathEnv(set={"sim.duration": 0.3}, action=action) for _ in range(n)]
    obs, _ = vec.reset(seed=10)
    for i, s in enumerate(singles):
        o, _ = s.reset(seed=10 + i)
        assert np.array_equal(obs[i], o)
    rng = np.random.default_rng(0)
    over = [False] * n
    ended = 0
    for _ in range(steps):
        actions = rng.uniform(-5, 5, (n, vec.single_action_space.shape[0])).astype(np.float32)
        obs, rewards, terminated, truncated, _ = vec.step(actions)
        for i, s in enumerate(singles):
            if not over[i]:
                o, r, te, tr, _ = s.step(actions[i])
                over[i] = te or tr
            else:
                # Next-step autoreset: the single one resets as the vector's copy does.
                o, _ = s.reset()
                r, te, tr = 0.0, False, False
                over[i] = False
            assert np.array_equal(obs[i], o), i
            assert rewards[i] == r and terminated[i] == te and truncated[i] == tr, i
            ended += te or tr
    assert ended >= n, "every copy ended at least once (the 300-step run)"


def test_the_vectorised_environment_truncates_at_its_limit_after_a_reset():
    v = gymnasium.make_vec("cobot/ScooterPath-v0", num_envs=2, vectorization_mode="vector_entry_point", max_episode_steps=50)
    v.reset(seed=0)
    lengths, steps = [], 0
    scripted = np.zeros((2, 3), dtype=np.float32)
    for _ in range(200):
        _, _, terminated, truncated, _ = v.step(scripted)
        steps += 1
        if truncated[0] or terminated[0]:
            lengths.append(steps)
            steps = -1  # the next step is the reset one, which takes no action
    assert lengths[:3] == [50, 50, 50], lengths


def test_a_refused_action_raises_in_both():
    e = PathEnv()
    e.reset(seed=0)
    with pytest.raises(cobot.CommandError, match="action"):
        e.step(np.array([np.nan, 0.0, 0.0], dtype=np.float32))
    v = PathVectorEnv(2)
    obs, _ = v.reset(seed=0)
    with pytest.raises(cobot.CommandError, match="action"):
        v.step(np.array([[0.0, 0.0, 0.0], [np.nan, 0.0, 0.0]], dtype=np.float32))
    with pytest.raises(cobot.CommandError, match="action: 2 values"):
        v.step(np.zeros((2, 2), dtype=np.float32))
    # Nothing stepped: the next step is the first one's.
    again, *_ = v.step(np.zeros((2, 3), dtype=np.float32))
    fresh = PathVectorEnv(2)
    fresh.reset(seed=0)
    first, *_ = fresh.step(np.zeros((2, 3), dtype=np.float32))
    assert np.array_equal(again, first)


def test_make_vec_uses_the_rust_batch():
    v = gymnasium.make_vec("cobot/ScooterPath-v0", num_envs=3, vectorization_mode="vector_entry_point")
    obs, _ = v.reset(seed=0)
    assert obs.shape == (3, 15)
    obs, rewards, *_ = v.step(np.zeros((3, 3), dtype=np.float32))
    assert rewards.shape == (3,)
