"""The simulator's fault options, each on a real sim process holding the seed
arm (no controller): what a subscriber of joint_state sees. Hang guards only."""
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import SIM
from test_e2e import Wire


def run_sim(tmp_path, *opts, seconds=1.5):
    """Starts the sim, collects every JointState (and its arrival time) for
    `seconds` of its own reports, and returns them with the sim's report."""
    instance = f"simopt{os.getpid()}{abs(hash(opts)) % 10000}"
    report = tmp_path / "r.json"
    w = Wire(instance)
    p = subprocess.Popen([sys.executable, os.path.join(SIM, "rtik_sim.py"), "--instance", instance,
                          "--model", "seed", "--start", "ready", "--duration", str(seconds),
                          "--json-out", str(report), *opts],
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    got = []
    end = time.monotonic() + 60  # hang guard
    while p.poll() is None and time.monotonic() < end:
        while (s := w.state.receive()) is not None:
            got.append((time.clock_gettime_ns(time.CLOCK_MONOTONIC),
                        type(s.payload().contents).from_buffer_copy(s.payload().contents)))
        time.sleep(0.0005)
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
    out = p.communicate(timeout=20)[0]
    assert p.returncode == 0, out
    return got, json.loads(report.read_text()), out


def test_plain_run_sequences_from_one(tmp_path):
    got, rep, out = run_sim(tmp_path)
    seq = [s.sequence for _, s in got]
    assert seq[0] == 1 and np.all(np.diff(seq) == 1)
    assert rep["states_published"] == len(got) and rep["commands_received"] == 0
    assert "no JointCommand" in out  # the warning when no controller runs


def test_drop_leaves_sequence_gaps(tmp_path):
    got, rep, _ = run_sim(tmp_path, "--drop", "0.2", "--seed", "3")
    seq = np.array([s.sequence for _, s in got])
    missing = seq[-1] - len(seq)
    # Every sample the sim dropped before the last one seen is missing here
    # (drops after it leave no gap); a loaded machine can make this
    # subscriber lose a few more (its buffer holds 16, 16 ms at 1 kHz).
    measured = rep["states_published"] + rep["states_dropped"]
    dropped_before = rep["states_dropped"] - (measured - seq[-1])
    assert dropped_before > 0
    assert dropped_before <= missing <= dropped_before + 0.02 * seq[-1]
    assert 0.1 < missing / seq[-1] < 0.3


def test_freeze_repeats_one_sample(tmp_path):
    got, rep, _ = run_sim(tmp_path, "--freeze-after", "0.5")
    late = [s for _, s in got[-200:]]
    assert len({(s.sequence, s.stamp_ns) for s in late}) == 1
    assert bytes(late[0]) == bytes(late[-1])


def test_latency_delays_publication(tmp_path):
    got, _, _ = run_sim(tmp_path, "--latency-ms", "20")
    delays = [(arrived - s.stamp_ns) / 1e6 for arrived, s in got]
    assert min(delays) >= 20.0  # never published before its time


def test_noise_on_positions(tmp_path):
    got, _, _ = run_sim(tmp_path, "--noise", "0.001")
    q = np.array([list(s.position[:8]) for _, s in got])
    sd = q.std(axis=0)
    assert np.all((sd > 0.0007) & (sd < 0.0013)), sd
    v = np.array([list(s.velocity[:8]) for _, s in got])
    assert np.abs(v).max() < 1e-6  # velocities stay clean: the noise is on the positions


def test_push_moves_the_arm_and_saturates(tmp_path):
    # 40 N m on sphere1 (limit 30 N m): the motor cannot hold
    got, rep, _ = run_sim(tmp_path, "--push-at", "0.3", "--push-torque", "40", "--push-joint", "sphere1",
                          seconds=1.5)
    q2 = np.array([s.position[1] for _, s in got])
    assert np.abs(q2 - np.radians(30)).max() > 0.05
    assert abs(q2[-1] - np.radians(30)) < 1e-3  # and it comes back once the push ends
    assert rep["saturated_steps"]["sphere1"] > 0


def test_priority_and_the_spin_wake_are_taken_and_reported(tmp_path):
    _, rep, out = run_sim(tmp_path, "--priority", "80", "--wake", "spin", "--spin-us", "200")
    assert rep["wake"] == "spin" and rep["spin_us"] == 200
    if os.geteuid() == 0:
        assert rep["scheduling"] == {"policy": "fifo", "priority": 80}, out
    else:
        # Without the privilege the sim says so and runs on, normally scheduled.
        assert "SCHED_FIFO priority 80 refused" in out
        assert rep["scheduling"]["policy"] == "other"
    assert rep["steps"] >= 1000 and "spin (polling the last 200 us)" in out


def test_a_refused_priority_is_said_once_and_the_sim_goes_on(monkeypatch, capsys):
    import rtik_sim as rs

    def refuse(*_):
        raise PermissionError(1, "Operation not permitted")
    monkeypatch.setattr(rs.os, "sched_setscheduler", refuse)
    rs.apply_priority(80)
    err = capsys.readouterr().err
    assert err.count("SCHED_FIFO priority 80 refused (Operation not permitted)") == 1, err
    assert "going on with normal scheduling" in err
    rs.apply_priority(0)  # 0 asks for nothing
    assert capsys.readouterr().err == ""
