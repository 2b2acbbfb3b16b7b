#!/usr/bin/env python3
"""rtik_sim: a MuJoCo-simulated arm as rtik's robot driver (issue 12, docs/sim.md).

It subscribes `<instance>/command` (the controller's JointCommand, every tick),
drives position and velocity actuators with the newest command's q and qdot,
steps MuJoCo at 1 kHz on CLOCK_MONOTONIC absolute deadlines and publishes the
measured state on `<instance>/joint_state` (JointState) every step.
The arm's model is built in sim_model.py, the report's statistics and text in
sim_report.py; this file is the entry point, the ports and the step loop.

    sim/.venv/bin/python sim/rtik_sim.py --instance NAME --model seed
    sim/.venv/bin/python sim/rtik_sim.py --instance NAME --model models/panda.urdf --tip-link panda_link8
"""

import argparse
import ctypes
import json
import math
import os
import random
import signal
import sys
import time
from collections import deque

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import rtik_wire as wire  # noqa: E402

try:
    import mujoco
    import numpy as np
except ImportError as e:  # pragma: no cover - the message is the point
    sys.exit(f"rtik_sim: {e}: run sim/setup.sh, then use sim/.venv/bin/python")

# The model (sim_model.py) and the report (sim_report.py), re-exported: the
# tests and callers use them as rtik_sim's.
from sim_model import (  # noqa: E402,F401
    DEFAULT_EFFORT, KP_PER_NM, MOVABLE, REPO, SEED_MJCF, URDF_ARMATURE, URDF_DAMPING, Arm,
    SimError, load_arm, parse_start,
)
from sim_report import percentiles, print_report  # noqa: E402,F401

PERIOD_NS = 1_000_000  # the 1 kHz physics step
# The reflex's limits until the controller's model says its own (its defaults).
DEFAULT_LIMITS = (math.radians(180.0), math.radians(600.0), math.radians(30000.0))


class Brake:
    """The communication reflex: from the last command's state (q, qd, qdd), to rest
    as fast as the velocity, acceleration and jerk limits allow, each joint on its own,
    within the position limits; one call per physics step. A real arm does the same
    when its commands stop (libfranka stops after missed cycles)."""

    def __init__(self, q, qd, qdd, limits, lower, upper, dt):
        self.q, self.qd, self.qdd = q.copy(), qd.copy(), qdd.copy()
        self.v_max, self.a_max, self.j_max = (np.asarray(x, dtype=float) for x in limits)
        self.lower, self.upper, self.dt = lower, upper, dt

    def at_rest(self):
        return bool(np.all(self.qd == 0.0) and np.all(self.qdd == 0.0))

    def step(self):
        for i in range(len(self.q)):
            v, a = self.qd[i], self.qdd[i]
            v_new, a_new = self._joint(v, a, self.a_max[i], self.j_max[i])
            self.q[i] = min(max(self.q[i] + 0.5 * (v + v_new) * self.dt, self.lower[i]),
                            self.upper[i])
            self.qd[i], self.qdd[i] = v_new, a_new

    def _joint(self, v, a, a_max, j_max):
        """One step of one joint: the hardest braking (acceleration within a_max, its
        change within one step of jerk) from which the deceleration can still be ramped
        off before the velocity reaches zero."""
        dt = self.dt
        if abs(a) <= j_max * dt and abs(v + 0.5 * a * dt) <= 0.5 * j_max * dt * dt:
            return 0.0, 0.0   # rounding-sized: at rest within one step of jerk
        s = math.copysign(1.0, v if v != 0.0 else -a)
        lo, hi = max(-a_max, a - j_max * dt), min(a_max, a + j_max * dt)

        def after(a_new):
            return v + 0.5 * (a + a_new) * dt

        def can_ramp_off(a_new):
            v_new = after(a_new)
            braking = -s * a_new
            return s * v_new >= 0.0 and (braking <= 0.0 or braking * braking / (2.0 * j_max) <= s * v_new)

        least, most = (hi, lo) if s > 0 else (lo, hi)   # least and most braking
        if can_ramp_off(most):
            a_new = most
        elif not can_ramp_off(least):
            a_new = least
        else:
            for _ in range(40):
                mid = 0.5 * (least + most)
                if can_ramp_off(mid):
                    least = mid
                else:
                    most = mid
            a_new = least
        return after(a_new), a_new


