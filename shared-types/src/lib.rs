//! rtik's wire contract: the payloads, service names and QoS every process
//! uses to talk to the controller over iceoryx2 shared memory.
//!
//! Three publish-subscribe services per controller instance (default
//! instance `rtik`):
//!
//! | service | payload | publisher | rate |
//! |---|---|---|---|
//! | `<instance>/target` | [`Target`] | clients | as they like |
//! | `<instance>/command` | [`JointCommand`] | the controller (one) | every tick |
//! | `<instance>/status` | [`Status`] | the controller (one) | ~10 Hz and on every state change |
//!
//! Every payload is `#[repr(C)]`, fixed size, pointer-free, starts with a
//! layout version ([`LAYOUT_VERSION`]) and has an explicit iceoryx2 type name,
//! so C, C++ and Python processes can match it (`docs/protocol.md`). Make
//! nodes with [`node`] and ports with [`ControllerPorts::open`] or
//! [`ClientPorts::open`] (feature `iceoryx2`, on by default), so every
//! process asks for the same QoS. Without the feature the crate is the
//! plain payloads, enums and limits, with no iceoryx2 in its tree.
//!
//! ```
//! use rtik_shared_types::{Target, Task, LAYOUT_VERSION};
//! let t = Target::position(7, 123, [20.0, 20.0, 20.0]);
//! assert_eq!(t.layout_version, LAYOUT_VERSION);
//! assert_eq!(t.task, Task::Position as u32);
//! ```

#![warn(missing_docs)]

#[cfg(feature = "iceoryx2")]
use iceoryx2::prelude::*;

mod bytes;
mod enums;
mod intake;
mod joint_state;
mod model;
pub mod stop;
mod target;
mod ticks;
pub use bytes::WireBytes;
pub use enums::{
    Clock, ClosestKind, ControllerState, FaultReason, Feedback, Frame, Kind, Mode, RejectReason,
    Slowing, Task,
};
pub use intake::{Intake, INTAKE_CLIENTS, INTAKE_HALTS};
pub use joint_state::*;
pub use model::{JointKindWire, ModelInfo};
pub use target::*;
pub use ticks::TickGaps;

#[cfg(feature = "iceoryx2")]
mod ports;
#[cfg(feature = "iceoryx2")]
mod services;
#[cfg(feature = "iceoryx2")]
pub use ports::*;
#[cfg(feature = "iceoryx2")]
pub use services::*;

/// Version of the byte layout of every payload below. A receiver refuses a
/// payload whose version differs.
pub const LAYOUT_VERSION: u32 = 16;

/// Joint slots in [`JointCommand`]: the controller's model has at most this
/// many joints; `joint_count` says how many are used.
pub const MAX_JOINTS: usize = 16;

/// Bytes of [`Status::model_name`] (UTF-8, NUL-padded).
pub const MODEL_NAME_LEN: usize = 32;

/// Bytes of each of [`ModelInfo::joint_names`] (UTF-8, NUL-padded).
pub const JOINT_NAME_LEN: usize = 32;

/// A `u32` field that holds no value of its enum: a peer of another
/// version, or a corrupted payload. Never read as a default.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "unknown `{field}` value {value}: the peer speaks another rtik protocol version (this side: layout {LAYOUT_VERSION})"
)]
pub struct UnknownValue {
    /// The payload field, e.g. `state`.
    pub field: &'static str,
    /// The value found there.
    pub value: u32,
}

