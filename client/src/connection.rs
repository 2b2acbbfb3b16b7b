//! A client's connection to one controller instance.

use std::time::Duration;

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use rtik_shared_types::{
    monotonic_ns, open_command_service, open_status_service, open_target_service, JointCommand,
    ServiceError, Status, Target, COMMAND_QOS, LAYOUT_VERSION, STATUS_QOS,
};

/// What can go wrong talking to a controller; each says what to do.
#[derive(Debug, Clone, PartialEq)]
pub enum ClientError {
    /// No command came within the heartbeat timeout after connecting.
    NoController { instance: String, waited: Duration },
    /// Commands stopped coming mid-run.
    ControllerGone {
        instance: String,
        silent_for: Duration,
    },
    /// Commands come but no Status within the heartbeat timeout.
    NoStatus { instance: String, waited: Duration },
    /// The controller speaks another layout version.
    LayoutMismatch { instance: String, theirs: u32 },
    /// A service could not be opened (type or version mismatch, permissions).
    Service(ServiceError),
    /// iceoryx2 failed otherwise.
    Transport(String),
}

impl std::fmt::Display for ClientError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ClientError::NoController { instance, waited } => write!(
                f,
                "no controller is running on instance `{instance}` (no command within {waited:?}): start one with `rtik-controller run --instance {instance}`"
            ),
            ClientError::ControllerGone { instance, silent_for } => write!(
                f,
                "the controller on instance `{instance}` went silent: no command for {silent_for:?} (heartbeat timeout); it crashed or was stopped"
            ),
            ClientError::NoStatus { instance, waited } => write!(
                f,
                "commands come on instance `{instance}` but no Status within {waited:?}: the publisher is not an rtik controller of this version"
            ),
            ClientError::LayoutMismatch { instance, theirs } => write!(
                f,
                "the controller on instance `{instance}` uses payload layout {theirs}, this client {LAYOUT_VERSION}: use matching rtik versions"
            ),
            ClientError::Service(e) => write!(f, "{e}"),
            ClientError::Transport(e) => write!(f, "iceoryx2: {e}"),
        }
    }
}

impl std::error::Error for ClientError {}

/// A received command with the client's receive time.
#[derive(Clone, Copy, Debug)]
pub struct Received {
    pub command: JointCommand,
    pub receive_ns: u64,
}

/// Ports to one instance, with a heartbeat on the command stream.
pub struct Connection {
    pub instance: String,
    pub heartbeat: Duration,
    _node: Node<ipc::Service>,
    targets: Publisher<ipc::Service, Target, ()>,
    commands: Subscriber<ipc::Service, JointCommand, ()>,
    status: Subscriber<ipc::Service, Status, ()>,
    last_command_ns: u64,
    last_status: Option<Status>,
    next_sequence: u64,
}