# ---------------------------------------------------------------- pacing

class _Timespec(ctypes.Structure):
    _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]


_libc = ctypes.CDLL(None, use_errno=True)
_CLOCK_MONOTONIC = time.CLOCK_MONOTONIC
_TIMER_ABSTIME = 1


def sleep_until(deadline_ns):
    """clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME): an absolute deadline, so
    sleeps never accumulate error. Returns early on a signal (the loop rechecks)."""
    ts = _Timespec(deadline_ns // 1_000_000_000, deadline_ns % 1_000_000_000)
    _libc.clock_nanosleep(_CLOCK_MONOTONIC, _TIMER_ABSTIME, ctypes.byref(ts), None)


def spin_until(deadline_ns, spin_ns):
    """Sleeps to `spin_ns` before the deadline, then polls the clock until it
    passes: the wake-up no longer waits on the kernel's timer and Python's
    return from the sleep, at the cost of up to `spin_ns` of CPU per period."""
    if spin_ns > 0:
        sleep_until(deadline_ns - spin_ns)
    while now_ns() < deadline_ns:
        pass


def set_priority(priority):
    """SCHED_FIFO at `priority` (1-99) for this thread, as a robot driver runs;
    None when it took, else why not (the simulator goes on with normal
    scheduling)."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        return None
    except (PermissionError, OSError) as e:
        return f"{e.strerror or e}"


def apply_priority(priority):
    """--priority: SCHED_FIFO when asked and permitted; refused, a warning on
    stderr and normal scheduling (a simulator that cannot get a real-time
    priority still simulates)."""
    if priority <= 0:
        return
    refused = set_priority(priority)
    if refused is not None:
        print(f"rtik_sim: SCHED_FIFO priority {priority} refused ({refused}); going on with "
              f"normal scheduling (run as root, or grant CAP_SYS_NICE or an rtprio limit)",
              file=sys.stderr, flush=True)


def scheduling():
    """This thread's policy and priority, for the report."""
    policy = os.sched_getscheduler(0)
    names = {os.SCHED_OTHER: "other", os.SCHED_FIFO: "fifo", os.SCHED_RR: "rr",
             getattr(os, "SCHED_IDLE", -1): "idle", getattr(os, "SCHED_BATCH", -2): "batch"}
    return {"policy": names.get(policy, str(policy)), "priority": os.sched_getparam(0).sched_priority}


def tighten_timer_slack():
    """prctl(PR_SET_TIMERSLACK, 1): wake-ups within 1 ns of the deadline asked
    instead of the default 50 us slack a normal thread gets."""
    try:
        _libc.prctl(29, ctypes.c_ulong(1), 0, 0, 0)
    except (AttributeError, OSError):
        pass


def now_ns():
    return time.clock_gettime_ns(_CLOCK_MONOTONIC)


# ---------------------------------------------------------------- the simulator

class Sim:
    def __init__(self, args, arm):
        self.args = args
        self.arm = arm
        self.m = arm.model
        if getattr(args, "gravcomp", "on") == "off":
            self.m.body_gravcomp[:] = 0.0
        self.d = mujoco.MjData(self.m)
        self.start = parse_start(args.start, arm)
        self.d.qpos[arm.qpos_adr] = self.start
        self.target_q = self.start.copy()
        self.target_qd = np.zeros(arm.n)
        self.target_qdd = np.zeros(arm.n)
        self.feedforward = getattr(args, "feedforward", "on") == "on"
        self._qacc = np.zeros(self.m.nv)
        self._tau = np.zeros(self.m.nv)
        self.d.ctrl[arm.pos_act] = self.target_q
        self.d.ctrl[arm.vel_act] = 0.0
        self.d.ctrl[arm.ff_act] = 0.0
        mujoco.mj_forward(self.m, self.d)
        self.rng = random.Random(args.seed)
        self.push_dof = None
        if args.push_at is not None:
            self.push_dof = arm.dof_adr[self._push_joint(args.push_joint)]
        self.stop = False
        # counters
        self.steps = 0
        self.missed = 0            # deadlines passed without a step of their own (caught up)
        self.lateness = []
        self.step_cost = []
        self.saturated = np.zeros(arm.n, dtype=np.int64)
        self.commands = 0
        self.commands_bad = 0
        self.commands_refused = 0
        self.following = False
        self.last_command_state = None
        self.first_command_step = None
        self.published = 0
        self.dropped = 0
        self.frozen_sample = None
        self.nan_started = False
        self.pending = deque()
        self.sequence = 0
        self.track_err = []        # max |measured - commanded| over joints, per step after the first command
        self.warned = set()
        # the communication reflex: commands stop for --command-timeout-ms -> brake
        self.last_command_ns = None
        self.brake = None
        self.brake_said = False
        self.reflexes = 0
        self.limits = DEFAULT_LIMITS

    def _push_joint(self, spec):
        if spec in self.arm.joint_names:
            return self.arm.joint_names.index(spec)
        try:
            i = int(spec) - 1
        except ValueError:
            i = -1
        if not 0 <= i < self.arm.n:
            raise SimError(f"--push-joint {spec}: a joint name ({', '.join(self.arm.joint_names)}) "
                           f"or a number from 1 to {self.arm.n}")
        return i

    def _warn_once(self, key, text):
        if key not in self.warned:
            self.warned.add(key)
            print(f"rtik_sim: {text}", file=sys.stderr, flush=True)

    def open_ports(self):
        import iceoryx2 as iox2
        iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
        try:
            self.node = (iox2.NodeBuilder.new()
                         .name(iox2.NodeName.new(f"rtik-sim-{os.getpid()}"))
                         .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
                         .create(iox2.ServiceType.Ipc))
        except Exception as e:
            raise SimError(f"cannot create an iceoryx2 node: {e!r} (check that /dev/shm and "
                           f"/tmp/iceoryx2 are writable by this user)")
        self.command_service = wire.open_service(self.node, self.args.instance, "command")
        self.state_service = wire.open_service(self.node, self.args.instance, "joint_state")
        self.sub = self.command_service.subscriber_builder().create()
        self.pub = self.state_service.publisher_builder().create()
        # After each joint state: a controller on the robot's clock ticks on it.
        self.ready = (wire.open_event_service(self.node, self.args.instance)
                      .notifier_builder().create())
        self.model_sub = (wire.open_service(self.node, self.args.instance, "model")
                          .subscriber_builder().create())
        self.controller_model = None

    def check_controller_model(self):
        """The controller's ModelInfo (history 1): its joints must be ours."""
        sample = self.model_sub.receive()
        if sample is None:
            return
        info = sample.payload().contents
        if info.layout_version != wire.LAYOUT_VERSION:
            return
        names = wire.joint_names(info)
        self.controller_model = wire.model_name(info)
        n = info.joint_count
        self.limits = (np.array(info.command_max_velocity[:n]),
                       np.array(info.command_max_acceleration[:n]),
                       np.array(info.command_max_jerk[:n]))
        if names != self.arm.joint_names:
            raise SimError(f"the controller on {self.args.instance} runs model "
                           f"`{self.controller_model}` with joints {', '.join(names)}; this "
                           f"simulator has {', '.join(self.arm.joint_names)}: give both the same "
                           f"model (and --tip-link)")
        print(f"rtik_sim: the controller's model `{self.controller_model}` has this arm's "
              f"{len(names)} joints", flush=True)
        self.model_sub = None

    def take_commands(self):
        """Drains the command buffer; the newest valid one sets the targets."""
        newest = None
        while True:
            sample = self.sub.receive()
            if sample is None:
                break
            c = sample.payload().contents
            if c.layout_version != wire.LAYOUT_VERSION or c.joint_count != self.arm.n:
                self.commands_bad += 1
                self._warn_once("bad", f"ignoring a JointCommand with layout_version "
                                f"{c.layout_version} and joint_count {c.joint_count} (this arm: "
                                f"layout {wire.LAYOUT_VERSION}, {self.arm.n} joints): is the "
                                f"controller running the same model?")
                continue
            self.commands += 1
            newest = (np.array(c.q[:self.arm.n]), np.array(c.qdot[:self.arm.n]),
                      np.array(c.qddot[:self.arm.n]), c.state)
        if newest is not None:
            q, qd, qdd, state = newest
            if np.all(np.isfinite(q)) and np.all(np.isfinite(qd)) and np.all(np.isfinite(qdd)):
                self.last_command_ns = now_ns()
                if self.brake is not None and self.brake_said:
                    print(f"rtik_sim: commands again after the reflex brake (step {self.steps})",
                          flush=True)
                self.brake = None
                self.follow(q, qd, qdd)
            else:
                self.commands_bad += 1
                self._warn_once("nan", "ignoring a JointCommand with a non-finite q or qdot")
            self.last_command_state = state
            if self.first_command_step is None:
                self.first_command_step = self.steps
                print(f"rtik_sim: first JointCommand at step {self.steps} "
                      f"(state {wire.STATE_NAMES.get(state, state)})", flush=True)

    def follow(self, q, qd, qdd):
        """Takes a command as a real arm's driver does (a Franka refuses a
        discontinuous one): the first must be within --accept-within of the
        measured posture; later ones within it of the last command or of the
        measured posture. A command that is neither is refused, and the arm
        holds where it is until one that is comes (the controller's reset)."""
        bound = self.args.accept_within
        measured = self.d.qpos[self.arm.qpos_adr]
        near_measured = np.max(np.abs(q - measured)) <= bound
        near_last = self.following and np.max(np.abs(q - self.target_q)) <= bound
        if near_measured or near_last:
            if not self.following and self.commands_refused:
                print(f"rtik_sim: following the commands again (step {self.steps})", flush=True)
            self.following = True
            self.target_q, self.target_qd, self.target_qdd = q, qd, qdd
            return
        self.commands_refused += 1
        if self.following:
            self.following = False
            self.target_q = measured.copy()
            self.target_qd = np.zeros(self.arm.n)
            self.target_qdd = np.zeros(self.arm.n)
            print(f"rtik_sim: refusing a command {np.max(np.abs(q - measured)):.3f} rad from the "
                  f"measured posture (--accept-within {bound}); holding here (step {self.steps})",
                  flush=True)
        self._warn_once("far", f"refusing commands further than {bound} rad from the measured "
                        f"posture: the controller must start from the arm's posture (run it "
                        f"with --feedback state, or --start at the sim's posture); holding")

    def watch_commands(self):
        """The communication reflex. A command late by more than a period starts a
        brake of the setpoint from the last command's state to rest within the
        limits (so the arm never holds a moving command); a command again ends it.
        Silence past --command-timeout-ms makes it the reflex: said, and counted."""
        if not self.following or self.last_command_ns is None:
            return
        silent_ns = now_ns() - self.last_command_ns
        if self.brake is None and silent_ns > 1.5 * PERIOD_NS:
            self.brake = Brake(self.target_q, self.target_qd, self.target_qdd, self.limits,
                               self.arm.lower, self.arm.upper, PERIOD_NS / 1e9)
            self.brake_said = False
        if self.brake is not None and not self.brake_said and \
                silent_ns > self.args.command_timeout_ms * 1e6:
            self.brake_said = True
            self.reflexes += 1
            print(f"rtik_sim: no JointCommand for {silent_ns / 1e6:.0f} ms (--command-timeout-ms "
                  f"{self.args.command_timeout_ms:g}): braking to rest within the limits, as a "
                  f"real arm does; is the controller running? (step {self.steps})", flush=True)

    def physics_step(self, t_s):
        arm, d = self.arm, self.d
        if self.brake is not None and not self.brake.at_rest():
            self.brake.step()
            self.target_q, self.target_qd, self.target_qdd = (
                self.brake.q.copy(), self.brake.qd.copy(), self.brake.qdd.copy())
            if self.brake.at_rest() and self.brake_said:
                print(f"rtik_sim: at rest after the reflex brake (step {self.steps}); holding",
                      flush=True)
        d.ctrl[arm.pos_act] = self.target_q
        d.ctrl[arm.vel_act] = self.target_qd
        if self.feedforward:
            # the inertia feed-forward M(q) qddot_cmd (M with armature, from the last step)
            self._qacc[:] = 0.0
            self._qacc[arm.dof_adr] = self.target_qdd
            mujoco.mj_mulM(self.m, d, self._tau, self._qacc)
            d.ctrl[arm.ff_act] = self._tau[arm.dof_adr]
        else:
            d.ctrl[arm.ff_act] = 0.0
        if self.push_dof is not None:
            on = self.args.push_at <= t_s < self.args.push_at + self.args.push_duration
            d.qfrc_applied[self.push_dof] = self.args.push_torque if on else 0.0
        mujoco.mj_step(self.m, d)
        effort = d.qfrc_actuator[arm.dof_adr]
        self.saturated += np.abs(effort) >= arm.torque_limit * (1 - 1e-9)
        self.steps += 1

    def measure(self, t_s):
        """The JointState of this step (None while the sample is dropped)."""
        arm, d = self.arm, self.d
        stamp = now_ns()
        self.sequence += 1
        q = d.qpos[arm.qpos_adr].copy()
        if self.first_command_step is not None:
            self.track_err.append(float(np.max(np.abs(q - self.target_q))))
        if self.args.noise > 0:
            q += np.array([self.rng.gauss(0.0, self.args.noise) for _ in range(arm.n)])
        s = wire.JointState()
        s.layout_version = wire.LAYOUT_VERSION
        s.joint_count = arm.n
        s.sequence = self.sequence
        s.stamp_ns = stamp
        s.valid = wire.VALID_POSITION | wire.VALID_VELOCITY | wire.VALID_EFFORT
        s.position[:arm.n] = q.tolist()
        s.velocity[:arm.n] = d.qvel[arm.dof_adr].tolist()
        s.effort[:arm.n] = d.qfrc_actuator[arm.dof_adr].tolist()
        if self.args.nan_after is not None and t_s >= self.args.nan_after:
            if not self.nan_started:
                self.nan_started = True
                print(f"rtik_sim: publishing NaN positions from sample {s.sequence} on", flush=True)
            s.position[0] = float("nan")
        if self.args.freeze_after is not None and t_s >= self.args.freeze_after:
            if self.frozen_sample is None:
                self.frozen_sample = s
                print(f"rtik_sim: freezing: publishing sample {s.sequence} from now on", flush=True)
            return self.frozen_sample
        if self.args.drop > 0 and self.rng.random() < self.args.drop:
            self.dropped += 1
            return None
        return s

    def publish_due(self, now):
        while self.pending and self.pending[0][0] <= now:
            _, s = self.pending.popleft()
            self.pub.send_copy(s)
            self.ready.notify()
            self.published += 1

    def run(self):
        args = self.args
        latency_ns = int(args.latency_ms * 1e6)
        duration_ns = None if args.duration is None else int(args.duration * 1e9)
        no_command_warn_ns = int(1e9)
        tighten_timer_slack()
        spin_ns = int(args.spin_us * 1000) if args.wake == "spin" else None
        t0 = now_ns() + PERIOD_NS
        k = 0
        while not self.stop:
            deadline = t0 + k * PERIOD_NS
            if spin_ns is None:
                sleep_until(deadline)
            else:
                spin_until(deadline, spin_ns)
            woke = now_ns()
            if woke >= deadline:
                # also the last wake-up, when a signal came meanwhile: a
                # simulator held off its CPU until it was stopped woke late
                self.lateness.append(woke - deadline)
            if self.stop:
                break
            if woke < deadline:    # a signal cut the sleep short
                continue
            # catch up: one physics step per deadline passed (at most 10 a wake-up),
            # so simulated time keeps to the wall clock
            behind = (woke - deadline) // PERIOD_NS
            if behind > 10:
                skip = behind - 10
                self.missed += skip
                k += skip
                behind = 10
            if self.model_sub is not None:
                self.check_controller_model()
            self.take_commands()
            self.watch_commands()
            for _ in range(behind + 1):
                t_s = (k + 1) * PERIOD_NS / 1e9
                self.physics_step(t_s)
                k += 1
            self.missed += behind
            s = self.measure(t_s)
            if s is not None:
                self.pending.append((s.stamp_ns + latency_ns, s))
            self.publish_due(now_ns())
            self.step_cost.append(now_ns() - woke)
            elapsed = k * PERIOD_NS
            if self.first_command_step is None and elapsed >= no_command_warn_ns:
                self._warn_once("nocmd", f"no JointCommand on {args.instance}/command after 1 s: "
                                f"is `rtik-controller run --instance {args.instance}` running "
                                f"(with this model)? holding the start posture")
                if args.require_controller is not None and elapsed >= args.require_controller * 1e9:
                    raise SimError(f"no JointCommand on {args.instance}/command within "
                                   f"{args.require_controller} s (--require-controller): start "
                                   f"`rtik-controller run --instance {args.instance}` first")
            if duration_ns is not None and elapsed >= duration_ns:
                break

    def report(self):
        arm = self.arm
        q = self.d.qpos[arm.qpos_adr]
        track = self.track_err
        rep = {
            "model": arm.name,
            "source": arm.source,
            "instance": self.args.instance,
            "joints": arm.joint_names,
            "steps": self.steps,
            "simulated_s": self.steps * PERIOD_NS / 1e9,
            "wake": self.args.wake,
            "spin_us": self.args.spin_us if self.args.wake == "spin" else None,
            "scheduling": scheduling(),
            "wakeups": len(self.lateness),
            "missed_deadlines": self.missed,
            "lateness": percentiles(self.lateness),
            "step_cost": percentiles(self.step_cost),
            "torque_limit_nm": arm.torque_limit.tolist(),
            "saturated_steps": dict(zip(arm.joint_names, self.saturated.tolist())),
            "controller_model": self.controller_model,
            "commands_received": self.commands,
            "commands_ignored": self.commands_bad,
            "commands_refused": self.commands_refused,
            "reflex_brakes": self.reflexes,
            "last_command_state": (None if self.last_command_state is None
                                   else wire.STATE_NAMES.get(self.last_command_state,
                                                             self.last_command_state)),
            "states_published": self.published,
            "states_dropped": self.dropped,
            "states_pending_at_exit": len(self.pending),
            "tracking_error_rad": ({
                "p50": float(np.percentile(track, 50)), "p99": float(np.percentile(track, 99)),
                "max": float(np.max(track)), "last": track[-1]} if track else None),
            "final_position_rad": q.tolist(),
            "final_target_rad": self.target_q.tolist(),
        }
        return rep


def build_parser():
    ap = argparse.ArgumentParser(
        prog="rtik_sim.py", description="A MuJoCo-simulated arm as rtik's robot driver: "
        "subscribes <instance>/command, publishes <instance>/joint_state at 1 kHz (docs/sim.md).")
    ap.add_argument("--instance", default="rtik", help="the controller's instance (default rtik)")
    ap.add_argument("--model", default="seed",
                    help="`seed` (models/seed-arm.xml), an MJCF .xml with actuators, or a .urdf")
    ap.add_argument("--tip-link", help="a URDF's tip link (default: its one leaf), as the controller's")
    ap.add_argument("--start", default="home",
                    help="home, ready, or Q1,...,Qn in degrees (default home, as the controller)")
    ap.add_argument("--duration", type=float, help="stop after this many simulated seconds")
    ap.add_argument("--latency-ms", type=float, default=0.0, help="publish each state this much later")
    ap.add_argument("--drop", type=float, default=0.0, help="drop this fraction of states (seeded)")
    ap.add_argument("--freeze-after", type=float, help="after this many seconds publish the same sample")
    ap.add_argument("--accept-within", type=float, default=0.05,
                    help="refuse a command further than this (rad) from both the measured "
                         "posture and the last command taken, as a real arm does (default 0.05)")
    ap.add_argument("--nan-after", type=float,
                    help="after this many seconds publish NaN as the first joint's position")
    ap.add_argument("--noise", type=float, default=0.0, help="gaussian noise on positions, RAD (std dev)")
    ap.add_argument("--push-at", type=float, help="apply an external torque from this time (s)")
    ap.add_argument("--push-torque", type=float, default=0.0, help="the push, N m")
    ap.add_argument("--push-joint", default="2", help="the joint pushed: name or number (default 2)")
    ap.add_argument("--push-duration", type=float, default=0.2, help="how long the push lasts, s")
    ap.add_argument("--gravcomp", choices=["on", "off"], default="on",
                    help="the motors carry the arm's weight (on, default) or plain PD (off)")
    ap.add_argument("--feedforward", choices=["on", "off"], default="on",
                    help="add the inertia feed-forward M(q) qddot of the command (on, default)")
    ap.add_argument("--command-timeout-ms", type=float, default=20.0,
                    help="brake to rest within the limits when no command came for this long "
                         "while following one (the communication reflex; default 20 ms)")
    ap.add_argument("--priority", type=int, default=0,
                    help="run the step loop at this SCHED_FIFO priority (1-99), as a robot "
                         "driver does; 0 (default) keeps normal scheduling. Refused (no "
                         "CAP_SYS_NICE or rtprio limit): said once, and it goes on")
    ap.add_argument("--wake", choices=["sleep", "spin"], default="sleep",
                    help="how each deadline is waited for: sleep (clock_nanosleep to it; the "
                         "default) or spin (sleep to --spin-us before it, then poll the clock)")
    ap.add_argument("--spin-us", type=float, default=200.0,
                    help="with --wake spin: how long before each deadline to start polling, "
                         "us (default 200)")
    ap.add_argument("--seed", type=int, default=1, help="random seed for --drop and --noise")
    ap.add_argument("--require-controller", type=float, metavar="SECONDS",
                    help="exit 2 when no command came within this time")
    ap.add_argument("--json-out", help="write the report as JSON to this file")
    return ap


def check_args(args):
    wire.check_instance(args.instance)
    bad = []
    if args.duration is not None and not args.duration > 0:
        bad.append("--duration must be above 0")
    if not (math.isfinite(args.latency_ms) and 0 <= args.latency_ms <= 10_000):
        bad.append("--latency-ms must be from 0 to 10000")
    if not 0 <= args.drop < 1:
        bad.append("--drop is a fraction from 0 to below 1")
    if args.freeze_after is not None and not args.freeze_after >= 0:
        bad.append("--freeze-after must be 0 or more seconds")
    if not (math.isfinite(args.accept_within) and args.accept_within > 0):
        bad.append("--accept-within must be above 0 rad")
    if args.nan_after is not None and not args.nan_after >= 0:
        bad.append("--nan-after must be 0 or more seconds")
    if not (math.isfinite(args.command_timeout_ms) and 1 <= args.command_timeout_ms <= 10_000):
        bad.append("--command-timeout-ms must be from 1 to 10000")
    if not 0 <= args.priority <= 99:
        bad.append("--priority is 0 (normal scheduling) or a SCHED_FIFO priority from 1 to 99")
    if not (math.isfinite(args.spin_us) and 0 <= args.spin_us < PERIOD_NS / 1000):
        bad.append("--spin-us must be from 0 to below the 1000 us period")
    if not (math.isfinite(args.noise) and args.noise >= 0):
        bad.append("--noise must be 0 or more radians")
    if args.push_at is not None:
        if not args.push_at >= 0:
            bad.append("--push-at must be 0 or more seconds")
        if not (math.isfinite(args.push_torque) and args.push_torque != 0):
            bad.append("--push-at needs a non-zero --push-torque (N m)")
        if not args.push_duration > 0:
            bad.append("--push-duration must be above 0")
    elif args.push_torque != 0:
        bad.append("--push-torque needs --push-at")
    if bad:
        raise SimError("; ".join(bad))


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        check_args(args)
        arm = load_arm(args.model, args.tip_link)
        sim = Sim(args, arm)
        sim.open_ports()
    except (SimError, ValueError, RuntimeError) as e:
        print(f"rtik_sim: {e}", file=sys.stderr)
        return 2

    apply_priority(args.priority)

    def on_signal(signum, _frame):
        sim.stop = True
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    print(f"rtik_sim: {arm.name} ({arm.n} joints: {', '.join(arm.joint_names)}) from {arm.source}; "
          f"publishing {args.instance}/joint_state at 1 kHz, subscribed to {args.instance}/command",
          flush=True)
    code = 0
    try:
        sim.run()
    except SimError as e:
        print(f"rtik_sim: {e}", file=sys.stderr)
        code = 2
    rep = sim.report()
    print_report(rep)
    sys.stdout.flush()
    if args.json_out:
        with open(args.json_out, "w") as f:
            json.dump(rep, f, indent=2)
            f.write("\n")
    return code


if __name__ == "__main__":
    sys.exit(main())
