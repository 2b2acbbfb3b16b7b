"""`rtik-client robot --sim` end to end: the client starts a --feedback state
controller and this simulator once per clock mode, streams the circle, and
reports the measured arm against the reference and the commands. This is the
authoritative check of the scenario: `cargo test` may run before sim/.venv
exists (.ci/run makes it afterwards), so tests/tests/robot.rs skips it then.

Checked: the run ends pass (or inconclusive with its reasons, for a machine
that stalled); both clock modes ran with joint states observed, no fault, the
arm settled on the command within 1e-3 rad after the circle; the simulator's
report and the controller's lateness are in the summary; the measured tip's
histogram has samples. Timeouts are hang guards only."""
import json
import os
import subprocess

import pytest

from conftest import REPO, SIM

BIN = os.environ.get("RTIK_BIN_DIR", os.path.join(REPO, "target", "release"))
CLIENT = os.path.join(BIN, "rtik-client")
HANG_GUARD_S = 180


def test_robot_scenario_runs_both_clock_modes_through_the_simulated_arm(tmp_path):
    if not os.access(CLIENT, os.X_OK):
        pytest.fail(f"{CLIENT} is missing: build it first with `cargo build --release`")
    out = tmp_path / "robot"
    p = subprocess.run(
        [CLIENT, "robot", "--sim", "--clock", "both", "--skip-goals", "--duration", "2",
         "--instance", f"py{os.getpid()}-robot", "--sim-dir", SIM, "--out", str(out)],
        capture_output=True, text=True, timeout=HANG_GUARD_S)
    assert (out / "summary.json").exists(), p.stdout + p.stderr
    s = json.loads((out / "summary.json").read_text())
    assert p.returncode in (0, 3), p.stdout + p.stderr
    if p.returncode == 3:
        assert s["verdict"] == "inconclusive" and s["inconclusive"], s
    else:
        assert s["verdict"] == "pass", s
    for clock in ("own", "robot"):
        run = s["values"][f"run_{clock}"]
        assert run["clock"] == clock
        assert run["joint_states"] > 1000, run
        assert run["faults"] == 0 and run["fault_commands"] == 0, run
        assert run["settled_error_rad"]["circle"] <= 1e-3, run
        lat = run["controller_lateness_ns"]
        assert lat["p50_ns"] <= lat["p99_ns"] <= lat["p999_ns"] <= lat["max_ns"], lat
        assert lat["max_ns"] > 0, lat
        sim = s["values"][f"sim_{clock}"]
        assert sim["steps"] > 1000 and sim["commands_received"] > 1000, sim
        assert set(sim["saturated_steps"]) == set(sim["joints"]), sim
        assert s["histograms"][f"measured_tip_error_{clock}"]["count"] > 100, s["histograms"]
        assert s["histograms"][f"joint_error_{clock}"]["count"] > 1000, s["histograms"]
        assert (out / clock / "track" / "summary.json").exists()
        assert (out / clock / "sim.json").exists()


def test_robot_scenario_refuses_an_open_loop_controller_naming_the_flag(tmp_path):
    ctl = os.path.join(BIN, "rtik-controller")
    inst = f"py{os.getpid()}-open"
    c = subprocess.Popen([ctl, "run", "--instance", inst, "--cpu", "1"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        p = subprocess.run([CLIENT, "robot", "--instance", inst, "--heartbeat-ms", "5000",
                            "--out", str(tmp_path / "o")],
                           capture_output=True, text=True, timeout=HANG_GUARD_S)
    finally:
        c.terminate()
        c.wait(timeout=30)
    assert p.returncode == 2, p.stdout + p.stderr
    assert "--feedback state" in p.stderr, p.stderr
