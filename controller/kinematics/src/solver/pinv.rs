//! The seed paper's step: a pseudo-inverse of the position Jacobian by
//! SVD, toward a waypoint (the method `Seed` of [`super::step`], and each
//! sub-step of [`super::seed`]'s path).

use nalgebra::Vector3;

use super::StepOptions;
use crate::fk::PositionJacobian;
use crate::model::JointVector;

/// The paper's step: `dq = tau pinv(J) gamma (waypoint - tip)`, pinv by SVD
/// with MATLAB's default tolerance `max(m, n) * eps * sigma_max`.
pub(super) fn pinv_step(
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
