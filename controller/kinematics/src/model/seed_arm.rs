//! The seed paper's 8-joint arm, defined once: the controller's default
//! model, the benchmark arm and Table I's robot.

use nalgebra::Vector3;

use super::builder::ModelBuilder;
use super::joint::{JointKind, JointSpec};
use super::{JointVector, Model};
use crate::collision::LinkShape;
use crate::frame::Frame;
use crate::geometry::Capsule;

/// The length of each module's rod.
const LINK: f64 = 14.0;

impl Model {
    /// The 8-joint arm of the seed paper, as an elementary-transform chain
    /// (`docs/seed-arm.md`):
    /// `Rz(q1) Rx(q2) Tz(14) Rz(q3) Rx(q4) Tz(14) ... Rz(q7) Rx(q8) Tz(14)`.
    /// Cone joints (odd) are limited to +-180 deg, sphere joints (even) to
    /// +-120 deg. `models/seed-arm.toml` is the same arm in modified DH form.
    pub fn seed_arm() -> Model {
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
            .and_then(|m| m.with_collision(seed_shapes(), seed_allowed()))
            .expect("the built-in seed arm is a valid model")
    }

    /// The seed arm's "ready" posture: every sphere joint at 30 deg. Well
    /// conditioned, and the start of the standard IK benchmark.
    pub fn seed_ready() -> JointVector {
        Model::seed_arm().ready
    }
}

/// The radius of a module's motor, a sphere at its joints (as drawn in
/// `models/seed-arm.xml`: 3 cm).
pub const SEED_MOTOR_RADIUS: f64 = 3.0;
/// The radius of a link, a rod from one module to the next (2.5 cm).
pub const SEED_ROD_RADIUS: f64 = 2.5;

/// The seed arm's shapes: each module's motor, a sphere at its joints, on
/// the body its cone joint moves (the first on the base: it never moves),
/// and its rod, on the body its sphere joint moves.
fn seed_shapes() -> Vec<LinkShape> {
    let ball = |link: String, body: usize| LinkShape {
        link,
        body,
        capsule: Capsule {
            a: Vector3::zeros(),
            b: Vector3::zeros(),
            radius: SEED_MOTOR_RADIUS,
        },
    };
    let mut shapes = vec![ball("base".into(), 0)];
    for m in 1..=4 {
        if m > 1 {
            shapes.push(ball(format!("cone{m}"), 2 * m - 1));
        }
        shapes.push(LinkShape {
            link: format!("sphere{m}"),
            body: 2 * m,
            capsule: Capsule {
                a: Vector3::zeros(),
                b: Vector3::new(0.0, 0.0, LINK),
                radius: SEED_ROD_RADIUS,
            },
        });
    }
    shapes
}

/// Pairs that always touch: each rod and the next (they meet at a joint),
/// and the first rod and the base's motor; and pairs that cannot meet: each
/// motor and the next, a rod's length apart whatever the joints do (both
/// sit on the joint axes at its ends).
fn seed_allowed() -> Vec<[String; 2]> {
    let mut allowed = vec![
        ["base".to_string(), "sphere1".to_string()],
        ["base".to_string(), "cone2".to_string()],
    ];
    for m in 1..4 {
        allowed.push([format!("sphere{m}"), format!("sphere{}", m + 1)]);
    }
    for m in 2..4 {
        allowed.push([format!("cone{m}"), format!("cone{}", m + 1)]);
    }
    allowed
}
