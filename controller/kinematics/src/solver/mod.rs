//! IK: step methods and the solve-to-convergence loop.
//!
//! ```
//! use nalgebra::Vector3;
//! use rtik_kinematics::{solve, Goal, Model, SolveOptions, SolveStatus};
//! let arm = Model::seed_arm();
//! let goal = Goal::Position(Vector3::new(20.0, 20.0, 20.0));
//! let start = Model::seed_ready();
//! let sol = solve(&arm, &goal, &start.as_slice()[..arm.dof()], &SolveOptions::default());
//! assert_eq!(sol.status, SolveStatus::Converged);
//! assert!(sol.position_error < 1e-6);
//! ```
//!
//! Methods (selectable by name, see [`Method`]):
//! - `seed` (`seed.rs`): the paper's subdivided straight path with the SVD
//!   pseudo-inverse.
//! - `dls` (`dls.rs`): damped least squares, damping grown as the smallest
//!   singular value falls.
//! - `lm` (`lm.rs`): Levenberg-Marquardt with error-dependent damping
//!   (Sugihara 2011), the default.
//!
//! Every step (`step.rs`) keeps the joint limits (`limits.rs`: limit-bound
//! joints are taken out of the step while the task pushes them outward, then
//! the result is clamped), may bound each joint's step, and may add a
//! null-space objective through the exact projector `I - J+ J`
//! (`null_space.rs`). `search.rs` holds the solve loop of `dls` and `lm`
//! as a resumable [`Search`]: trust control, stall detection and seeded
//! restarts (`restart.rs`).

mod dls;
mod evaluation;
mod goal;
mod limits;
mod lm;
mod method;
mod null_space;
mod options;
mod pinv;
mod restart;
mod search;
mod seed;
mod step;
mod validation;

pub use evaluation::{evaluate, evaluate_into, smallest_singular_value, Evaluation};
pub use goal::Goal;
pub use method::Method;
pub use null_space::{NullSpace, Objective};
pub use options::{SolveOptions, StepOptions, Tolerance, Weights};
pub use search::Search;
pub use step::{step, step_with_caution, StepReport};
pub use validation::{validate, validate_target, InvalidInput, UNIT_QUATERNION_TOLERANCE};

use crate::frame::Frame;
use crate::model::{JointVector, Model};

/// The outcome of a solve. (Named `SolveStatus` so it does not clash with
/// the wire's `Status` payload, the controller's published state.)
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolveStatus {
    /// Error below tolerance.
    Converged,
    /// The goal is outside what the arm can reach: the arm stops at the
    /// nearest point it found and the residual is reported.
    Unreachable,
    /// The iteration budget ran out first.
    NotConverged,
    /// Rejected before any work.
    Invalid(InvalidInput),
}

impl SolveStatus {
    /// The name JSON output uses.
    pub fn name(&self) -> &'static str {
        match self {
            SolveStatus::Converged => "converged",
            SolveStatus::Unreachable => "unreachable",
            SolveStatus::NotConverged => "not_converged",
            SolveStatus::Invalid(_) => "invalid",
        }
    }
}

/// The result of a solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Solution {
    pub q: JointVector,
    pub tip: Frame,
    /// Distance from the tip to the goal position at `q`, length units.
    pub position_error: f64,
    /// Angle of the rotation from the tip's orientation to the goal's at
    /// `q`, radians (0 for a position goal).
    pub orientation_error: f64,
    pub iterations: usize,
    pub restarts: usize,
    pub status: SolveStatus,
}

impl Solution {
    pub(super) fn invalid(reason: InvalidInput) -> Solution {
        Solution {
            q: JointVector::zeros(),
            tip: Frame::IDENTITY,
            position_error: f64::NAN,
            orientation_error: f64::NAN,
            iterations: 0,
            restarts: 0,
            status: SolveStatus::Invalid(reason),
        }
    }
}

/// Solves IK from `start` (one value per joint) to convergence, to the
/// nearest reachable point, or until the iteration budget is spent. Pure and
/// deterministic: identical inputs give bit-identical outputs. Never
/// allocates.
pub fn solve(model: &Model, goal: &Goal, start: &[f64], opts: &SolveOptions) -> Solution {
    if opts.step.method != Method::Seed {
        let mut search = Search::new(model, goal, start, opts);
        loop {
            // An unbounded run always ends with a solution.
            if let Some(solution) = search.run(model, usize::MAX) {
                return *solution;
            }
        }
    }
    match validate(model, goal, start, opts) {
        Ok(q) => seed::solve_seed(model, goal, q, opts),
        Err(reason) => Solution::invalid(reason),
    }
}

/// A lower bound on the position error any posture can reach: how far the
/// goal lies beyond the model's reach.
fn distance_lower_bound(model: &Model, goal: &Goal) -> f64 {
    ((goal.position() - model.base().p).norm() - model.reach()).max(0.0)
}
