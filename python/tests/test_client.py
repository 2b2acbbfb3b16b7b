"""The client against the real controller (target/release/rtik-controller, each test
on its own instance, --cpu 1). Timeouts are hang guards only: a run that hangs fails
with a message; nothing here bounds how fast the machine is."""
import ctypes
import math
import os
import signal
import pathlib
import time
import tomllib
import xml.etree.ElementTree as ET

import pytest

import rtik
from rtik import wire
from conftest import HANG_GUARD_S, PYTHON_DIR, REPO

SEED_TOML = os.path.join(REPO, "models", "seed-arm.toml")
PANDA = os.path.join(REPO, "models", "panda.urdf")


def test_the_installed_package_is_this_checkout():
    """The tests import the package pip installed into python/.venv: it must be the
    sources beside them (python/setup.sh reinstalls it when they change)."""
    installed = pathlib.Path(rtik.__file__).parent
    src = pathlib.Path(PYTHON_DIR) / "rtik"
    assert installed.resolve() != src.resolve(), "rtik was imported from the source tree"
    names = sorted(p.name for p in src.glob("*.py"))
    assert names == sorted(p.name for p in installed.glob("*.py"))
    for n in names:
        assert (src / n).read_bytes() == (installed / n).read_bytes(), (
            f"the installed rtik/{n} differs from python/rtik/{n}: run python/setup.sh")


def test_connect_reads_the_model_and_numbers_from_the_controller(controller):
    ctl = controller()
    with ctl.connect() as c:
        with open(SEED_TOML, "rb") as f:
            toml = tomllib.load(f)
        m = c.model
        assert m.name == toml["name"] == c.last_status.model()
        assert m.joint_count == len(toml["joints"]) == c.last_command.joint_count
        assert list(m.joint_names) == [j["name"] for j in toml["joints"]]
        for i, j in enumerate(toml["joints"]):
            lo, hi = (math.radians(v) for v in j["limits"])
            assert m.lower[i] == pytest.approx(lo, abs=1e-12)
            assert m.upper[i] == pytest.approx(hi, abs=1e-12)
        assert m.ready == pytest.approx([math.radians(v) for v in toml["ready"]], abs=1e-12)
        assert all(k == rtik.JointKind.REVOLUTE for k in m.kinds)
        assert m.hash == m.info.compute_hash() != 0
        assert c.last_status.pid == ctl.proc.pid
        assert c.client_id == (os.getpid() << 32) | (c.client_id & 0xFFFFFFFF)
        assert c.client_id & 0xFFFFFFFF >= 1
        assert c.next_sequence() == c.last_status.target_sequence + 1 == 1
        assert c.state == rtik.State.HOLDING
        with ctl.connect(observe=True) as o:
            assert o.client_id != c.client_id, "one id per connection"


def test_connect_reads_a_urdf_model(controller):
    ctl = controller("--model", PANDA, "--tip-link", "panda_link8")
    with ctl.connect() as c:
        root = ET.parse(PANDA).getroot()
        assert c.model.name == "panda"
        assert list(c.model.joint_names) == [f"panda_joint{i}" for i in range(1, 8)]
        for i, name in enumerate(c.model.joint_names):
            lim = root.find(f"joint[@name='{name}']/limit")
            assert c.model.lower[i] == pytest.approx(float(lim.get("lower")))
            assert c.model.upper[i] == pytest.approx(float(lim.get("upper")))
            assert c.model.max_velocity[i] == pytest.approx(float(lim.get("velocity")))
        with pytest.raises(ValueError, match="panda_joint1.*give 7 numbers, not 8"):
            c.joints([0.0] * 8)


def test_a_goal_converges_and_the_status_names_this_client(controller):
    with controller().connect() as c:
        goal = [20.0, 20.0, 20.0]
        seq = c.goal(goal)
        assert seq == 1
        cmd = c.wait_converged(seq, timeout=HANG_GUARD_S)
        assert isinstance(cmd, rtik.JointCommand)
        assert cmd.target_sequence == seq and cmd.state == rtik.State.CONVERGED
        assert cmd.position_error <= 1e-6  # the controller's default position_tolerance
        assert math.dist(cmd.tip, goal) <= 1e-6
        st = next(s for s in c.status(timeout=HANG_GUARD_S) if s.target_sequence == seq)
        assert st.target_client_id == c.client_id
        seq2 = c.goal([22.0, 18.0, 20.0], max_speed=50.0)
        assert seq2 == seq + 1
        assert math.dist(c.wait_converged(seq2, HANG_GUARD_S).tip, [22, 18, 20]) <= 1e-6
        # a new connection numbers on from the last target served
        with rtik.connect(c.instance) as c2:
            assert c2.next_sequence() == seq2 + 1