impl Connection {
    /// Opens the services and waits (up to `heartbeat`) for the first command.
    pub fn open(instance: &str, heartbeat: Duration) -> Result<Connection, ClientError> {
        set_log_level_from_env_or(LogLevel::Error);
        let node = NodeBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| ClientError::Transport(format!("cannot create a node: {e:?}")))?;
        let targets = open_target_service(&node, instance)
            .map_err(ClientError::Service)?
            .publisher_builder()
            .create()
            .map_err(|e| ClientError::Transport(format!("target publisher: {e:?}")))?;
        let commands = open_command_service(&node, instance)
            .map_err(ClientError::Service)?
            .subscriber_builder()
            .buffer_size(COMMAND_QOS.subscriber_buffer)
            .create()
            .map_err(|e| ClientError::Transport(format!("command subscriber: {e:?}")))?;
        let status = open_status_service(&node, instance)
            .map_err(ClientError::Service)?
            .subscriber_builder()
            .buffer_size(STATUS_QOS.subscriber_buffer)
            .create()
            .map_err(|e| ClientError::Transport(format!("status subscriber: {e:?}")))?;
        let mut c = Connection {
            instance: instance.to_string(),
            heartbeat,
            _node: node,
            targets,
            commands,
            status,
            last_command_ns: monotonic_ns(),
            last_status: None,
            next_sequence: 1,
        };
        let t0 = monotonic_ns();
        loop {
            match c.commands.receive() {
                Ok(Some(s)) => {
                    if s.layout_version != LAYOUT_VERSION {
                        return Err(ClientError::LayoutMismatch {
                            instance: instance.to_string(),
                            theirs: s.layout_version,
                        });
                    }
                    c.last_command_ns = monotonic_ns();
                    // The last status (history 1) says who the controller is
                    // and where the sequence numbers stand; it follows soon.
                    let t1 = monotonic_ns();
                    while c.poll_status().is_none()
                        && monotonic_ns() - t1 < heartbeat.as_nanos() as u64
                    {
                        while let Ok(Some(_)) = c.commands.receive() {}
                        std::thread::sleep(Duration::from_micros(200));
                    }
                    c.last_command_ns = monotonic_ns();
                    let Some(st) = c.last_status else {
                        return Err(ClientError::NoStatus {
                            instance: instance.to_string(),
                            waited: heartbeat,
                        });
                    };
                    c.next_sequence = st.target_sequence + 1;
                    return Ok(c);
                }
                Ok(None) => {}
                Err(e) => return Err(ClientError::Transport(format!("receive: {e:?}"))),
            }
            if monotonic_ns() - t0 > heartbeat.as_nanos() as u64 {
                return Err(ClientError::NoController {
                    instance: instance.to_string(),
                    waited: heartbeat,
                });
            }
            std::thread::sleep(Duration::from_micros(100));
        }
    }

    /// A fresh target sequence number.
    pub fn next_sequence(&mut self) -> u64 {
        let s = self.next_sequence;
        self.next_sequence += 1;
        s
    }

    pub fn send(&self, t: Target) -> Result<(), ClientError> {
        self.targets
            .send_copy(t)
            .map(|_| ())
            .map_err(|e| ClientError::Transport(format!("send target: {e:?}")))
    }

    /// The next command, if one is waiting; `ControllerGone` once the
    /// stream has been silent for longer than the heartbeat timeout.
    pub fn poll_command(&mut self) -> Result<Option<Received>, ClientError> {
        match self.commands.receive() {
            Ok(Some(s)) => {
                let receive_ns = monotonic_ns();
                self.last_command_ns = receive_ns;
                Ok(Some(Received {
                    command: *s.payload(),
                    receive_ns,
                }))
            }
            Ok(None) => {
                let silent = monotonic_ns().saturating_sub(self.last_command_ns);
                if silent > self.heartbeat.as_nanos() as u64 {
                    Err(ClientError::ControllerGone {
                        instance: self.instance.clone(),
                        silent_for: Duration::from_nanos(silent),
                    })
                } else {
                    Ok(None)
                }
            }
            Err(e) => Err(ClientError::Transport(format!("receive: {e:?}"))),
        }
    }

    /// After [`ClientError::ControllerGone`]: waits up to `timeout` for
    /// commands to come again (a restarted controller's new publisher
    /// connects to these same ports).
    pub fn wait_return(&mut self, timeout: Duration) -> Result<Received, ClientError> {
        let t0 = monotonic_ns();
        loop {
            match self.commands.receive() {
                Ok(Some(s)) => {
                    let receive_ns = monotonic_ns();
                    self.last_command_ns = receive_ns;
                    return Ok(Received {
                        command: *s.payload(),
                        receive_ns,
                    });
                }
                Ok(None) => {}
                Err(e) => return Err(ClientError::Transport(format!("receive: {e:?}"))),
            }
            let waited = monotonic_ns() - t0;
            if waited > timeout.as_nanos() as u64 {
                return Err(ClientError::ControllerGone {
                    instance: self.instance.clone(),
                    silent_for: Duration::from_nanos(waited),
                });
            }
            std::thread::sleep(Duration::from_micros(200));
        }
    }

    /// Busy-polls until a command satisfying `pred` arrives.
    pub fn wait_command(
        &mut self,
        mut pred: impl FnMut(&Received) -> bool,
    ) -> Result<Received, ClientError> {
        loop {
            if let Some(r) = self.poll_command()? {
                if pred(&r) {
                    return Ok(r);
                }
            } else {
                std::hint::spin_loop();
            }
        }
    }

    /// Drains status messages; returns the newest seen so far.
    pub fn poll_status(&mut self) -> Option<Status> {
        while let Ok(Some(s)) = self.status.receive() {
            self.last_status = Some(*s.payload());
        }
        self.last_status
    }
}
