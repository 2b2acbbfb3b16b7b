//! The one way every process makes its iceoryx2 node and opens its ports
//! on an instance: the controller ([`ControllerPorts`]), a client
//! ([`ClientPorts`]), the tests and the benches. Buffer sizes and loan
//! counts are set here, beside the QoS of [`crate::services`].
//!
//! ```no_run
//! use std::time::Duration;
//! use rtik_shared_types::{node, ClientPorts, Target, DEFAULT_INSTANCE};
//!
//! let node = node(None).expect("an iceoryx2 node");
//! let ports = ClientPorts::open(&node, DEFAULT_INSTANCE).expect("the instance's services");
//! let first = ports
//!     .wait_for_controller(DEFAULT_INSTANCE, Duration::from_secs(2))
//!     .expect("a running controller");
//! ports.targets.send_copy(Target::position(1, 0, [20.0, 20.0, 20.0])).unwrap();
//! # let _ = first;
//! ```

use std::time::Duration;

use iceoryx2::node::NodeView;
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::port::subscriber::{Subscriber, SubscriberCreateError};
use iceoryx2::prelude::*;

use crate::{
    monotonic_ns, open_command_service, open_halt_service, open_joint_state_service,
    open_model_service, open_status_service, open_target_service, JointCommand, ModelInfo,
    ServiceError, Status, Target, COMMAND_QOS, HALT_QOS, JOINT_STATE_QOS, LAYOUT_VERSION,
    MODEL_QOS, STATUS_QOS, TARGET_QOS,
};

/// Why a node or a port could not be made: says which, and what to do.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PortsError {
    /// iceoryx2 could not make a node (shared memory not writable).
    #[error("{}", node_message(.error))]
    Node {
        /// iceoryx2's error.
        error: String,
    },
    /// A service could not be opened. Its message is the service error's
    /// own, and it is not a source: printers that walk the chain would
    /// repeat it.
    #[error("{0}")]
    Service(ServiceError),
    /// A publisher could not be made on a service.
    #[error("{}", publisher_message(.service, .error))]
    Publisher {
        /// The service's name.
        service: String,
        /// iceoryx2's error.
        error: PublisherCreateError,
    },
    /// A subscriber could not be made on a service.
    #[error("{}", subscriber_message(.service, .error))]
    Subscriber {
        /// The service's name.
        service: String,
        /// iceoryx2's error.
        error: SubscriberCreateError,
    },
    /// Too little room in the shared-memory file system: mapping the
    /// services would succeed and the first write kill the process
    /// (SIGBUS).
    #[error(
        "{path} has {:.1} MiB free, and {who} maps about {:.1} MiB there (its services' shared memory): stop programs that use it (other rtik instances included), or give it more room (in a container: `docker run --shm-size=256m`; on a host: `mount -o remount,size=256m {path}`); never delete its iox2_* files by hand",
        mib(*.free),
        mib(*.needed)
    )]
    ShmFull {
        /// The file system checked (`/dev/shm`).
        path: &'static str,
        /// Bytes free there.
        free: u64,
        /// About how many this process maps.
        needed: u64,
        /// What needs them (`a controller`, `a client`).
        who: &'static str,
    },
    /// Another controller already publishes on the instance.
    #[error(
        "another controller already serves instance `{instance}`{}: stop it first, or start this one with another --instance",
        pid_note(*.pid)
    )]
    AnotherController {
        /// The instance asked for.
        instance: String,
        /// The other controller's process id, if its node can be seen.
        pid: Option<u32>,
    },
}

/// The message of [`PortsError::Node`]: names the owner when another user
/// owns iceoryx2's resources, else says what to check.
fn node_message(error: &str) -> String {
    match foreign_owner() {
        Some((path, uid)) => format!(
            "cannot create an iceoryx2 node ({error}): {path} belongs to another user (uid {uid}) and iceoryx2's resources are owner-only: run as that user (the one who started the controller); do not chmod them"
        ),
        None => format!(
            "cannot create an iceoryx2 node ({error}): check that /dev/shm and /tmp/iceoryx2 are writable by this user, and that /dev/shm has room (df /dev/shm)"
        ),
    }
}

