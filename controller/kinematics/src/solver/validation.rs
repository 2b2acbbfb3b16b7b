//! Input checks done before any work: a solve either starts from valid
//! input or returns [`SolveStatus::Invalid`](super::SolveStatus::Invalid)
//! saying what was wrong.

use nalgebra::Vector3;

use super::{Goal, Method, SolveOptions};
use crate::model::{JointVector, Model};

/// How far from 1 a goal quaternion's norm may be (the wire contract's).
pub use rtik_shared_types::UNIT_QUATERNION_TOLERANCE;

/// Why an input was rejected before any work was done.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum InvalidInput {
    #[error("target has a NaN or infinite coordinate")]
    NonFiniteTarget,
    #[error(
        "target orientation is not a unit quaternion (|q| must be within {} of 1)",
        UNIT_QUATERNION_TOLERANCE
    )]
    NonUnitQuaternion,
    /// The start vector has the wrong number of joints.
    #[error("start has {got} joint values, the model has {expected}")]
    WrongDimension { expected: usize, got: usize },
    #[error("start posture has a NaN or infinite value")]
    NonFiniteStart,
    /// A start joint lies outside its limits.
    #[error("start posture joint {} is outside its limits", .joint + 1)]
    StartOutsideLimits { joint: usize },
    /// A pose goal for a method that solves position goals only (`seed`,
    /// `dls`; see [`Method::solves_pose`]).
    #[error(
        "the {method} method solves position targets only; pose targets need {}",
        Method::pose_methods()
    )]
    PositionOnlyMethod { method: Method },
    /// A solver option is out of range (non-positive tolerance, and so on).
    #[error("a solver option is out of range")]
    BadOption,
}

/// Checks a goal: finite, and a unit quaternion for a pose.
pub fn validate_target(goal: &Goal) -> Result<(), InvalidInput> {
    let finite = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
    match goal {
        Goal::Position(p) if !finite(p) => Err(InvalidInput::NonFiniteTarget),
        Goal::Pose {
            position,
            orientation,
        } => {
            if !finite(position) || !orientation.coords.iter().all(|x| x.is_finite()) {
                Err(InvalidInput::NonFiniteTarget)
            } else if (orientation.norm() - 1.0).abs() > UNIT_QUATERNION_TOLERANCE {
                Err(InvalidInput::NonUnitQuaternion)
            } else {
                Ok(())
            }
        }
        _ => Ok(()),
    }
}

/// Checks everything `solve` takes; `Ok` carries the start as a joint vector.
pub fn validate(
    model: &Model,
    goal: &Goal,
    start: &[f64],
    opts: &SolveOptions,
) -> Result<JointVector, InvalidInput> {
    validate_target(goal)?;
    if !opts.step.method.solves_pose() && !matches!(goal, Goal::Position(_)) {
        return Err(InvalidInput::PositionOnlyMethod {
            method: opts.step.method,
        });
    }
    let q = model
        .joint_vector(start)
        .ok_or(InvalidInput::WrongDimension {
            expected: model.dof(),
            got: start.len(),
        })?;
    if !q.iter().all(|x| x.is_finite()) {
        return Err(InvalidInput::NonFiniteStart);
    }
    if let Some(joint) =
        (0..model.dof()).find(|&i| q[i] < model.lower_limits()[i] || q[i] > model.upper_limits()[i])
    {
        return Err(InvalidInput::StartOutsideLimits { joint });
    }
    let s = &opts.step;
    let positive = [
        opts.tolerance.position,
        opts.tolerance.orientation,
        s.weights.position,
        s.weights.orientation,
        s.lm_bias,
        s.dls_sigma_threshold,
        s.dls_max_damping,
        s.dls_max_task_step,
        s.seed_gamma,
        s.seed_tau,
    ];
    let bounds_ok = s
        .max_joint_step
        .map(|b| (0..model.dof()).all(|i| b[i] > 0.0 && !b[i].is_nan()))
        .unwrap_or(true);
    let ns_ok = s
        .null_space
        .map(|n| n.gain.is_finite() && n.gain >= 0.0)
        .unwrap_or(true);
    if !positive.iter().all(|x| x.is_finite() && *x > 0.0)
        || !bounds_ok
        || !ns_ok
        || (s.method == Method::Seed && opts.seed_substeps == 0)
        || opts.attempt_iterations == 0
    {
        return Err(InvalidInput::BadOption);
    }
    Ok(q)
}