/// The joint command of one tick, published by the controller every tick.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("rtik::JointCommand")
)]
pub struct JointCommand {
    /// Must equal [`LAYOUT_VERSION`].
    pub layout_version: u32,
    /// A [`ControllerState`] value.
    pub state: u32,
    /// Tick number, from 0, one per period (skipped ticks after an overrun
    /// are not numbered).
    pub tick: u64,
    /// The tick's absolute deadline on `CLOCK_MONOTONIC`, ns.
    pub deadline_ns: u64,
    /// `CLOCK_MONOTONIC` just before publishing, ns.
    pub publish_ns: u64,
    /// Sequence number of the target this command serves (0: none yet);
    /// with `target_client_id`, which sender's.
    pub target_sequence: u64,
    /// That target's `send_time_ns`.
    pub target_send_ns: u64,
    /// Joints used in `q` and `qdot`.
    pub joint_count: u32,
    /// Zero; keeps `q` 8-byte aligned.
    pub reserved: u32,
    /// Joint positions, radians (or length units for prismatic joints).
    pub q: [f64; MAX_JOINTS],
    /// Joint velocities of the commanded state, per second (the
    /// trajectory's own, not the change of `q` over a tick).
    pub qdot: [f64; MAX_JOINTS],
    /// Distance from the tip to the served target's position, length
    /// units (0 before the first target).
    pub position_error: f64,
    /// Angle of the rotation from the tip's orientation to the served
    /// target's, radians, in `[0, pi]` (0 for a position target and before
    /// the first target).
    pub orientation_error: f64,
    /// Smallest singular value of the task Jacobian at `q`.
    pub sigma_min: f64,
    /// Tip position at `q`.
    pub tip: [f64; 3],
    /// Joint accelerations of the commanded state, per second squared.
    pub qddot: [f64; MAX_JOINTS],
    /// The time along the trajectory this setpoint is for, CLOCK_MONOTONIC
    /// ns: tick 0's deadline plus `(tick + 1)` periods (with no overrun,
    /// this tick's deadline plus one period; behind the wall clock by the
    /// deadlines an overrun skipped).
    pub trajectory_time_ns: u64,
    /// A [`Mode`] value: the kind of motion served.
    pub mode: u32,
    /// A [`Slowing`] value: why the arm moves slower than asked.
    pub slowing: u32,
    /// The speed override in force this tick, 0 to 1 (it follows the one
    /// asked for at a bounded rate).
    pub speed_override: f64,
    /// `CLOCK_MONOTONIC` once the tick, after waking, had taken the joint
    /// states that came: the time the control core was given for this
    /// tick's targets and states (no state taken is stamped after it).
    pub wake_ns: u64,
    /// Targets taken since start (valid or not), this tick's included.
    pub targets_taken: u64,
    /// Joint states taken since start (valid or not), this tick's included.
    pub states_taken: u64,
    /// The `client_id` of the target this command serves (0: none yet, or
    /// a sender that gave none): sequence numbers are per client, so this
    /// and `target_sequence` name the target.
    pub target_client_id: u64,
    /// The signed distance of the closest pair at `q` (the arm with itself,
    /// or with the cell), length units: negative is a contact's depth; 0
    /// when `closest_kind` is `none`.
    pub closest_distance: f64,
    /// The arm's shape of that pair (an index into the model's collision
    /// shapes).
    pub closest_shape: u32,
    /// The other: a shape's index, or an obstacle's (by `closest_kind`).
    pub closest_other: u32,
    /// A [`ClosestKind`] value.
    pub closest_kind: u32,
    /// Zero; keeps the payload 8-byte sized.
    pub reserved_closest: u32,
}

impl JointCommand {
    /// Whether this command serves target `sequence` of sender `client_id`
    /// (sequence numbers are per sender).
    pub fn serves(&self, client_id: u64, sequence: u64) -> bool {
        self.target_client_id == client_id && self.target_sequence == sequence
    }

    /// The decoded [`ControllerState`]; an unknown value is an error.
    pub fn state(&self) -> Result<ControllerState, UnknownValue> {
        ControllerState::try_from(self.state)
    }

    /// The decoded [`Mode`].
    pub fn mode(&self) -> Result<Mode, UnknownValue> {
        Mode::try_from(self.mode)
    }

    /// The decoded [`Slowing`].
    pub fn slowing(&self) -> Result<Slowing, UnknownValue> {
        Slowing::try_from(self.slowing)
    }