/// The message of [`PortsError::Publisher`]: full publisher slots get the
/// service's limit and what to stop.
fn publisher_message(service: &str, error: &PublisherCreateError) -> String {
    match error {
        PublisherCreateError::ExceedsMaxSupportedPublishers => format!(
            "`{service}` (instance `{}`) has all its {} publisher slots taken: stop a client that publishes there (a process that only watches should open it as an observer: `rtik-client monitor` does), or use another --instance; a client that died is cleaned up within a second, then retry",
            instance_of(service),
            crate::services::qos_of(service).map_or(0, |q| q.max_publishers)
        ),
        _ => format!(
            "cannot create a publisher on `{service}` ({error:?}): check /dev/shm space and permissions"
        ),
    }
}

/// The message of [`PortsError::Subscriber`]: full subscriber slots get
/// the service's limit and what to stop.
fn subscriber_message(service: &str, error: &SubscriberCreateError) -> String {
    match error {
        SubscriberCreateError::ExceedsMaxSupportedSubscribers => format!(
            "`{service}` (instance `{}`) has all its {} subscriber slots taken: stop a monitor, recorder or client that listens there, or use another --instance; a client that died is cleaned up within a second, then retry",
            instance_of(service),
            crate::services::qos_of(service).map_or(0, |q| q.max_subscribers)
        ),
        _ => format!(
            "cannot subscribe to `{service}` ({error:?}): check /dev/shm space and permissions"
        ),
    }
}

/// ` (pid <pid>)` when the other controller's pid is known, else nothing.
fn pid_note(pid: Option<u32>) -> String {
    pid.map(|p| format!(" (pid {p})")).unwrap_or_default()
}

/// Bytes in MiB.
fn mib(bytes: u64) -> f64 {
    bytes as f64 / MIB
}

/// The instance part of a service name `<instance>/<service>`.
fn instance_of(service: &str) -> &str {
    service.rsplit_once('/').map_or(service, |(i, _)| i)
}

impl From<ServiceError> for PortsError {
    fn from(e: ServiceError) -> Self {
        PortsError::Service(e)
    }
}

/// Makes this process's iceoryx2 node, optionally named. iceoryx2's own
/// signal handling is off: each program installs what it needs.
pub fn node(name: Option<&str>) -> Result<Node<ipc::Service>, PortsError> {
    let mut builder = NodeBuilder::new().signal_handling_mode(SignalHandlingMode::Disabled);
    if let Some(name) = name {
        let name: NodeName = name.try_into().map_err(|e| PortsError::Node {
            error: format!("node name `{name}`: {e:?}"),
        })?;
        builder = builder.name(&name);
    }
    builder
        .create::<ipc::Service>()
        .map_err(|e| PortsError::Node {
            error: format!("{e:?}"),
        })
}

/// iceoryx2's folder or shared memory when another user owns it: the path
/// and that user's uid.
fn foreign_owner() -> Option<(String, u32)> {
    use std::os::unix::fs::MetadataExt;
    // SAFETY: geteuid has no preconditions and cannot fail.
    let me = unsafe { libc::geteuid() };
    let mut paths = vec![std::path::PathBuf::from("/tmp/iceoryx2")];
    if let Ok(dir) = std::fs::read_dir(SHM_PATH) {
        paths.extend(dir.flatten().map(|e| e.path()).filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("iox2_"))
        }));
    }
    paths.into_iter().find_map(|p| {
        let m = std::fs::metadata(&p).ok()?;
        (m.uid() != me).then(|| (p.display().to_string(), m.uid()))
    })
}

/// The node name of the controller serving `instance`.
pub fn controller_node_name(instance: &str) -> String {
    format!("rtik-controller.{instance}")
}

