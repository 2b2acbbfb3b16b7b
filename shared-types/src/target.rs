//! The one payload clients send: [`Target`], a command of any [`Kind`].

#[cfg(feature = "iceoryx2")]
use iceoryx2::prelude::*;

use crate::{Frame, Kind, RejectReason, Task, LAYOUT_VERSION, MAX_JOINTS};

/// The smallest non-zero `max_speed` accepted, units/s.
pub const MIN_SPEED: f64 = 1e-6;

/// A pose goal's quaternion norm may differ from 1 by at most this.
pub const UNIT_QUATERNION_TOLERANCE: f64 = 1e-6;

/// A coordinate or velocity beyond this is refused as absurd, whatever the
/// model.
pub const MAX_COORDINATE: f64 = 1e9;

/// A twist or jog stream's dead-man time when its `timeout_ns` is 0, ns.
pub const DEFAULT_TIMEOUT_NS: u64 = 100_000_000;

/// The longest `timeout_ns` accepted, ns: a stream that stops moves the arm
/// for at most this long before it ramps to rest.
pub const MAX_TIMEOUT_NS: u64 = 1_000_000_000;

/// A command to the controller, sent by a client on `<instance>/target`:
/// a goal (Cartesian or joint), a streamed velocity (twist, jog), or a
/// halt, resume or speed override. Fields a kind does not use are ignored.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("rtik::Target"))]
pub struct Target {
    /// Must equal [`LAYOUT_VERSION`].
    pub layout_version: u32,
    /// A [`Task`] value (goal and twist).
    pub task: u32,
    /// The sender's sequence number; echoed in every command that serves it.
    pub sequence: u64,
    /// `CLOCK_MONOTONIC` at send time, nanoseconds (the intended send time
    /// for a load generator).
    pub send_time_ns: u64,
    /// Tip position in the model's base frame and length unit (goal).
    pub position: [f64; 3],
    /// Unit quaternion `(w, x, y, z)` (goal with [`Task::Pose`]).
    pub orientation: [f64; 4],
    /// Largest Cartesian tip speed toward this goal, length units per
    /// second; `0` means the controller's configured speed; otherwise at
    /// least [`MIN_SPEED`] (goal).
    pub max_speed: f64,
    /// A [`Kind`] value.
    pub kind: u32,
    /// A [`Frame`] value (twist).
    pub frame: u32,
    /// Entries of `joints` used: the model's joint count (joints, jog).
    pub joint_count: u32,
    /// Zero; keeps `joints` 8-byte aligned.
    pub reserved: u32,
    /// Joint positions (joints) or velocities per second (jog).
    pub joints: [f64; MAX_JOINTS],
    /// Linear velocity (length units/s) then angular velocity (rad/s) of the
    /// tip, in `frame` (twist; the angular part is ignored for
    /// [`Task::Position`]).
    pub twist: [f64; 6],
    /// Twist and jog: the arm ramps to rest when no newer twist or jog came
    /// this long after this one, ns; 0: [`DEFAULT_TIMEOUT_NS`]; at most
    /// [`MAX_TIMEOUT_NS`].
    pub timeout_ns: u64,
    /// Override: the factor, 0 to 1, every motion's speed is scaled by.
    pub speed_override: f64,
    /// Who sent it: a number the sender picks, the same for all its
    /// targets (0: not said). `Status` names the client of the target served
    /// and of the last one rejected. `rtik-client` uses its process id times
    /// 2^32 plus its connection number.
    pub client_id: u64,
}

impl Target {
    /// A command of `kind` with every other field zero (and the identity
    /// orientation).
    pub fn of_kind(kind: Kind, sequence: u64, send_time_ns: u64) -> Target {
        Target {
            layout_version: LAYOUT_VERSION,
            task: Task::Position as u32,
            sequence,
            send_time_ns,
            position: [0.0; 3],
            orientation: [1.0, 0.0, 0.0, 0.0],
            max_speed: 0.0,
            kind: kind as u32,
            frame: Frame::Base as u32,
            joint_count: 0,
            reserved: 0,
            joints: [0.0; MAX_JOINTS],
            twist: [0.0; 6],
            timeout_ns: 0,
            speed_override: 0.0,
            client_id: 0,
        }
    }

    /// A tip-position goal at the controller's configured speed.
    pub fn position(sequence: u64, send_time_ns: u64, position: [f64; 3]) -> Target {
        Target {
            position,
            ..Target::of_kind(Kind::Goal, sequence, send_time_ns)
        }
    }

    /// A tip position and orientation goal (unit quaternion `w, x, y, z`).
    pub fn pose(
        sequence: u64,
        send_time_ns: u64,
        position: [f64; 3],
        orientation: [f64; 4],
    ) -> Target {
        Target {
            task: Task::Pose as u32,
            orientation,
            ..Target::position(sequence, send_time_ns, position)
        }
    }

    /// A joint-posture goal (`q.len()` joints, at most [`MAX_JOINTS`]).
    pub fn joints(sequence: u64, send_time_ns: u64, q: &[f64]) -> Target {
        let mut t = Target::of_kind(Kind::Joints, sequence, send_time_ns);
        t.set_joints(q);
        t
    }

    /// A twist: tip velocity `[vx, vy, vz, wx, wy, wz]` in `frame`, for
    /// `timeout_ns` (0: the default).
    pub fn twist(
        sequence: u64,
        send_time_ns: u64,
        task: Task,
        frame: Frame,
        twist: [f64; 6],
        timeout_ns: u64,
    ) -> Target {
        Target {
            task: task as u32,
            frame: frame as u32,
            twist,
            timeout_ns,
            ..Target::of_kind(Kind::Twist, sequence, send_time_ns)
        }
    }

