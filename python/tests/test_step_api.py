"""User laws through the step API: a controller, a fixture, a person."""

import numpy as np
import pytest

import cobot


def wrap(a):
    return (a + np.pi / 2) % np.pi - np.pi / 2


@pytest.mark.parametrize("plant", ["kinematic", "physics"])
def test_a_python_steering_controller_follows_the_jib_s_line(plant):
    sim = cobot.load("jib_line", set={"sim.plant": plant}).simulation()
    obs = sim.reset()
    start = obs.truth["distance"]
    while not sim.done:
        # Lean back onto the line, through the model's tangent transformation.
        across = obs.error - obs.tangent * (obs.error @ obs.tangent)
        want = obs.tangent - 4.0 * across
        angle = sim.steering_for(want / np.linalg.norm(want))
        obs = sim.step(steering_rates=20.0 * wrap(angle - obs.steering))
    assert start > 1.0
    assert obs.truth["distance"] < 1e-3, obs.truth["distance"]


@pytest.mark.parametrize("name", ["jib_line", "scooter_helix"])
def test_the_controller_s_own_direction_reproduces_its_run(name):
    w = cobot.load(name, set={"sim.plant": "physics"})
    own = w.run()
    sim = w.simulation()
    obs = sim.reset()
    configs = [obs.config.copy()]
    while not sim.done:
        obs = sim.step(direction=obs.direction, curvature=obs.curvature)
        configs.append(obs.truth_flat.copy())
    coords = sim.layout.coordinates
    fed = np.array([[row[sim.layout.column[c]] for c in coords] for row in configs[1:]])
    theirs = np.stack([own[c] for c in coords], axis=1)[1:]
    assert fed.shape == theirs.shape
    assert np.abs(fed - theirs).max() <= 1e-9


def test_a_python_person_lets_go():
    # With nobody pushing, a passive cobot can only lose kinetic energy.
    sim = cobot.load("jib_line", set={"sim.plant": "physics"}).simulation()
    obs = sim.reset()
    while obs.time < 1.0:
        obs = sim.step()
    moving = obs.truth["kinetic_energy"]
    energies = []
    while not sim.done:
        obs = sim.step(force=[0.0, 0.0])
        energies.append(obs.truth["kinetic_energy"])
    assert moving > 0.1
    assert max(energies) <= moving + 1e-9
    assert energies[-1] < energies[0]


def test_seeds_repeat_and_differ():
    w = cobot.load("jib_line", set={"sim.plant": "physics", "noise.config": 1e-4})

    def sensed(seed):
        sim = w.simulation()
        sim.reset(seed=seed)
        for _ in range(100):
            obs = sim.step()
        return obs.config.copy()

    assert np.array_equal(sensed(3), sensed(3))
    assert not np.array_equal(sensed(3), sensed(4))


def test_many_steps_at_once_equal_single_steps():
    w = cobot.load("jib_line", set={"sim.plant": "physics"})
    a, b = w.simulation(), w.simulation()
    a.reset()
    b.reset()
    rates = np.full((500, 1), np.nan)
    rates[100:200] = 0.2
    assert a.run_steering(rates) == 500
    for r in rates:
        obs = b.step(steering_rates=None if np.isnan(r[0]) else r)
    assert np.array_equal(a.observe().flat, obs.flat, equal_nan=True)


def test_a_hand_pushes_where_the_world_s_person_does():
    # The hand's force on Scooter's handle, step by step, moves it as a script
    # operator giving that force does: to the bit, the turn its offset makes too.
    def world(key):
        return cobot.load("scooter_free", set={"operator.keys": [key], "operator.frame": "world", "plant.handle": [0.3, 0.1], "sim.duration": 1.0})

    scripted = world([0.0, 6.0, 2.5, 0.0]).run()
    sim = world([0.0, 0.0, 0.0, 0.0]).simulation()
    sim.reset()
    while not sim.done:
        obs = sim.step(hand=(6.0, 2.5))
    for name in ("x", "y", "theta"):
        assert obs.truth[name] == scripted[name][-1], name
    assert abs(obs.truth["theta"]) > 1e-3
    s = world([0.0, 0.0, 0.0, 0.0]).simulation()
    s.reset()
    with pytest.raises(cobot.CommandError, match="give one"):
        s.step(hand=(1.0, 0.0), force=np.zeros(3))
    for wrong in [(1.0,), (1.0, 2.0, 3.0)]:
        with pytest.raises(cobot.CommandError, match="hand: .* the cobot takes 2"):
            s.step(hand=wrong)
