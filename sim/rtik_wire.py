"""rtik's wire contract (docs/protocol.md) for Python: the ctypes payloads the
simulator and its tests use, the services' QoS and a helper that opens a service
with exactly those QoS. Layout version 12, iceoryx2 0.10.0."""

import ctypes
from ctypes import c_double, c_uint32, c_uint64

LAYOUT_VERSION = 12
MAX_JOINTS = 16
ICEORYX2_VERSION = "0.10.0"

# JointState.valid bits
VALID_POSITION = 1
VALID_VELOCITY = 2
VALID_EFFORT = 4

# controller states (docs/protocol.md, "Controller state")
STATE_NAMES = {0: "holding", 1: "tracking", 2: "converged", 3: "unreachable",
               4: "stopped", 5: "halting", 6: "halted", 7: "waiting", 8: "fault"}
KIND_GOAL, KIND_JOINTS, KIND_HALT, KIND_RESUME, KIND_RESET = 0, 1, 4, 5, 7
# Status.fault_reason (docs/protocol.md, "Fault reason")
FAULT_NAMES = {0: "none", 1: "no_state", 2: "delayed", 3: "dropped", 4: "frozen",
               5: "stamp_backwards", 6: "non_finite", 7: "out_of_limits", 8: "diverged"}
# Status.last_reject_reason, the ones the feedback tests look for
REJECT_FAULTED, REJECT_NO_STATE = 15, 16


