//! One joint: its kind, its axis, the fixed transform before it, its limits.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::frame::Frame;
use crate::name::{parse_name, UnknownName};

/// What a joint does; model files name it `type = "revolute"` or `"prismatic"`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JointKind {
    Revolute,
    Prismatic,
}

impl JointKind {
    pub const ALL: [JointKind; 2] = [JointKind::Revolute, JointKind::Prismatic];

    /// The name model files use (and serde writes).
    pub fn name(self) -> &'static str {
        match self {
            JointKind::Revolute => "revolute",
            JointKind::Prismatic => "prismatic",
        }
    }
}

impl std::fmt::Display for JointKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for JointKind {
    type Err = UnknownName;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        parse_name("joint type", &JointKind::ALL, JointKind::name, s)
    }
}

/// A joint axis in the joint's own frame. The base axes get fast paths.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Axis {
    X,
    Y,
    Z,
    /// A unit vector.
    Other(Vector3<f64>),
}

impl Axis {
    pub fn vector(&self) -> Vector3<f64> {
        match *self {
            Axis::X => Vector3::x(),
            Axis::Y => Vector3::y(),
            Axis::Z => Vector3::z(),
            Axis::Other(v) => v,
        }
    }

    /// Normalises `v`, recognising the base axes. `None` for a zero or
    /// non-finite vector.
    pub fn from_vector(v: Vector3<f64>) -> Option<Axis> {
        let n = v.norm();
        if !n.is_finite() || n == 0.0 {
            return None;
        }
        let u = v / n;
        Some(if u == Vector3::x() {
            Axis::X
        } else if u == Vector3::y() {
            Axis::Y
        } else if u == Vector3::z() {
            Axis::Z
        } else {
            Axis::Other(u)
        })
    }
}

/// How the fixed transform before a joint is applied: most are identity or a
/// pure translation, which FK applies without a matrix product.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Origin {
    Identity,
    Translation(Vector3<f64>),
    General(Frame),
}

impl Origin {
    pub(crate) fn from_frame(f: Frame) -> Origin {
        if f.is_identity() {
            Origin::Identity
        } else if f.is_translation() {
            Origin::Translation(f.p)
        } else {
            Origin::General(f)
        }
    }

    pub(crate) fn frame(&self) -> Frame {
        match *self {
            Origin::Identity => Frame::IDENTITY,
            Origin::Translation(p) => Frame::translation(p),
            Origin::General(f) => f,
        }
    }
}

/// One joint in canonical form.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    pub(crate) origin: Origin,
    pub axis: Axis,
    /// Added to the joint variable before the motion (DH's theta or d offset).
    pub offset: f64,
    pub lower: f64,
    pub upper: f64,
    /// Per second, in the joint's unit. `f64::INFINITY` when not given.
    pub max_velocity: f64,
    /// Per second squared, in the joint's unit. `f64::INFINITY` when not
    /// given (the controller then applies its configured default).
    pub max_acceleration: f64,
    /// Per second cubed, in the joint's unit. `f64::INFINITY` when not given.
    pub max_jerk: f64,
}

impl Joint {
    /// The fixed transform before this joint's motion.
    pub fn origin(&self) -> Frame {
        self.origin.frame()
    }
}

/// One joint as the builder takes it: the canonical form plus limits.
#[derive(Clone, Debug)]
pub struct JointSpec {
    pub name: String,
    pub kind: JointKind,
    pub origin: Frame,
    pub axis: Vector3<f64>,
    pub offset: f64,
    pub lower: f64,
    pub upper: f64,
    pub max_velocity: Option<f64>,
    pub max_acceleration: Option<f64>,
    pub max_jerk: Option<f64>,
}
