"""A small client of one rtik controller instance over iceoryx2 (docs/python.md).

`connect()` opens an iceoryx2 node (its signal handling off), subscribes to the
instance's commands, status and model, opens a target publisher (unless it only
observes), and waits for the controller. The send helpers number every target from
the controller's last served sequence plus one and stamp it with this client's id;
`wait_for()` watches commands and status for a state and raises `Rejected` at once
when the controller refuses one of this client's targets.
"""

import itertools
import math
import os
import time
from dataclasses import dataclass, field

from . import wire
from .wire import (DEFAULT_INSTANCE, LAYOUT_VERSION, MAX_TIMEOUT_NS,
                   SERVICES, Frame, JointCommand, JointKind, Kind, ModelInfo,
                   RejectReason, State, Status, Target, Task)

# Connections made by this process: the low half of each client id.
_CONNECTIONS = itertools.count(1)
_POLL_S = 0.0005

#: What to do about each reject reason (docs/protocol.md, "Reject reason").
REJECT_ADVICE = {
    RejectReason.NONE: "nothing rejected",
    RejectReason.LAYOUT_VERSION: "the target's layout_version is not the controller's: use matching rtik versions",
    RejectReason.UNKNOWN_TASK: "task is not 0 (position) or 1 (pose)",
    RejectReason.NON_FINITE: "a NaN or infinite number in a field the kind uses: send finite values",
    RejectReason.NON_UNIT_QUATERNION: "the orientation (w, x, y, z) must be a unit quaternion (norm within 1e-6 of 1)",
    RejectReason.OUT_OF_RANGE: "a coordinate, joint value or velocity above 1e9 in magnitude",
    RejectReason.BAD_SPEED: "max_speed must be 0 (the controller's) or from 1e-6 to 1e9",
    RejectReason.UNSUPPORTED_TASK: "a pose goal needs the `lm` method: the controller runs a position-only one",
    RejectReason.UNKNOWN_KIND: "kind is not a command kind",
    RejectReason.UNKNOWN_FRAME: "frame must be base or tool",
    RejectReason.JOINT_COUNT: "give one value per joint of the model",
    RejectReason.JOINT_LIMIT: "a joint outside the model's position limits (client.model.lower/upper)",
    RejectReason.BAD_TIMEOUT: "a twist or jog timeout must be at most 1 s",
    RejectReason.BAD_OVERRIDE: "the speed override must be from 0 to 1",
    RejectReason.HALTED: "the controller is halted: send resume() first",
    RejectReason.FAULTED: "the controller is in fault: send reset() once the driver publishes valid joint states",
    RejectReason.NO_STATE: "no fresh valid joint state: start the robot driver",
    RejectReason.NO_SEQUENCE: "sequence 0 means none: number targets from 1",
    RejectReason.CANNOT_STOP: "the measured state cannot be brought to rest within the limits: bring the arm inside them, then reset()",
    RejectReason.UNREACHABLE: "the mirror reaches no serving bridge, so the target was not sent: check the serving bridge, the network and the access list",
}


class RtikError(Exception):
    """Every error of this package's client; its message says what to do."""


class NoController(RtikError):
    """No controller serves the instance (nothing within the connect timeout)."""


class LayoutMismatch(RtikError):
    """The controller speaks another wire layout version."""


class PortError(RtikError):
    """A service or port could not be opened (slots taken, another type or version)."""


#: Where iceoryx2 keeps shared memory, and about how much a client maps there
#: (measured with the Rust client: 0.3 MB; a margin on top).
SHM_PATH = "/dev/shm"
CLIENT_SHM_BYTES = 1024 * 1024


def check_shm_room(needed: int, who: str, path: str = SHM_PATH) -> None:
    """Raises PortError when `path` has less than `needed` bytes free: mapping the
    services there would succeed and the first write kill the process (SIGBUS)."""
    try:
        st = os.statvfs(path)
    except OSError:
        return
    free = st.f_bavail * st.f_frsize
    if free < needed:
        raise PortError(
            f"{path} has {free / 2**20:.1f} MiB free, and {who} maps about "
            f"{needed / 2**20:.1f} MiB there (its services' shared memory): stop programs "
            f"that use it (other rtik instances included), or give it more room (in a "
            f"container: `docker run --shm-size=256m`); never delete its iox2_* files by hand")


