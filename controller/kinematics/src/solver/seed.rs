//! The seed paper's method as published: a straight path from the tip to
//! the goal in K sub-steps, one SVD pseudo-inverse step toward each
//! waypoint. Kept for Table I; it ends short of the goal by design (the
//! tip lags the last waypoint) and is position-only.

use super::{distance_lower_bound, evaluate, step, Goal, Solution, SolveOptions, SolveStatus};
use crate::model::{JointVector, Model};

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