    /// The decoded [`ClosestKind`].
    pub fn closest_kind(&self) -> Result<ClosestKind, UnknownValue> {
        ClosestKind::try_from(self.closest_kind)
    }
}

impl Default for JointCommand {
    fn default() -> Self {
        JointCommand {
            layout_version: LAYOUT_VERSION,
            state: ControllerState::Holding as u32,
            tick: 0,
            deadline_ns: 0,
            publish_ns: 0,
            target_sequence: 0,
            target_send_ns: 0,
            joint_count: 0,
            reserved: 0,
            q: [0.0; MAX_JOINTS],
            qdot: [0.0; MAX_JOINTS],
            position_error: 0.0,
            orientation_error: 0.0,
            sigma_min: 0.0,
            tip: [0.0; 3],
            qddot: [0.0; MAX_JOINTS],
            trajectory_time_ns: 0,
            mode: Mode::Idle as u32,
            slowing: Slowing::None as u32,
            speed_override: 1.0,
            wake_ns: 0,
            targets_taken: 0,
            states_taken: 0,
            target_client_id: 0,
            closest_distance: 0.0,
            closest_shape: 0,
            closest_other: 0,
            closest_kind: ClosestKind::None as u32,
            reserved_closest: 0,
        }
    }
}

/// Four percentiles of a latency histogram, ns.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("rtik::Percentiles")
)]
pub struct Percentiles {
    /// Median.
    pub p50_ns: u64,
    /// 99th percentile.
    pub p99_ns: u64,
    /// 99.9th percentile.
    pub p999_ns: u64,
    /// Largest value recorded.
    pub max_ns: u64,
}

