//! How the arm gets to a target when the straight Cartesian path cannot be
//! followed.
//!
//! The core first follows the path (a few IK steps per tick toward a
//! waypoint moving at the target's speed). A path can run into a joint
//! limit or a local minimum of the task error, where the local steps stop
//! making progress though the goal is reachable from elsewhere. Then the
//! core runs a full [`Search`] (restarts included) from the posture the
//! motion began at, a bounded number of iterations per tick, and, if it
//! found a posture nearer the goal, moves there in joint space (all joints
//! in step, within their velocity limits). Only when that search finds
//! nothing better is the target `unreachable`: the word means what the
//! offline solver from the same start would say.

use rtik_kinematics::{
    evaluate, Evaluation, Goal, JointVector, Method, Model, Search, SolveOptions, Tolerance,
};

/// How the current target is being approached (in a `Copy` goal record:
/// the joint move's two postures are its size).
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Phase {
    /// Along the straight Cartesian path.
    Path,
    /// The path is stuck; the core's search runs.
    Search,
    /// A joint move along the straight joint-space line (to the posture
    /// the search found, or a joints goal).
    Joint { from: JointVector, to: JointVector },
}

/// Ticks of a progress window at the path's end: the error must fall by
/// [`PROGRESS_FRACTION`] over each, or the path is stuck.
const PROGRESS_TICKS: u64 = 20;
const PROGRESS_FRACTION: f64 = 0.01;

/// The task error the core compares postures by: the solver's scaled
/// error (position in units of the model's length scale, and radians).
pub(crate) fn measure(model: &Model, ev: &Evaluation) -> f64 {
    ev.scaled_error(model.length_scale())
}

/// [`measure`] at posture `q`.
pub(crate) fn solution_measure(model: &Model, goal: &Goal, q: &JointVector) -> f64 {
    measure(model, &evaluate(model, goal, q))
}

/// Whether a progress window just ended without the error falling enough;
/// opens a new window when one ends.
pub(crate) fn progress_window(
    window_error: &mut f64,
    window_tick: &mut u64,
    tick: u64,
    error: f64,
) -> bool {
    if window_error.is_infinite() {
        *window_error = error;
        *window_tick = tick;
        return false;
    }
    if tick.saturating_sub(*window_tick) < PROGRESS_TICKS {
        return false;
    }
    let stuck = error > (1.0 - PROGRESS_FRACTION) * *window_error;
    *window_error = error;
    *window_tick = tick;
    stuck
}

/// A search for a posture meeting half the core's tolerance (so the joint
/// move ends within it) from `start`, with `lm` whatever method tracks the
/// path: it is the method that solves every target the controller takes.
pub(crate) fn start_search(
    model: &Model,
    goal: &Goal,
    start: &JointVector,
    tolerance: &Tolerance,
) -> Search {
    let opts = SolveOptions {
        tolerance: Tolerance {
            position: 0.5 * tolerance.position,
            orientation: 0.5 * tolerance.orientation,
        },
        ..SolveOptions::with_method(Method::Lm)
    };
    Search::new(model, goal, &start.as_slice()[..model.dof()], &opts)
}

/// Scales the motion from `q0` to `q` down so that no joint moves more than
/// its `max_step` (keeping the direction); true when it did.
pub(crate) fn limit_step(
    model: &Model,
    q0: &JointVector,
    q: &mut JointVector,
    max_step: &JointVector,
) -> bool {
    let mut ratio: f64 = 1.0;
    for i in 0..model.dof() {
        ratio = ratio.max((q[i] - q0[i]).abs() / max_step[i]);
    }
    if ratio > 1.0 {
        for i in 0..model.dof() {
            q[i] = q0[i] + (q[i] - q0[i]) / ratio;
        }
    }
    ratio > 1.0
}
