//! What the runtime reports, through a trait the binary implements: the
//! library itself never prints.

use rtik_control::Nanos;
use rtik_shared_types::{ControllerState, FaultReason, RejectReason};

/// One thing worth telling the operator. Times (`at`) are from the first
/// deadline (`None`: after the loop ended).
#[derive(Clone, Copy, Debug)]
pub enum Report<'a> {
    /// The configuration in force, as text.
    Config(&'a str),
    /// Something the controller does differently than asked (affinity,
    /// priority or memory locking refused).
    Warning(&'a str),
    /// The ports are up and the loop runs.
    Serving {
        instance: &'a str,
        cleaned_dead_nodes: u64,
    },
    State {
        at: Option<Nanos>,
        state: ControllerState,
        target: u64,
        /// Length units.
        position_error: f64,
        /// Radians.
        orientation_error: f64,
    },
    Rejected {
        at: Nanos,
        sequence: u64,
        client_id: u64,
        reason: RejectReason,
    },
    /// The loop's own stall (see [`super::Event::Stall`]).
    Stall {
        at: Nanos,
        gap: Nanos,
        feedback: bool,
    },
    /// The watchdog tripped (see [`super::Event::Fault`]).
    Fault {
        at: Nanos,
        reason: FaultReason,
        resynced: bool,
        refused: Option<rtik_control::StateRefusal>,
    },
    /// The first malformed joint state of its kind.
    StateRefused {
        at: Nanos,
        refusal: rtik_control::StateRefusal,
    },
    /// Overruns in the last second (summarised, so a struggling loop
    /// cannot flood the log).
    Overruns { at: Nanos, count: u64 },
    /// The resources of dead nodes (crashed clients) were removed.
    DeadNodesRemoved { at: Nanos, count: u64 },
    /// A line iceoryx2 logged (through the non-blocking queue).
    Transport(&'a str),
    /// iceoryx2 log lines dropped in all (the queue was full).
    TransportDropped(u64),
}

/// Where the runtime's reports go.
pub trait Output {
    fn report(&mut self, report: Report<'_>);
}

/// Reports what iceoryx2 logged since the last call (its lines and the
/// count of dropped ones).
pub fn report_transport_log(out: &mut dyn Output) {
    crate::iox_log::take_pending(|p| match p {
        crate::iox_log::Pending::Line(text) => out.report(Report::Transport(text)),
        crate::iox_log::Pending::Dropped(n) => out.report(Report::TransportDropped(n)),
    });
}

/// Reports nothing.
pub struct Silent;

impl Output for Silent {
    fn report(&mut self, _: Report<'_>) {}
}
