"""rtik's wire contract for the simulator: the payloads, enumerations and QoS
come from the `rtik` Python package (`python/rtik/wire.py`, held to
docs/protocol.md by its tests), imported from the checkout; this module adds
the few names the simulator and its tests use and the helpers that open a
service with exactly the documented QoS."""

import os
import sys

_PYTHON = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "python")
if _PYTHON not in sys.path:
    sys.path.insert(0, _PYTHON)

from rtik.wire import (  # noqa: E402
    EVENT_SERVICES, ICEORYX2_VERSION, LAYOUT_VERSION, MAX_JOINTS, SERVICES, STATE_EFFORT,
    STATE_POSITION, STATE_VELOCITY, FaultReason, JointCommand, JointState, Kind, ModelInfo,
    Percentiles, RejectReason, State, Status, Target, _text, check_instance,
)
from rtik.wire import open_service as _open_service  # noqa: E402

__all__ = ["LAYOUT_VERSION", "MAX_JOINTS", "ICEORYX2_VERSION", "JointCommand", "JointState",
           "ModelInfo", "Percentiles", "Status", "Target", "check_instance", "open_service",
           "open_event_service", "joint_names", "model_name"]

# JointState.valid bits
VALID_POSITION, VALID_VELOCITY, VALID_EFFORT = STATE_POSITION, STATE_VELOCITY, STATE_EFFORT

# value -> documented name
STATE_NAMES = {int(s): str(s) for s in State}
FAULT_NAMES = {int(f): str(f) for f in FaultReason}
KIND_GOAL, KIND_JOINTS, KIND_HALT, KIND_RESUME, KIND_RESET = (
    int(Kind.GOAL), int(Kind.JOINTS), int(Kind.HALT), int(Kind.RESUME), int(Kind.RESET))
# Status.last_reject_reason, the ones the feedback tests look for
REJECT_FAULTED, REJECT_NO_STATE = int(RejectReason.FAULTED), int(RejectReason.NO_STATE)


def joint_names(info: ModelInfo):
    """The joint names a ModelInfo announces."""
    return [_text(info.joint_names[i]) for i in range(info.joint_count)]


def model_name(info: ModelInfo) -> str:
    return _text(info.name)


def open_event_service(node, instance: str, which: str = "joint_state_ready"):
    """Opens (or creates) the event service `<instance>/<which>` with the documented QoS."""
    import iceoryx2 as iox2

    q = EVENT_SERVICES[which]
    name = f"{instance}/{which}"
    try:
        return (node.service_builder(iox2.ServiceName.new(name)).event()
                .max_notifiers(q.max_notifiers).max_listeners(q.max_listeners)
                .max_nodes(q.max_nodes).open_or_create())
    except Exception as e:
        raise RuntimeError(f"cannot open iceoryx2 event service `{name}`: {e!r} "
                           f"(try another --instance)") from e


def open_service(node, instance: str, which: str):
    """Opens (or creates) `<instance>/<which>` with exactly the documented QoS."""
    name = f"{instance}/{which}"
    try:
        return _open_service(node, instance, which)
    except Exception as e:  # iceoryx2 raises its own exception types
        raise RuntimeError(
            f"cannot open iceoryx2 service `{name}`: {e!r} (another payload type or "
            f"layout version means another rtik build on this instance; a version "
            f"mismatch means a process not on iceoryx2 {ICEORYX2_VERSION}; "
            f"try another --instance)") from e
