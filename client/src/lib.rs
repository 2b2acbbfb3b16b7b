//! rtik-client: the Rust client library of an rtik controller, the twin of
//! the Python package `rtik`. Connect to an instance, send goals, twists,
//! jogs, halts and overrides, and wait for the commands and Status that say
//! what became of them; every error says what to do.
//!
//! ```no_run
//! use std::time::Duration;
//! use rtik_client::{ClientError, Connection};
//!
//! fn main() -> Result<(), ClientError> {
//!     let mut c = Connection::open("rtik", Duration::from_secs(2))?;
//!     let home = vec![0.0; c.model().dof()];
//!     let done = c.go_to_joints(&home, 10_000_000_000, |_| {})?;
//!     println!("converged: {}", done.is_some());
//!     Ok(())
//! }
//! ```
//!
//! - [`connection`]: the services of one instance, a heartbeat on the
//!   command stream, a missing or vanished controller said so.
//! - [`limits`]: the limits every command keeps, from the announcement,
//!   and a check of commands against them.

pub mod connection;
mod error;
pub mod limits;

pub use connection::{Capture, Connection, Received};
pub use error::ClientError;
pub use limits::{CommandLimits, LimitCheck};