def test_a_nan_goal_is_rejected_naming_its_sequence_and_client(controller):
    ctl = controller()
    with ctl.connect() as a, ctl.connect() as b:
        seq = a.goal([float("nan"), 0.0, 0.0])
        with pytest.raises(rtik.Rejected) as e:
            a.wait_converged(seq, timeout=HANG_GUARD_S)
        err = e.value
        assert (err.sequence, err.client_id, err.reason) == (seq, a.client_id, rtik.RejectReason.NON_FINITE)
        assert (err.status.rejected_sequence, err.status.rejected_client_id) == (seq, a.client_id)
        assert err.status.last_reject_reason == rtik.RejectReason.NON_FINITE
        assert f"target {seq}" in str(err) and f"{a.client_id:#x}" in str(err)
        assert "non_finite" in str(err) and "send finite values" in str(err)
        # another client's rejection under the same sequence number is not this one's
        same = a.goal([20.0, 20.0, 20.0])
        bad = rtik.Target.of_kind(rtik.Kind.GOAL, sequence=same)
        bad.position[:] = [1e12, 0, 0]
        assert b.send(bad) == same
        with pytest.raises(rtik.Rejected, match="out_of_range") as e:
            b.wait_converged(same, HANG_GUARD_S)
        assert e.value.client_id == b.client_id != a.client_id
        cmd = a.wait_converged(same, HANG_GUARD_S)
        assert cmd.target_sequence == same
        assert a.rejection(same) is None and a.rejection(seq) is not None
        # a pose goal with a quaternion that is not unit (the task is sent as pose)
        with pytest.raises(rtik.Rejected, match="non_unit_quaternion"):
            a.wait_converged(a.goal([20.0, 20.0, 20.0], orientation=[1, 1, 0, 0]), HANG_GUARD_S)


def test_a_timed_out_wait_says_the_last_state_and_rejection(controller):
    ctl = controller()
    with ctl.connect() as a, ctl.connect() as b:
        with pytest.raises(rtik.WaitTimeout) as e:
            a.wait_for(rtik.State.UNREACHABLE, timeout=0.3)
        assert "state unreachable" in str(e.value)
        assert "last Status: state holding" in str(e.value) and "none rejected" in str(e.value)
        bad = b.goal([0.0, float("inf"), 0.0])
        with pytest.raises(rtik.Rejected):
            b.wait_converged(bad, HANG_GUARD_S)
        with pytest.raises(rtik.WaitTimeout) as e:
            a.wait_for("unreachable", timeout=0.3)
        msg = str(e.value)
        assert f"last rejected: target {bad} of client {b.client_id:#x}, non_finite" in msg
        assert "(another client's)" in msg and f"this client is {a.client_id:#x}" in msg


def test_a_halt_survives_a_flood_of_targets_after_it(controller):
    """The package sends each halt twice (I/target, then I/halt): with the controller
    stopped while a halt and 300 goals go out, its buffer keeps only the newest 64 of
    them, and the copy of the halt is taken in its place."""
    ctl = controller()
    with ctl.connect() as c:
        n = c.model.joint_count
        far = [-0.8 * (i % 2 * 2 - 1) for i in range(n)]
        c.wait_for(rtik.State.TRACKING, c.joints(far), HANG_GUARD_S)
        ctl.pause()
        try:
            c.halt()
            for k in range(300):
                c.joints([0.01 * (k % 5)] * n)
        finally:
            ctl.proc.send_signal(signal.SIGCONT)
        st = next(s for s in c.status(timeout=HANG_GUARD_S) if s.state == rtik.State.HALTED)
        assert st.halts == 1 and st.halts_recovered == 1
        assert st.targets_lost == 300 - 64


