//! Velocity modes: a tip twist or a joint jog turned into the reference's
//! joint velocity for one tick.
//!
//! A twist is mapped by damped least squares on the task Jacobian (the
//! position rows in units of the model's length scale, so one threshold
//! suits a model in any length unit): no damping while the smallest singular
//! value `sigma` is above `sigma_slow`, damping that grows to `max_damping`
//! as it falls to zero (Nakamura and Hanafusa), so a joint velocity stays
//! bounded through a singularity. Like MoveIt Servo, a motion that brings
//! the arm nearer a singular posture (`sigma` smaller one step ahead) is
//! also scaled down, linearly from 1 at `sigma_slow` to 0 at `sigma_stop`;
//! a motion away from it is not, so at a singular posture (the seed arm
//! stretched at home) a twist that folds the arm still moves it, without a
//! jump. Either way, a joint velocity above its limit scales the whole
//! vector down (keeping its direction).

use nalgebra::{SMatrix, SVector, Vector3};
use rtik_kinematics::linalg::{cholesky_solve, gram, smallest_eigenvalue};
use rtik_kinematics::{JointVector, Model, PoseJacobian};
use rtik_shared_types::{Frame, Slowing, Task};

/// How a twist is damped and slowed near singular postures (dimensionless
/// singular values of the scaled Jacobian).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwistSettings {
    pub sigma_slow: f64,
    pub sigma_stop: f64,
    pub max_damping: f64,
}

impl Default for TwistSettings {
    fn default() -> Self {
        TwistSettings {
            sigma_slow: 0.05,
            sigma_stop: 0.005,
            max_damping: 0.05,
        }
    }
}

/// The joint velocity that moves the tip at `twist` (linear, length units
/// per second; angular, rad/s; in `frame`) from posture `q`, and why it is
/// slower than asked, if it is.
pub fn twist_velocity(
    model: &Model,
    q: &JointVector,
    task: Task,
    frame: Frame,
    twist: &[f64; 6],
    settings: &TwistSettings,
) -> (JointVector, Slowing) {
    let mut v = Vector3::new(twist[0], twist[1], twist[2]);
    let mut w = Vector3::new(twist[3], twist[4], twist[5]);
    if frame == Frame::Tool {
        let r = model.tip(q).r;
        v = r * v;
        w = r * w;
    }
    let n = model.dof();
    let (qd, sigma) = joint_rate(model, q, task, &v, &w, settings);
    let mut slowing = Slowing::None;
    let mut qd = qd;
    if sigma < settings.sigma_slow {
        // One small step ahead along the motion: nearer the singularity?
        let peak = (0..n).fold(0.0f64, |m, i| m.max(qd[i].abs()));
        if peak > 0.0 {
            let mut ahead = *q;
            for i in 0..n {
                ahead[i] += qd[i] * (1e-3 / peak);
            }
            if task_sigma(model, &ahead, task) < sigma {
                let f = ((sigma - settings.sigma_stop)
                    / (settings.sigma_slow - settings.sigma_stop))
                    .clamp(0.0, 1.0);
                if f < 1.0 {
                    qd *= f;
                    slowing = Slowing::Singularity;
                }
            }
        }
    }
    (qd, slowing)
}

/// The joint velocity that moves the tip at linear velocity `v` and angular
/// velocity `w` (base frame; `w` ignored for [`Task::Position`]) from `q`, by
/// the damped least squares above (no slowing), and the scaled Jacobian's
/// smallest singular value there.
pub fn joint_rate(
    model: &Model,
    q: &JointVector,
    task: Task,
    v: &Vector3<f64>,
    w: &Vector3<f64>,
    settings: &TwistSettings,
) -> (JointVector, f64) {
    let chain = model.forward(q);
    let scale = model.length_scale();
    let mut jac = PoseJacobian::zeros();
    chain.pose_jacobian_into(&mut jac);
    let n = model.dof();
    match task {
        Task::Position => damped::<3>(
            n,
            &jac.fixed_rows::<3>(0).into_owned(),
            &(v / scale),
            scale,
            settings,
        ),
        Task::Pose => {
            let mut x = SVector::<f64, 6>::zeros();
            x.fixed_rows_mut::<3>(0).copy_from(&(v / scale));
            x.fixed_rows_mut::<3>(3).copy_from(w);
            damped::<6>(n, &jac, &x, scale, settings)
        }
    }
}

/// The scaled task Jacobian's smallest singular value at `q`.
pub fn task_sigma(model: &Model, q: &JointVector, task: Task) -> f64 {
    let chain = model.forward(q);
    let mut jac = PoseJacobian::zeros();
    chain.pose_jacobian_into(&mut jac);
    let s = model.length_scale();
    for c in 0..model.dof() {
        for r in 0..3 {
            jac[(r, c)] /= s;
        }
    }
    let n = model.dof();
    match task {
        Task::Position => smallest_eigenvalue(&gram(n, &jac.fixed_rows::<3>(0).into_owned())),
        Task::Pose => smallest_eigenvalue(&gram(n, &jac)),
    }
    .max(0.0)
    .sqrt()
}

/// `J^T (J J^T + lambda^2 I)^-1 x` on the Jacobian with its position rows
/// divided by `scale`, and that Jacobian's smallest singular value.
fn damped<const M: usize>(
    n: usize,
    jac: &SMatrix<f64, M, { rtik_kinematics::MAX_JOINTS }>,
    x: &SVector<f64, M>,
    scale: f64,
    s: &TwistSettings,
) -> (JointVector, f64) {
    let mut j = *jac;
    for c in 0..n {
        for r in 0..M.min(3) {
            j[(r, c)] /= scale;
        }
    }
    let mut a = gram(n, &j);
    let sigma = smallest_eigenvalue(&a).max(0.0).sqrt();
    let lambda2 = if sigma < s.sigma_slow {
        (1.0 - (sigma / s.sigma_slow).powi(2)) * s.max_damping * s.max_damping
    } else {
        0.0
    };
    for k in 0..M {
        a[(k, k)] += lambda2.max(1e-12);
    }
    let mut qd = JointVector::zeros();
    if let Some(y) = cholesky_solve(&a, x) {
        for c in 0..n {
            qd[c] = j.column(c).dot(&y);
        }
    }
    (qd, sigma)
}

/// Scales `qd` down so that no joint passes its `limit` (keeping the
/// direction); true when it did.
pub fn limit_velocity(n: usize, qd: &mut JointVector, limit: &JointVector) -> bool {
    let ratio = (0..n).fold(1.0f64, |m, i| m.max(qd[i].abs() / limit[i]));
    if ratio > 1.0 {
        for i in 0..n {
            qd[i] /= ratio;
        }
        true
    } else {
        false
    }
}