    /// A jog: joint velocities (`qdot.len()` joints), for `timeout_ns` (0:
    /// the default).
    pub fn jog(sequence: u64, send_time_ns: u64, qdot: &[f64], timeout_ns: u64) -> Target {
        let mut t = Target::of_kind(Kind::Jog, sequence, send_time_ns);
        t.set_joints(qdot);
        t.timeout_ns = timeout_ns;
        t
    }

    /// A speed override, 0 to 1.
    pub fn speed_override(sequence: u64, send_time_ns: u64, factor: f64) -> Target {
        Target {
            speed_override: factor,
            ..Target::of_kind(Kind::Override, sequence, send_time_ns)
        }
    }

    /// Writes `values` into `joints` (at most [`MAX_JOINTS`]) and
    /// `joint_count`.
    pub fn set_joints(&mut self, values: &[f64]) {
        let n = values.len().min(MAX_JOINTS);
        self.joints = [0.0; MAX_JOINTS];
        self.joints[..n].copy_from_slice(&values[..n]);
        self.joint_count = n as u32;
    }

    /// The controller's acceptance rules, in the order they are applied
    /// (the first broken rule is the reason): the layout version, the kind,
    /// then the kind's own fields (see `docs/protocol.md`, "Target rules").
    /// The model adds its own (a joint count, a joint goal within the
    /// limits, a pose under a position-only method).
    pub fn check(&self) -> Result<Kind, RejectReason> {
        if self.layout_version != LAYOUT_VERSION {
            return Err(RejectReason::LayoutVersion);
        }
        if self.sequence == 0 {
            return Err(RejectReason::NoSequence);
        }
        let kind = Kind::try_from(self.kind).map_err(|_| RejectReason::UnknownKind)?;
        match kind {
            Kind::Goal => self.check_goal()?,
            Kind::Joints => self.check_joints()?,
            Kind::Twist => {
                let task = self.task()?;
                Frame::try_from(self.frame).map_err(|_| RejectReason::UnknownFrame)?;
                // The angular part is unused for a position twist: ignored,
                // as every field a kind does not use.
                let used = match task {
                    Task::Position => &self.twist[..3],
                    Task::Pose => &self.twist[..],
                };
                check_values(used)?;
                self.check_timeout()?;
            }
            Kind::Jog => {
                self.check_joints()?;
                self.check_timeout()?;
            }
            Kind::Halt | Kind::Resume | Kind::Reset => {}
            Kind::Override => {
                if !self.speed_override.is_finite() {
                    return Err(RejectReason::NonFinite);
                }
                if !(0.0..=1.0).contains(&self.speed_override) {
                    return Err(RejectReason::BadOverride);
                }
            }
        }
        Ok(kind)
    }

    /// The decoded task.
    pub fn task(&self) -> Result<Task, RejectReason> {
        Task::try_from(self.task).map_err(|_| RejectReason::UnknownTask)
    }

    /// The twist's frame ([`Frame::Base`] for an unknown value: check first).
    pub fn frame(&self) -> Frame {
        Frame::try_from(self.frame).unwrap_or(Frame::Base)
    }

    /// The used entries of `joints`.
    pub fn joint_values(&self) -> &[f64] {
        &self.joints[..(self.joint_count as usize).min(MAX_JOINTS)]
    }

    /// The stream's dead-man time, ns.
    pub fn timeout(&self) -> u64 {
        if self.timeout_ns == 0 {
            DEFAULT_TIMEOUT_NS
        } else {
            self.timeout_ns
        }
    }

    fn check_goal(&self) -> Result<(), RejectReason> {
        let task = self.task()?;
        if !self.max_speed.is_finite() {
            return Err(RejectReason::NonFinite);
        }
        if self.max_speed < 0.0
            || (self.max_speed > 0.0 && self.max_speed < MIN_SPEED)
            || self.max_speed > MAX_COORDINATE
        {
            return Err(RejectReason::BadSpeed);
        }
        if !self.position.iter().all(|c| c.is_finite()) {
            return Err(RejectReason::NonFinite);
        }
        if task == Task::Pose {
            if !self.orientation.iter().all(|c| c.is_finite()) {
                return Err(RejectReason::NonFinite);
            }
            let norm = self.orientation.iter().map(|c| c * c).sum::<f64>().sqrt();
            if (norm - 1.0).abs() > UNIT_QUATERNION_TOLERANCE {
                return Err(RejectReason::NonUnitQuaternion);
            }
        }
        check_values(&self.position)
    }

    fn check_joints(&self) -> Result<(), RejectReason> {
        if self.joint_count == 0 || self.joint_count as usize > MAX_JOINTS {
            return Err(RejectReason::JointCount);
        }
        check_values(self.joint_values())
    }

    fn check_timeout(&self) -> Result<(), RejectReason> {
        if self.timeout_ns > MAX_TIMEOUT_NS {
            return Err(RejectReason::BadTimeout);
        }
        Ok(())
    }
}

/// Finite, then within [`MAX_COORDINATE`].
fn check_values(values: &[f64]) -> Result<(), RejectReason> {
    if !values.iter().all(|c| c.is_finite()) {
        return Err(RejectReason::NonFinite);
    }
    if values.iter().any(|c| c.abs() > MAX_COORDINATE) {
        return Err(RejectReason::OutOfRange);
    }
    Ok(())
}
