//! No loops: a mirror makes an instance whose commands come from Zenoh,
//! and a serving bridge puts an instance's commands on Zenoh. Both on one
//! instance would relay what the mirror takes straight back out, and a
//! chain of such relays across hosts can come round to where it started,
//! every command then circulating for ever. So a bridge does not relay: a
//! mirror refuses an instance a serving bridge on this host serves, and a
//! serving bridge refuses an instance a mirror on this host makes. Each
//! bridge's iceoryx2 node is named after its role and instance, which is
//! what the other looks for.

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;

use crate::net::BridgeError;

/// A bridge's role.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    Serve,
    Mirror,
}

impl Role {
    fn name(self) -> &'static str {
        match self {
            Role::Serve => "serve",
            Role::Mirror => "mirror",
        }
    }

    fn other(self) -> Role {
        match self {
            Role::Serve => Role::Mirror,
            Role::Mirror => Role::Serve,
        }
    }
}

/// The iceoryx2 node name of a bridge of `role` on `instance`.
pub fn node_name(role: Role, instance: &str) -> String {
    format!("rtik-bridge.{}.{instance}", role.name())
}

/// Refuses to start when a bridge of the other role is on the same
/// instance on this host.
pub fn refuse_a_loop(
    node: &Node<ipc::Service>,
    role: Role,
    instance: &str,
) -> Result<(), BridgeError> {
    let other = node_name(role.other(), instance);
    let mut pid = None;
    let _ = Node::<ipc::Service>::list(node.config(), |state| {
        if let NodeState::Alive(view) = &state {
            if let Some(d) = view.details() {
                if d.name().as_str() == other {
                    pid = Some(d.process_id().value());
                    return CallbackProgression::Stop;
                }
            }
        }
        CallbackProgression::Continue
    });
    match (pid, role) {
        (None, _) => Ok(()),
        (Some(pid), Role::Mirror) => Err(BridgeError::Config(format!(
            "a bridge on this host (pid {pid}) serves instance `{instance}` onto Zenoh: a mirror onto it would send what it takes straight back out, and round in a loop; mirror onto another --instance"
        ))),
        (Some(pid), Role::Serve) => Err(BridgeError::Config(format!(
            "instance `{instance}` is a mirror (bridge pid {pid}): serving it would send what the mirror takes straight back out, and round in a loop; serve the controller's own instance (a bridge does not relay)"
        ))),
    }
}
