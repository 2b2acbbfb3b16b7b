//! The knobs of a step and of a solve, with defaults that work on the seed
//! arm and on models of a similar scale.

use super::{Evaluation, Method, NullSpace};
use crate::model::JointVector;

/// Weights of the task error: position and orientation. For a pose goal
/// the position error is first measured in units of the model's
/// [`length_scale`](crate::Model::length_scale) (half its reach), so the
/// weights are relative and the defaults suit an arm in metres as well as
/// one in the paper's units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Weights {
    pub position: f64,
    pub orientation: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Weights {
            position: 1.0,
            orientation: 1.0,
        }
    }
}

/// Options of one IK step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOptions {
    pub method: Method,
    pub weights: Weights,
    /// `lm`: the constant part `w_bar` of the damping `E + w_bar`.
    pub lm_bias: f64,
    /// `dls`: damping starts when the smallest singular value falls below this.
    pub dls_sigma_threshold: f64,
    /// `dls`: the damping factor lambda at a full singularity.
    pub dls_max_damping: f64,
    /// `dls`: the task error is clamped to this norm per step (Buss).
    pub dls_max_task_step: f64,
    /// `seed`: the velocity gain gamma of `v = gamma (waypoint - tip)`.
    pub seed_gamma: f64,
    /// `seed`: the step length tau of `q += tau J+ v`.
    pub seed_tau: f64,
    pub null_space: Option<NullSpace>,
    /// Per-joint bound on one step (the controller passes velocity limit x
    /// period); the whole step is scaled down to meet it, keeping direction.
    pub max_joint_step: Option<JointVector>,
}

impl Default for StepOptions {
    fn default() -> Self {
        StepOptions {
            method: Method::Lm,
            weights: Weights::default(),
            lm_bias: 1e-3,
            dls_sigma_threshold: 2.0,
            dls_max_damping: 2.0,
            dls_max_task_step: 8.0,
            seed_gamma: 0.1,
            seed_tau: 1.0,
            null_space: None,
            max_joint_step: None,
        }
    }
}

impl StepOptions {
    pub fn with_method(method: Method) -> Self {
        StepOptions {
            method,
            ..Self::default()
        }
    }
}

/// When a goal counts as reached: the position error and the orientation
/// error are bounded separately (a pose goal meets both; a position goal
/// has no orientation error).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerance {
    /// Largest distance from the tip to the goal position, length units.
    pub position: f64,
    /// Largest angle of the rotation from the tip's orientation to the
    /// goal's, radians.
    pub orientation: f64,
}

impl Tolerance {
    /// The same bound on position (length units) and orientation (radians).
    pub const fn both(value: f64) -> Tolerance {
        Tolerance {
            position: value,
            orientation: value,
        }
    }

    /// Whether an evaluation meets both bounds.
    #[inline]
    pub fn met(&self, ev: &Evaluation) -> bool {
        ev.position_error.norm() <= self.position && ev.orientation_error.norm() <= self.orientation
    }

    /// Both bounds finite and above zero.
    pub fn is_valid(&self) -> bool {
        [self.position, self.orientation]
            .iter()
            .all(|x| x.is_finite() && *x > 0.0)
    }
}

/// Options of a solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveOptions {
    pub step: StepOptions,
    /// Converged when the position error and the orientation error are
    /// within these.
    pub tolerance: Tolerance,
    /// Total iteration budget across restarts.
    pub max_iterations: usize,
    /// Seeded restarts after a stalled attempt (a singular start, a local
    /// minimum at a joint limit).
    pub max_restarts: usize,
    /// Iterations one attempt may take before a restart.
    pub attempt_iterations: usize,
    /// `seed`: number of sub-steps K of the straight path.
    pub seed_substeps: usize,
    /// Seed of the restart generator; results are a pure function of the
    /// inputs and this.
    pub rng_seed: u64,
}

impl Default for SolveOptions {
    fn default() -> Self {
        SolveOptions {
            step: StepOptions::default(),
            tolerance: Tolerance::both(1e-9),
            max_iterations: 2000,
            max_restarts: 100,
            attempt_iterations: 300,
            seed_substeps: 10_000,
            rng_seed: 0x5EED_A12E_2010,
        }
    }
}

impl SolveOptions {
    pub fn with_method(method: Method) -> Self {
        SolveOptions {
            step: StepOptions::with_method(method),
            ..Self::default()
        }
    }
}
