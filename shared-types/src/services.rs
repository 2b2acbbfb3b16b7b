//! Service names and the one builder per service that every process uses,
//! so all ask for the same QoS (QoS given when opening are minimums; safe
//! overflow must match).

use iceoryx2::prelude::*;
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeCreateError, PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;

use crate::{JointCommand, ModelInfo, Status, Target};

/// The instance prefix when none is given.
pub const DEFAULT_INSTANCE: &str = "rtik";

/// The iceoryx2 version every process must use (services refuse others).
pub const ICEORYX2_VERSION: &str = "0.10.0";

/// The opened `<instance>/target` service.
pub type TargetService = PortFactory<ipc::Service, Target, ()>;
/// The opened `<instance>/command` service.
pub type CommandService = PortFactory<ipc::Service, JointCommand, ()>;
/// The opened `<instance>/status` service.
pub type StatusService = PortFactory<ipc::Service, Status, ()>;
/// The opened `<instance>/model` service.
pub type ModelService = PortFactory<ipc::Service, ModelInfo, ()>;
/// The joint-state service's port factory.
pub type JointStateService = PortFactory<ipc::Service, crate::JointState, ()>;

/// The QoS of one service.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Qos {
    /// Publisher ports at once.
    pub max_publishers: usize,
    /// Subscriber ports at once.
    pub max_subscribers: usize,
    /// Nodes (processes) that may open the service at once.
    pub max_nodes: usize,
    /// Samples a subscriber can hold unread before the oldest is overwritten.
    pub subscriber_buffer: usize,
    /// Samples a late subscriber receives on connecting.
    pub history: usize,
}

/// Subscribers a service takes at once, beside the controller's own: 32
/// observers (monitors, recorders, dashboards) and room for the clients
/// that drive it. A command subscriber's buffer is 1024 samples of 568
/// bytes, so each costs about 0.5 MiB of shared memory (23 MiB for 40).
pub const MAX_OBSERVERS: usize = 40;

/// Processes (iceoryx2 nodes) that may open one service at once.
pub const MAX_NODES: usize = 48;

/// Targets: a few clients may publish (a driver, a fault injector); the
/// controller drains the buffer every tick and serves the newest.
pub const TARGET_QOS: Qos = Qos {
    max_publishers: 4,
    max_subscribers: 8,
    max_nodes: MAX_NODES,
    subscriber_buffer: 64,
    history: 0,
};

/// The copies of halts and resumes (see [`halt_service_name`]): as many
/// publishers as `target`; rarely used, so a small buffer.
pub const HALT_QOS: Qos = Qos {
    max_publishers: 4,
    max_subscribers: 8,
    max_nodes: MAX_NODES,
    subscriber_buffer: 16,
    history: 0,
};

/// Commands: one publisher (the controller: a second one is refused), every
/// tick. The buffer lets a client be descheduled for ~1 s at 1 kHz without
/// losing a command.
pub const COMMAND_QOS: Qos = Qos {
    max_publishers: 1,
    max_subscribers: MAX_OBSERVERS,
    max_nodes: MAX_NODES,
    subscriber_buffer: 1024,
    history: 0,
};

/// Status: one publisher; a late subscriber gets the last status at once.
pub const STATUS_QOS: Qos = Qos {
    max_publishers: 1,
    max_subscribers: MAX_OBSERVERS,
    max_nodes: MAX_NODES,
    subscriber_buffer: 16,
    history: 1,
};

/// The model: one publisher (the controller, once at start); a subscriber
/// gets it at once on connecting (history 1).
pub const MODEL_QOS: Qos = Qos {
    max_publishers: 1,
    max_subscribers: MAX_OBSERVERS,
    max_nodes: MAX_NODES,
    subscriber_buffer: 1,
    history: 1,
};

/// The measured joint state: a robot driver (or a simulator) publishes,
/// the controller subscribes (and observers may); no history (a stale
/// state is worse than none).
pub const JOINT_STATE_QOS: Qos = Qos {
    max_publishers: 2,
    max_subscribers: MAX_OBSERVERS,
    max_nodes: MAX_NODES,
    subscriber_buffer: 16,
    history: 0,
};

/// The QoS of a service named `<instance>/<service>`, if it is one of rtik's.
pub fn qos_of(service: &str) -> Option<Qos> {
    match service.rsplit_once('/').map(|(_, s)| s)? {
        "target" => Some(TARGET_QOS),
        "halt" => Some(HALT_QOS),
        "command" => Some(COMMAND_QOS),
        "status" => Some(STATUS_QOS),
        "model" => Some(MODEL_QOS),
        "joint_state" => Some(JOINT_STATE_QOS),
        _ => None,
    }
}

