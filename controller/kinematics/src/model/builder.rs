//! Assembling a [`Model`] from joints and checking it: every limit, axis and
//! transform is validated here, so the kinematics never meets a bad model.
//!
//! ```
//! use nalgebra::Vector3;
//! use rtik_kinematics::{Frame, JointKind, JointSpec, ModelBuilder};
//! let arm = ModelBuilder::new("one")
//!     .joint(JointSpec {
//!         name: "j".into(),
//!         kind: JointKind::Revolute,
//!         origin: Frame::IDENTITY,
//!         axis: Vector3::z(),
//!         offset: 0.0,
//!         lower: -1.0,
//!         upper: 1.0,
//!         max_velocity: None,
//!         max_acceleration: None,
//!         max_jerk: None,
//!     })
//!     .tool(Frame::translation(Vector3::new(1.0, 0.0, 0.0)))
//!     .build()
//!     .expect("a valid one-joint arm");
//! assert_eq!(arm.dof(), 1);
//! ```

use super::error::ModelError;
use super::joint::{Axis, Joint, JointKind, JointSpec, Origin};
use super::{
    JointVector, Model, LIMIT_RANGE_ACCELERATION, LIMIT_RANGE_JERK, LIMIT_RANGE_VELOCITY,
    MAX_JOINTS,
};
use crate::collision::Collision;
use crate::frame::Frame;

/// Assembles a [`Model`] from joints in any of the three conventions and
/// checks it.
#[derive(Clone, Debug, Default)]
pub struct ModelBuilder {
    name: String,
    base: Option<Frame>,
    pub(super) tool: Option<Frame>,
    ready: Option<Vec<f64>>,
    pub(super) joints: Vec<JointSpec>,
    /// Show revolute angles in degrees in errors (the file gave them so).
    degrees: bool,
}

impl ModelBuilder {
    pub fn new(name: &str) -> Self {
        Self {
            name: name.to_string(),
            ..Self::default()
        }
    }

    pub fn base(mut self, f: Frame) -> Self {
        self.base = Some(f);
        self
    }

    pub fn tool(mut self, f: Frame) -> Self {
        self.tool = Some(f);
        self
    }

    /// The "ready" posture, a well-conditioned start (one value per joint);
    /// home (all zero, clamped into the limits) when not given.
    pub fn ready(mut self, q: &[f64]) -> Self {
        self.ready = Some(q.to_vec());
        self
    }

    /// Errors show revolute angles (limits, ready, rates) in degrees, the
    /// unit the file was written in; the values given are radians still.
    pub fn errors_in_degrees(mut self, yes: bool) -> Self {
        self.degrees = yes;
        self
    }

    /// A joint of an elementary-transform chain: fixed `origin`, then motion
    /// about/along `axis`.
    pub fn joint(mut self, spec: JointSpec) -> Self {
        self.joints.push(spec);
        self
    }

