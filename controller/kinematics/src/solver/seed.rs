//! The seed paper's method as published: a straight path from the tip to
//! the goal in K sub-steps, one SVD pseudo-inverse step toward each
//! waypoint. Kept for Table I; it ends short of the goal by design (the
//! tip lags the last waypoint) and is position-only.

use nalgebra::Vector3;

use super::StepOptions;
use super::{distance_lower_bound, evaluate, step, Goal, Solution, SolveOptions, SolveStatus};
use crate::fk::PositionJacobian;
use crate::model::{JointVector, Model};

/// The paper's step: `dq = tau pinv(J) gamma (waypoint - tip)`, pinv by SVD
/// with MATLAB's default tolerance `max(m, n) * eps * sigma_max`.
pub(super) fn seed_step(
    opts: &StepOptions,
    dof: usize,
    jac: &PositionJacobian,
    e: &Vector3<f64>,
) -> JointVector {
    let v = e * opts.seed_gamma;
    // nalgebra's SVD panics on NaN; a non-finite Jacobian or error means no
    // step (model bounds make it unreachable from valid models and goals).
    if !(jac.iter().all(|x| x.is_finite()) && v.iter().all(|x| x.is_finite())) {
        return JointVector::zeros();
    }
    let svd = jac.svd(true, true);
    let smax = svd.singular_values.max();
    let tol = dof.max(3) as f64 * f64::EPSILON * smax;
    // pinv(J) v = V S^+ U^T v
    let (u, vt) = (svd.u.expect("u"), svd.v_t.expect("v_t"));
    let mut dq = JointVector::zeros();
    for k in 0..3 {
        let s = svd.singular_values[k];
        if s > tol {
            let coef = u.column(k).dot(&v) / s;
            dq += vt.row(k).transpose() * coef;
        }
    }
    dq * opts.seed_tau
}

/// The paper's experiment: a straight path from the current tip to the
/// goal in K sub-steps, one pseudo-inverse step toward each waypoint.
pub(super) fn solve_seed(
    model: &Model,
    goal: &Goal,
    mut q: JointVector,
    opts: &SolveOptions,
) -> Solution {
    let end = goal.position();
    let p0 = model.tip_position(&q);
    let k_total = opts.seed_substeps;
    for k in 1..=k_total {
        let waypoint = Goal::Position(p0 + (end - p0) * (k as f64 / k_total as f64));
        let ev = evaluate(model, &waypoint, &q);
        step(model, &waypoint, &ev, &mut q, &opts.step);
    }
    let ev = evaluate(model, goal, &q);
    let status = if opts.tolerance.met(&ev) {
        SolveStatus::Converged
    } else if distance_lower_bound(model, goal) > opts.tolerance.position {
        SolveStatus::Unreachable
    } else {
        SolveStatus::NotConverged
    };
    Solution {
        q,
        tip: ev.chain.tip,
        position_error: ev.position_error.norm(),
        orientation_error: 0.0,
        iterations: k_total,
        restarts: 0,
        status,
    }
}
