"""rtik for Python: the wire payloads (layout `rtik.LAYOUT_VERSION`), enumerations, services and QoS of the
rtik real-time IK controller (`rtik.wire`), and a small client over iceoryx2 0.10.0
(`rtik.connect`). Pure Python; see docs/python.md.

    import rtik
    with rtik.connect("rtik") as c:
        seq = c.goal([20.0, 20.0, 20.0])
        c.wait_converged(seq, timeout=30)
"""

__version__ = "0.1.0"

from .wire import *  # noqa: F401,F403
from .wire import (  # noqa: F401
    LAYOUT_VERSION, MAX_JOINTS, ICEORYX2_VERSION, DEFAULT_INSTANCE, PAYLOADS, ENUMS,
    SERVICES, EVENT_SERVICES, Qos, EventQos, Target, JointCommand, Percentiles, Status,
    ModelInfo, JointState, State, Kind, Task, Frame, Mode, Slowing, RejectReason,
    Feedback, Clock, FaultReason, JointKind, ClosestKind, check_instance, service_name,
)
from .client import (  # noqa: F401
    Client, Model, RtikError, NoController, LayoutMismatch, PortError, ControllerGone,
    Rejected, Unreachable, WaitTimeout, REJECT_ADVICE, connect, now_ns,
)