/// Why a service could not be opened: says which, and what to do.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ServiceError {
    /// The instance name cannot be part of a service name.
    #[error(
        "instance name `{instance}`: use letters, digits, `-`, `_` or `.` (1 to 64 characters)"
    )]
    BadInstance {
        /// The name given.
        instance: String,
    },
    /// iceoryx2 refused to open or create the service.
    #[error("{}", open_message(.service, .error))]
    Open {
        /// The service's name.
        service: String,
        /// iceoryx2's error.
        error: PublishSubscribeOpenOrCreateError,
    },
}

/// The message of [`ServiceError::Open`]: the service, its node limit when
/// that is what was exceeded, what to do, and iceoryx2's error.
fn open_message(service: &str, error: &PublishSubscribeOpenOrCreateError) -> String {
    let what = advice(error);
    let nodes = qos_of(service)
        .filter(|_| {
            matches!(
                error,
                PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
                    PublishSubscribeOpenError::ExceedsMaxNumberOfNodes
                )
            )
        })
        .map(|q| format!(" (at most {} processes)", q.max_nodes))
        .unwrap_or_default();
    format!("cannot open iceoryx2 service `{service}`{nodes}: {what} ({error:?})")
}

fn advice(e: &PublishSubscribeOpenOrCreateError) -> &'static str {
    use PublishSubscribeOpenError as O;
    match e {
        PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(o) => match o {
            O::IncompatibleTypes => {
                "it carries another payload type or layout version: a process built from another rtik version (or another program) uses this instance; use the same rtik version or another --instance"
            }
            O::VersionMismatch => {
                "it was made by another iceoryx2 version: every process must use iceoryx2 0.10.0"
            }
            O::InsufficientPermissions => {
                "it belongs to another user: run as the user who started the controller"
            }
            O::IncompatibleOverflowBehavior
            | O::IncompatibleMessagingPattern
            | O::DoesNotSupportRequestedMinBufferSize
            | O::DoesNotSupportRequestedMinHistorySize
            | O::DoesNotSupportRequestedMinSubscriberBorrowedSamples
            | O::DoesNotSupportRequestedAmountOfPublishers
            | O::DoesNotSupportRequestedAmountOfSubscribers
            | O::DoesNotSupportRequestedAmountOfNodes => {
                "it exists with other QoS: a process not built on rtik-shared-types made it; stop it or use another --instance"
            }
            O::ExceedsMaxNumberOfNodes => {
                "too many processes use it; if some died, their resources are cleaned when a new node starts: retry"
            }
            O::ServiceInCorruptedState | O::IsMarkedForDestruction | O::HangsInCreation => {
                "it is being created or removed, or was left half-made by a crash: retry in a moment"
            }
            _ => "see the iceoryx2 error",
        },
        PublishSubscribeOpenOrCreateError::PublishSubscribeCreateError(c) => match c {
            PublishSubscribeCreateError::InsufficientPermissions => {
                "no permission to create it: check /dev/shm and /tmp/iceoryx2"
            }
            _ => "creation failed: retry; if it persists, check /dev/shm space",
        },
        PublishSubscribeOpenOrCreateError::SystemInFlux => {
            "services are being created and removed concurrently: retry"
        }
    }
}

/// Checks an instance name.
pub fn check_instance(instance: &str) -> Result<(), ServiceError> {
    let ok = !instance.is_empty()
        && instance.len() <= 64
        && instance
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'));
    if ok {
        Ok(())
    } else {
        Err(ServiceError::BadInstance {
            instance: instance.to_string(),
        })
    }
}

/// `<instance>/target`.
pub fn target_service_name(instance: &str) -> String {
    format!("{instance}/target")
}

/// `<instance>/halt`: a second copy of every halt and resume a sender
/// puts on `<instance>/target`, sent after the first. A flood of targets
/// can overwrite the first in the controller's buffer; the copy makes sure
/// a halt is never lost (see [`crate::Intake`]).
pub fn halt_service_name(instance: &str) -> String {
    format!("{instance}/halt")
}

/// `<instance>/command`.
pub fn command_service_name(instance: &str) -> String {
    format!("{instance}/command")
}

/// `<instance>/status`.
pub fn status_service_name(instance: &str) -> String {
    format!("{instance}/status")
}

/// `<instance>/model`.
pub fn model_service_name(instance: &str) -> String {
    format!("{instance}/model")
}

/// `<instance>/joint_state`.
pub fn joint_state_service_name(instance: &str) -> String {
    format!("{instance}/joint_state")
}

