"""The robot in the loop, real processes: rtik-controller run with
`--feedback state` against the MuJoCo arm (rtik_sim.py) over iceoryx2.

- a reachable target is reached by the simulated arm (its measured tip within
  TIP_TOL of the target once the controller converged and 1 s passed), on the
  controller's own clock and on the robot's;
- killing the simulator faults the controller (`no_state`) within the watchdog
  time, and no command ever jumps (each step within the velocity limit);
- restarting it and sending `reset` go on from the measured posture, and the arm
  moves again;
- a push that moves the arm trips `diverged` (and, with --auto-resync, resyncs);
- delayed, dropped, frozen and NaN joint states each give their fault reason.

Timeouts are hang guards only, never bounds on speed."""
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import rtik_sim as rs
import rtik_wire as wire
from conftest import SIM
from test_e2e import CONTROLLER, HANG_GUARD_S, need_controller, stop

SEED_UNIT_M = 0.01         # models/seed-arm.xml: one seed length unit = 1 cm
TIP_TOL = 1e-3            # seed units (1 unit = 1 cm in the MJCF): 10 um
STATE_TIMEOUT = 50        # periods (the controller's default), 1 ms each
STATE_NAME = {v: k for k, v in wire.STATE_NAMES.items()}
FAULT = {v: k for k, v in wire.FAULT_NAMES.items()}