class ControllerGone(RtikError):
    """The controller went silent: no command or status for the heartbeat time."""


class Rejected(RtikError):
    """The controller rejected one of this client's targets."""

    def __init__(self, message, sequence, client_id, reason, status):
        super().__init__(message)
        self.sequence, self.client_id, self.reason, self.status = sequence, client_id, reason, status


class Unreachable(RtikError):
    """A goal ended `unreachable`: the controller holds at the nearest point."""

    def __init__(self, message, sequence, command):
        super().__init__(message)
        self.sequence, self.command = sequence, command


class WaitTimeout(RtikError):
    """`wait_for` saw no sample with the state asked for within its timeout."""

    def __init__(self, message, status, command):
        super().__init__(message)
        self.status, self.command = status, command


def now_ns() -> int:
    """CLOCK_MONOTONIC now, ns: the clock of every timestamp on the wire."""
    return time.clock_gettime_ns(time.CLOCK_MONOTONIC)


@dataclass(frozen=True)
class Model:
    """The controller's model, from its `ModelInfo` (per-joint tuples of `joint_count`)."""
    name: str
    joint_count: int
    joint_names: tuple
    kinds: tuple
    lower: tuple
    upper: tuple
    ready: tuple
    max_velocity: tuple
    max_acceleration: tuple
    max_jerk: tuple
    command_max_velocity: tuple
    command_max_acceleration: tuple
    command_max_jerk: tuple
    reach: float
    hash: int
    info: ModelInfo = field(repr=False, compare=False)

    @classmethod
    def from_wire(cls, m: ModelInfo) -> "Model":
        n = m.joint_count
        per = lambda a: tuple(float(x) for x in a[:n])  # noqa: E731
        return cls(
            name=wire._text(m.name), joint_count=n,
            joint_names=tuple(wire._text(m.joint_names[i]) for i in range(n)),
            kinds=tuple(JointKind(k) for k in m.kinds[:n]),
            lower=per(m.lower), upper=per(m.upper), ready=per(m.ready),
            max_velocity=per(m.max_velocity), max_acceleration=per(m.max_acceleration),
            max_jerk=per(m.max_jerk), command_max_velocity=per(m.command_max_velocity),
            command_max_acceleration=per(m.command_max_acceleration),
            command_max_jerk=per(m.command_max_jerk), reach=float(m.reach), hash=int(m.hash),
            info=m.copy())


def _iox2():
    try:
        import iceoryx2
    except ImportError as e:
        raise RtikError(f"{e}: the rtik package needs iceoryx2=={wire.ICEORYX2_VERSION} "
                        f"(pip install iceoryx2=={wire.ICEORYX2_VERSION}, or python/setup.sh)") from e
    return iceoryx2


def _advice(error: Exception) -> str:
    text = f"{type(error).__name__} {error}"
    for key, what in [
        ("IncompatibleTypes", "it carries another payload type or layout version: a process of "
                              "another rtik version uses this instance; use the same rtik version "
                              "or another instance"),
        ("VersionMismatch", f"it was made by another iceoryx2 version: every process must use "
                            f"iceoryx2 {wire.ICEORYX2_VERSION}"),
        ("InsufficientPermissions", "it belongs to another user: run as the user who started "
                                    "the controller"),
        ("ExceedsMaxNumberOfNodes", f"too many processes use it (at most {wire.MAX_NODES}); if "
                                    f"some died, their resources are cleaned when a new node "
                                    f"starts: retry"),
        ("DoesNotSupport", "it exists with other QoS: a process not built on rtik's contract "
                           "made it; stop it or use another instance"),
        ("IncompatibleOverflowBehavior", "it exists with other QoS: a process not built on "
                                         "rtik's contract made it; stop it or use another instance"),
    ]:
        if key in text:
            return what
    return "see the iceoryx2 error; retry, or check /dev/shm and /tmp/iceoryx2"