/// The pid of a live controller node on `instance` other than `node`, if
/// one can be seen.
pub fn other_controller_pid(node: &Node<ipc::Service>, instance: &str) -> Option<u32> {
    let want = controller_node_name(instance);
    let mut pid = None;
    let _ = Node::<ipc::Service>::list(node.config(), |state| {
        if let NodeState::Alive(view) = &state {
            if let Some(d) = view.details() {
                if d.name().as_str() == want && view.id() != node.id() {
                    pid = Some(d.process_id().value() as u32);
                    return CallbackProgression::Stop;
                }
            }
        }
        CallbackProgression::Continue
    });
    pid
}

/// Removes the resources of every dead node (a process that died without
/// cleaning up). Returns how many it removed.
pub fn remove_dead_nodes() -> u64 {
    let mut removed = 0;
    let _ = Node::<ipc::Service>::list(Config::global_config(), |state| {
        if let NodeState::Dead(view) = state {
            if view.try_remove_stale_resources().is_ok() {
                removed += 1;
            }
        }
        CallbackProgression::Continue
    });
    removed
}

const MIB: f64 = 1024.0 * 1024.0;

/// Where iceoryx2 (with its default configuration) keeps shared memory.
pub const SHM_PATH: &str = "/dev/shm";

/// About how much shared memory a controller maps: its publishers' data
/// segments hold every subscriber's buffer (measured: 25,382,864 bytes with
/// iceoryx2 0.10's defaults and rtik's QoS), with a margin.
pub const CONTROLLER_SHM_BYTES: u64 = 26 * 1024 * 1024;

/// About how much a client or observer maps (measured: 0.30 MB a client,
/// 0.06 MB an observer), with a margin.
pub const CLIENT_SHM_BYTES: u64 = 1024 * 1024;

/// Refuses, before any service is opened, when [`SHM_PATH`] has less than
/// `needed` bytes free: a mapping there succeeds whatever the room, and the
/// first write beyond it kills the process with SIGBUS. Where it cannot be
/// checked (no such file system) it says nothing.
pub fn check_shm_room(needed: u64, who: &'static str) -> Result<(), PortsError> {
    let Some(free) = free_bytes(SHM_PATH) else {
        return Ok(());
    };
    if free < needed {
        return Err(PortsError::ShmFull {
            path: SHM_PATH,
            free,
            needed,
            who,
        });
    }
    Ok(())
}

/// Bytes an unprivileged process may still write in the file system at
/// `path` (`statvfs`), if it can be asked.
pub fn free_bytes(path: &str) -> Option<u64> {
    let c = std::ffi::CString::new(path).ok()?;
    let mut st = std::mem::MaybeUninit::<libc::statvfs>::zeroed();
    // SAFETY: `c` is a NUL-terminated path and `st` a buffer statvfs fills;
    // it is read only when the call succeeded.
    let ok = unsafe { libc::statvfs(c.as_ptr(), st.as_mut_ptr()) } == 0;
    if !ok {
        return None;
    }
    // SAFETY: statvfs returned 0, so it wrote the whole struct.
    let st = unsafe { st.assume_init() };
    Some(st.f_bavail.saturating_mul(st.f_frsize))
}

/// The controller's side of an instance: it subscribes to targets and is
/// the sole publisher of commands and status.
pub struct ControllerPorts {
    /// `<instance>/target`, drained every tick.
    pub targets: Subscriber<ipc::Service, Target, ()>,
    /// `<instance>/halt`, drained every tick before `targets`.
    pub halts: Subscriber<ipc::Service, Target, ()>,
    /// `<instance>/command`, one sample a tick.
    pub commands: Publisher<ipc::Service, JointCommand, ()>,
    /// `<instance>/status`.
    pub status: Publisher<ipc::Service, Status, ()>,
    /// `<instance>/model`, sent once at start.
    pub model: Publisher<ipc::Service, ModelInfo, ()>,
    /// `<instance>/joint_state`, drained every tick (the robot driver's).
    pub joint_states: Subscriber<ipc::Service, crate::JointState, ()>,
}

