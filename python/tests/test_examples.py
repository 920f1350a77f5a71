"""The examples run, and do what they say."""

import os
import re
import subprocess
import sys

HERE = os.path.join(os.path.dirname(__file__), "..", "examples")


def run(name, *args, cwd):
    o = subprocess.run([sys.executable, os.path.join(HERE, name), *args], capture_output=True, text=True, cwd=cwd)
    assert o.returncode == 0, o.stderr
    return o.stdout


def test_the_python_wall_keeps_scooter_off_the_box(tmp_path):
    out = run("wall_law.py", "fig.png", cwd=tmp_path)
    closest = {m[0]: float(m[1]) for m in re.findall(r"(built-in wall|python wall)\s+closest to the box\s+([\d.]+) mm", out)}
    margin_mm = 20.0
    assert closest["python wall"] >= margin_mm - 1.0, out
    assert closest["built-in wall"] >= margin_mm - 1.0, out
    assert (tmp_path / "fig.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_pd_steering_controller_follows_the_line(tmp_path):
    out = run("pd_steering.py", cwd=tmp_path)
    ends = [float(x) for x in re.findall(r"to ([\d.e+-]+) m off the line", out)]
    assert len(ends) == 2 and max(ends) < 1e-3, out


def test_the_scripted_policy_beats_the_random_one(tmp_path):
    out = run("rollout.py", "2000", cwd=tmp_path)
    ret = {m[0]: float(m[1]) for m in re.findall(r"(random|scripted)\s+return\s+(-?[\d.]+)", out)}
    assert ret["scripted"] > ret["random"] + 100, out