    pub fn build(self) -> Result<Model, ModelError> {
        let n = self.joints.len();
        if n == 0 || n > MAX_JOINTS {
            return Err(ModelError {
                field: "joints".into(),
                value: format!("{n} joints"),
                allowed: format!("between 1 and {MAX_JOINTS} joints"),
            });
        }
        let mut joints = Vec::with_capacity(n);
        let mut lower = JointVector::zeros();
        let mut upper = JointVector::zeros();
        let mut max_velocity = JointVector::zeros();
        let mut max_acceleration = JointVector::zeros();
        let mut max_jerk = JointVector::zeros();
        let mut reach = 0.0;
        let degrees = self.degrees;
        for (i, s) in self.joints.into_iter().enumerate() {
            let field = |f: &str| format!("joints[{i}].{f} (joint `{}`)", s.name);
            // An angle as the file wrote it (a length as it is).
            let shown = |v: f64| match (s.kind, degrees) {
                (JointKind::Revolute, true) => format!("{}", round(v.to_degrees())),
                _ => format!("{v}"),
            };
            let unit = match (s.kind, degrees) {
                (JointKind::Revolute, true) => "deg",
                (JointKind::Revolute, false) => "rad",
                (JointKind::Prismatic, _) => "length units",
            };
            let axis = Axis::from_vector(s.axis).ok_or_else(|| ModelError {
                field: field("axis"),
                value: format!("{:?}", s.axis.as_slice()),
                allowed: "a finite, non-zero vector".into(),
            })?;
            if !(s.lower.is_finite() && s.upper.is_finite()) || s.lower >= s.upper {
                return Err(ModelError {
                    field: field("limits"),
                    value: format!("[{}, {}] {unit}", shown(s.lower), shown(s.upper)),
                    allowed: "finite [lower, upper] with lower < upper".into(),
                });
            }
            if s.kind == JointKind::Revolute
                && (s.lower < -2.0 * std::f64::consts::TAU || s.upper > 2.0 * std::f64::consts::TAU)
            {
                return Err(ModelError {
                    field: field("limits"),
                    value: format!("[{}, {}] {unit}", shown(s.lower), shown(s.upper)),
                    allowed: "revolute limits within [-720, 720] degrees (±4 pi rad)".into(),
                });
            }
            // A limit not given is none (infinite): the controller's default
            // applies. One given must be a number in its range.
            let rate = |value: Option<f64>, key: &str, what: &str, (lo, hi): (f64, f64), unit| {
                let Some(v) = value else {
                    return Ok(f64::INFINITY);
                };
                if v >= lo && v <= hi {
                    Ok(v)
                } else {
                    Err(ModelError {
                        field: field(key),
                        value: format!("{} {unit}", shown(v)),
                        allowed: format!(
                            "{what} limit from {} to {} {unit}, or leave it out for the controller's default",
                            short(&shown(lo)),
                            short(&shown(hi))
                        ),
                    })
                }
            };
            let per = |p: &str| format!("{unit}/s{p}");
            let vel = rate(
                s.max_velocity,
                "max_velocity",
                "a velocity",
                LIMIT_RANGE_VELOCITY,
                per(""),
            )?;
            let acc = rate(
                s.max_acceleration,
                "max_acceleration",
                "an acceleration",
                LIMIT_RANGE_ACCELERATION,
                per("^2"),
            )?;
            let jerk = rate(
                s.max_jerk,
                "max_jerk",
                "a jerk",
                LIMIT_RANGE_JERK,
                per("^3"),
            )?;
            if !frame_is_finite(&s.origin) || !s.offset.is_finite() {
                return Err(ModelError {
                    field: field("origin"),
                    value: "non-finite".into(),
                    allowed: "finite numbers".into(),
                });
            }
            if !frame_is_rigid(&s.origin) {
                return Err(ModelError {
                    field: field("origin"),
                    value: format!("rotation {:?}", s.origin.r.as_slice()),
                    allowed: "a rotation matrix (orthonormal, determinant 1)".into(),
                });
            }
            reach += s.origin.p.norm();
            if s.kind == JointKind::Prismatic {
                reach += (s.lower + s.offset).abs().max((s.upper + s.offset).abs());
            }
            lower[i] = s.lower;
            upper[i] = s.upper;
            max_velocity[i] = vel;
            max_acceleration[i] = acc;
            max_jerk[i] = jerk;
            joints.push(Joint {
                name: s.name,
                kind: s.kind,
                origin: Origin::from_frame(s.origin),
                axis,
                offset: s.offset,
                lower: s.lower,
                upper: s.upper,
                max_velocity: vel,
                max_acceleration: acc,
                max_jerk: jerk,
            });
        }
        let tool = self.tool.unwrap_or(Frame::IDENTITY);
        let base = self.base.unwrap_or(Frame::IDENTITY);
        for (f, name) in [(&tool, "tool"), (&base, "base")] {
            if !frame_is_finite(f) {
                return Err(ModelError {
                    field: name.into(),
                    value: "non-finite".into(),
                    allowed: "finite numbers".into(),
                });
            }
            if !frame_is_rigid(f) {
                return Err(ModelError {
                    field: name.into(),
                    value: format!("rotation {:?}", f.r.as_slice()),
                    allowed: "a rotation matrix (orthonormal, determinant 1)".into(),
                });
            }
        }
        reach += tool.p.norm();
        // Sizes far from f64's range: FK, Jacobians and the solvers then
        // cannot overflow, whatever the posture.
        if !(reach <= MAX_REACH && base.p.norm() <= MAX_REACH) {
            return Err(ModelError {
                field: "joints".into(),
                value: format!(
                    "links, prismatic travel and tool adding up to {reach:e}, base at {:e}",
                    base.p.norm()
                ),
                allowed: format!("a chain (and base offset) of at most {MAX_REACH:e} length units"),
            });
        }
        let mut home = JointVector::zeros();
        for i in 0..n {
            home[i] = 0f64.clamp(lower[i], upper[i]);
        }
        let ready = match &self.ready {
            None => home,
            Some(r) => {
                let ok = r.len() == n
                    && r.iter()
                        .enumerate()
                        .all(|(i, x)| *x >= lower[i] && *x <= upper[i]);
                if r.len() != n {
                    return Err(ModelError {
                        field: "ready".into(),
                        value: format!("{} values", r.len()),
                        allowed: format!("{n} joint values, one per joint"),
                    });
                }
                if !ok {
                    let i = (0..n)
                        .find(|&i| !(r[i] >= lower[i] && r[i] <= upper[i]))
                        .unwrap_or(0);
                    let revolute = joints
                        .get(i)
                        .is_some_and(|j: &Joint| j.kind == JointKind::Revolute);
                    let in_degrees = revolute && degrees;
                    let show = |v: f64| {
                        if in_degrees {
                            format!("{}", round(v.to_degrees()))
                        } else {
                            format!("{v}")
                        }
                    };
                    let unit = match (revolute, degrees) {
                        (true, true) => "deg",
                        (true, false) => "rad",
                        (false, _) => "length units",
                    };
                    return Err(ModelError {
                        field: format!("ready[{i}]"),
                        value: format!("{} {unit}", show(r[i])),
                        allowed: format!(
                            "within joint {}'s limits [{}, {}] {unit}",
                            i + 1,
                            show(lower[i]),
                            show(upper[i])
                        ),
                    });
                }
                let mut q = JointVector::zeros();
                q.as_mut_slice()[..n].copy_from_slice(r);
                q
            }
        };
        Ok(Model {
            name: self.name,
            joints,
            base: Origin::from_frame(base),
            tool,
            reach,
            lower,
            upper,
            max_velocity,
            max_acceleration,
            max_jerk,
            ready,
            collision: Collision::default(),
        })
    }
}

