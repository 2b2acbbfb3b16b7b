//! What can go wrong talking to a controller; each message says what to do.

use std::time::Duration;

use rtik_shared_types::{PortsError, UnknownValue, WaitError};

/// An error of [`crate::Connection`]: connecting, sending or waiting.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ClientError {
    /// No controller (no Status within the heartbeat timeout after
    /// connecting), a publisher that is not one, or one that speaks another
    /// layout version.
    #[error("{0}")]
    Wait(WaitError),
    /// Commands stopped coming mid-run.
    #[error("the controller on instance `{instance}` went silent: no command or Status for {:.1} s (heartbeat timeout); it crashed or was stopped: check its log, and restart it with `rtik-controller run --instance {instance}`", silent_for.as_secs_f64())]
    ControllerGone {
        instance: String,
        silent_for: Duration,
    },
    /// The node or a port could not be made (type or version mismatch,
    /// permissions, slots taken).
    #[error("{0}")]
    Ports(PortsError),
    /// The controller's model announcement could not be rebuilt.
    #[error("the model the controller on `{instance}` announces cannot be rebuilt ({error}): use matching rtik versions")]
    Model { instance: String, error: String },
    /// A payload field holds no value of its enum (another protocol version).
    #[error("{0}")]
    Unknown(#[from] UnknownValue),
    /// An observer connection was asked to send.
    #[error("an observer connection cannot send targets: open it with Connection::open")]
    Observer,
    /// iceoryx2 failed otherwise.
    #[error("iceoryx2: {0}")]
    Transport(String),
    /// The controller's watchdog tripped while a command of another state
    /// was awaited (`--feedback state` only): it brakes and holds, and
    /// refuses motions until a reset, so the wait would never end.
    #[error("the controller on instance `{instance}` faulted (`{reason}`): it brakes to rest, holds, and refuses motions until a reset; its log says why and what to do (a robot driver late or stopped: give it a core of its own), then send a reset or restart it")]
    Faulted {
        instance: String,
        /// The fault reason's name from its Status (`?` if none came).
        reason: String,
    },
}