impl ControllerPorts {
    /// Opens the instance's services and makes the controller's ports.
    /// [`PortsError::AnotherController`] when another controller holds the
    /// instance (the command and status services take one publisher).
    pub fn open(node: &Node<ipc::Service>, instance: &str) -> Result<Self, PortsError> {
        check_shm_room(CONTROLLER_SHM_BYTES, "a controller")?;
        let target_svc = open_target_service(node, instance)?;
        let halt_svc = open_halt_service(node, instance)?;
        let command_svc = open_command_service(node, instance)?;
        let status_svc = open_status_service(node, instance)?;
        let model_svc = open_model_service(node, instance)?;
        let joint_state_svc = open_joint_state_service(node, instance)?;
        let sole = |service: String, error: PublisherCreateError| match error {
            PublisherCreateError::ExceedsMaxSupportedPublishers => PortsError::AnotherController {
                instance: instance.to_string(),
                pid: other_controller_pid(node, instance),
            },
            error => PortsError::Publisher { service, error },
        };
        // Two loans: the one being written and the one being sent.
        let commands = command_svc
            .publisher_builder()
            .max_loaned_samples(2)
            .create()
            .map_err(|e| sole(crate::command_service_name(instance), e))?;
        let status = status_svc
            .publisher_builder()
            .max_loaned_samples(2)
            .create()
            .map_err(|e| sole(crate::status_service_name(instance), e))?;
        let model = model_svc
            .publisher_builder()
            .max_loaned_samples(1)
            .create()
            .map_err(|e| sole(crate::model_service_name(instance), e))?;
        let targets = target_svc
            .subscriber_builder()
            .buffer_size(TARGET_QOS.subscriber_buffer)
            .create()
            .map_err(|error| PortsError::Subscriber {
                service: crate::target_service_name(instance),
                error,
            })?;
        let halts = halt_svc
            .subscriber_builder()
            .buffer_size(HALT_QOS.subscriber_buffer)
            .create()
            .map_err(|error| PortsError::Subscriber {
                service: crate::halt_service_name(instance),
                error,
            })?;
        let joint_states = joint_state_svc
            .subscriber_builder()
            .buffer_size(JOINT_STATE_QOS.subscriber_buffer)
            .create()
            .map_err(|error| PortsError::Subscriber {
                service: crate::joint_state_service_name(instance),
                error,
            })?;
        Ok(ControllerPorts {
            targets,
            halts,
            commands,
            status,
            model,
            joint_states,
        })
    }
}

/// Why [`ClientPorts::wait_for_controller`] returned without a controller.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum WaitError {
    /// No controller's Status came within the time allowed.
    #[error(
        "no controller is running on instance `{instance}` (no Status within {waited:?}): start one with `rtik-controller run --instance {instance}`"
    )]
    NoController {
        /// The instance waited on.
        instance: String,
        /// How long.
        waited: Duration,
    },
    /// Commands come but no Status: a publisher that is not a controller.
    #[error(
        "commands come on instance `{instance}` but no Status within {:.1} s: the publisher is not an rtik controller of this version: stop the process publishing on `{instance}/command`, or use another --instance", waited.as_secs_f64()
    )]
    NoStatus {
        /// The instance waited on.
        instance: String,
        /// How long.
        waited: Duration,
    },
    /// The controller speaks another layout version.
    #[error(
        "the controller on instance `{instance}` uses payload layout {theirs}, this client {LAYOUT_VERSION}: use matching rtik versions"
    )]
    LayoutMismatch {
        /// The instance.
        instance: String,
        /// The controller's `layout_version`.
        theirs: u32,
    },
    /// Commands come but no model within the time allowed.
    #[error(
        "the controller on instance `{instance}` announced no model within {waited:?}: it is not an rtik controller of this version"
    )]
    NoModel {
        /// The instance waited on.
        instance: String,
        /// How long.
        waited: Duration,
    },
    /// iceoryx2 failed to receive.
    #[error("iceoryx2: receive: {0}")]
    Receive(String),
}

