//! The seed paper's 8-joint arm, defined once: the controller's default
//! model, the benchmark arm and Table I's robot.

use nalgebra::Vector3;

use super::builder::ModelBuilder;
use super::joint::{JointKind, JointSpec};
use super::{JointVector, Model};
use crate::frame::Frame;

impl Model {
    /// The 8-joint arm of the seed paper, as an elementary-transform chain
    /// (`docs/seed-arm.md`):
    /// `Rz(q1) Rx(q2) Tz(14) Rz(q3) Rx(q4) Tz(14) ... Rz(q7) Rx(q8) Tz(14)`.
    /// Cone joints (odd) are limited to +-180 deg, sphere joints (even) to
    /// +-120 deg. `models/seed-arm.toml` is the same arm in modified DH form.
    pub fn seed_arm() -> Model {
        const LINK: f64 = 14.0;
        let cone = std::f64::consts::PI;
        let sphere = 120f64.to_radians();
        let mut b = ModelBuilder::new("seed-arm");
        for module in 0..4 {
            let origin = if module == 0 {
                Frame::IDENTITY
            } else {
                Frame::translation(Vector3::new(0.0, 0.0, LINK))
            };
            b = b
                .joint(JointSpec {
                    name: format!("cone{}", module + 1),
                    kind: JointKind::Revolute,
                    origin,
                    axis: Vector3::z(),
                    offset: 0.0,
                    lower: -cone,
                    upper: cone,
                    max_velocity: None,
                    max_acceleration: None,
                    max_jerk: None,
                })
                .joint(JointSpec {
                    name: format!("sphere{}", module + 1),
                    kind: JointKind::Revolute,
                    origin: Frame::IDENTITY,
                    axis: Vector3::x(),
                    offset: 0.0,
                    lower: -sphere,
                    upper: sphere,
                    max_velocity: None,
                    max_acceleration: None,
                    max_jerk: None,
                });
        }
        let mut ready = [0.0; 8];
        for i in (1..8).step_by(2) {
            ready[i] = 30f64.to_radians();
        }
        b.tool(Frame::translation(Vector3::new(0.0, 0.0, LINK)))
            .ready(&ready)
            .build()
            .expect("the built-in seed arm is a valid model")
    }

    /// The seed arm's "ready" posture: every sphere joint at 30 deg. Well
    /// conditioned, and the start of the standard IK benchmark.
    pub fn seed_ready() -> JointVector {
        Model::seed_arm().ready
    }
}
