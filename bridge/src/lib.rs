//! `rtik-bridge`: an rtik instance on a Zenoh network.
//!
//! Two roles, each its own process, so the controller's loop never waits
//! on a network:
//!
//! - [`serve`] runs beside the controller. Targets put on Zenoh at
//!   `<prefix>/target` go to the instance's `target` service; the
//!   instance's commands, status and model go out as `<prefix>/command`,
//!   `<prefix>/status` and `<prefix>/model` (a queryable answers the model
//!   to a bridge that starts later).
//! - [`mirror`] runs on another host (or the same one) and makes a local
//!   instance out of a bridged one: it publishes the commands, status and
//!   model it receives on the local instance's services and forwards the
//!   local targets to Zenoh. Every rtik client (`rtik-client`, the Python
//!   package) then works through it unchanged.
//!
//! A payload crosses as its bytes ([`rtik_shared_types::WireBytes`]),
//! unchanged; each side refuses one of the wrong size or layout version
//! ([`payload`]) with a message that says what to do.

pub mod access;
pub mod loops;
pub mod mirror;
pub mod net;
pub mod payload;
pub mod peers;
pub mod serve;
pub mod stamp;
pub mod watch;

pub use net::{BridgeError, Link, Net};

/// The Zenoh key of `service` (`target`, `command`, `status`, `model`)
/// under `prefix`.
pub fn key(prefix: &str, service: &str) -> String {
    format!("{prefix}/{service}")
}

/// The default key prefix of an instance: `rtik/<instance>`.
pub fn default_prefix(instance: &str) -> String {
    format!("rtik/{instance}")
}
