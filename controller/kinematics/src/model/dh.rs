//! Denavit-Hartenberg tables, turned into the canonical joint form at build
//! time: each link's transform is split into the fixed part (the joint's
//! `origin`) and the joint's motion about (or along) its local `z`.

use nalgebra::Vector3;

use super::builder::ModelBuilder;
use super::joint::{JointKind, JointSpec};
use crate::frame::{compose, Elementary, Frame};

/// Modified (Craig) DH parameters of one link: `Rx(alpha) Tx(a) Rz(theta) Tz(d)`,
/// with `theta = q + theta_offset` for a revolute joint and `d = q + d` for a
/// prismatic one. Angles in radians.
#[derive(Clone, Copy, Debug)]
pub struct DhRow {
    pub alpha: f64,
    pub a: f64,
    pub d: f64,
    pub theta: f64,
}

/// One joint of a DH table with its limits.
#[derive(Clone, Debug)]
pub struct DhJoint {
    pub name: String,
    pub kind: JointKind,
    pub row: DhRow,
    pub lower: f64,
    pub upper: f64,
    pub max_velocity: Option<f64>,
    pub max_acceleration: Option<f64>,
    pub max_jerk: Option<f64>,
}

impl DhRow {
    /// The part of the link's `z` motion that is not the joint's (`Tz(d)` of
    /// a revolute joint, `Rz(theta)` of a prismatic one), and the joint's
    /// offset (the other). `Rz(theta)` and `Tz(d)` commute, so the fixed one
    /// can join the fixed part on either side.
    fn split(&self, kind: JointKind) -> (Elementary, f64) {
        match kind {
            JointKind::Revolute => (Elementary::Tz(self.d), self.theta),
            JointKind::Prismatic => (Elementary::Rz(self.theta), self.d),
        }
    }
}

impl ModelBuilder {
    /// A joint from a row of Craig's modified DH table (the seed's Eq. 1):
    /// the fixed part `Rx(alpha) Tx(a)` and the non-joint `z` motion come
    /// before the joint.
    pub fn modified_dh(self, joint: DhJoint) -> Self {
        let DhJoint {
            name,
            kind,
            row,
            lower,
            upper,
            max_velocity,
            max_acceleration,
            max_jerk,
        } = joint;
        let (fixed_z, offset) = row.split(kind);
        let origin = compose(&[Elementary::Rx(row.alpha), Elementary::Tx(row.a), fixed_z]);
        self.joint(JointSpec {
            name,
            kind,
            origin,
            axis: Vector3::z(),
            offset,
            lower,
            upper,
            max_velocity,
            max_acceleration,
            max_jerk,
        })
    }

    /// Joints from a standard DH table: link i is `Rz(theta) Tz(d) Tx(a) Rx(alpha)`.
    /// The fixed part after each joint's motion becomes the next joint's
    /// origin (or the tool's prefix for the last link), so the whole table is
    /// given at once.
    pub fn standard_dh(mut self, rows: &[DhJoint]) -> Self {
        let mut carry = Frame::IDENTITY;
        for joint in rows {
            let (fixed_z, offset) = joint.row.split(joint.kind);
            let after = compose(&[
                fixed_z,
                Elementary::Tx(joint.row.a),
                Elementary::Rx(joint.row.alpha),
            ]);
            self.joints.push(JointSpec {
                name: joint.name.clone(),
                kind: joint.kind,
                origin: carry,
                axis: Vector3::z(),
                offset,
                lower: joint.lower,
                upper: joint.upper,
                max_velocity: joint.max_velocity,
                max_acceleration: joint.max_acceleration,
                max_jerk: joint.max_jerk,
            });
            carry = after;
        }
        let tool = self.tool.unwrap_or(Frame::IDENTITY);
        self.tool = Some(carry.then(&tool));
        self
    }
}
