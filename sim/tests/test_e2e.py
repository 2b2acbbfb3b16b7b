"""End to end, real processes: rtik-controller (target/release) drives the
simulated Panda; a goal sent over iceoryx2 (a Target, docs/protocol.md) is
followed by the simulated arm, read back from <instance>/joint_state.

Tolerances: once the controller reports `converged` and 1 s has passed, every
measured joint is within SETTLED_TOL of the commanded one. The timeouts below are
hang guards only (a run that hangs fails with a message), never bounds on speed."""
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import rtik_wire as wire
from conftest import REPO, SIM

BIN = os.environ.get("RTIK_BIN_DIR", os.path.join(REPO, "target", "release"))
CONTROLLER = os.path.join(BIN, "rtik-controller")
PANDA = os.path.join(REPO, "models", "panda.urdf")
SETTLED_TOL = 1e-3        # rad, measured vs commanded, settled
HANG_GUARD_S = 60.0


def need_controller():
    if not os.access(CONTROLLER, os.X_OK):
        pytest.fail(f"{CONTROLLER} is missing: build it first with `cargo build --release` "
                    f"(or set RTIK_BIN_DIR to the directory holding rtik-controller)")


class Wire:
    """The test's own iceoryx2 node: command and joint_state in, target out."""

    def __init__(self, instance):
        import iceoryx2 as iox2
        iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
        self.node = (iox2.NodeBuilder.new().signal_handling_mode(iox2.SignalHandlingMode.Disabled)
                     .create(iox2.ServiceType.Ipc))
        self.cmd = wire.open_service(self.node, instance, "command").subscriber_builder().create()
        self.state = wire.open_service(self.node, instance, "joint_state").subscriber_builder().create()
        self.target = wire.open_service(self.node, instance, "target").publisher_builder().create()
        self.last_cmd = None
        self.last_state = None
        self.states = 0

    def poll(self):
        while (s := self.cmd.receive()) is not None:
            c = s.payload().contents
            self.last_cmd = wire.JointCommand.from_buffer_copy(c)
        while (s := self.state.receive()) is not None:
            self.last_state = wire.JointState.from_buffer_copy(s.payload().contents)
            self.states += 1

    def wait(self, what, cond, procs):
        end = time.monotonic() + HANG_GUARD_S
        while time.monotonic() < end:
            self.poll()
            if cond():
                return
            for name, p in procs.items():
                if p.poll() is not None:
                    out = p.stdout.read() if p.stdout else ""
                    pytest.fail(f"{name} exited ({p.returncode}) while waiting for {what}:\n{out}")
            time.sleep(0.002)
        pytest.fail(f"no {what} within the {HANG_GUARD_S:.0f} s hang guard")

    def send(self, t):
        t.layout_version = wire.LAYOUT_VERSION
        t.send_time_ns = time.clock_gettime_ns(time.CLOCK_MONOTONIC)
        self.target.send_copy(t)


def stop(p):
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
    return p.stdout.read() if p.stdout else ""


def goal_and_settle(w, procs, t, n):
    w.send(t)
    w.wait(f"converged on target {t.sequence}",
           lambda: w.last_cmd is not None and w.last_cmd.target_sequence == t.sequence
           and w.last_cmd.state == 2, procs)
    settle_until = time.monotonic() + 1.0
    while time.monotonic() < settle_until:
        w.poll()
        time.sleep(0.002)
    cmd = np.array(w.last_cmd.q[:n])
    meas = np.array(w.last_state.position[:n])
    return cmd, meas