/// The controller's health, ~10 Hz and on every state change.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("rtik::Status"))]
pub struct Status {
    /// Must equal [`LAYOUT_VERSION`].
    pub layout_version: u32,
    /// A [`ControllerState`] value.
    pub state: u32,
    /// The controller's process id.
    pub pid: u32,
    /// Joints of the model.
    pub joint_count: u32,
    /// Status message number, from 0.
    pub sequence: u64,
    /// `CLOCK_MONOTONIC` when written, ns.
    pub time_ns: u64,
    /// Configured loop rate, Hz.
    pub rate_hz: f64,
    /// Ticks run.
    pub ticks: u64,
    /// Ticks whose work ran past the next deadline.
    pub overruns: u64,
    /// Targets taken from the target service (valid or not).
    pub targets_received: u64,
    /// Targets refused (see `last_reject_reason`).
    pub targets_rejected: u64,
    /// Targets replaced by a newer one before a tick could serve them.
    pub targets_superseded: u64,
    /// A [`RejectReason`] value: why the last refused target was refused.
    pub last_reject_reason: u32,
    /// 1 when no valid target has come for longer than the configured stale
    /// time (the controller keeps holding; it never moves on its own).
    pub stale: u32,
    /// Sequence number of the target being served (0: none).
    pub target_sequence: u64,
    /// Wake-up lateness (wake time minus deadline) since start.
    pub lateness: Percentiles,
    /// Wake-up lateness over the last status interval.
    pub lateness_interval: Percentiles,
    /// Tick compute time (wake to publish) since start.
    pub compute: Percentiles,
    /// Tick compute time over the last status interval.
    pub compute_interval: Percentiles,
    /// Heap allocations on the loop thread by rtik's own code since start
    /// (0 is the guarantee).
    pub loop_allocations: u64,
    /// Heap allocations on the loop thread inside iceoryx2 calls since start
    /// (iceoryx2 0.10 allocates once per loaned sample; see README).
    pub transport_allocations: u64,
    /// Time since the last valid target, ns (`u64::MAX` before the first).
    pub target_age_ns: u64,
    /// The model's name, UTF-8, NUL-padded.
    pub model_name: [u8; MODEL_NAME_LEN],
    /// Calls into the system allocator (allocate, free, resize) from the
    /// loop thread since start: requests its real-time pool could not
    /// serve (0 is the guarantee).
    pub system_allocations: u64,
    /// The most bytes of the loop thread's real-time pool in use at once.
    pub pool_high_water_bytes: u64,
    /// A [`Mode`] value: the kind of motion served.
    pub mode: u32,
    /// A [`Slowing`] value: why the arm moves slower than asked.
    pub slowing: u32,
    /// The speed override in force, 0 to 1.
    pub speed_override: f64,
    /// The speed override last asked for (the one in force follows it).
    pub requested_override: f64,
    /// Halts taken since start.
    pub halts: u64,
    /// Twist and jog streams that stopped (their timeout passed) since
    /// start: each ramped the arm to rest.
    pub stream_timeouts: u64,
    /// Joint states taken from `<instance>/joint_state` since start (valid
    /// or not).
    pub states_received: u64,
    /// Joint states refused (another layout version, another joint count,
    /// no position, a NaN or infinite position).
    pub states_rejected: u64,
    /// Time since the last valid joint state, ns (`u64::MAX` before the
    /// first).
    pub state_age_ns: u64,
    /// The largest difference over the joints between the last valid
    /// joint state's positions and the command of the tick that took it
    /// (0 before the first).
    pub state_error: f64,
    /// A [`Feedback`] value: open loop, or the measured joint state.
    pub feedback: u32,
    /// A [`Clock`] value: what starts a tick.
    pub clock: u32,
    /// A [`FaultReason`] value: the last fault's reason (`none` before the
    /// first; `state` says whether it is in force).
    pub fault_reason: u32,
    /// Zero; keeps the next field 8-byte aligned.
    pub reserved: u32,
    /// Faults since start (every trip of the watchdog, auto-resyncs too).
    pub faults: u64,
    /// Resets taken since start (`reset` commands and automatic resyncs).
    pub resets: u64,
    /// Joint-state samples missing since start (gaps in their `sequence`).
    pub states_missed: u64,
    /// The last valid joint state's `sequence` (0 before the first).
    pub state_sequence: u64,
    /// How old the last valid joint state was when it came: arrival minus
    /// its `stamp_ns`, ns (0 before the first).
    pub state_delay_ns: u64,
    /// `client_id` of the target being served (0: none, or not said).
    pub target_client_id: u64,
    /// `client_id` of the last target rejected (0: none, or not said);
    /// `last_reject_reason` says why. A Status goes out at once on every
    /// rejection.
    pub rejected_client_id: u64,
    /// `sequence` of the last target rejected (0: none).
    pub rejected_sequence: u64,
    /// The loop's own stalls since start: ticks after a gap longer than the
    /// state timeout (the controller stopped, or starved of CPU).
    pub stalls: u64,
    /// Targets missing by their senders' sequence numbers (per
    /// `client_id`, 0 excluded): overwritten in `I/target` before a tick
    /// took them.
    pub targets_lost: u64,
    /// Halts and resumes taken from their copy on `I/halt` because the
    /// original on `I/target` was overwritten.
    pub halts_recovered: u64,
    /// `clock = robot`: wake-ups that were not ticks (a notification with no
    /// new joint state, a state stamped too soon, or one ahead of the wall
    /// clock).
    pub wakeups_ignored: u64,
    /// The closest pair at the commanded posture, as in [`JointCommand`].
    pub closest_distance: f64,
    /// The guard's stop distance: no pair comes nearer (0: guard off).
    pub stop_distance: f64,
    /// Times the guard braked the arm short of a contact.
    pub collision_stops: u64,
    /// The cell's version: 0 with none, counting up from 1 with each one
    /// taken.
    pub scene_version: u64,
    /// The arm's shape of the closest pair, as in [`JointCommand`].
    pub closest_shape: u32,
    /// The other of the closest pair, as in [`JointCommand`].
    pub closest_other: u32,
    /// A [`ClosestKind`] value.
    pub closest_kind: u32,
    /// The model's collision shapes the guard checks (0: guard off, or none).
    pub collision_shapes: u32,
    /// The cell's obstacles.
    pub obstacles: u32,
    /// Zero; keeps the payload 8-byte sized.
    pub reserved_collision: u32,
}