/// A client's side of an instance: it publishes targets and subscribes to
/// commands and status.
pub struct ClientPorts {
    /// `<instance>/target`.
    pub targets: Publisher<ipc::Service, Target, ()>,
    /// `<instance>/halt`: every halt and resume goes here too, after
    /// `targets` ([`ClientPorts::send`] does both).
    pub halts: Publisher<ipc::Service, Target, ()>,
    /// `<instance>/command` (buffers a second of commands at 1 kHz).
    pub commands: Subscriber<ipc::Service, JointCommand, ()>,
    /// `<instance>/status` (delivers the last Status on connecting).
    pub status: Subscriber<ipc::Service, Status, ()>,
    /// `<instance>/model` (delivers the controller's model on connecting).
    pub model: Subscriber<ipc::Service, ModelInfo, ()>,
}

/// Sends `t` on `targets`, and again on `halts` when it is a halt or a
/// resume (the copy the controller takes if a flood overwrote the first).
pub fn send_target(
    targets: &Publisher<ipc::Service, Target, ()>,
    halts: &Publisher<ipc::Service, Target, ()>,
    t: &Target,
) -> Result<(), iceoryx2::port::SendError> {
    targets.send_copy(*t)?;
    if t.kind == crate::Kind::Halt as u32 || t.kind == crate::Kind::Resume as u32 {
        halts.send_copy(*t)?;
    }
    Ok(())
}

/// An observer's side of an instance (a monitor, a recorder, a
/// dashboard): subscribers only, so it takes none of the four target
/// publisher slots; [`MAX_OBSERVERS`](crate::MAX_OBSERVERS) may watch at once.
pub struct ObserverPorts {
    /// `<instance>/command` (buffers a second of commands at 1 kHz).
    pub commands: Subscriber<ipc::Service, JointCommand, ()>,
    /// `<instance>/status` (delivers the last Status on connecting).
    pub status: Subscriber<ipc::Service, Status, ()>,
    /// `<instance>/model` (delivers the controller's model on connecting).
    pub model: Subscriber<ipc::Service, ModelInfo, ()>,
}

impl ClientPorts {
    /// Opens the instance's services (creating them if no controller has
    /// yet) and makes a client's ports.
    pub fn open(node: &Node<ipc::Service>, instance: &str) -> Result<Self, PortsError> {
        check_shm_room(CLIENT_SHM_BYTES, "a client")?;
        let targets = open_target_service(node, instance)?
            .publisher_builder()
            .create()
            .map_err(|error| PortsError::Publisher {
                service: crate::target_service_name(instance),
                error,
            })?;
        let halts = open_halt_service(node, instance)?
            .publisher_builder()
            .create()
            .map_err(|error| PortsError::Publisher {
                service: crate::halt_service_name(instance),
                error,
            })?;
        let o = ObserverPorts::open(node, instance)?;
        Ok(ClientPorts {
            targets,
            halts,
            commands: o.commands,
            status: o.status,
            model: o.model,
        })
    }

    /// Sends a target on `<instance>/target`, and a halt or resume a second
    /// time on `<instance>/halt`, so that no flood of targets after it can
    /// make the controller lose it.
    pub fn send(&self, t: &Target) -> Result<(), iceoryx2::port::SendError> {
        send_target(&self.targets, &self.halts, t)
    }

    /// Waits up to `timeout` for a running controller (see the free
    /// [`wait_for_controller`]): its newest Status. Checks layout versions.
    pub fn wait_for_controller(
        &self,
        instance: &str,
        timeout: Duration,
    ) -> Result<Status, WaitError> {
        wait_for_controller(&self.commands, &self.status, instance, timeout)
    }

    /// Waits up to `timeout` for the controller's model (history 1 delivers
    /// it soon after connecting); checks its layout version and hash.
    pub fn wait_for_model(
        &self,
        instance: &str,
        timeout: Duration,
    ) -> Result<ModelInfo, WaitError> {
        wait_for_model(&self.model, instance, timeout)
    }
}