class Client:
    """One connection to a controller instance; make it with `rtik.connect()`."""

    def __init__(self, instance: str = DEFAULT_INSTANCE, timeout: float = 2.0,
                 observe: bool = False, heartbeat: float = 2.0):
        wire.check_instance(instance)
        for name, v in (("timeout", timeout), ("heartbeat", heartbeat)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive number of seconds, not {v!r}")
        iox2 = _iox2()
        iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
        self.instance = instance
        self.heartbeat = float(heartbeat)
        self.observe = observe
        #: This client's id, in every target it sends: pid << 32 | connection number.
        self.client_id = (os.getpid() << 32) | next(_CONNECTIONS)
        #: The last JointCommand and Status received (None before the first).
        self.last_command = None
        self.last_status = None
        self.model = None
        self._publisher = None
        self._halt_publisher = None
        self._subs = {}
        self._sent = {}       # sequence -> (kind, send_ns)
        self._rejected = {}   # sequence -> Status that named it
        self._next_sequence = 1
        self._last_heard = time.monotonic()
        check_shm_room(CLIENT_SHM_BYTES, "a client")
        try:
            self._node = (iox2.NodeBuilder.new()
                          .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
                          .create(iox2.ServiceType.Ipc))
        except Exception as e:
            raise PortError(f"cannot create an iceoryx2 node ({e!r}): check that /dev/shm and "
                            f"/tmp/iceoryx2 are writable by this user") from e
        try:
            for which in (wire.COMMAND, wire.STATUS, wire.MODEL):
                self._subs[which] = self._subscriber(which)
            if not observe:
                self._publisher = self._target_publisher(wire.TARGET)
                self._halt_publisher = self._target_publisher(wire.HALT)
            self._wait_for_controller(float(timeout))
        except BaseException:
            self.close()
            raise

    # -- ports ---------------------------------------------------------------
    def _service(self, which):
        _iox2()
        name = wire.service_name(self.instance, which)
        try:
            return wire.open_service(self._node, self.instance, which)
        except Exception as e:  # iceoryx2 raises its own exception types
            raise PortError(f"cannot open iceoryx2 service `{name}`: {_advice(e)} ({e!r})") from e

    def _subscriber(self, which):
        name = wire.service_name(self.instance, which)
        q = SERVICES[which][1]
        try:
            return self._service(which).subscriber_builder().buffer_size(q.subscriber_buffer).create()
        except PortError:
            raise
        except Exception as e:
            if "ExceedsMaxSupportedSubscribers" in f"{type(e).__name__} {e}":
                raise PortError(
                    f"`{name}` (instance `{self.instance}`) has all its {q.max_subscribers} "
                    f"subscriber slots taken: stop a monitor, recorder or client that listens "
                    f"there, or use another instance; a client that died is cleaned up within "
                    f"a second, then retry") from e
            raise PortError(f"cannot subscribe to `{name}` ({e!r}): check /dev/shm space and "
                            f"permissions") from e

    def _target_publisher(self, which):
        name = wire.service_name(self.instance, which)
        q = SERVICES[which][1]
        try:
            return self._service(which).publisher_builder().create()
        except PortError:
            raise
        except Exception as e:
            if "ExceedsMaxSupportedPublishers" in f"{type(e).__name__} {e}":
                raise PortError(
                    f"`{name}` (instance `{self.instance}`) has all its {q.max_publishers} "
                    f"publisher slots taken: stop a client that publishes there (a process "
                    f"that only watches should connect with observe=True), or use another "
                    f"instance; a client that died is cleaned up within a second, then "
                    f"retry") from e
            raise PortError(f"cannot create a publisher on `{name}` ({e!r}): check /dev/shm "
                            f"space and permissions") from e

    def _wait_for_controller(self, timeout: float):
        start = f"start one with `rtik-controller run --instance {self.instance}`"
        end = time.monotonic() + timeout
        alive = False
        while time.monotonic() < end:
            for c in self._drain(wire.COMMAND):
                alive = True
            for s in self._drain(wire.STATUS):
                # Under feedback `state` a waiting controller publishes status only.
                alive = alive or s.state == State.WAITING
            if self.model is None:
                for m in self._drain(wire.MODEL):
                    if m.hash != m.compute_hash():
                        raise RtikError(f"the model on instance `{self.instance}` fails its hash "
                                        f"check: a corrupted or foreign payload; {start} of "
                                        f"this version")
                    self.model = Model.from_wire(m)
            if alive and self.model is not None and self.last_status is not None:
                self._next_sequence = max(1, self.last_status.target_sequence + 1)
                self._last_heard = time.monotonic()
                return
            time.sleep(_POLL_S)
        if not alive:
            raise NoController(f"no controller is running on instance `{self.instance}` (no "
                               f"JointCommand within {timeout:g} s): {start}")
        if self.model is None:
            raise NoController(f"the controller on instance `{self.instance}` announced no model "
                               f"within {timeout:g} s: it is not an rtik controller of layout "
                               f"{LAYOUT_VERSION}; {start} from the same rtik version")
        raise NoController(f"commands come on instance `{self.instance}` but no Status within "
                           f"{timeout:g} s: the publisher is not an rtik controller of layout "
                           f"{LAYOUT_VERSION}; {start}")

    def _drain(self, which):
        """Every sample waiting on `which`, as owned copies; checks the layout version."""
        sub = self._subs.get(which)
        if sub is None:
            raise RtikError(f"the client of instance `{self.instance}` is closed: connect again")
        payload = SERVICES[which][0]
        while True:
            sample = sub.receive()
            if sample is None:
                return
            p = payload.from_buffer_copy(sample.payload().contents)
            del sample
            if p.layout_version != LAYOUT_VERSION:
                raise LayoutMismatch(
                    f"the controller on instance `{self.instance}` uses payload layout "
                    f"{p.layout_version} ({payload.type_name()}), this package {LAYOUT_VERSION}: "
                    f"use matching rtik versions (pip install ./python from the controller's "
                    f"checkout)")
            if which == wire.COMMAND:
                self.last_command = p
                self._last_heard = time.monotonic()
            elif which == wire.STATUS:
                self.last_status = p
                self._last_heard = time.monotonic()
                if p.rejected_client_id == self.client_id and p.rejected_sequence:
                    self._rejected.setdefault(p.rejected_sequence, p)
            yield p

    def _check_alive(self):
        silent = time.monotonic() - self._last_heard
        if silent > self.heartbeat:
            raise ControllerGone(
                f"the controller on instance `{self.instance}` went silent: no command or "
                f"status for {silent:.1f} s (heartbeat {self.heartbeat:g} s); it crashed or was "
                f"stopped: start it again with `rtik-controller run --instance {self.instance}`")

    # -- receiving -----------------------------------------------------------
    def poll(self):
        """Takes every waiting command and status; returns (commands, statuses)."""
        return list(self._drain(wire.COMMAND)), list(self._drain(wire.STATUS))

    def commands(self, timeout=None):
        """Yields every JointCommand as it comes (the controller publishes one a tick),
        until `timeout` seconds have passed (None: for ever). Raises ControllerGone when
        the controller goes silent."""
        end = None if timeout is None else time.monotonic() + timeout
        while end is None or time.monotonic() < end:
            got = False
            for c in self._drain(wire.COMMAND):
                got = True
                yield c
            for _ in self._drain(wire.STATUS):
                pass
            if not got:
                self._check_alive()
                time.sleep(_POLL_S)

    def status(self, timeout=None):
        """Yields every Status as it comes (about 10 Hz, on every state change and every
        rejection), until `timeout` seconds have passed (None: for ever)."""
        end = None if timeout is None else time.monotonic() + timeout
        while end is None or time.monotonic() < end:
            got = False
            for s in self._drain(wire.STATUS):
                got = True
                yield s
            for _ in self._drain(wire.COMMAND):
                pass
            if not got:
                self._check_alive()
                time.sleep(_POLL_S)

    @property
    def state(self):
        """The controller's state in the last command or status received (newest)."""
        c, s = self.last_command, self.last_status
        if c is None and s is None:
            return None
        if s is None or (c is not None and c.publish_ns >= s.time_ns):
            return State(c.state)
        return State(s.state)

    def rejection(self, sequence: int):
        """The Status that named this client's target `sequence` as rejected, or None."""
        self.poll()
        return self._rejected.get(sequence)

    def wait_for(self, state, sequence=None, timeout: float = 10.0):
        """Waits until a JointCommand or Status published after target `sequence` was
        sent shows `state` (a State or its name) and, when `sequence` is a motion (goal,
        joints, twist, jog), serves it. Returns that sample. Raises `Rejected` at once
        when the controller rejects target `sequence` of this client, `Unreachable`
        when it is a goal that ended unreachable while `converged` was asked for,
        `WaitTimeout` after `timeout` seconds (a hang guard: its message has the last
        Status), `ControllerGone` when the controller goes silent."""
        state = State.parse(state)
        sent_ns, motion = 0, False
        end = time.monotonic() + timeout
        if sequence is not None:
            kind, sent_ns, _ = self._sent_target(sequence)
            motion = kind in (Kind.GOAL, Kind.JOINTS, Kind.TWIST, Kind.JOG)
            if not motion:
                # halt, resume, override, reset: no command names them; the
                # controller has taken it (or rejected it) first
                taken = self.confirm(sequence, timeout)
                if taken.state == state:
                    return taken
                sent_ns = getattr(taken, "publish_ns", None) or taken.time_ns
        while True:
            for c in self._drain(wire.COMMAND):
                if c.publish_ns < sent_ns or (motion and not self._serves(c, sequence)):
                    continue
                if c.state == state:
                    return c
                if (motion and state == State.CONVERGED and c.state == State.UNREACHABLE):
                    raise Unreachable(
                        f"target {sequence} of client {self.client_id:#x} on instance "
                        f"`{self.instance}` is unreachable: the controller holds at tip "
                        f"{list(c.tip)}, {c.position_error:.3g} from it", sequence, c)
            for s in self._drain(wire.STATUS):
                if s.time_ns < sent_ns or (motion and not self._serves(s, sequence)):
                    continue
                if s.state == state:
                    return s
            if sequence is not None:
                self._raise_if_rejected(sequence)
            if time.monotonic() >= end:
                raise WaitTimeout(self._timeout_message(state, sequence, timeout),
                                  self.last_status, self.last_command)
            self._check_alive()
            time.sleep(_POLL_S)

    def _serves(self, p, sequence) -> bool:
        """Whether a JointCommand or Status serves this client's target `sequence`
        (sequence numbers are per sender: the client id says whose)."""
        return p.target_sequence == sequence and p.target_client_id == self.client_id

    def _sent_target(self, sequence):
        got = self._sent.get(sequence)
        if got is None:
            raise ValueError(f"target {sequence} was not sent by this client (client id "
                             f"{self.client_id:#x}): pass a sequence a send helper returned")
        return got

    def _raise_if_rejected(self, sequence):
        s = self._rejected.get(sequence)
        if s is None:
            return
        reason = RejectReason(s.last_reject_reason)
        raise Rejected(
            f"the controller on instance `{self.instance}` rejected target {sequence} of "
            f"client {self.client_id:#x} (this one): {reason} — {REJECT_ADVICE.get(reason, '')}",
            sequence, self.client_id, reason, s)

    def confirm(self, sequence: int, timeout: float = 10.0):
        """Waits until the controller has taken target `sequence` of this client and
        returns the first JointCommand after it (or the Status, while the controller is
        `waiting` and publishes no command); raises `Rejected` when it refused it.

        How it knows: a command whose tick's deadline is after the target was
        delivered comes from a tick that drained it; a rejection's Status goes out in
        that tick, before the next tick's command."""
        _, _, delivered_ns = self._sent_target(sequence)
        end = time.monotonic() + timeout
        first_tick = None
        while True:
            done = None
            for c in self._drain(wire.COMMAND):
                if c.deadline_ns > delivered_ns:
                    if first_tick is None:
                        first_tick = c.tick
                    elif c.tick > first_tick and done is None:
                        done = c
            for s in self._drain(wire.STATUS):
                period_ns = 1e9 / s.rate_hz if s.rate_hz > 0 else 1e6
                if (done is None and s.state == State.WAITING
                        and s.time_ns > delivered_ns + 3 * period_ns):
                    done = s
            self._raise_if_rejected(sequence)
            if done is not None:
                return done
            if time.monotonic() >= end:
                raise WaitTimeout(f"the controller on instance `{self.instance}` did not take "
                                  f"target {sequence} within {timeout:g} s; "
                                  + self._last_status_text(), self.last_status, self.last_command)
            self._check_alive()
            time.sleep(_POLL_S)

    def wait_converged(self, sequence: int, timeout: float = 30.0):
        """Waits for the JointCommand that shows goal (or joints) `sequence` converged;
        returns it. Raises as `wait_for` does."""
        return self.wait_for(State.CONVERGED, sequence, timeout)

    def _timeout_message(self, state, sequence, timeout):
        what = f"state {state}" + ("" if sequence is None else f" for target {sequence}")
        return (f"no command or status showed {what} within {timeout:g} s on instance "
                f"`{self.instance}`; " + self._last_status_text())

    def _last_status_text(self):
        s = self.last_status
        last = "no Status received" if s is None else f"last Status: {s.describe()}"
        if s is not None and s.rejected_sequence and s.rejected_client_id != self.client_id:
            last += " (another client's)"
        return f"{last} (this client is {self.client_id:#x})"

    # -- sending -------------------------------------------------------------
    def next_sequence(self) -> int:
        """The sequence the next target will take (never 0)."""
        return self._next_sequence

    def send(self, target: Target) -> int:
        """Sends `target` with this client's id; a `sequence` of 0 takes the next one,
        a zero `layout_version` and `send_time_ns` are filled in. Returns the sequence."""
        if self._publisher is None:
            if self.observe:
                raise RtikError("this client only observes (connect(observe=True)) and cannot "
                                "send: connect without observe=True to send targets")
            raise RtikError(f"the client of instance `{self.instance}` is closed: connect again")
        if target.sequence == 0:
            target.sequence = self._next_sequence
        self._next_sequence = max(self._next_sequence, target.sequence + 1)
        if target.layout_version == 0:
            target.layout_version = LAYOUT_VERSION
        if target.send_time_ns == 0:
            target.send_time_ns = now_ns()
        target.client_id = self.client_id
        self._publisher.send_copy(target)
        if target.kind in (Kind.HALT, Kind.RESUME):
            # A second copy: the controller takes it if a flood of targets after
            # this one overwrote the first in its buffer (docs/protocol.md).
            self._halt_publisher.send_copy(target)
        # send_copy returns once the sample is in the controller's queue
        delivered_ns = now_ns()
        try:
            kind = Kind(target.kind)
        except ValueError:
            kind = target.kind
        self._sent[target.sequence] = (kind, target.send_time_ns, delivered_ns)
        if len(self._sent) > 4096:
            for old in sorted(self._sent)[:1024]:
                del self._sent[old]
        return target.sequence

    def goal(self, position, orientation=None, max_speed: float = 0.0) -> int:
        """A tip goal: `position` (x, y, z) in the model's base frame and length unit;
        with `orientation` (unit quaternion w, x, y, z) a pose goal. `max_speed` 0: the
        controller's speed. Returns the sequence."""
        t = Target.of_kind(Kind.GOAL)
        t.position[:] = _numbers(position, 3, "position (x, y, z)")
        if orientation is not None:
            t.task = Task.POSE
            t.orientation[:] = _numbers(orientation, 4, "orientation (w, x, y, z)")
        t.max_speed = _number(max_speed, "max_speed")
        return self.send(t)

    def joints(self, q) -> int:
        """A joint-posture goal, one value per joint of the model. Returns the sequence."""
        t = Target.of_kind(Kind.JOINTS)
        self._set_joints(t, q, "q")
        return self.send(t)

    def twist(self, v, w=None, frame="base", timeout_s: float = 0.1) -> int:
        """One sample of a twist stream: tip linear velocity `v` (length units/s) and,
        for the pose task, angular velocity `w` (rad/s), in `frame` ("base" or "tool").
        Send the next within `timeout_s` (0: 100 ms; at most 1 s) or the arm ramps to
        rest. Returns the sequence."""
        t = Target.of_kind(Kind.TWIST)
        lin = _numbers(v, 3, "v (vx, vy, vz)")
        ang = [0.0, 0.0, 0.0] if w is None else _numbers(w, 3, "w (wx, wy, wz)")
        t.task = Task.POSITION if w is None else Task.POSE
        t.frame = Frame.parse(frame)
        t.twist[:] = lin + ang
        t.timeout_ns = _timeout_ns(timeout_s)
        return self.send(t)

    def jog(self, qdot, timeout_s: float = 0.1) -> int:
        """One sample of a jog stream: joint velocities per second, one per joint (above a
        joint's limit it is scaled down, keeping its direction). Returns the sequence."""
        t = Target.of_kind(Kind.JOG)
        self._set_joints(t, qdot, "qdot")
        t.timeout_ns = _timeout_ns(timeout_s)
        return self.send(t)

    def halt(self) -> int:
        """Brake within the limits and hold (`halted`) until `resume()`."""
        return self.send(Target.of_kind(Kind.HALT))

    def resume(self) -> int:
        """End a halt; an unfinished goal is taken up again."""
        return self.send(Target.of_kind(Kind.RESUME))

    def speed_override(self, factor: float) -> int:
        """Scale every motion's speed by `factor`, 0 to 1 (the controller rejects others)."""
        t = Target.of_kind(Kind.OVERRIDE)
        t.speed_override = _number(factor, "factor")
        return self.send(t)

    def reset(self) -> int:
        """Feedback `state`: clear a fault and go on from the measured posture. Under
        feedback `none` the controller takes it and changes nothing."""
        return self.send(Target.of_kind(Kind.RESET))

    def _set_joints(self, t, values, what):
        n = self.model.joint_count
        vals = _numbers(values, n, f"{what} (one value per joint of `{self.model.name}`: "
                                   f"{', '.join(self.model.joint_names)})")
        t.joint_count = n
        t.joints[:n] = vals

    # -- closing -------------------------------------------------------------
    def close(self):
        """Gives back the ports and the node (a second call does nothing)."""
        publishers = [p for p in (self._publisher, self._halt_publisher) if p]
        ports = list(self._subs.values()) + publishers
        self._subs, self._publisher, self._halt_publisher = {}, None, None
        for p in ports:
            try:
                p.delete()
            except Exception:
                pass
        self._node = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def __repr__(self):
        mode = "observer" if self.observe else "client"
        return f"<rtik {mode} of instance {self.instance!r}, id {self.client_id:#x}>"


def _number(v, what):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"{what} must be a number, not {v!r}")
    return float(v)


