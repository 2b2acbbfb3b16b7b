"""rtik's wire contract (docs/protocol.md; `LAYOUT_VERSION` below): the payloads as ctypes
structures (each with the iceoryx2 type name of its Rust twin), the enumerations as
`IntEnum`s, the limits, the service names and their QoS.

`python/tests/test_layout.py` parses docs/protocol.md and holds every size, field,
offset, type, enum value and QoS row here to it.
"""

import ctypes
import enum
from ctypes import c_double, c_uint8, c_uint32, c_uint64
from dataclasses import dataclass

#: Version of the byte layout of every payload; a receiver refuses another.
LAYOUT_VERSION = 16
#: Joint slots in the per-joint arrays; `joint_count` says how many are used.
MAX_JOINTS = 16
#: Bytes of `Status.model_name` and `ModelInfo.name` (UTF-8, NUL-padded).
MODEL_NAME_LEN = 32
#: Bytes of each of `ModelInfo.joint_names` (UTF-8, NUL-padded).
JOINT_NAME_LEN = 32
#: The iceoryx2 version every process must use (services refuse others).
ICEORYX2_VERSION = "0.10.0"
#: The instance prefix when none is given.
DEFAULT_INSTANCE = "rtik"

# Target limits (docs/protocol.md, "Target limits").
#: The smallest non-zero `max_speed` accepted, length units per second.
MIN_SPEED = 1e-6
#: A pose goal's quaternion norm may differ from 1 by at most this.
UNIT_QUATERNION_TOLERANCE = 1e-6
#: A coordinate or velocity beyond this is refused, whatever the model.
MAX_COORDINATE = 1e9
#: A twist or jog stream's dead-man time when its `timeout_ns` is 0, ns.
DEFAULT_TIMEOUT_NS = 100_000_000
#: The longest `timeout_ns` accepted, ns.
MAX_TIMEOUT_NS = 1_000_000_000

# JointState.valid bits.
STATE_POSITION = 1
STATE_VELOCITY = 2
STATE_EFFORT = 4


class _WireEnum(enum.IntEnum):
    """A `u32` enumeration of the payloads. `str()` is the documented name."""

    def __str__(self) -> str:
        return self.name.lower()

    @classmethod
    def parse(cls, value):
        """A member from itself, its value or its documented name (any case)."""
        if isinstance(value, cls):
            return value
        if isinstance(value, str):
            try:
                return cls[value.upper()]
            except KeyError:
                names = ", ".join(str(m) for m in cls)
                raise ValueError(f"unknown {cls.__name__} `{value}`: use one of {names}") from None
        return cls(value)

    @classmethod
    def name_of(cls, value: int) -> str:
        """The documented name of a wire value, or `unknown (N)` (another version)."""
        try:
            return str(cls(value))
        except ValueError:
            return f"unknown ({value})"


class State(_WireEnum):
    """Controller state, in `JointCommand.state` and `Status.state`."""
    HOLDING = 0
    TRACKING = 1
    CONVERGED = 2
    UNREACHABLE = 3
    STOPPED = 4
    HALTING = 5
    HALTED = 6
    WAITING = 7
    FAULT = 8


class Kind(_WireEnum):
    """Command kind, in `Target.kind`."""
    GOAL = 0
    JOINTS = 1
    TWIST = 2
    JOG = 3
    HALT = 4
    RESUME = 5
    OVERRIDE = 6
    RESET = 7


class Task(_WireEnum):
    """Which part of the tip pose a goal or twist concerns, in `Target.task`."""
    POSITION = 0
    POSE = 1


class Frame(_WireEnum):
    """The frame a twist is given in, in `Target.frame`."""
    BASE = 0
    TOOL = 1


class Mode(_WireEnum):
    """The kind of motion served, in `JointCommand.mode` and `Status.mode`."""
    IDLE = 0
    CARTESIAN = 1
    JOINT = 2
    TWIST = 3
    JOG = 4