impl ObserverPorts {
    /// Opens the instance's services and makes an observer's subscribers.
    pub fn open(node: &Node<ipc::Service>, instance: &str) -> Result<Self, PortsError> {
        check_shm_room(CLIENT_SHM_BYTES, "a client")?;
        let commands = open_command_service(node, instance)?
            .subscriber_builder()
            .buffer_size(COMMAND_QOS.subscriber_buffer)
            .create()
            .map_err(|error| PortsError::Subscriber {
                service: crate::command_service_name(instance),
                error,
            })?;
        let status = open_status_service(node, instance)?
            .subscriber_builder()
            .buffer_size(STATUS_QOS.subscriber_buffer)
            .create()
            .map_err(|error| PortsError::Subscriber {
                service: crate::status_service_name(instance),
                error,
            })?;
        let model = open_model_service(node, instance)?
            .subscriber_builder()
            .buffer_size(MODEL_QOS.subscriber_buffer)
            .create()
            .map_err(|error| PortsError::Subscriber {
                service: crate::model_service_name(instance),
                error,
            })?;
        Ok(ObserverPorts {
            commands,
            status,
            model,
        })
    }
}

/// Waits up to `timeout` for a running controller: the first [`Status`]
/// after a [`JointCommand`], or one that says `waiting` (under feedback
/// `state` no command goes out before the first joint state). The
/// controller subscribes to the targets before it publishes either, so a
/// target sent after this is taken.
pub fn wait_for_controller(
    commands: &Subscriber<ipc::Service, JointCommand, ()>,
    status: &Subscriber<ipc::Service, Status, ()>,
    instance: &str,
    timeout: Duration,
) -> Result<Status, WaitError> {
    let t0 = monotonic_ns();
    let mismatch = |theirs| WaitError::LayoutMismatch {
        instance: instance.to_string(),
        theirs,
    };
    let receive = |e: iceoryx2::port::ReceiveError| WaitError::Receive(format!("{e:?}"));
    let mut commanded = false;
    let mut newest: Option<Status> = None;
    loop {
        while let Some(s) = commands.receive().map_err(receive)? {
            if s.layout_version != LAYOUT_VERSION {
                return Err(mismatch(s.layout_version));
            }
            commanded = true;
        }
        while let Some(s) = status.receive().map_err(receive)? {
            if s.layout_version != LAYOUT_VERSION {
                return Err(mismatch(s.layout_version));
            }
            newest = Some(*s.payload());
        }
        if let Some(st) = newest {
            if commanded || st.state == crate::ControllerState::Waiting as u32 {
                return Ok(st);
            }
        }
        if monotonic_ns().saturating_sub(t0) > timeout.as_nanos() as u64 {
            let (instance, waited) = (instance.to_string(), timeout);
            return Err(match (commanded, newest) {
                (true, None) => WaitError::NoStatus { instance, waited },
                _ => WaitError::NoController { instance, waited },
            });
        }
        std::thread::sleep(Duration::from_micros(100));
    }
}

/// Waits up to `timeout` for the controller's model on `model` (history 1
/// delivers it soon after connecting); checks its layout version and hash.
pub fn wait_for_model(
    model: &Subscriber<ipc::Service, ModelInfo, ()>,
    instance: &str,
    timeout: Duration,
) -> Result<ModelInfo, WaitError> {
    let t0 = monotonic_ns();
    loop {
        match model.receive() {
            Ok(Some(s)) if s.layout_version != LAYOUT_VERSION => {
                return Err(WaitError::LayoutMismatch {
                    instance: instance.to_string(),
                    theirs: s.layout_version,
                })
            }
            Ok(Some(s)) if s.hash != s.compute_hash() => {
                return Err(WaitError::Receive(format!(
                    "the model on `{instance}` fails its hash check: a corrupted or foreign payload"
                )))
            }
            Ok(Some(s)) => return Ok(*s.payload()),
            Ok(None) => {}
            Err(e) => return Err(WaitError::Receive(format!("{e:?}"))),
        }
        if monotonic_ns().saturating_sub(t0) > timeout.as_nanos() as u64 {
            return Err(WaitError::NoModel {
                instance: instance.to_string(),
                waited: timeout,
            });
        }
        std::thread::sleep(Duration::from_micros(200));
    }
}
