//! Forward kinematics and the analytic geometric Jacobian.
//!
//! One pass over the chain gives the tip pose and, for every joint, its axis
//! and origin in the base frame; the Jacobian's columns follow from those:
//! `z_i x (p_tip - o_i)` and `z_i` for a revolute joint, `z_i` and `0` for a
//! prismatic one. Everything lives on the stack.

use nalgebra::{Matrix3, SMatrix, Vector3};

use super::frame::{rotation_matrix, Frame};
use super::model::{Axis, JointKind, JointVector, Model, Origin, MAX_JOINTS};

/// The 3 x n position Jacobian (the seed's `J_s`); columns past `dof` are zero.
pub type PositionJacobian = SMatrix<f64, 3, MAX_JOINTS>;
/// The 6 x n geometric Jacobian: linear velocity rows, then angular.
pub type PoseJacobian = SMatrix<f64, 6, MAX_JOINTS>;

/// The result of one forward pass: tip pose, and each joint's world axis and
/// origin.
#[derive(Clone, Copy, Debug)]
pub struct ChainState {
    pub dof: usize,
    pub tip: Frame,
    pub kinds: [JointKind; MAX_JOINTS],
    pub axes: [Vector3<f64>; MAX_JOINTS],
    pub origins: [Vector3<f64>; MAX_JOINTS],
}

impl Default for ChainState {
    fn default() -> Self {
        ChainState {
            dof: 0,
            tip: Frame::IDENTITY,
            kinds: [JointKind::Revolute; MAX_JOINTS],
            axes: [Vector3::zeros(); MAX_JOINTS],
            origins: [Vector3::zeros(); MAX_JOINTS],
        }
    }
}

#[inline(always)]
fn rotate_columns(r: &mut Matrix3<f64>, a: usize, b: usize, c: f64, s: f64) {
    // R * (rotation in the a-b plane): col_a' = c col_a + s col_b, col_b' = -s col_a + c col_b.
    for k in 0..3 {
        let ca = r[(k, a)];
        let cb = r[(k, b)];
        r[(k, a)] = c * ca + s * cb;
        r[(k, b)] = -s * ca + c * cb;
    }
}

/// The frame of every body of a chain: `[0]` the base, `[i]` the body that
/// joint `i` moves (its frame after the joint's motion), up to `[dof]`.
pub type BodyFrames = [Frame; MAX_JOINTS + 1];

impl Model {
    /// Forward kinematics of every joint frame, into `out`.
    pub fn forward_into(&self, q: &JointVector, out: &mut ChainState) {
        self.walk(q, out, None);
    }

    /// Forward kinematics into `out`, and every body's frame into `bodies`
    /// (entries past `dof` are left as they were).
    pub fn forward_bodies_into(
        &self,
        q: &JointVector,
        out: &mut ChainState,
        bodies: &mut BodyFrames,
    ) {
        self.walk(q, out, Some(bodies));
    }

    /// The one pass over the chain, writing each body's frame (the base
    /// first) where `bodies` is given.
    #[inline(always)]
    fn walk(&self, q: &JointVector, out: &mut ChainState, mut bodies: Option<&mut BodyFrames>) {
        let mut t = self.base.frame();
        if let Some(b) = bodies.as_deref_mut() {
            b[0] = t;
        }
        out.dof = self.dof();
        for (i, j) in self.joints.iter().enumerate() {
            match j.origin {
                Origin::Identity => {}
                Origin::Translation(v) => t.p += t.r * v,
                Origin::General(f) => t = t.then(&f),
            }
            let axis_world = match j.axis {
                Axis::X => t.r.column(0).into(),
                Axis::Y => t.r.column(1).into(),
                Axis::Z => t.r.column(2).into(),
                Axis::Other(v) => t.r * v,
            };
            out.kinds[i] = j.kind;
            out.axes[i] = axis_world;
            out.origins[i] = t.p;
            let x = q[i] + j.offset;
            match j.kind {
                JointKind::Revolute => {
                    let (s, c) = super::trig::sin_cos(x);
                    match j.axis {
                        // R * Rx: columns y, z rotate; R * Ry: z, x; R * Rz: x, y.
                        Axis::X => rotate_columns(&mut t.r, 1, 2, c, s),
                        Axis::Y => rotate_columns(&mut t.r, 2, 0, c, s),
                        Axis::Z => rotate_columns(&mut t.r, 0, 1, c, s),
                        Axis::Other(v) => t.r *= rotation_matrix(&v, x),
                    }
                }
                JointKind::Prismatic => t.p += axis_world * x,
            }
            if let Some(b) = bodies.as_deref_mut() {
                b[i + 1] = t;
            }
        }
        out.tip = t.then(&self.tool);
    }

    pub fn forward(&self, q: &JointVector) -> ChainState {
        let mut s = ChainState::default();
        self.forward_into(q, &mut s);
        s
    }

    /// The tip pose.
    pub fn tip(&self, q: &JointVector) -> Frame {
        self.forward(q).tip
    }

    pub fn tip_position(&self, q: &JointVector) -> Vector3<f64> {
        self.forward(q).tip.p
    }
}

impl ChainState {
    /// The 3 x n position Jacobian at this state.
    pub fn position_jacobian(&self) -> PositionJacobian {
        let mut jac = PositionJacobian::zeros();
        self.position_jacobian_into(&mut jac);
        jac
    }

    pub fn position_jacobian_into(&self, jac: &mut PositionJacobian) {
        for i in 0..self.dof {
            let col = match self.kinds[i] {
                JointKind::Revolute => self.axes[i].cross(&(self.tip.p - self.origins[i])),
                JointKind::Prismatic => self.axes[i],
            };
            jac.fixed_view_mut::<3, 1>(0, i).copy_from(&col);
        }
        for i in self.dof..MAX_JOINTS {
            jac.fixed_view_mut::<3, 1>(0, i).fill(0.0);
        }
    }

    /// The 6 x n geometric Jacobian at this state.
    pub fn pose_jacobian(&self) -> PoseJacobian {
        let mut jac = PoseJacobian::zeros();
        self.pose_jacobian_into(&mut jac);
        jac
    }

    pub fn pose_jacobian_into(&self, jac: &mut PoseJacobian) {
        for i in 0..self.dof {
            let (lin, ang) = match self.kinds[i] {
                JointKind::Revolute => (
                    self.axes[i].cross(&(self.tip.p - self.origins[i])),
                    self.axes[i],
                ),
                JointKind::Prismatic => (self.axes[i], Vector3::zeros()),
            };
            jac.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
            jac.fixed_view_mut::<3, 1>(3, i).copy_from(&ang);
        }
        for i in self.dof..MAX_JOINTS {
            jac.fixed_view_mut::<6, 1>(0, i).fill(0.0);
        }
    }
}