macro_rules! open_service {
    ($node:expr, $name:expr, $payload:ty, $qos:expr) => {{
        let name = $name;
        let service_name: ServiceName =
            name.as_str()
                .try_into()
                .map_err(|_| ServiceError::BadInstance {
                    instance: name.clone(),
                })?;
        let q = $qos;
        $node
            .service_builder(&service_name)
            .publish_subscribe::<$payload>()
            .max_publishers(q.max_publishers)
            .max_subscribers(q.max_subscribers)
            .max_nodes(q.max_nodes)
            .subscriber_max_buffer_size(q.subscriber_buffer)
            .history_size(q.history)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|error| ServiceError::Open {
                service: name.clone(),
                error,
            })
    }};
}

/// Opens (or creates) `<instance>/target`.
pub fn open_target_service(
    node: &Node<ipc::Service>,
    instance: &str,
) -> Result<TargetService, ServiceError> {
    check_instance(instance)?;
    open_service!(node, target_service_name(instance), Target, TARGET_QOS)
}

/// Opens (or creates) `<instance>/halt`.
pub fn open_halt_service(
    node: &Node<ipc::Service>,
    instance: &str,
) -> Result<TargetService, ServiceError> {
    check_instance(instance)?;
    open_service!(node, halt_service_name(instance), Target, HALT_QOS)
}

/// Opens (or creates) `<instance>/command`.
pub fn open_command_service(
    node: &Node<ipc::Service>,
    instance: &str,
) -> Result<CommandService, ServiceError> {
    check_instance(instance)?;
    open_service!(
        node,
        command_service_name(instance),
        JointCommand,
        COMMAND_QOS
    )
}

/// Opens (or creates) `<instance>/status`.
pub fn open_status_service(
    node: &Node<ipc::Service>,
    instance: &str,
) -> Result<StatusService, ServiceError> {
    check_instance(instance)?;
    open_service!(node, status_service_name(instance), Status, STATUS_QOS)
}

/// Opens (or creates) `<instance>/model`.
pub fn open_model_service(
    node: &Node<ipc::Service>,
    instance: &str,
) -> Result<ModelService, ServiceError> {
    check_instance(instance)?;
    open_service!(node, model_service_name(instance), ModelInfo, MODEL_QOS)
}

/// Opens (or creates) `<instance>/joint_state` with [`JOINT_STATE_QOS`].
pub fn open_joint_state_service(
    node: &Node<ipc::Service>,
    instance: &str,
) -> Result<JointStateService, ServiceError> {
    check_instance(instance)?;
    open_service!(
        node,
        joint_state_service_name(instance),
        crate::JointState,
        JOINT_STATE_QOS
    )
}

/// `<instance>/joint_state_ready`: the event a driver notifies after each
/// joint state it publishes (for the controller's `clock = robot`).
pub fn joint_state_ready_service_name(instance: &str) -> String {
    format!("{instance}/joint_state_ready")
}

/// The QoS of an event service.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EventQos {
    /// Notifier ports at once.
    pub max_notifiers: usize,
    /// Listener ports at once.
    pub max_listeners: usize,
    /// Nodes (processes) that may open the service at once.
    pub max_nodes: usize,
}

/// `joint_state_ready`: the driver notifies (a second one may, as for the
/// joint state), the controller listens (and an observer may).
pub const JOINT_STATE_READY_QOS: EventQos = EventQos {
    max_notifiers: 2,
    max_listeners: 2,
    max_nodes: MAX_NODES,
};

/// The opened `<instance>/joint_state_ready` event service.
pub type JointStateReadyService = iceoryx2::service::port_factory::event::PortFactory<ipc::Service>;

/// Why the `joint_state_ready` event service could not be opened.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "cannot open iceoryx2 event service `{service}` ({error:?}): a process not built on rtik-shared-types made it with other settings, or it is being created or removed: retry, or use another --instance"
)]
pub struct EventServiceError {
    /// The service's name.
    pub service: String,
    /// iceoryx2's error.
    pub error: iceoryx2::service::builder::event::EventOpenOrCreateError,
}

/// Opens (or creates) `<instance>/joint_state_ready` with
/// [`JOINT_STATE_READY_QOS`].
pub fn open_joint_state_ready_service(
    node: &Node<ipc::Service>,
    instance: &str,
) -> Result<JointStateReadyService, EventServiceError> {
    let service = joint_state_ready_service_name(instance);
    let fail = |error| EventServiceError {
        service: service.clone(),
        error,
    };
    let name: ServiceName = service.as_str().try_into().map_err(|_| {
        fail(iceoryx2::service::builder::event::EventOpenOrCreateError::SystemInFlux)
    })?;
    let q = JOINT_STATE_READY_QOS;
    node.service_builder(&name)
        .event()
        .max_notifiers(q.max_notifiers)
        .max_listeners(q.max_listeners)
        .max_nodes(q.max_nodes)
        .open_or_create()
        .map_err(fail)
}
