"""The package against the command line: the same runs, the same problems."""

import json
import os

import numpy as np
import pytest

import cobot
from conftest import read_csv, same


@pytest.mark.parametrize("plant", ["kinematic", "physics"])
def test_every_bundled_world_runs_as_the_cli_does(cli, tmp_path, plant):
    compared = 0
    for name in cobot.worlds():
        path = tmp_path / f"{name}-{plant}.csv"
        o = cli("run", name, "--plant", plant, "--csv", str(path), "--quiet")
        if o.returncode == 2:
            # A world this plant cannot run: the same problems, raised.
            with pytest.raises(cobot.WorldError) as e:
                cobot.load(name, set={"sim.plant": plant})
            assert str(e.value) in o.stderr, name
            continue
        world = cobot.load(name, set={"sim.plant": plant})
        if o.returncode == 0:
            run = world.run()
            header, table = read_csv(path)
        else:
            # A failed run: the rows up to the failure, in the partial CSV.
            assert o.returncode == 1, (name, o.stderr)
            with pytest.raises(cobot.RunError) as e:
                world.run()
            run = e.value.run
            assert e.value.kind, name
            header, table = read_csv(str(path) + ".partial")
        assert header == run.names, name
        assert same(table, run.table), f"{name} {plant}: world.run() differs from the CLI's CSV"
        compared += table.size
    assert compared > 1_000_000, compared


def test_stepping_with_empty_commands_writes_the_cli_s_csv(cli, tmp_path):
    for name, plant in [("jib_line", "kinematic"), ("scooter_obstacle", "physics"), ("study_walls", "physics")]:
        ours = tmp_path / f"{name}-steps.csv"
        theirs = tmp_path / f"{name}-cli.csv"
        assert cli("run", name, "--plant", plant, "--csv", str(theirs), "-q").returncode == 0
        sim = cobot.load(name, set={"sim.plant": plant}).simulation(csv=ours)
        sim.reset()
        steps = 0
        while not sim.done:
            sim.step()
            steps += 1
        assert sim.close() == []
        assert steps == sim.layout.steps
        assert ours.read_bytes() == theirs.read_bytes(), name


def test_a_world_s_problems_are_the_cli_s(cli, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(open(os.path.join(os.path.dirname(cobot.__file__), "..", "..", "worlds", "jib_line.toml")).read().replace("lambda = 2.0", "lambda = -2.0"))
    o = cli("run", str(bad))
    assert o.returncode == 2
    with pytest.raises(cobot.WorldError) as e:
        cobot.load(bad)
    assert str(e.value) == o.stderr.strip()
    (p,) = [p for p in e.value.problems if p["severity"] == "error"]
    assert p["key"] == "controller.lambda" and p["line"] is not None and p["file"] == str(bad)
    with pytest.raises(cobot.WorldError) as e:
        cobot.load("jib_line", set={"controller.lambda": 0})
    assert e.value.problems[0]["set_by"] == "controller.lambda"
    with pytest.raises(cobot.WorldError):
        cobot.load("no_such_world")


def test_info_and_sweep_are_the_cli_s(cli, tmp_path):
    w = cobot.load("jib_line")
    assert w.info() == json.loads(cli("info", "jib_line", "--json").stdout)
    csv = tmp_path / "sweep.csv"
    assert cli("sweep", "jib_line", "--vary", "model.rho=0.9:1.1:5", "--csv", str(csv), "-q", "--threads", "2").returncode == 0
    table = w.sweep({"model.rho": "0.9:1.1:5"}, threads=2)
    import csv as csvlib

    with open(csv) as f:
        rows = list(csvlib.DictReader(f))
    assert len(rows) == 5
    for k, v in table.items():
        for i, r in enumerate(rows):
            if isinstance(v, list):
                assert v[i] == r[k], k
            else:
                expect = float(r[k]) if r[k] != "" else np.nan
                assert v[i] == expect or (np.isnan(v[i]) and np.isnan(expect)), k


def test_a_failed_run_raises_with_what_it_got_to():
    w = cobot.load("arm4_paper", set={"sim.plant": "physics", "plant.cvt_preload": 0.2})
    with pytest.raises(cobot.RunError) as e:
        w.run()
    assert e.value.kind == "diverged"
    assert 4.5 < e.value.run["t"][-1] < 4.6
    assert e.value.summary["simulated_time"] > 4.0


def test_bad_commands_raise_and_change_nothing():
    w = cobot.load("jib_line", set={"sim.plant": "physics"})
    sim, clean = w.simulation(), w.simulation()
    sim.reset()
    clean.reset()
    with pytest.raises(cobot.CommandError, match=r"steering_rates\[0\] = NaN"):
        sim.step(steering_rates=[np.nan])
    with pytest.raises(cobot.CommandError, match="steering_rates: 2 values, the cobot takes 1"):
        sim.step(steering_rates=[0.0, 0.0])
    with pytest.raises(cobot.CommandError, match="speed"):
        sim.step(speed=0.5)
    with pytest.raises(cobot.CommandError, match="unit"):
        sim.step(direction=[2.0, 0.0])
    for _ in range(200):
        a, b = sim.step(), clean.step()
    assert np.array_equal(a.flat, b.flat, equal_nan=True)
    with pytest.raises(cobot.RunOver):
        s = w.simulation()
        s.step()


def test_a_stepped_run_that_fails_keeps_its_csv(tmp_path):
    csv = tmp_path / "arm.csv"
    w = cobot.load("arm4_paper", set={"sim.plant": "physics", "plant.cvt_preload": 0.2})
    sim = w.simulation(csv=csv)
    sim.reset()
    with pytest.raises(cobot.RunError) as e:
        while not sim.done:
            sim.step()
    assert e.value.kind == "diverged" and sim.done
    with pytest.raises(cobot.RunOver):
        sim.step()
    kept = sim.close()
    assert kept == [str(csv) + ".partial"] and not csv.exists()
    header, table = read_csv(kept[0])
    t = table[:, header.index("t")]
    assert 4.5 < t[-1] < 4.6


def test_each_reset_writes_files_of_its_own(cli, tmp_path):
    csv = tmp_path / "mine.csv"
    sim = cobot.load("jib_line", set={"sim.duration": 0.5}).simulation(csv=csv)
    sim.reset()
    while not sim.done:
        sim.step()
    sim.reset()  # the first run's file is complete and stays
    for _ in range(10):
        sim.step()
    sim.reset()  # the second stopped early: kept under its partial name
    while not sim.done:
        sim.step()
    assert sim.close() == [str(tmp_path / "mine-1.csv.partial")]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine-1.csv.partial", "mine-2.csv", "mine.csv"]
    whole = tmp_path / "cli.csv"
    assert cli("run", "jib_line", "--set", "sim.duration=0.5", "--csv", str(whole), "-q").returncode == 0
    assert csv.read_bytes() == whole.read_bytes() == (tmp_path / "mine-2.csv").read_bytes()
    header, table = read_csv(tmp_path / "mine-1.csv.partial")
    # The ten steps it took, steps 0 to 9, each logged.
    assert list(table[:, header.index("step")]) == list(range(10))
