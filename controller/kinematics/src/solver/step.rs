//! One IK step, dispatched by method: the task (position or pose) in
//! weighted coordinates, the method's damped solve, the joint limits, the
//! null-space objective, then the bounded, clamped update of `q`.
//!
//! ```
//! use nalgebra::Vector3;
//! use rtik_kinematics::{evaluate, step, Goal, Model, StepOptions};
//! let arm = Model::seed_arm();
//! let goal = Goal::Position(Vector3::new(20.0, 20.0, 20.0));
//! let mut q = arm.ready();
//! let before = evaluate(&arm, &goal, &q);
//! step(&arm, &goal, &before, &mut q, &StepOptions::default());
//! assert!(evaluate(&arm, &goal, &q).error < before.error);
//! ```

use nalgebra::{SMatrix, SVector, Vector3};

use super::limits::{apply, drop_columns, limit_mask, mask_pushed};
use super::null_space::add_null_space;
use super::pinv::pinv_step;
use super::{dls, lm, Evaluation, Goal, Method, NullSpace, StepOptions};
use crate::fk::PoseJacobian;
use crate::linalg::{cholesky_solve, gram};
use crate::model::{JointVector, Model, MAX_JOINTS};

/// What one step did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepReport {
    /// The change applied to `q` (after bounding and clamping).
    pub dq: JointVector,
    /// Norm of the task gradient `J^T W e` over joints free to move: zero at
    /// a stationary point (a solution, an unreachable goal's nearest point,
    /// or a singular start).
    pub gradient_norm: f64,
}

/// One IK step from `q` toward `goal`, given the evaluation at `q`; updates
/// `q` in place, within the joint limits. For `seed` the goal is the
/// current waypoint of the straight path.
pub fn step(
    model: &Model,
    goal: &Goal,
    ev: &Evaluation,
    q: &mut JointVector,
    opts: &StepOptions,
) -> StepReport {
    step_with_caution(model, goal, ev, q, opts, 1.0)
}

/// [`step`] with a caution factor (>= 1 is more careful): `lm` multiplies
/// its damping by it, `dls` and `seed` divide their step by it. `solve` raises
/// it after a step that made the error worse and lowers it after good ones,
/// the classic Levenberg-Marquardt trust control.
pub fn step_with_caution(
    model: &Model,
    goal: &Goal,
    ev: &Evaluation,
    q: &mut JointVector,
    opts: &StepOptions,
    caution: f64,
) -> StepReport {
    let wp = opts.weights.position.sqrt();
    match (goal, opts.method) {
        (_, Method::Seed) => {
            let jac = ev.chain.position_jacobian();
            let dq = pinv_step(opts, model.dof(), &jac, &ev.position_error) / caution;
            let gradient_norm = (jac.transpose() * ev.position_error).norm();
            let dq = apply(model, q, dq, opts);
            StepReport { dq, gradient_norm }
        }
        (Goal::Position(_), _) => {
            let jac = ev.chain.position_jacobian();
            step_task(
                model,
                q,
                &jac,
                &ev.position_error,
                &Vector3::repeat(wp),
                opts,
                caution,
            )
        }
        (Goal::Pose { .. }, _) => {
            let jac: PoseJacobian = ev.chain.pose_jacobian();
            // Position in units of the model's length scale, so lengths and
            // radians weigh alike whatever the model's unit.
            let wp = wp / model.length_scale();
            let wr = opts.weights.orientation.sqrt();
            let e = SVector::<f64, 6>::from_fn(|k, _| {
                if k < 3 {
                    ev.position_error[k]
                } else {
                    ev.orientation_error[k - 3]
                }
            });
            let w = SVector::<f64, 6>::from_fn(|k, _| if k < 3 { wp } else { wr });
            step_task(model, q, &jac, &e, &w, opts, caution)
        }
    }
}

/// The `dls` or `lm` step for an M-dimensional task error `e` with Jacobian
/// `jac` and square-root weights `sqrt_w`.
fn step_task<const M: usize>(
    model: &Model,
    q: &mut JointVector,
    jac: &SMatrix<f64, M, MAX_JOINTS>,
    e: &SVector<f64, M>,
    sqrt_w: &SVector<f64, M>,
    opts: &StepOptions,
    caution: f64,
) -> StepReport {
    let n = model.dof();
    let mut jw = *jac;
    let mut ew = *e;
    if sqrt_w.iter().any(|&w| w != 1.0) {
        for r in 0..M {
            jw.row_mut(r).scale_mut(sqrt_w[r]);
        }
        ew.component_mul_assign(sqrt_w);
    }
    let mut g = JointVector::zeros();
    for i in 0..n {
        g[i] = jw.column(i).dot(&ew);
    }
    let mut mask = limit_mask(model, q, &g);
    drop_columns(n, &mask, &mut jw);
    let mut dq = damped_step(opts, n, &jw, &ew, caution);
    // Active set: joints the step pushes into a limit leave it too, and the
    // step is recomputed (three rounds at most).
    for _ in 0..3 {
        if !mask_pushed(model, q, &dq, &mut mask) {
            break;
        }
        drop_columns(n, &mask, &mut jw);
        dq = damped_step(opts, n, &jw, &ew, caution);
    }
    let mut gradient_norm = 0.0;
    for i in 0..n {
        if !mask[i] {
            gradient_norm += g[i] * g[i];
        }
    }
    if let Some(ns) = &opts.null_space {
        // The trust control of `solve` restrains the null-space motion too.
        let ns = NullSpace {
            gain: ns.gain / caution,
            ..*ns
        };
        add_null_space(model, q, &jw, &mask, &ns, &mut dq);
    }
    let dq = apply(model, q, dq, opts);
    StepReport {
        dq,
        gradient_norm: gradient_norm.sqrt(),
    }
}

/// The step of `dls` or `lm` in weighted coordinates: `jw = W^1/2 J`,
/// `ew = W^1/2 e`, masked columns already zero. Uses the m x m form
/// `dq = Jw^T (Jw Jw^T + lambda I)^-1 rhs`, a 3x3 or 6x6 Cholesky; the
/// method chooses `lambda` and `rhs`.
fn damped_step<const M: usize>(
    opts: &StepOptions,
    n: usize,
    jw: &SMatrix<f64, M, MAX_JOINTS>,
    ew: &SVector<f64, M>,
    caution: f64,
) -> JointVector {
    let a = gram(n, jw);
    let (lambda, rhs) = match opts.method {
        Method::Lm => lm::damping(opts, ew, caution),
        Method::Dls | Method::Seed => dls::damping(opts, &a, ew),
    };
    let mut damped = a;
    for k in 0..M {
        damped[(k, k)] += lambda;
    }
    let Some(y) = cholesky_solve(&damped, &rhs) else {
        return JointVector::zeros();
    };
    // `lm` is cautious through its damping; `dls` through a shorter step.
    let scale = match opts.method {
        Method::Lm => 1.0,
        _ => 1.0 / caution,
    };
    let mut dq = JointVector::zeros();
    for i in 0..n {
        dq[i] = jw.column(i).dot(&y) * scale;
    }
    dq
}