def test_joints_halt_resume(controller):
    with controller().connect() as c:
        n = c.model.joint_count
        near = [0.1 * (i + 1) for i in range(n)]
        cmd = c.wait_converged(c.joints(near), HANG_GUARD_S)
        assert cmd.joints() == pytest.approx(near, abs=1e-9)
        assert cmd.mode == rtik.Mode.JOINT
        # a long joints goal, halted on the way
        far = [-0.8 * (i % 2 * 2 - 1) for i in range(n)]
        seq = c.joints(far)
        c.wait_for(rtik.State.TRACKING, seq, HANG_GUARD_S)
        halts = c.last_status.halts
        h = c.wait_for(rtik.State.HALTED, c.halt(), HANG_GUARD_S)
        assert isinstance(h, rtik.JointCommand) and max(map(abs, h.qdot[:n])) == 0.0
        assert h.joints() != pytest.approx(far, abs=1e-3), "halted before the goal"
        st = next(s for s in c.status(timeout=HANG_GUARD_S) if s.state == rtik.State.HALTED)
        assert st.halts == halts + 1
        # a motion while halted is rejected; resume takes the goal up again
        with pytest.raises(rtik.Rejected, match="halted.*send resume"):
            c.wait_converged(c.goal([20.0, 20.0, 20.0]), HANG_GUARD_S)
        c.confirm(c.resume(), HANG_GUARD_S)
        cmd = c.wait_converged(seq, HANG_GUARD_S)
        assert cmd.joints() == pytest.approx(far, abs=1e-9)
        # a joints goal outside the limits
        out = list(far)
        out[1] = c.model.upper[1] + 0.1
        with pytest.raises(rtik.Rejected, match="joint_limit"):
            c.wait_converged(c.joints(out), HANG_GUARD_S)


def test_speed_override_is_taken_and_a_bad_one_rejected(controller):
    with controller().connect() as c:
        c.confirm(c.speed_override(0.5), HANG_GUARD_S)
        st = next(s for s in c.status(timeout=HANG_GUARD_S) if s.speed_override == 0.5)
        assert st.requested_override == 0.5
        with pytest.raises(rtik.Rejected, match="bad_override.*from 0 to 1") as e:
            c.confirm(c.speed_override(1.5), HANG_GUARD_S)
        assert e.value.reason == rtik.RejectReason.BAD_OVERRIDE
        assert c.last_status.requested_override == 0.5, "a rejected override changes nothing"
        # a goal under the override says so while it moves
        seq = c.goal([20.0, 20.0, 20.0])
        moving = []
        for x in c.commands(timeout=HANG_GUARD_S):
            if x.target_sequence == seq and x.state == rtik.State.TRACKING:
                moving.append(x)
            if x.target_sequence == seq and x.state == rtik.State.CONVERGED:
                break
        assert moving and {x.speed_override for x in moving} == {0.5}
        assert rtik.Slowing.OVERRIDE in {x.slowing for x in moving}


def test_a_twist_stream_moves_the_tip_its_way_then_stops(controller):
    with controller("--start", "ready").connect() as c:
        start = list(c.last_command.tip)
        timeouts = c.last_status.stream_timeouts
        direction = [0.0, 0.0, -1.0]
        modes = set()
        seq = None
        for _ in range(40):  # 0.4 s at 100 Hz
            seq = c.twist([5.0 * d for d in direction], timeout_s=0.5)
            end = time.monotonic() + 0.01
            while time.monotonic() < end:
                modes.update(x.mode for x in c.poll()[0])
                time.sleep(0.001)
        held = c.wait_for(rtik.State.HOLDING, seq, HANG_GUARD_S)
        assert rtik.Mode.TWIST in modes
        moved = [b - a for a, b in zip(start, held.tip)]
        dist = math.sqrt(sum(m * m for m in moved))
        assert dist > 0.1, f"the tip moved {dist} units"
        along = sum(m * d for m, d in zip(moved, direction))
        assert along >= 0.95 * dist, f"moved {moved}, asked {direction}"
        st = next(s for s in c.status(timeout=HANG_GUARD_S) if s.stream_timeouts > timeouts)
        assert st.stream_timeouts == timeouts + 1
        # a timeout above 1 s is the controller's to reject
        with pytest.raises(rtik.Rejected, match="bad_timeout"):
            c.wait_for(rtik.State.TRACKING, c.twist([1, 0, 0], timeout_s=1.5), HANG_GUARD_S)
        with pytest.raises(ValueError, match="timeout_s must be from 0"):
            c.twist([1, 0, 0], timeout_s=-1)
        with pytest.raises(ValueError, match="unknown Frame `world`: use one of base, tool"):
            c.twist([1, 0, 0], frame="world")