class Slowing(_WireEnum):
    """Why the arm moves slower than asked, in `JointCommand.slowing` and `Status.slowing`."""
    NONE = 0
    LIMIT = 1
    SINGULARITY = 2
    OVERRIDE = 3
    HALT = 4
    TIMEOUT = 5
    COLLISION = 6


class ClosestKind(_WireEnum):
    """What the closest pair is, in `JointCommand.closest_kind` and `Status.closest_kind`."""
    NONE = 0
    SHAPE = 1
    OBSTACLE = 2


class RejectReason(_WireEnum):
    """Why the controller refused a target, in `Status.last_reject_reason`."""
    NONE = 0
    LAYOUT_VERSION = 1
    UNKNOWN_TASK = 2
    NON_FINITE = 3
    NON_UNIT_QUATERNION = 4
    OUT_OF_RANGE = 5
    BAD_SPEED = 6
    UNSUPPORTED_TASK = 7
    UNKNOWN_KIND = 8
    UNKNOWN_FRAME = 9
    JOINT_COUNT = 10
    JOINT_LIMIT = 11
    BAD_TIMEOUT = 12
    BAD_OVERRIDE = 13
    HALTED = 14
    FAULTED = 15
    NO_STATE = 16
    NO_SEQUENCE = 17
    CANNOT_STOP = 18
    UNREACHABLE = 19


class Feedback(_WireEnum):
    """Where the controller's joint state comes from, in `Status.feedback`."""
    NONE = 0
    STATE = 1


class Clock(_WireEnum):
    """What starts a tick, in `Status.clock`."""
    OWN = 0
    ROBOT = 1


class FaultReason(_WireEnum):
    """Why the watchdog put the controller in `fault`, in `Status.fault_reason`."""
    NONE = 0
    NO_STATE = 1
    DELAYED = 2
    DROPPED = 3
    FROZEN = 4
    STAMP_BACKWARDS = 5
    NON_FINITE = 6
    OUT_OF_LIMITS = 7
    DIVERGED = 8
    STAMP_AHEAD = 9
    STALL = 10
    CANNOT_STOP = 11


class JointKind(_WireEnum):
    """A joint's kind, in `ModelInfo.kinds`."""
    REVOLUTE = 0
    PRISMATIC = 1


#: Every enumeration with the heading of its table in docs/protocol.md.
ENUMS = {
    "Joint kind": JointKind,
    "Controller state": State,
    "Command kind": Kind,
    "Task": Task,
    "Frame": Frame,
    "Mode": Mode,
    "Slowing": Slowing,
    "Closest kind": ClosestKind,
    "Reject reason": RejectReason,
    "Feedback": Feedback,
    "Clock": Clock,
    "Fault reason": FaultReason,
}

F16 = c_double * MAX_JOINTS


def _text(field) -> str:
    return bytes(field).split(b"\0", 1)[0].decode("utf-8", "replace")


class _Payload(ctypes.Structure):
    def copy(self):
        """A copy that owns its bytes (a received sample's memory goes back to iceoryx2)."""
        return type(self).from_buffer_copy(self)

    def __repr__(self) -> str:
        fields = ", ".join(f"{f}={_show(getattr(self, f))}" for f, _ in self._fields_[:6])
        return f"{type(self).__name__}({fields}, ...)"


def _show(v):
    if isinstance(v, ctypes.Array):
        return list(v)[:4]
    return v


