"""The examples in examples/python/, run as their own processes against the real
controller (a hang guard on each; nothing bounds their speed)."""
import os
import re
import subprocess
import sys

import rtik
from conftest import HANG_GUARD_S, REPO

EXAMPLES = os.path.join(REPO, "examples", "python")


def run(name, *args):
    # run from outside the repository: the example uses the installed package
    p = subprocess.run([sys.executable, os.path.join(EXAMPLES, name), *args], cwd="/",
                       capture_output=True, text=True, timeout=HANG_GUARD_S)
    return p.returncode, p.stdout, p.stderr


def test_goal_example_converges(controller):
    ctl = controller()
    rc, out, err = run("goal.py", "--instance", ctl.instance)
    assert rc == 0, out + err
    assert "model seed-arm, 8 joints" in out
    assert re.search(r"target 1: go from \(0\.000, 0\.000, 56\.000\) to \(0\.000, 0\.000, 50\.400\)", out), out
    m = re.search(r"converged at \(([-\d.]+), ([-\d.]+), ([-\d.]+)\)", out)
    assert m and [float(x) for x in m.groups()] == [0.0, 0.0, 50.4], out
    rc, out, err = run("goal.py", "--instance", ctl.instance, "--xyz", "20", "20", "20")
    assert rc == 0, out + err
    assert "target 2:" in out and "converged at (20.000, 20.000, 20.000)" in out


def test_goal_example_without_a_controller_says_how_to_start_one():
    instance = f"noexample{os.getpid()}"
    rc, out, err = run("goal.py", "--instance", instance)
    assert rc == 1
    assert f"rtik-controller run --instance {instance}" in err


def test_twist_example_moves_and_stops(controller):
    ctl = controller("--start", "ready")
    rc, out, err = run("twist_stream.py", "--instance", ctl.instance, "--seconds", "0.5")
    assert rc == 0, out + err
    assert "the stream stopped and the arm holds" in out
    m = re.search(r"tip moved ([\d.]+) units: \(([-\d.]+), ([-\d.]+), ([-\d.]+)\)", out)
    assert m, out
    dist, dx, dy, dz = (float(x) for x in m.groups())
    assert dist > 0.05 and dz < 0 and abs(dz) >= 0.95 * dist, out
    assert "stream timeouts 1" in out


def test_monitor_example_observes_a_client_at_work(controller):
    ctl = controller()
    mon = subprocess.Popen([sys.executable, os.path.join(EXAMPLES, "monitor.py"), "--instance",
                            ctl.instance, "--seconds", "5"], cwd="/", stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    try:
        with ctl.connect() as c:
            c.wait_converged(c.goal([20.0, 20.0, 20.0]), HANG_GUARD_S)
        out, err = mon.communicate(timeout=HANG_GUARD_S)
    finally:
        if mon.poll() is None:
            mon.kill()
    assert mon.returncode == 0, out + err
    assert f"watching `{ctl.instance}`: model seed-arm, 8 joints" in out
    assert "state converged, serving target 1" in out, out
    n = int(re.search(r"(\d+) status messages", out).group(1))
    assert n >= 2 and len(re.findall(r"^#\d+ state ", out, re.M)) == n
