//! The `u32` enumerations of the payloads: each has its wire values, its
//! documented names, `ALL` in wire order and a checked `TryFrom<u32>` (an
//! unknown value is an [`UnknownValue`], never a default).

use crate::UnknownValue;

/// Declares a `#[repr(u32)]` wire enumeration: `Variant = value => "name"`,
/// with `ALL`, `name()` and `TryFrom<u32>` naming `field` in its error.
macro_rules! wire_enum {
    (
        $(#[$meta:meta])*
        $name:ident, field $field:literal {
            $($(#[$vmeta:meta])* $variant:ident = $value:literal => $text:literal,)+
        }
    ) => {
        $(#[$meta])*
        #[repr(u32)]
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub enum $name {
            $($(#[$vmeta])* $variant = $value,)+
        }

        impl $name {
            /// Every value, in wire order.
            pub const ALL: [$name; [$($value),+].len()] = [$($name::$variant),+];

            /// The value's name as printed and documented.
            pub fn name(self) -> &'static str {
                match self {
                    $($name::$variant => $text,)+
                }
            }
        }

        impl TryFrom<u32> for $name {
            type Error = UnknownValue;
            fn try_from(v: u32) -> Result<$name, UnknownValue> {
                match v {
                    $($value => Ok($name::$variant),)+
                    _ => Err(UnknownValue { field: $field, value: v }),
                }
            }
        }
    };
}

wire_enum! {
    /// Which part of the tip pose a Cartesian goal or twist concerns, in
    /// [`Target::task`](crate::Target::task).
    Task, field "task" {
        /// Tip position only; orientation (and angular velocity) is free.
        Position = 0 => "position",
        /// Tip position and orientation.
        Pose = 1 => "pose",
    }
}

wire_enum! {
    /// What a [`Target`](crate::Target) asks of the controller, in
    /// [`Target::kind`](crate::Target::kind).
    Kind, field "kind" {
        /// Go to a tip position or pose (`task`, `position`, `orientation`)
        /// along the straight line.
        Goal = 0 => "goal",
        /// Go to a joint posture (`joints`), all joints in step.
        Joints = 1 => "joints",
        /// Move the tip at a velocity (`twist`, in `frame`) until `timeout_ns`
        /// passes without a newer twist.
        Twist = 2 => "twist",
        /// Move the joints at velocities (`joints`) until `timeout_ns`
        /// passes without a newer jog.
        Jog = 3 => "jog",
        /// Stop within the motion limits and hold until `resume`.
        Halt = 4 => "halt",
        /// End a halt; an unfinished goal is taken up again from where the
        /// arm stopped.
        Resume = 5 => "resume",
        /// Scale every motion by `speed_override` (0 to 1), changed smoothly.
        Override = 6 => "override",
        /// With joint-state feedback: clear a fault (or a divergence) and go
        /// on from the measured posture without a jump.
        Reset = 7 => "reset",
    }
}

wire_enum! {
    /// The frame a twist is given in, in [`Target::frame`](crate::Target::frame).
    Frame, field "frame" {
        /// The model's base frame.
        Base = 0 => "base",
        /// The tool (tip) frame, turning with the tip.
        Tool = 1 => "tool",
    }
}

wire_enum! {
    /// What the controller is doing, in `JointCommand::state` and
    /// `Status::state`.
    ControllerState, field "state" {
        /// Nothing to do: holding the start posture, or where the last
        /// stream (twist, jog) brought the arm to rest.
        Holding = 0 => "holding",
        /// Moving: toward a goal, or at a streamed velocity.
        Tracking = 1 => "tracking",
        /// At the goal (within the tolerances, or on the joint posture), at
        /// rest, holding.
        Converged = 2 => "converged",
        /// The goal is out of reach: holding at the nearest point reached.
        Unreachable = 3 => "unreachable",
        /// Shutting down: the last command and status.
        Stopped = 4 => "stopped",
        /// A halt: braking within the limits.
        Halting = 5 => "halting",
        /// Halted at rest, holding until `resume`.
        Halted = 6 => "halted",
        /// Joint-state feedback: no valid joint state yet; no command is
        /// published until one comes (the first command is that posture).
        Waiting = 7 => "waiting",
        /// The watchdog tripped (`Status::fault_reason`): braked within the
        /// limits, holding, until `reset`.
        Fault = 8 => "fault",
    }
}

wire_enum! {
    /// The kind of motion being served, in `JointCommand::mode` and
    /// `Status::mode`.
    Mode, field "mode" {
        /// None yet, or the last one ended.
        Idle = 0 => "idle",
        /// A Cartesian goal (position or pose).
        Cartesian = 1 => "cartesian",
        /// A joint-posture goal.
        Joint = 2 => "joint",
        /// A streamed twist.
        Twist = 3 => "twist",
        /// A streamed jog.
        Jog = 4 => "jog",
    }
}

wire_enum! {
    /// Why the arm moves slower than asked this tick, in
    /// `JointCommand::slowing` and `Status::slowing`.
    Slowing, field "slowing" {
        /// It is not (or it is at rest).
        None = 0 => "none",
        /// A joint limit: a velocity asked beyond a joint's limit was
        /// scaled down (jog, twist, path), or a joint stands at a position
        /// limit.
        Limit = 1 => "limit",
        /// Near a singular posture (twist): the motion toward it is damped
        /// by the smallest singular value.
        Singularity = 2 => "singularity",
        /// The speed override is below 1.
        Override = 3 => "override",
        /// A halt is stopping the arm.
        Halt = 4 => "halt",
        /// A twist or jog stream stopped (its timeout passed): ramping to
        /// rest.
        Timeout = 5 => "timeout",
        /// Near a contact (the arm with itself or with the cell): the
        /// motion toward it is slowed, or the arm brakes short of it.
        Collision = 6 => "collision",
    }
}

wire_enum! {
    /// Why the controller refused a target, in `Status::last_reject_reason`.
    RejectReason, field "last_reject_reason" {
        /// Nothing refused yet.
        None = 0 => "none",
        /// `layout_version` is not [`LAYOUT_VERSION`](crate::LAYOUT_VERSION).
        LayoutVersion = 1 => "layout_version",
        /// `task` is not a [`Task`] value.
        UnknownTask = 2 => "unknown_task",
        /// A NaN or infinite number.
        NonFinite = 3 => "non_finite",
        /// A pose goal whose quaternion is not unit (within
        /// [`UNIT_QUATERNION_TOLERANCE`](crate::UNIT_QUATERNION_TOLERANCE)).
        NonUnitQuaternion = 4 => "non_unit_quaternion",
        /// A coordinate or velocity beyond any sensible workspace (|x| >
        /// [`MAX_COORDINATE`](crate::MAX_COORDINATE)).
        OutOfRange = 5 => "out_of_range",
        /// `max_speed` negative, above 0 but below
        /// [`MIN_SPEED`](crate::MIN_SPEED), or above
        /// [`MAX_COORDINATE`](crate::MAX_COORDINATE).
        BadSpeed = 6 => "bad_speed",
        /// A pose goal while the controller runs a position-only method
        /// (`seed` or `dls`).
        UnsupportedTask = 7 => "unsupported_task",
        /// `kind` is not a [`Kind`] value.
        UnknownKind = 8 => "unknown_kind",
        /// `frame` is not a [`Frame`] value.
        UnknownFrame = 9 => "unknown_frame",
        /// `joint_count` is not the model's joint count.
        JointCount = 10 => "joint_count",
        /// A joint goal outside the model's position limits.
        JointLimit = 11 => "joint_limit",
        /// `timeout_ns` above [`MAX_TIMEOUT_NS`](crate::MAX_TIMEOUT_NS).
        BadTimeout = 12 => "bad_timeout",
        /// `speed_override` outside 0 to 1.
        BadOverride = 13 => "bad_override",
        /// A motion (goal, joints, twist, jog) while halted: send `resume`
        /// first.
        Halted = 14 => "halted",
        /// A motion while in `fault`: send `reset` first (once the driver
        /// publishes valid joint states again).
        Faulted = 15 => "faulted",
        /// Joint-state feedback and no fresh valid joint state: a motion
        /// before the first one, or a `reset` while the driver is silent.
        /// Start (or restart) the robot driver.
        NoState = 16 => "no_state",
        /// `sequence` is 0, which means "none" in `Status` and
        /// `JointCommand`: number targets from 1.
        NoSequence = 17 => "no_sequence",
        /// A `reset` from a measured state that cannot be brought to rest
        /// within the limits (beyond a position limit, or moving toward one
        /// too fast to stop before it): bring the arm inside them first.
        CannotStop = 18 => "cannot_stop",
        /// Said by a bridge's mirror, not the controller: no serving bridge
        /// was reachable, so the target was not sent (a halt too). Check
        /// the serving bridge, the network and the access list.
        Unreachable = 19 => "unreachable",
    }
}

wire_enum! {
    /// Where the controller's joint state comes from, in `Status::feedback`.
    Feedback, field "feedback" {
        /// Open loop: the controller integrates its own commands.
        None = 0 => "none",
        /// The measured joint state from `<instance>/joint_state`: it waits
        /// for the first, starts from it, and watches it.
        State = 1 => "state",
    }
}

wire_enum! {
    /// What starts a tick, in `Status::clock`.
    Clock, field "clock" {
        /// The controller's own absolute-deadline loop at its rate.
        Own = 0 => "own",
        /// Each joint state's arrival (`<instance>/joint_state_ready`
        /// event) starts a tick.
        Robot = 1 => "robot",
    }
}

wire_enum! {
    /// Why the watchdog put the controller in `fault`, in
    /// `Status::fault_reason`.
    FaultReason, field "fault_reason" {
        /// No fault yet.
        None = 0 => "none",
        /// No joint state for `state_timeout_periods` periods.
        NoState = 1 => "no_state",
        /// A joint state older than `max_state_age_periods` periods when it
        /// came (its `stamp_ns` against the controller's clock).
        Delayed = 2 => "delayed",
        /// More than `max_missed_states` consecutive samples missing (gaps
        /// in `sequence`).
        Dropped = 3 => "dropped",
        /// A joint state with the same `stamp_ns` as the one before: the
        /// driver repeats a sample.
        Frozen = 4 => "frozen",
        /// A joint state stamped before the one before it.
        StampBackwards = 5 => "stamp_backwards",
        /// A NaN or infinite position (or velocity, where valid).
        NonFinite = 6 => "non_finite",
        /// A measured position outside the model's limits (by more than
        /// `limit_margin`).
        OutOfLimits = 7 => "out_of_limits",
        /// Measured and commanded positions apart by more than
        /// `resync_bound` (the arm was moved, or the driver restarted).
        Diverged = 8 => "diverged",
        /// A `stamp_ns` ahead of the controller's clock by more than a
        /// period: refused, never the reference later states are judged
        /// against (the driver's clock is not `CLOCK_MONOTONIC`, or lies).
        StampAhead = 9 => "stamp_ahead",
        /// The controller's own loop did not tick for longer than the state
        /// timeout (stopped, or starved of CPU): it brakes from the measured
        /// state, never from its stale command.
        Stall = 10 => "stall",
        /// The measured state cannot be brought to rest within the limits
        /// (beyond a position limit, or moving toward one too fast to stop
        /// before it): no command goes out from it.
        CannotStop = 11 => "cannot_stop",
    }
}

impl RejectReason {
    /// What the sender should do about it, for an operator's log.
    pub fn advice(self) -> &'static str {
        use RejectReason as R;
        match self {
            R::None => "nothing rejected",
            R::LayoutVersion => "the target's layout_version is not the controller's: use matching rtik versions",
            R::UnknownTask => "task must be 0 (position) or 1 (pose)",
            R::NonFinite => "a NaN or infinite number in a field the kind uses: send finite values",
            R::NonUnitQuaternion => "the orientation (w, x, y, z) must be a unit quaternion (norm within 1e-6 of 1)",
            R::OutOfRange => "a coordinate, joint value or velocity above 1e9 in magnitude",
            R::BadSpeed => "max_speed must be 0 (the controller's) or from 1e-6 to 1e9",
            R::UnsupportedTask => "a pose goal needs the `lm` method: the controller runs a position-only one",
            R::UnknownKind => "kind is not a command kind of this protocol version",
            R::UnknownFrame => "frame must be 0 (base) or 1 (tool)",
            R::JointCount => "give one value per joint of the model",
            R::JointLimit => "a joint outside the model's position limits",
            R::BadTimeout => "a twist or jog timeout must be at most 1 s",
            R::BadOverride => "the speed override must be from 0 to 1",
            R::Halted => "the controller is halted: send resume first",
            R::Faulted => "the controller is in fault: send reset once the driver publishes valid joint states",
            R::NoState => "no fresh valid joint state: start the robot driver (or wait for its states)",
            R::NoSequence => "sequence 0 means none: number targets from 1",
            R::CannotStop => "the measured state cannot be brought to rest within the limits: bring the arm inside them, then reset",
            R::Unreachable => "the mirror reaches no serving bridge, so the target was not sent: check the serving bridge, the network and the access list",
        }
    }
}

// `wire_enum!` derives no `Default` (most wire enums have none that makes
// sense); a controller's own clock is the default one.
#[allow(clippy::derivable_impls)]
impl Default for Clock {
    fn default() -> Self {
        Clock::Own
    }
}

wire_enum! {
    /// What the closest pair is, in `JointCommand::closest_kind` and
    /// `Status::closest_kind`.
    ClosestKind, field "closest_kind" {
        /// Nothing is checked: the model has no collision shapes, or the
        /// guard is off.
        None = 0 => "none",
        /// Two of the arm's own shapes (`closest_shape`, `closest_other`).
        Shape = 1 => "shape",
        /// A shape and an obstacle of the cell (`closest_other` its index).
        Obstacle = 2 => "obstacle",
    }
}