def _numbers(values, n, what):
    try:
        vals = [_number(v, what) for v in values]
    except TypeError:
        raise ValueError(f"{what}: give {n} numbers, not {values!r}") from None
    if len(vals) != n:
        raise ValueError(f"{what}: give {n} numbers, not {len(vals)}")
    return vals


def _timeout_ns(timeout_s):
    t = _number(timeout_s, "timeout_s")
    if not math.isfinite(t) or t < 0:
        raise ValueError(f"timeout_s must be from 0 (the controller's 100 ms) to "
                         f"{MAX_TIMEOUT_NS / 1e9:g} s, not {timeout_s!r}")
    return round(t * 1e9)


def connect(instance: str = DEFAULT_INSTANCE, timeout: float = 2.0, observe: bool = False,
            heartbeat: float = 2.0) -> Client:
    """Connects to the controller serving `instance`: waits up to `timeout` seconds for
    its first JointCommand (or a Status saying `waiting`: under feedback `state` no
    command goes out before the first joint state), its ModelInfo and a Status, or
    raises `NoController` (naming
    the instance and the command that starts a controller). `observe=True` opens
    subscribers only: no target publisher slot is taken and nothing can be sent.
    `heartbeat`: seconds of silence after which a wait raises `ControllerGone`."""
    return Client(instance, timeout, observe, heartbeat)