def test_a_jog_moves_one_joint_within_its_limit(controller):
    with controller("--start", "ready").connect() as c:
        n = c.model.joint_count
        q0 = c.last_command.joints()
        qdot = [0.0] * n
        qdot[2] = 100.0  # far above the limit: scaled down, not rejected
        limit = c.model.command_max_velocity[2]
        fastest, slowing = 0.0, set()
        for _ in range(30):
            seq = c.jog(qdot, timeout_s=0.5)
            end = time.monotonic() + 0.01
            while time.monotonic() < end:
                for x in c.poll()[0]:
                    fastest = max(fastest, abs(x.qdot[2]))
                    slowing.add(x.slowing)
                time.sleep(0.001)
        held = c.wait_for(rtik.State.HOLDING, seq, HANG_GUARD_S)
        q1 = held.joints()
        assert q1[2] > q0[2] + 1e-3, f"joint 3 went from {q0[2]} to {q1[2]}"
        for i in range(n):
            if i != 2:
                assert q1[i] == pytest.approx(q0[i], abs=1e-12), f"joint {i + 1} moved"
        assert 0 < fastest <= limit * (1 + 1e-9)
        assert rtik.Slowing.LIMIT in slowing


def test_reset_under_feedback_none_changes_nothing(controller):
    with controller().connect() as c:
        assert c.last_status.feedback == rtik.Feedback.NONE
        cmd = c.wait_converged(c.goal([20.0, 20.0, 20.0]), HANG_GUARD_S)
        before = c.last_status
        taken = c.confirm(c.reset(), HANG_GUARD_S)
        after = next(s for s in c.status(timeout=HANG_GUARD_S) if s.time_ns > taken.publish_ns)
        assert after.targets_received == before.targets_received + 1
        assert after.targets_rejected == before.targets_rejected
        assert after.resets == 0 and after.state == rtik.State.CONVERGED
        assert c.last_command.joints() == cmd.joints()
        assert c.last_command.target_sequence == cmd.target_sequence


def test_feedback_state_without_a_driver_waits_and_rejects_motions(controller):
    with controller("--feedback", "state").connect() as c:
        assert c.last_status.state == rtik.State.WAITING
        assert c.last_status.feedback == rtik.Feedback.STATE
        with pytest.raises(rtik.Rejected, match="no_state.*start the robot driver"):
            c.wait_converged(c.goal([20.0, 20.0, 20.0]), HANG_GUARD_S)
        with pytest.raises(rtik.Rejected, match="no_state"):
            c.confirm(c.reset(), HANG_GUARD_S)


def test_connect_without_a_controller_raises_no_controller():
    instance = f"nobody{os.getpid()}"
    t0 = time.monotonic()
    with pytest.raises(rtik.NoController) as e:
        rtik.connect(instance, timeout=0.5)
    assert time.monotonic() - t0 < HANG_GUARD_S  # a hang guard
    msg = str(e.value)
    assert f"no controller is running on instance `{instance}`" in msg
    assert f"`rtik-controller run --instance {instance}`" in msg
    with pytest.raises(ValueError, match="use letters, digits"):
        rtik.connect("not/an/instance")
    with pytest.raises(ValueError, match="timeout must be a positive number"):
        rtik.connect(instance, timeout=0)


def test_a_controller_that_stops_is_told(controller):
    ctl = controller()
    with ctl.connect(heartbeat=0.5) as c:
        ctl.stop()
        with pytest.raises(rtik.ControllerGone, match="went silent.*rtik-controller run --instance"):
            c.wait_for(rtik.State.CONVERGED, timeout=HANG_GUARD_S)
        assert c.state == rtik.State.STOPPED