class Target(_Payload):
    """`rtik::Target`, 304 bytes, alignment 8: a command to the controller, sent on
    `<instance>/target`. Fields a kind does not use are ignored (send them zero)."""
    _fields_ = [
        ("layout_version", c_uint32),
        ("task", c_uint32),
        ("sequence", c_uint64),
        ("send_time_ns", c_uint64),
        ("position", c_double * 3),
        ("orientation", c_double * 4),
        ("max_speed", c_double),
        ("kind", c_uint32),
        ("frame", c_uint32),
        ("joint_count", c_uint32),
        ("reserved", c_uint32),
        ("joints", F16),
        ("twist", c_double * 6),
        ("timeout_ns", c_uint64),
        ("speed_override", c_double),
        ("client_id", c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        return "rtik::Target"

    @classmethod
    def of_kind(cls, kind, sequence: int = 0, send_time_ns: int = 0) -> "Target":
        """A target of `kind` with every other field zero and the identity orientation."""
        t = cls()
        t.layout_version = LAYOUT_VERSION
        t.kind = int(Kind.parse(kind))
        t.sequence = sequence
        t.send_time_ns = send_time_ns
        t.orientation[:] = [1.0, 0.0, 0.0, 0.0]
        return t


class JointCommand(_Payload):
    """`rtik::JointCommand`, 544 bytes, alignment 8: the controller's command of one
    tick, on `<instance>/command`."""
    _fields_ = [
        ("layout_version", c_uint32),
        ("state", c_uint32),
        ("tick", c_uint64),
        ("deadline_ns", c_uint64),
        ("publish_ns", c_uint64),
        ("target_sequence", c_uint64),
        ("target_send_ns", c_uint64),
        ("joint_count", c_uint32),
        ("reserved", c_uint32),
        ("q", F16),
        ("qdot", F16),
        ("position_error", c_double),
        ("orientation_error", c_double),
        ("sigma_min", c_double),
        ("tip", c_double * 3),
        ("qddot", F16),
        ("trajectory_time_ns", c_uint64),
        ("mode", c_uint32),
        ("slowing", c_uint32),
        ("speed_override", c_double),
        ("wake_ns", c_uint64),
        ("targets_taken", c_uint64),
        ("states_taken", c_uint64),
        ("target_client_id", c_uint64),
        ("closest_distance", c_double),
        ("closest_shape", c_uint32),
        ("closest_other", c_uint32),
        ("closest_kind", c_uint32),
        ("reserved_closest", c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        return "rtik::JointCommand"

    def joints(self):
        """The used entries of `q`."""
        return list(self.q[: self.joint_count])


class Percentiles(_Payload):
    """`rtik::Percentiles`, 32 bytes, alignment 8."""
    _fields_ = [
        ("p50_ns", c_uint64),
        ("p99_ns", c_uint64),
        ("p999_ns", c_uint64),
        ("max_ns", c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        return "rtik::Percentiles"


class Status(_Payload):
    """`rtik::Status`, 448 bytes, alignment 8: the controller's health, on
    `<instance>/status` at about 10 Hz, on every state change and every rejection."""
    _fields_ = [
        ("layout_version", c_uint32),
        ("state", c_uint32),
        ("pid", c_uint32),
        ("joint_count", c_uint32),
        ("sequence", c_uint64),
        ("time_ns", c_uint64),
        ("rate_hz", c_double),
        ("ticks", c_uint64),
        ("overruns", c_uint64),
        ("targets_received", c_uint64),
        ("targets_rejected", c_uint64),
        ("targets_superseded", c_uint64),
        ("last_reject_reason", c_uint32),
        ("stale", c_uint32),
        ("target_sequence", c_uint64),
        ("lateness", Percentiles),
        ("lateness_interval", Percentiles),
        ("compute", Percentiles),
        ("compute_interval", Percentiles),
        ("loop_allocations", c_uint64),
        ("transport_allocations", c_uint64),
        ("target_age_ns", c_uint64),
        ("model_name", c_uint8 * MODEL_NAME_LEN),
        ("system_allocations", c_uint64),
        ("pool_high_water_bytes", c_uint64),
        ("mode", c_uint32),
        ("slowing", c_uint32),
        ("speed_override", c_double),
        ("requested_override", c_double),
        ("halts", c_uint64),
        ("stream_timeouts", c_uint64),
        ("states_received", c_uint64),
        ("states_rejected", c_uint64),
        ("state_age_ns", c_uint64),
        ("state_error", c_double),
        ("feedback", c_uint32),
        ("clock", c_uint32),
        ("fault_reason", c_uint32),
        ("reserved", c_uint32),
        ("faults", c_uint64),
        ("resets", c_uint64),
        ("states_missed", c_uint64),
        ("state_sequence", c_uint64),
        ("state_delay_ns", c_uint64),
        ("target_client_id", c_uint64),
        ("rejected_client_id", c_uint64),
        ("rejected_sequence", c_uint64),
        ("stalls", c_uint64),
        ("targets_lost", c_uint64),
        ("halts_recovered", c_uint64),
        ("wakeups_ignored", c_uint64),
        ("closest_distance", c_double),
        ("stop_distance", c_double),
        ("collision_stops", c_uint64),
        ("scene_version", c_uint64),
        ("closest_shape", c_uint32),
        ("closest_other", c_uint32),
        ("closest_kind", c_uint32),
        ("collision_shapes", c_uint32),
        ("obstacles", c_uint32),
        ("reserved_collision", c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        return "rtik::Status"

    def model(self) -> str:
        """The model name as text."""
        return _text(self.model_name)

    def describe(self) -> str:
        """One line: the state, the target served and the last rejection, by name."""
        line = (f"state {State.name_of(self.state)}, serving target {self.target_sequence} "
                f"(client {self.target_client_id:#x})")
        if self.rejected_sequence:
            line += (f"; last rejected: target {self.rejected_sequence} of client "
                     f"{self.rejected_client_id:#x}, "
                     f"{RejectReason.name_of(self.last_reject_reason)}")
        else:
            line += "; none rejected"
        if self.state == State.FAULT:
            line += f"; fault {FaultReason.name_of(self.fault_reason)}"
        return line


class ModelInfo(_Payload):
    """`rtik::ModelInfo`, 4032 bytes, alignment 8: the controller's model, on
    `<instance>/model` once at start (history 1)."""
    _fields_ = [
        ("layout_version", c_uint32),
        ("joint_count", c_uint32),
        ("name", c_uint8 * MODEL_NAME_LEN),
        ("hash", c_uint64),
        ("reach", c_double),
        ("base", c_double * 12),
        ("tool", c_double * 12),
        ("joint_names", (c_uint8 * JOINT_NAME_LEN) * MAX_JOINTS),
        ("kinds", c_uint32 * MAX_JOINTS),
        ("origins", (c_double * 12) * MAX_JOINTS),
        ("axes", (c_double * 3) * MAX_JOINTS),
        ("offsets", F16),
        ("lower", F16),
        ("upper", F16),
        ("max_velocity", F16),
        ("ready", F16),
        ("max_acceleration", F16),
        ("max_jerk", F16),
        ("command_max_velocity", F16),
        ("command_max_acceleration", F16),
        ("command_max_jerk", F16),
        ("jerk_limited", c_uint32),
        ("reserved", c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        return "rtik::ModelInfo"

    def compute_hash(self) -> int:
        """FNV-1a (64 bit) over `joint_count`, `name` and every field from `reach` on,
        as the bytes are (little-endian, no padding): must equal `hash`."""
        raw = bytes(self)
        h = 0xCBF29CE484222325
        for b in raw[4:40] + raw[ModelInfo.reach.offset:]:
            h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
        return h


class JointState(_Payload):
    """`rtik::JointState`, 416 bytes, alignment 8: a robot driver's measured state,
    on `<instance>/joint_state`."""
    _fields_ = [
        ("layout_version", c_uint32),
        ("joint_count", c_uint32),
        ("sequence", c_uint64),
        ("stamp_ns", c_uint64),
        ("valid", c_uint32),
        ("reserved", c_uint32),
        ("position", F16),
        ("velocity", F16),
        ("effort", F16),
    ]

    @staticmethod
    def type_name() -> str:
        return "rtik::JointState"


#: Every payload, in the order of docs/protocol.md.
PAYLOADS = [Target, JointCommand, Percentiles, Status, ModelInfo, JointState]


@dataclass(frozen=True)
class Qos:
    """The QoS of a publish-subscribe service: open it with exactly these values."""
    max_publishers: int
    max_subscribers: int
    max_nodes: int
    subscriber_buffer: int
    history: int
    safe_overflow: bool = True


@dataclass(frozen=True)
class EventQos:
    """The QoS of an event service."""
    max_notifiers: int
    max_listeners: int
    max_nodes: int


#: Subscribers a service takes at once (32 observers and the driving clients).
MAX_OBSERVERS = 40
#: Processes (iceoryx2 nodes) that may open one service at once.
MAX_NODES = 48

TARGET_QOS = Qos(4, 8, MAX_NODES, 64, 0)
HALT_QOS = Qos(4, 8, MAX_NODES, 16, 0)
COMMAND_QOS = Qos(1, MAX_OBSERVERS, MAX_NODES, 1024, 0)
STATUS_QOS = Qos(1, MAX_OBSERVERS, MAX_NODES, 16, 1)
MODEL_QOS = Qos(1, MAX_OBSERVERS, MAX_NODES, 1, 1)
JOINT_STATE_QOS = Qos(2, MAX_OBSERVERS, MAX_NODES, 16, 0)
JOINT_STATE_READY_QOS = EventQos(2, 2, MAX_NODES)

# Service names: `<instance>/<name>`.
TARGET = "target"
#: A second copy of every halt and resume, sent after the one on `target`.
HALT = "halt"
COMMAND = "command"
STATUS = "status"
MODEL = "model"
JOINT_STATE = "joint_state"
JOINT_STATE_READY = "joint_state_ready"

#: publish-subscribe service -> (payload, QoS)
SERVICES = {
    TARGET: (Target, TARGET_QOS),
    HALT: (Target, HALT_QOS),
    COMMAND: (JointCommand, COMMAND_QOS),
    STATUS: (Status, STATUS_QOS),
    MODEL: (ModelInfo, MODEL_QOS),
    JOINT_STATE: (JointState, JOINT_STATE_QOS),
}
#: event service -> QoS (event id 0: any)
EVENT_SERVICES = {JOINT_STATE_READY: JOINT_STATE_READY_QOS}


def check_instance(instance: str) -> None:
    """Raises ValueError unless `instance` can prefix rtik's service names."""
    ok = (isinstance(instance, str) and 1 <= len(instance) <= 64
          and all(c.isascii() and (c.isalnum() or c in "-_.") for c in instance))
    if not ok:
        raise ValueError(f"instance name {instance!r}: use letters, digits, `-`, `_` or `.` "
                         f"(1 to 64 characters)")


def service_name(instance: str, service: str) -> str:
    """`<instance>/<service>` for one of rtik's services (checked)."""
    check_instance(instance)
    if service not in SERVICES and service not in EVENT_SERVICES:
        known = ", ".join(list(SERVICES) + list(EVENT_SERVICES))
        raise ValueError(f"unknown rtik service `{service}`: use one of {known}")
    return f"{instance}/{service}"


def open_service(node, instance: str, which: str):
    """Opens (or creates) `<instance>/<which>` on an iceoryx2 `node` with exactly the
    documented QoS. iceoryx2's own exception comes through unchanged: the client and
    the simulator each add their advice."""
    import iceoryx2 as iox2

    payload, q = SERVICES[which]
    name = service_name(instance, which)
    return (node.service_builder(iox2.ServiceName.new(name))
            .publish_subscribe(payload)
            .max_publishers(q.max_publishers)
            .max_subscribers(q.max_subscribers)
            .max_nodes(q.max_nodes)
            .subscriber_max_buffer_size(q.subscriber_buffer)
            .history_size(q.history)
            .enable_safe_overflow(q.safe_overflow)
            .open_or_create())