def test_simulated_panda_follows_the_controller(tmp_path):
    need_controller()
    instance = f"simtest{os.getpid()}"
    report = tmp_path / "sim.json"
    procs = {}
    try:
        procs["rtik-controller"] = subprocess.Popen(
            [CONTROLLER, "run", "--instance", instance, "--cpu", "1", "--start", "ready",
             "--model", PANDA, "--tip-link", "panda_link8"],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        w = Wire(instance)
        w.wait("a first JointCommand from the controller", lambda: w.last_cmd is not None, procs)
        n = w.last_cmd.joint_count
        assert n == 7
        procs["rtik_sim"] = subprocess.Popen(
            [sys.executable, os.path.join(SIM, "rtik_sim.py"), "--instance", instance,
             "--model", PANDA, "--tip-link", "panda_link8", "--start", "ready",
             "--json-out", str(report)],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        w.wait("a first JointState from the simulator", lambda: w.last_state is not None, procs)
        s = w.last_state
        assert (s.layout_version, s.joint_count, s.valid) == (wire.LAYOUT_VERSION, 7, 7)
        assert s.sequence >= 1 and s.stamp_ns > 0

        # 1. a joints goal
        t = wire.Target()
        t.kind, t.sequence, t.joint_count = wire.KIND_JOINTS, 1, n
        goal = np.radians([20, -30, 10, -120, 15, 100, 30])
        t.joints[:n] = goal.tolist()
        cmd, meas = goal_and_settle(w, procs, t, n)
        assert np.allclose(cmd, goal, atol=1e-6)
        err1 = np.abs(meas - cmd).max()
        assert err1 <= SETTLED_TOL, f"joints goal: measured {meas} vs commanded {cmd}"

        # 2. a Cartesian goal (the tip 10 cm along -x, +y and -z from there)
        tip = np.array(w.last_cmd.tip[:])
        t = wire.Target()
        t.kind, t.task, t.sequence = wire.KIND_GOAL, 0, 2
        t.position[:] = (tip + [-0.1, 0.1, -0.1]).tolist()
        t.orientation[:] = [1, 0, 0, 0]
        cmd, meas = goal_and_settle(w, procs, t, n)
        err2 = np.abs(meas - cmd).max()
        assert err2 <= SETTLED_TOL, f"Cartesian goal: measured {meas} vs commanded {cmd}"

        sim_out = stop(procs["rtik_sim"])
        assert procs["rtik_sim"].returncode == 0, sim_out
        rep = json.loads(report.read_text())
        print(sim_out)
        print(f"settled |measured - commanded|: joints goal {err1:.2e} rad, "
              f"Cartesian goal {err2:.2e} rad")
        # the step timing and the rest of the report are there
        assert rep["steps"] > 0 and rep["wakeups"] > 0
        for k in ("p50_ns", "p99_ns", "max_ns"):
            assert isinstance(rep["lateness"][k], int)
        assert "wake-up lateness" in sim_out
        assert "the controller's model `panda` has this arm's 7 joints" in sim_out
        assert rep["controller_model"] == "panda"
        assert rep["commands_received"] > 0 and rep["commands_ignored"] == 0
        assert set(rep["saturated_steps"]) == {f"panda_joint{i}" for i in range(1, 8)}
        assert rep["states_published"] > 0
    finally:
        for p in procs.values():
            stop(p)


def test_simulator_refuses_another_model_than_the_controllers():
    need_controller()
    instance = f"simmis{os.getpid()}"
    procs = {}
    try:
        procs["rtik-controller"] = subprocess.Popen(
            [CONTROLLER, "run", "--instance", instance, "--cpu", "1",
             "--model", PANDA, "--tip-link", "panda_link8"],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        w = Wire(instance)
        w.wait("a first JointCommand from the controller", lambda: w.last_cmd is not None, procs)
        sim = subprocess.run(
            [sys.executable, os.path.join(SIM, "rtik_sim.py"), "--instance", instance,
             "--model", "seed", "--duration", "30"],
            capture_output=True, text=True, timeout=HANG_GUARD_S)
        assert sim.returncode == 2, sim.stdout + sim.stderr
        assert "runs model `panda` with joints panda_joint1" in sim.stderr, sim.stderr
        assert "give both the same model" in sim.stderr
    finally:
        for p in procs.values():
            stop(p)