def test_observers_take_no_target_publisher_slot(controller):
    ctl = controller()
    clients = [ctl.connect() for _ in range(wire.TARGET_QOS.max_publishers)]
    observers = []
    try:
        with pytest.raises(rtik.PortError) as e:
            rtik.connect(ctl.instance)
        msg = str(e.value)
        assert f"`{ctl.instance}/target`" in msg and "all its 4 publisher slots taken" in msg
        assert "observe=True" in msg
        for _ in range(6):
            observers.append(ctl.connect(observe=True))
        for o in observers:
            assert o.model.name == "seed-arm"
            assert next(o.commands(timeout=HANG_GUARD_S)).layout_version == rtik.LAYOUT_VERSION
            assert next(o.status(timeout=HANG_GUARD_S)).pid == ctl.proc.pid
        with pytest.raises(rtik.RtikError, match="only observes.*without observe=True"):
            observers[0].halt()
        # the drivers still drive, the observers see it
        seq = clients[0].goal([20.0, 20.0, 20.0])
        clients[0].wait_converged(seq, HANG_GUARD_S)
        seen = next(x for x in observers[-1].commands(timeout=HANG_GUARD_S)
                    if x.target_sequence == seq and x.state == rtik.State.CONVERGED)
        assert seen.target_sequence == seq
    finally:
        for x in clients + observers:
            x.close()
    # a closed client's slot is free again
    with ctl.connect() as again:
        assert again.client_id not in [x.client_id for x in clients]


def test_a_controller_of_another_layout_is_refused_clearly():
    """A stand-in controller (this test's own iceoryx2 node) publishes a command of
    the previous layout with this layout's types: the client refuses it, saying both versions."""
    import iceoryx2 as iox2

    instance = f"oldlayout{os.getpid()}"
    node = (iox2.NodeBuilder.new().signal_handling_mode(iox2.SignalHandlingMode.Disabled)
            .create(iox2.ServiceType.Ipc))
    pubs = {}
    for which in (wire.COMMAND, wire.STATUS, wire.MODEL):
        payload, q = wire.SERVICES[which]
        svc = (node.service_builder(iox2.ServiceName.new(f"{instance}/{which}"))
               .publish_subscribe(payload).max_publishers(q.max_publishers)
               .max_subscribers(q.max_subscribers).max_nodes(q.max_nodes)
               .subscriber_max_buffer_size(q.subscriber_buffer).history_size(q.history)
               .enable_safe_overflow(True).open_or_create())
        pubs[which] = svc.publisher_builder().create()
    stop = time.monotonic() + HANG_GUARD_S

    import threading

    done = threading.Event()

    def publish():
        cmd = wire.JointCommand()
        cmd.layout_version = wire.LAYOUT_VERSION - 1
        while not done.is_set() and time.monotonic() < stop:
            pubs[wire.COMMAND].send_copy(cmd)
            time.sleep(0.001)

    th = threading.Thread(target=publish, daemon=True)
    th.start()
    try:
        with pytest.raises(rtik.LayoutMismatch) as e:
            rtik.connect(instance, timeout=5.0)
        msg = str(e.value)
        assert f"instance `{instance}` uses payload layout {wire.LAYOUT_VERSION - 1}" in msg
        assert f"this package {wire.LAYOUT_VERSION}" in msg and "matching rtik versions" in msg
    finally:
        done.set()
        th.join()
        for p in pubs.values():
            p.delete()


def test_payload_structures_are_plain_bytes():
    t = rtik.Target.of_kind("twist", sequence=3)
    assert (t.kind, t.sequence, list(t.orientation)) == (2, 3, [1.0, 0.0, 0.0, 0.0])
    raw = bytes(t)
    assert len(raw) == ctypes.sizeof(rtik.Target) == 304
    assert int.from_bytes(raw[88:92], "little") == rtik.Kind.TWIST
    assert rtik.Target.from_buffer_copy(raw).sequence == 3


def test_a_nearly_full_dev_shm_is_refused_with_what_a_client_needs(monkeypatch):
    from rtik import client as rc

    class Full:
        f_bavail, f_frsize = 128, 4096          # 0.5 MiB free
    monkeypatch.setattr(rc.os, "statvfs", lambda path: Full)
    with pytest.raises(rtik.PortError, match=r"/dev/shm has 0.5 MiB free, and a client maps "
                                             r"about 1.0 MiB.*--shm-size"):
        rtik.connect("nowhere", timeout=0.1)
