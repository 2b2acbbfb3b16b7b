//! Why the controller could not start.

use rtik_shared_types::PortsError;

/// Why [`super::run`] could not start serving; each says what to do.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    /// The configuration or model cannot be served (e.g. a start posture
    /// outside the joint limits).
    #[error("{0}")]
    Config(String),
    /// A service of the transport could not be used at start (the model's
    /// announcement, the robot clock's event).
    #[error("{0}")]
    Transport(String),
    /// The node or a port could not be made (another controller holds the
    /// instance, permissions, shared memory).
    #[error("{0}")]
    Ports(#[from] PortsError),
    /// The operating system refused the loop thread.
    #[error("cannot start the loop thread: {0}")]
    Thread(#[from] std::io::Error),
    /// The loop thread ended before it reported its ports.
    #[error("the loop thread ended during start-up")]
    Vanished,
    /// The loop thread panicked (a bug: please report it).
    #[error("the loop thread panicked")]
    Panicked,
}
