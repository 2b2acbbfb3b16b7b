//! The control law's settings and their defaults.

use rtik_kinematics::{Method, StepOptions, Tolerance};

use rtik_shared_types::Feedback;

use crate::velocity::TwistSettings;
use crate::Nanos;

/// Joint-state feedback and its watchdog (see `feedback.rs`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeedbackConfig {
    /// Open loop, or the measured joint state.
    pub mode: Feedback,
    /// `no_state` after this many periods without a joint state.
    pub state_timeout_periods: u64,
    /// `delayed` when a joint state is older than this many periods when
    /// it comes (arrival minus its stamp).
    pub max_state_age_periods: u64,
    /// `dropped` when more than this many consecutive samples are missing.
    pub max_missed_states: u64,
    /// `diverged` when a measured position is further than this from the
    /// command (rad, or length units for prismatic joints).
    pub resync_bound: f64,
    /// `out_of_limits` when a measured position is beyond a limit by more
    /// than this.
    pub limit_margin: f64,
    /// On `diverged`, go on from the measured posture at once (counted as
    /// a fault and a reset) instead of waiting for `reset`.
    pub auto_resync: bool,
}

impl Default for FeedbackConfig {
    fn default() -> Self {
        FeedbackConfig {
            mode: Feedback::None,
            state_timeout_periods: 50,
            max_state_age_periods: 50,
            max_missed_states: 10,
            resync_bound: 0.1,
            limit_margin: 0.01,
            auto_resync: false,
        }
    }
}

/// The control law's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoreConfig {
    /// Loop period.
    pub period: Nanos,
    /// The IK step (method and its parameters).
    pub step: StepOptions,
    /// IK iterations per tick at most.
    pub iterations_per_tick: usize,
    /// Converged when the position error (length units) and, for a pose
    /// target, the orientation error (radians) are within these.
    pub tolerance: Tolerance,
    /// Iterations per tick of the search for a joint posture (see
    /// `motion.rs`) once the Cartesian path cannot be followed.
    pub search_iterations_per_tick: usize,
    /// Largest Cartesian tip speed toward a new target, length units / s.
    pub cartesian_speed: f64,
    /// Length units one radian of tip rotation counts as, when pacing a pose
    /// path; `None`: the model's [`length_scale`](rtik_kinematics::Model::length_scale) (half
    /// its reach), so the pacing suits a model in any length unit.
    pub rotation_scale: Option<f64>,
    /// Joint velocity limit, rad/s (or length/s), for joints whose model
    /// gives none; the model's own limit applies where it is lower.
    pub joint_velocity: f64,
    /// Joint acceleration limit, rad/s^2 (or length/s^2), for joints whose
    /// model gives none; the model's own limit applies where it is lower.
    pub joint_acceleration: f64,
    /// Joint jerk limit, rad/s^3 (or length/s^3), likewise.
    pub joint_jerk: f64,
    /// How a twist is damped and slowed near singular postures.
    pub twist: TwistSettings,
    /// Multiplies every joint limit of the motion (velocity, acceleration,
    /// jerk; 1: the limits).
    pub velocity_scale: f64,
    /// Status says "stale" when no valid target came for this long.
    pub stale_after: Nanos,
    /// Ticks at the path's end without progress before the target is
    /// declared unreachable.
    pub settle_ticks: u64,
    /// Gain of the null-space pull toward the model's ready posture while
    /// tracking (0: off). It steers the arm out of singular postures such
    /// as home without disturbing the task.
    pub null_space_gain: f64,
    /// Joint-state feedback and its watchdog.
    pub feedback: FeedbackConfig,
    /// Where motion near a contact slows and stops.
    pub collision: super::guard::CollisionConfig,
}

impl Default for CoreConfig {
    fn default() -> Self {
        CoreConfig {
            period: Nanos::from_millis(1),
            step: StepOptions::with_method(Method::Lm),
            iterations_per_tick: 4,
            tolerance: Tolerance::both(1e-6),
            search_iterations_per_tick: 20,
            joint_acceleration: 600f64.to_radians(),
            joint_jerk: 30_000f64.to_radians(),
            twist: TwistSettings::default(),
            velocity_scale: 1.0,
            cartesian_speed: 100.0,
            rotation_scale: None,
            joint_velocity: std::f64::consts::PI,
            stale_after: Nanos::from_secs(1),
            settle_ticks: 200,
            null_space_gain: 0.02,
            feedback: FeedbackConfig::default(),
            collision: super::guard::CollisionConfig {
                enabled: false,
                stop_distance: None,
            },
        }
    }
}
