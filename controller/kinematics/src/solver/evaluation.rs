//! The task error at one posture: FK, then the position error and the
//! orientation error as a rotation vector.

use nalgebra::{Matrix3, Vector3};

use super::Goal;
use crate::fk::ChainState;
use crate::frame::rotation_log;
use crate::linalg::smallest_eigenvalue;
use crate::model::{JointVector, Model};

/// The task error at one posture, with the forward pass it came from.
#[derive(Clone, Copy, Debug)]
pub struct Evaluation {
    pub chain: ChainState,
    /// Position error `goal - tip`.
    pub position_error: Vector3<f64>,
    /// Orientation error as a rotation vector (pose goals; zero otherwise).
    pub orientation_error: Vector3<f64>,
    /// `sqrt(|position_error|^2 + |orientation_error|^2)`.
    pub error: f64,
}

impl Default for Evaluation {
    fn default() -> Self {
        Evaluation {
            chain: ChainState::default(),
            position_error: Vector3::zeros(),
            orientation_error: Vector3::zeros(),
            error: f64::INFINITY,
        }
    }
}

impl Evaluation {
    /// The task error as the solver weighs it: the position error in units
    /// of `length_scale` (a model's [`length_scale`](Model::length_scale))
    /// combined with the orientation error in radians. Dimensionless; for a
    /// position goal, the position error over `length_scale`.
    #[inline]
    pub fn scaled_error(&self, length_scale: f64) -> f64 {
        ((self.position_error / length_scale).norm_squared()
            + self.orientation_error.norm_squared())
        .sqrt()
    }
}

/// FK at `q` and the task error against a goal whose orientation (if any)
/// is given as a rotation matrix, written in place (an evaluation is ~900
/// bytes; the solve loop reuses two).
pub(super) fn evaluate_with(
    model: &Model,
    position: &Vector3<f64>,
    rotation: Option<&Matrix3<f64>>,
    q: &JointVector,
    out: &mut Evaluation,
) {
    model.forward_into(q, &mut out.chain);
    out.position_error = position - out.chain.tip.p;
    out.orientation_error = match rotation {
        Some(r) => rotation_log(&(r * out.chain.tip.r.transpose())),
        None => Vector3::zeros(),
    };
    out.error = (out.position_error.norm_squared() + out.orientation_error.norm_squared()).sqrt();
}

/// FK at `q` and the task error, into `out`.
pub fn evaluate_into(model: &Model, goal: &Goal, q: &JointVector, out: &mut Evaluation) {
    evaluate_with(model, &goal.position(), goal.rotation().as_ref(), q, out)
}

/// FK at `q` and the task error.
pub fn evaluate(model: &Model, goal: &Goal, q: &JointVector) -> Evaluation {
    let mut out = Evaluation::default();
    evaluate_into(model, goal, q, &mut out);
    out
}

/// The smallest singular value of the task Jacobian at an evaluation (the
/// position Jacobian for position goals, the 6 x n one for poses).
pub fn smallest_singular_value(ev: &Evaluation, goal: &Goal) -> f64 {
    match goal {
        Goal::Position(_) => {
            let j = ev.chain.position_jacobian();
            smallest_eigenvalue(&(j * j.transpose())).max(0.0).sqrt()
        }
        Goal::Pose { .. } => {
            let j = ev.chain.pose_jacobian();
            smallest_eigenvalue(&(j * j.transpose())).max(0.0).sqrt()
        }
    }
}
