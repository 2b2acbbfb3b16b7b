//! The control law as a pure step: `(state, newest target, tick) -> command`.
//!
//! Nothing here touches shared memory, the clock or the heap: the shell
//! (`rtik-controller`'s runtime) reads targets, takes the time, sleeps and publishes;
//! this module decides. So overrun handling, rejection, superseding, holding
//! and path progress are tested deterministically, without sleeping.
//!
//! ```
//! use rtik_control::{ControlCore, CoreConfig, Nanos, Tick};
//! use rtik_kinematics::Model;
//! use rtik_shared_types::{ControllerState, Target};
//!
//! let arm = Model::seed_arm();
//! let start = arm.ready();
//! let mut core = ControlCore::new(arm, CoreConfig::default(), start);
//! core.offer(&Target::position(1, 0, [20.0, 20.0, 20.0]), Nanos::ZERO);
//! let period = core.config().period;
//! for k in 0..5000 {
//!     core.tick(&Tick::at(k, period * k));
//! }
//! assert_eq!(core.command().state, ControllerState::Converged as u32);
//! ```

// Kinematics reads best with explicit joint indices.
#![allow(clippy::needless_range_loop)]

mod core;
mod motion;
mod path;
mod schedule;
mod smoother;
mod stats;
mod time;
mod velocity;

pub use self::core::{
    validate_wire_target, CollisionConfig, ControlCore, CoreConfig, Counters, FeedbackConfig,
    GuardDistances, ShellFigures, StateRefusal, Tick, TickOutput, OVERRIDE_RATE,
};
pub use path::{Path, PathBounds, Progress};
pub use schedule::{RobotClock, Schedule, WakeUp, ROBOT_CLOCK_BURST};
pub use smoother::{JointSmoother, LimitError, MotionLimits, MAX_JERK_PER_ACCELERATION};
pub use stats::{LatencyStats, TimeHistograms};
pub use time::Nanos;
pub use velocity::{joint_rate, limit_velocity, task_sigma, twist_velocity, TwistSettings};