/// The longest chain a model may describe, in its length units.
pub const MAX_REACH: f64 = 1e6;

/// `f.r` is a proper rotation (within rounding of a parsed file).
fn frame_is_rigid(f: &Frame) -> bool {
    let off = (f.r.transpose() * f.r - nalgebra::Matrix3::identity())
        .abs()
        .max();
    off < 1e-6 && f.r.determinant() > 0.0
}

fn frame_is_finite(f: &Frame) -> bool {
    f.r.iter().chain(f.p.iter()).all(|x| x.is_finite())
}

/// A range's end to four significant digits (0.0573 for 0.057295779...).
fn short(v: &str) -> String {
    v.parse::<f64>()
        .ok()
        .and_then(|x| format!("{x:.3e}").parse::<f64>().ok())
        .map_or_else(|| v.to_string(), |x| x.to_string())
}

/// A degree value as a file would write it: the rounding of the radian
/// round trip taken off (170.00000000000003 -> 170).
fn round(deg: f64) -> f64 {
    let r = (deg * 1e9).round() / 1e9;
    if r == 0.0 {
        0.0
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn one_joint(origin: Frame, tool: Frame) -> Result<Model, ModelError> {
        ModelBuilder::new("one")
            .tool(tool)
            .joint(JointSpec {
                name: "j".into(),
                kind: JointKind::Revolute,
                origin,
                axis: Vector3::z(),
                offset: 0.0,
                lower: -1.0,
                upper: 1.0,
                max_velocity: None,
                max_acceleration: None,
                max_jerk: None,
            })
            .build()
    }

    #[test]
    fn origins_must_be_rigid_motions() {
        let id = Frame::IDENTITY;
        assert!(one_joint(Frame::rotation(&Vector3::x(), 0.3), id).is_ok());
        let mut scaled = Frame::IDENTITY;
        scaled.r *= 1e200;
        let e = one_joint(scaled, id).unwrap_err().to_string();
        assert!(
            e.contains("joints[0].origin") && e.contains("rotation matrix"),
            "{e}"
        );
        let mut mirrored = Frame::IDENTITY;
        mirrored.r[(0, 0)] = -1.0;
        let e = one_joint(mirrored, id).unwrap_err().to_string();
        assert!(e.contains("determinant 1"), "{e}");
        let e = one_joint(id, scaled).unwrap_err().to_string();
        assert!(e.starts_with("tool = rotation"), "{e}");
    }
}