class JointCommand(ctypes.Structure):
    """`rtik::JointCommand`, 536 bytes, alignment 8."""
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
        ("q", c_double * MAX_JOINTS),
        ("qdot", c_double * MAX_JOINTS),
        ("position_error", c_double),
        ("orientation_error", c_double),
        ("sigma_min", c_double),
        ("tip", c_double * 3),
        ("qddot", c_double * MAX_JOINTS),
        ("trajectory_time_ns", c_uint64),
        ("mode", c_uint32),
        ("slowing", c_uint32),
        ("speed_override", c_double),
        ("wake_ns", c_uint64),
        ("targets_taken", c_uint64),
        ("states_taken", c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        return "rtik::JointCommand"


class JointState(ctypes.Structure):
    """`rtik::JointState`, 416 bytes, alignment 8."""
    _fields_ = [
        ("layout_version", c_uint32),
        ("joint_count", c_uint32),
        ("sequence", c_uint64),
        ("stamp_ns", c_uint64),
        ("valid", c_uint32),
        ("reserved", c_uint32),
        ("position", c_double * MAX_JOINTS),
        ("velocity", c_double * MAX_JOINTS),
        ("effort", c_double * MAX_JOINTS),
    ]

    @staticmethod
    def type_name() -> str:
        return "rtik::JointState"


class Target(ctypes.Structure):
    """`rtik::Target`, 304 bytes, alignment 8 (the tests send goals with it)."""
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
        ("joints", c_double * MAX_JOINTS),
        ("twist", c_double * 6),
        ("timeout_ns", c_uint64),
        ("speed_override", c_double),
        ("client_id", c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        return "rtik::Target"


F16 = c_double * MAX_JOINTS


class Percentiles(ctypes.Structure):
    """`rtik::Percentiles`, 32 bytes, alignment 8."""
    _fields_ = [("p50_ns", c_uint64), ("p99_ns", c_uint64), ("p999_ns", c_uint64),
                ("max_ns", c_uint64)]


class Status(ctypes.Structure):
    """`rtik::Status`, 448 bytes, alignment 8."""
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
        ("model_name", ctypes.c_uint8 * 32),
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
    ]

    @staticmethod
    def type_name() -> str:
        return "rtik::Status"


class ModelInfo(ctypes.Structure):
    """`rtik::ModelInfo`, 4032 bytes, alignment 8 (the simulator checks the
    controller's joint names against its own)."""
    _fields_ = [
        ("layout_version", c_uint32),
        ("joint_count", c_uint32),
        ("name", ctypes.c_uint8 * 32),
        ("hash", c_uint64),
        ("reach", c_double),
        ("base", c_double * 12),
        ("tool", c_double * 12),
        ("joint_names", (ctypes.c_uint8 * 32) * MAX_JOINTS),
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

    def names(self):
        return [bytes(self.joint_names[i]).rstrip(b"\0").decode("utf-8", "replace")
                for i in range(self.joint_count)]

    def model_name(self):
        return bytes(self.name).rstrip(b"\0").decode("utf-8", "replace")


# The layouts of docs/protocol.md: (type, size, {field: offset}) checked at import.
_LAYOUTS = [
    (JointCommand, 536, {"q": 56, "qdot": 184, "position_error": 312, "tip": 336,
                         "qddot": 360, "trajectory_time_ns": 488, "mode": 496,
                         "speed_override": 504}),
    (JointState, 416, {"sequence": 8, "stamp_ns": 16, "valid": 24, "position": 32,
                       "velocity": 160, "effort": 288}),
    (ModelInfo, 4032, {"name": 8, "hash": 40, "base": 56, "tool": 152, "joint_names": 248,
                       "kinds": 760, "origins": 824, "axes": 2360, "offsets": 2744,
                       "lower": 2872, "ready": 3256, "command_max_jerk": 3896,
                       "jerk_limited": 4024}),
    (Status, 448, {"lateness": 96, "model_name": 248, "mode": 296, "state_error": 360,
                   "feedback": 368, "fault_reason": 376, "faults": 384,
                   "state_delay_ns": 416}),
    (Target, 304, {"position": 24, "orientation": 48, "max_speed": 80, "kind": 88,
                   "joint_count": 96, "joints": 104, "twist": 232, "timeout_ns": 280,
                   "speed_override": 288}),
]
for _t, _size, _offsets in _LAYOUTS:
    assert ctypes.sizeof(_t) == _size and ctypes.alignment(_t) == 8, _t
    for _f, _o in _offsets.items():
        assert getattr(_t, _f).offset == _o, (_t, _f)

# service -> (payload, max_publishers, max_subscribers, max_nodes, subscriber buffer, history)
QOS = {
    "target": (Target, 4, 8, 48, 64, 0),
    "command": (JointCommand, 1, 40, 48, 1024, 0),
    "joint_state": (JointState, 2, 40, 48, 16, 0),
    "model": (ModelInfo, 1, 40, 48, 1, 1),
    "status": (Status, 1, 40, 48, 16, 1),
}

# event service -> (max_notifiers, max_listeners, max_nodes)
EVENT_QOS = {"joint_state_ready": (2, 2, 48)}


def open_event_service(node, instance: str, which: str = "joint_state_ready"):
    """Opens (or creates) the event service `<instance>/<which>` with the documented QoS."""
    import iceoryx2 as iox2

    notifiers, listeners, nodes = EVENT_QOS[which]
    name = f"{instance}/{which}"
    try:
        return (node.service_builder(iox2.ServiceName.new(name)).event()
                .max_notifiers(notifiers).max_listeners(listeners).max_nodes(nodes)
                .open_or_create())
    except Exception as e:
        raise RuntimeError(f"cannot open iceoryx2 event service `{name}`: {e!r} "
                           f"(try another --instance)") from e


def open_service(node, instance: str, which: str):
    """Opens (or creates) `<instance>/<which>` with exactly the documented QoS."""
    import iceoryx2 as iox2

    payload, pubs, subs, nodes, buffer, history = QOS[which]
    name = f"{instance}/{which}"
    try:
        return (node.service_builder(iox2.ServiceName.new(name))
                .publish_subscribe(payload)
                .max_publishers(pubs)
                .max_subscribers(subs)
                .max_nodes(nodes)
                .subscriber_max_buffer_size(buffer)
                .history_size(history)
                .enable_safe_overflow(True)
                .open_or_create())
    except Exception as e:  # iceoryx2 raises its own exception types
        raise RuntimeError(
            f"cannot open iceoryx2 service `{name}`: {e!r} (another payload type or "
            f"layout version means another rtik build on this instance; a version "
            f"mismatch means a process not on iceoryx2 {ICEORYX2_VERSION}; "
            f"try another --instance)") from e


def check_instance(instance: str) -> None:
    ok = 1 <= len(instance) <= 64 and all(c.isalnum() or c in "-_." for c in instance)
    if not ok:
        raise ValueError(f"instance name `{instance}`: use letters, digits, `-`, `_` "
                         f"or `.` (1 to 64 characters)")