impl Default for Status {
    fn default() -> Self {
        Status {
            layout_version: LAYOUT_VERSION,
            state: ControllerState::Holding as u32,
            pid: 0,
            joint_count: 0,
            sequence: 0,
            time_ns: 0,
            rate_hz: 0.0,
            ticks: 0,
            overruns: 0,
            targets_received: 0,
            targets_rejected: 0,
            targets_superseded: 0,
            last_reject_reason: RejectReason::None as u32,
            stale: 0,
            target_sequence: 0,
            lateness: Percentiles::default(),
            lateness_interval: Percentiles::default(),
            compute: Percentiles::default(),
            compute_interval: Percentiles::default(),
            loop_allocations: 0,
            transport_allocations: 0,
            target_age_ns: u64::MAX,
            model_name: [0; MODEL_NAME_LEN],
            system_allocations: 0,
            pool_high_water_bytes: 0,
            mode: Mode::Idle as u32,
            slowing: Slowing::None as u32,
            speed_override: 1.0,
            requested_override: 1.0,
            halts: 0,
            stream_timeouts: 0,
            states_received: 0,
            states_rejected: 0,
            state_age_ns: u64::MAX,
            state_error: 0.0,
            feedback: Feedback::None as u32,
            clock: Clock::Own as u32,
            fault_reason: FaultReason::None as u32,
            reserved: 0,
            faults: 0,
            resets: 0,
            states_missed: 0,
            state_sequence: 0,
            state_delay_ns: 0,
            target_client_id: 0,
            rejected_client_id: 0,
            rejected_sequence: 0,
            stalls: 0,
            targets_lost: 0,
            halts_recovered: 0,
            wakeups_ignored: 0,
            closest_distance: 0.0,
            stop_distance: 0.0,
            collision_stops: 0,
            scene_version: 0,
            closest_shape: 0,
            closest_other: 0,
            closest_kind: ClosestKind::None as u32,
            collision_shapes: 0,
            obstacles: 0,
            reserved_collision: 0,
        }
    }
}

impl Status {
    /// The decoded [`ControllerState`]; an unknown value is an error.
    pub fn state(&self) -> Result<ControllerState, UnknownValue> {
        ControllerState::try_from(self.state)
    }

    /// The decoded [`Mode`].
    pub fn mode(&self) -> Result<Mode, UnknownValue> {
        Mode::try_from(self.mode)
    }

    /// The decoded [`Slowing`].
    pub fn slowing(&self) -> Result<Slowing, UnknownValue> {
        Slowing::try_from(self.slowing)
    }

    /// The decoded reason of the last refused target.
    pub fn last_reject_reason(&self) -> Result<RejectReason, UnknownValue> {
        RejectReason::try_from(self.last_reject_reason)
    }

    /// The model name as text.
    pub fn model(&self) -> &str {
        text(&self.model_name)
    }

    /// Writes `name` into `model_name`, truncated at a character boundary.
    pub fn set_model(&mut self, name: &str) {
        set_text(&mut self.model_name, name);
    }
}

/// Writes `name` into a NUL-padded field, truncated at a character boundary.
pub fn set_text(field: &mut [u8], name: &str) {
    field.fill(0);
    let mut end = name.len().min(field.len());
    while !name.is_char_boundary(end) {
        end -= 1;
    }
    field[..end].copy_from_slice(&name.as_bytes()[..end]);
}

/// A NUL-padded UTF-8 field as text (`?` if it is not UTF-8).
pub fn text(field: &[u8]) -> &str {
    let end = field.iter().position(|&b| b == 0).unwrap_or(field.len());
    std::str::from_utf8(&field[..end]).unwrap_or("?")
}

/// `CLOCK_MONOTONIC` now, ns: the clock every timestamp in the payloads uses.
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes the timespec we pass; CLOCK_MONOTONIC
    // always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}