class Loop:
    """A controller (feedback state) and a simulator on one instance, and this
    test's node: it reads command, status and joint_state, and sends targets."""

    def __init__(self, tag, controller_args=(), sim_args=()):
        need_controller()
        import iceoryx2 as iox2
        iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
        self.instance = f"fb{tag}{os.getpid()}"
        self.procs = {}
        self.procs["rtik-controller"] = subprocess.Popen(
            [CONTROLLER, "run", "--instance", self.instance, "--cpu", "1",
             "--feedback", "state", *controller_args],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.node = (iox2.NodeBuilder.new().signal_handling_mode(iox2.SignalHandlingMode.Disabled)
                     .create(iox2.ServiceType.Ipc))
        sub = lambda which: (wire.open_service(self.node, self.instance, which)
                             .subscriber_builder().create())
        self.cmd, self.status_sub, self.state = sub("command"), sub("status"), sub("joint_state")
        self.target = (wire.open_service(self.node, self.instance, "target")
                       .publisher_builder().create())
        self.commands = []        # (arrival ns, JointCommand), every one
        self.status = None
        self.last_state = None
        self.stamps = set()       # every joint state's stamp_ns seen
        self.keep_states = False  # keep every joint state in self.states
        self.states = []
        self.sequence = 0
        self.wait("the controller's first Status",
                  lambda: self.status is not None)
        assert self.status.feedback == 1 and STATE_NAME["waiting"] == self.status.state
        assert not self.commands, "no command before the first joint state"
        self.start_sim(*sim_args)

    def start_sim(self, *args):
        self.procs["rtik_sim"] = subprocess.Popen(
            [sys.executable, os.path.join(SIM, "rtik_sim.py"), "--instance", self.instance,
             "--model", "seed", "--start", "ready", *args],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)

    def poll(self):
        while (s := self.cmd.receive()) is not None:
            self.commands.append((time.monotonic_ns(),
                                  wire.JointCommand.from_buffer_copy(s.payload().contents)))
        while (s := self.status_sub.receive()) is not None:
            self.status = wire.Status.from_buffer_copy(s.payload().contents)
        while (s := self.state.receive()) is not None:
            self.last_state = wire.JointState.from_buffer_copy(s.payload().contents)
            self.stamps.add(self.last_state.stamp_ns)
            if self.keep_states:
                self.states.append(self.last_state)

    def wait(self, what, cond, also_dead=()):
        end = time.monotonic() + HANG_GUARD_S
        while time.monotonic() < end:
            self.poll()
            if cond():
                return
            for name, p in self.procs.items():
                if p.poll() is not None and name not in also_dead:
                    pytest.fail(f"{name} exited ({p.returncode}) while waiting for {what}:\n"
                                f"{p.stdout.read()}")
            time.sleep(0.002)
        pytest.fail(f"no {what} within the {HANG_GUARD_S:.0f} s hang guard "
                    f"(last status: {self.describe()})")

    def describe(self):
        s = self.status
        if s is None:
            return "none"
        return (f"state {wire.STATE_NAMES.get(s.state)}, fault_reason "
                f"{wire.FAULT_NAMES.get(s.fault_reason)}, faults {s.faults}, resets {s.resets}, "
                f"reject {s.last_reject_reason}, states {s.states_received}")

    def in_state(self, name):
        return self.status is not None and self.status.state == STATE_NAME[name]

    def send(self, kind, **fields):
        self.sequence += 1
        t = wire.Target()
        t.layout_version = wire.LAYOUT_VERSION
        t.kind, t.sequence = kind, self.sequence
        t.send_time_ns = time.clock_gettime_ns(time.CLOCK_MONOTONIC)
        for k, v in fields.items():
            if k == "joints":
                t.joint_count = len(v)
                t.joints[:len(v)] = list(v)
            elif k == "position":
                t.position[:] = list(v)
                t.orientation[:] = [1, 0, 0, 0]
            else:
                setattr(t, k, v)
        self.target.send_copy(t)
        return self.sequence

    def kill_sim(self):
        p = self.procs.pop("rtik_sim")
        p.kill()
        p.wait()
        p.stdout.read()

    def close(self):
        out = {}
        for name, p in self.procs.items():
            out[name] = stop(p)
        return out


@pytest.fixture
def loops():
    made = []

    def make(*a, **k):
        made.append(Loop(*a, **k))
        return made[-1]
    yield make
    for lp in made:
        lp.close()


def command_steps_within_limits(commands, limits, period_s=1e-3):
    """Every published command's step from the one before is within the
    velocity limit times the ticks between them (no jump)."""
    prev = None
    for _, c in commands:
        q = np.array(c.q[:8])
        if prev is not None:
            ticks = max(c.tick - prev[1], 1)
            step = np.abs(q - prev[0])
            assert np.all(step <= limits * period_s * ticks * (1 + 1e-9) + 1e-12), (
                f"command jumped at tick {c.tick}: {step} rad over {ticks} tick(s)")
        prev = (q, c.tick)


@pytest.mark.parametrize("clock", ["own", "robot"])
def test_a_reachable_target_is_reached_by_the_simulated_arm(loops, clock):
    lp = loops(f"reach{clock}", ["--clock", clock])
    lp.wait("holding at the measured posture", lambda: lp.in_state("holding") and lp.commands)
    first = lp.commands[0][1]
    assert np.allclose(first.q[:8], np.radians([0, 30, 0, 30, 0, 30, 0, 30]), atol=1e-6), \
        "the first command is the measured (ready) posture"
    assert lp.status.clock == (1 if clock == "robot" else 0)
    tip0 = np.array(first.tip[:])
    goal = tip0 + [-3.0, 4.0, -2.0]
    seq = lp.send(wire.KIND_GOAL, position=goal)
    lp.wait("converged", lambda: lp.in_state("converged") and lp.status.target_sequence == seq)
    settle = time.monotonic() + 1.0
    while time.monotonic() < settle:
        lp.poll()
        time.sleep(0.002)
    q_meas = np.array(lp.last_state.position[:8])
    tip = rs_tip(q_meas)
    err = np.linalg.norm(tip - goal)
    print(f"clock {clock}: measured tip {err:.2e} units from the target; "
          f"state_error {lp.status.state_error:.2e} rad; lateness p99 "
          f"{lp.status.lateness.p99_ns / 1e3:.0f} us")
    assert err <= TIP_TOL, f"measured tip {tip} vs target {goal}"
    assert lp.status.faults == 0, lp.describe()
    # The loop thread made no allocation of its own and no call into the
    # system allocator on either clock (the robot clock's listener wait is
    # counted with iceoryx2's own, as transport).
    assert (lp.status.loop_allocations, lp.status.system_allocations) == (0, 0)
    print(f"clock {clock}: transport allocations {lp.status.transport_allocations} "
          f"in {lp.status.ticks} ticks")
    # On the robot's clock each tick's deadline is a joint state's stamp; on
    # its own, the deadlines are its grid (a stamp only by chance).
    on_stamps = np.mean([c.deadline_ns in lp.stamps for _, c in lp.commands[10:]])
    print(f"clock {clock}: {on_stamps:.1%} of the command deadlines are joint-state stamps")
    deadlines = [c.deadline_ns for _, c in lp.commands]
    assert all(a < b for a, b in zip(deadlines, deadlines[1:])), "deadlines only go forward"
    if clock == "robot":
        assert on_stamps > 0.9
    else:
        assert on_stamps < 0.1


def rs_tip(q):
    """The seed arm's tip for joint angles q, in rtik's length units: the
    MJCF's FK (its test in test_models.py holds it to docs/seed-arm.md's
    vectors), 1 unit = 1 cm."""
    import mujoco
    arm = rs.load_arm("seed")
    d = mujoco.MjData(arm.model)
    d.qpos[arm.qpos_adr] = q
    mujoco.mj_kinematics(arm.model, d)
    site = mujoco.mj_name2id(arm.model, mujoco.mjtObj.mjOBJ_SITE, "tip")
    return d.site_xpos[site] / SEED_UNIT_M


def test_killing_the_simulator_faults_no_state_without_a_jump_and_reset_resumes(loops):
    lp = loops("kill")
    lp.wait("holding", lambda: lp.in_state("holding") and lp.commands)
    q = np.radians([20, 40, -10, 30, 10, 20, 0, 30])
    lp.send(wire.KIND_JOINTS, joints=q)
    lp.wait("tracking", lambda: lp.in_state("tracking"))
    time.sleep(0.2)                      # moving when the driver dies
    lp.poll()
    lp.kill_sim()
    lp.wait("fault", lambda: lp.in_state("fault"))
    assert lp.status.fault_reason == FAULT["no_state"], lp.describe()
    # The watchdog: the fault comes after the state timeout of silence, no
    # sooner (the last state before it is that many ticks older).
    first_fault = next(c for _, c in lp.commands if c.state == STATE_NAME["fault"])
    last_moving = [c for _, c in lp.commands if c.tick < first_fault.tick]
    assert last_moving and last_moving[-1].state == STATE_NAME["tracking"]
    silent_ms = (first_fault.deadline_ns - lp.last_state.stamp_ns) / 1e6
    print(f"fault {silent_ms:.1f} ms after the last joint state's stamp "
          f"(state timeout {STATE_TIMEOUT} ms)")
    assert silent_ms > STATE_TIMEOUT, "not before the state timeout"
    # Braked to rest, holding; no command jumped.
    lp.wait("at rest", lambda: lp.commands and
            np.abs(np.array(lp.commands[-1][1].qdot[:8])).max() == 0.0)
    limits = np.radians(180.0) * np.ones(8)   # the seed arm's joints: 180 deg/s (docs/seed-arm.md)
    command_steps_within_limits(lp.commands, limits)
    # Motions are refused while in fault.
    lp.send(wire.KIND_JOINTS, joints=q)
    lp.wait("the motion refused (faulted)",
            lambda: lp.status.last_reject_reason == wire.REJECT_FAULTED)
    # A reset while the driver is silent is refused (no_state).
    lp.send(wire.KIND_RESET)
    lp.wait("the reset refused (no_state)",
            lambda: lp.status.last_reject_reason == wire.REJECT_NO_STATE)
    # Restart the simulator from another posture: reset goes on from there.
    held = np.array(lp.commands[-1][1].q[:8])
    lp.start_sim("--start", "home")
    lp.wait("a joint state from the new simulator",
            lambda: lp.last_state is not None and lp.last_state.sequence < 100
            and lp.status.state_sequence >= 1 and lp.status.state_age_ns < 20e6)
    time.sleep(0.1)
    lp.poll()
    n_before = len(lp.commands)
    lp.send(wire.KIND_RESET)
    lp.wait("holding after the reset", lambda: lp.in_state("holding"))
    after = [c for _, c in lp.commands[n_before:] if c.state == STATE_NAME["holding"]]
    assert np.abs(np.array(after[0].q[:8]) - np.zeros(8)).max() < 1e-3, \
        "the command after the reset is the measured (home) posture"
    assert np.abs(held - np.zeros(8)).max() > 0.1, "the held and measured postures differed"
    assert lp.status.resets == 1 and lp.status.faults == 1, lp.describe()
    # And the arm moves again.
    seq = lp.send(wire.KIND_JOINTS, joints=q)
    lp.wait("converged after the reset",
            lambda: lp.in_state("converged") and lp.status.target_sequence == seq)
    time.sleep(0.5)
    lp.poll()
    assert np.abs(np.array(lp.last_state.position[:8]) - q).max() < 1e-3
    # Every step after the reset's one (onto the measured posture) is within
    # the limits again.
    i = next(k for k, (_, c) in enumerate(lp.commands) if c is after[0])
    command_steps_within_limits(lp.commands[i:], limits)


def measured_motion(states, window_s=0.020):
    """The largest measured joint speed, and the largest change of measured velocity
    per second over `window_s` windows. The stamps are wall time and a simulator
    late on a loaded machine steps its physics several times at one wake-up, so
    shorter windows see the machine's jitter as acceleration."""
    t = np.array([s.stamp_ns for s in states]) / 1e9
    v = np.array([s.velocity[:8] for s in states])
    speed = np.abs(v).max(axis=0)
    acc = np.zeros(8)
    j = 0
    for i in range(len(t)):
        while j < len(t) and t[j] < t[i] + window_s:
            j += 1
        if j == len(t):
            break
        acc = np.maximum(acc, np.abs(v[j] - v[i]) / (t[j] - t[i]))
    return speed, acc


def test_killing_the_controller_mid_motion_makes_the_simulator_brake_within_the_limits(loops):
    lp = loops("ckill")
    lp.wait("holding", lambda: lp.in_state("holding") and lp.commands)
    q = np.radians([-60, 80, -60, 80, -60, 80, -60, 80])
    lp.send(wire.KIND_JOINTS, joints=q)
    lp.wait("tracking", lambda: lp.in_state("tracking"))
    lp.wait("up to speed", lambda: np.abs(np.array(lp.commands[-1][1].qdot[:8])).max() > 2.0)
    lp.keep_states = True
    c = lp.procs.pop("rtik-controller")
    c.kill()
    c.wait()
    # The simulator brakes to rest: its measured joints stop.
    lp.wait("the arm at rest", lambda: len(lp.states) > 100 and
            np.abs(np.array(lp.states[-1].velocity[:8])).max() < 1e-3,
            also_dead=("rtik-controller",))
    v_lim = np.radians(180.0)
    a_lim = np.radians(600.0)      # the seed arm's commands: 180 deg/s, 600 deg/s^2
    speed, acc = measured_motion(lp.states)
    print(f"after the controller died: measured speed at most {speed.max() / v_lim:.3f} of "
          f"the limit, acceleration (20 ms windows) at most {acc.max() / a_lim:.3f}")
    assert speed.max() <= v_lim * 1.05, speed
    # The setpoint keeps the limits exactly (its own test); the arm follows it
    # through the PD actuators, a little behind, and a loaded machine's late
    # steps add some. Without the reflex it was about 5 times.
    assert acc.max() <= a_lim * 1.5, acc
    out = stop(lp.procs.pop("rtik_sim"))
    assert "braking to rest within the limits" in out, out
    assert "at rest after the reflex brake" in out, out


def test_stopping_the_controller_mid_motion_faults_stall_and_the_arm_stays_within_its_limits(loops):
    lp = loops("cstop")
    lp.wait("holding", lambda: lp.in_state("holding") and lp.commands)
    q = np.radians([-60, 80, -60, 80, -60, 80, -60, 80])
    lp.send(wire.KIND_JOINTS, joints=q)
    lp.wait("up to speed", lambda: np.abs(np.array(lp.commands[-1][1].qdot[:8])).max() > 2.0)
    lp.keep_states = True
    c = lp.procs["rtik-controller"]
    c.send_signal(signal.SIGSTOP)
    try:
        end = time.monotonic() + 1.0   # the simulator's reflex brakes the arm meanwhile
        while time.monotonic() < end:
            lp.poll()
            time.sleep(0.002)
    finally:
        c.send_signal(signal.SIGCONT)
    lp.wait("fault stall", lambda: lp.in_state("fault") and lp.status.fault_reason == FAULT["stall"])
    assert lp.status.stalls == 1, lp.describe()
    lp.wait("the arm at rest", lambda: np.abs(np.array(lp.states[-1].velocity[:8])).max() < 1e-3)
    # The controller braked from where the arm was: no command after the gap moves
    # away from the measured arm faster than the limits allow.
    gap = max(range(1, len(lp.commands)), key=lambda k: lp.commands[k][0] - lp.commands[k - 1][0])
    command_steps_within_limits(lp.commands[gap:], np.radians(180.0) * np.ones(8))
    speed, acc = measured_motion(lp.states)
    print(f"controller stopped 1 s: measured speed at most {speed.max() / np.radians(180):.3f} "
          f"of the limit, acceleration at most {acc.max() / np.radians(600):.3f}")
    assert len(lp.states) > 900, "the states of the stop were all seen"
    assert speed.max() <= np.radians(180.0) * 1.05 and acc.max() <= np.radians(600.0) * 1.5
    lp.send(wire.KIND_RESET)
    lp.wait("holding after the reset", lambda: lp.in_state("holding"))
    seq = lp.send(wire.KIND_JOINTS, joints=np.radians([0, 30, 0, 30, 0, 30, 0, 30]))
    lp.wait("converged after the reset",
            lambda: lp.in_state("converged") and lp.status.target_sequence == seq)
    out = stop(lp.procs.pop("rtik_sim"))
    assert "braking to rest within the limits" in out, out


def test_stopping_the_simulator_mid_motion_faults_no_state_and_a_reset_recovers(loops):
    lp = loops("sstop")
    lp.wait("holding", lambda: lp.in_state("holding") and lp.commands)
    q = np.radians([-60, 80, -60, 80, -60, 80, -60, 80])
    lp.send(wire.KIND_JOINTS, joints=q)
    lp.wait("up to speed", lambda: np.abs(np.array(lp.commands[-1][1].qdot[:8])).max() > 2.0)
    sim = lp.procs["rtik_sim"]
    sim.send_signal(signal.SIGSTOP)
    try:
        lp.wait("fault no_state", lambda: lp.in_state("fault"))
    finally:
        sim.send_signal(signal.SIGCONT)
    assert lp.status.fault_reason == FAULT["no_state"], lp.describe()
    lp.wait("braked to rest", lambda: np.abs(np.array(lp.commands[-1][1].qdot[:8])).max() == 0.0)
    command_steps_within_limits(lp.commands, np.radians(180.0) * np.ones(8))
    time.sleep(0.1)
    lp.poll()
    lp.send(wire.KIND_RESET)
    lp.wait("holding after the reset", lambda: lp.in_state("holding"))
    seq = lp.send(wire.KIND_JOINTS, joints=np.radians([0, 30, 0, 30, 0, 30, 0, 30]))
    lp.wait("converged after the reset",
            lambda: lp.in_state("converged") and lp.status.target_sequence == seq)


def test_a_push_that_moves_the_arm_trips_diverged(loops):
    # 40 N m on sphere1 (its motor holds 30 N m) for 0.3 s from 1.5 s.
    push = ["--push-at", "1.5", "--push-torque", "40", "--push-joint", "sphere1",
            "--push-duration", "0.3"]
    lp = loops("push", sim_args=push)
    lp.wait("fault", lambda: lp.in_state("fault"))
    assert lp.status.fault_reason == FAULT["diverged"], lp.describe()
    assert lp.status.state_error > 0.1


def test_with_auto_resync_a_push_resyncs_at_once(loops):
    push = ["--push-at", "1.5", "--push-torque", "40", "--push-joint", "sphere1",
            "--push-duration", "0.3"]
    lp = loops("auto", ["--auto-resync"], sim_args=push)
    lp.wait("a resync", lambda: lp.status.resets >= 1)
    assert lp.status.fault_reason == FAULT["diverged"], lp.describe()
    assert lp.status.faults >= 1 and not lp.in_state("fault")


@pytest.mark.parametrize("option,reason", [
    (["--latency-ms", "100"], "delayed"),
    (["--drop", "0.7", "--seed", "5"], "dropped"),
    (["--freeze-after", "1.0"], "frozen"),
    (["--nan-after", "1.0"], "non_finite"),
])
def test_bad_joint_states_each_give_their_fault_reason(loops, option, reason):
    lp = loops(reason.replace("_", ""), sim_args=option)
    lp.wait(f"fault ({reason})", lambda: lp.in_state("fault"))
    assert lp.status.fault_reason == FAULT[reason], lp.describe()
    assert lp.status.faults == 1
    if reason == "dropped":
        assert lp.status.states_missed > 10
    # and every command it published kept the velocity limit
    command_steps_within_limits(lp.commands, np.radians(180.0) * np.ones(8))
