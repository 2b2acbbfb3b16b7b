//! The shipped real arms (models/*.urdf) against their vendors' kinematic
//! tables at random configurations, and against published poses at named
//! configurations. Sources: models/README.md.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};
use std::path::Path;

use nalgebra::{Matrix3, Vector3};
use rtik_kinematics::model::{DhJoint, DhRow};
use rtik_kinematics::rng::SplitMix64;
use rtik_kinematics::{Frame, JointKind, JointVector, Model, ModelBuilder, UrdfChain};

fn arm(file: &str, base: &str, tip: &str) -> Model {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../models")
        .join(file);
    let chain = UrdfChain {
        base_link: Some(base.into()),
        tip_link: Some(tip.into()),
    };
    Model::from_file(&path, &chain).unwrap_or_else(|e| panic!("{e}"))
}

fn q(model: &Model, v: &[f64]) -> JointVector {
    model.joint_vector(v).expect("one value per joint")
}

fn dh(name: &str, rows: &[(f64, f64, f64)], model: &Model) -> Vec<DhJoint> {
    rows.iter()
        .enumerate()
        .map(|(i, &(alpha, a, d))| DhJoint {
            name: format!("{name}{i}"),
            kind: JointKind::Revolute,
            row: DhRow {
                alpha,
                a,
                d,
                theta: 0.0,
            },
            lower: model.lower_limits()[i],
            upper: model.upper_limits()[i],
            max_velocity: None,
            max_acceleration: None,
            max_jerk: None,
        })
        .collect()
}

/// FK of `a` and `b` agree at 1,000 random configurations (positions within
/// `tol` length units, rotations within `tol`).
fn agree(a: &Model, b: &Model, base: &Frame, tol: f64) {
    let mut rng = SplitMix64::new(17);
    let mut worst: f64 = 0.0;
    for _ in 0..1000 {
        let q = a.random_configuration(&mut rng);
        let (ta, tb) = (a.tip(&q), base.then(&b.tip(&q)));
        worst = worst.max((ta.p - tb.p).norm()).max((ta.r - tb.r).norm());
    }
    assert!(worst < tol, "largest difference {worst:e}");
}

#[test]
fn the_panda_urdf_is_frankas_modified_dh_table() {
    let panda = arm("panda.urdf", "panda_link0", "panda_link8");
    assert_eq!(panda.dof(), 7);
    // Franka's FCI documentation, Craig's convention (alpha_{i-1}, a_{i-1},
    // d_i), flange d = 0.107.
    let rows = [
        (0.0, 0.0, 0.333),
        (-FRAC_PI_2, 0.0, 0.0),
        (FRAC_PI_2, 0.0, 0.316),
        (FRAC_PI_2, 0.0825, 0.0),
        (-FRAC_PI_2, -0.0825, 0.384),
        (FRAC_PI_2, 0.0, 0.0),
        (FRAC_PI_2, 0.088, 0.0),
    ];
    let mut b = ModelBuilder::new("franka-dh");
    for j in dh("j", &rows, &panda) {
        b = b.modified_dh(j);
    }
    let table = b
        .tool(Frame::translation(Vector3::new(0.0, 0.0, 0.107)))
        .build()
        .unwrap();
    agree(&panda, &table, &Frame::IDENTITY, 1e-12);
    // Published limits (Franka's "Limits for Panda").
    assert!((panda.upper_limits()[0] - 2.8973).abs() < 1e-12);
    assert!((panda.lower_limits()[3] + 3.0718).abs() < 1e-12);
    assert!((panda.velocity_limits()[6] - 2.61).abs() < 1e-12);
    // The flange at zero: (0.088, 0, 0.926), rotation diag(1, -1, -1).
    let zero = panda.tip(&JointVector::zeros());
    assert!((zero.p - Vector3::new(0.088, 0.0, 0.926)).norm() < 1e-12);
    assert!((zero.r - Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0))).norm() < 1e-12);
    // libfranka's default "ready" posture: the hand's TCP at (0.3069, 0, 0.4869).
    let hand = arm("panda.urdf", "panda_link0", "panda_hand_tcp");
    let ready = q(
        &hand,
        &[
            0.0,
            -FRAC_PI_4,
            0.0,
            -3.0 * FRAC_PI_4,
            0.0,
            FRAC_PI_2,
            FRAC_PI_4,
        ],
    );
    let tcp = hand.tip(&ready);
    assert!(
        (tcp.p - Vector3::new(0.306891, 0.0, 0.486882)).norm() < 1e-6,
        "{}",
        tcp.p
    );
}

#[test]
fn the_ur5e_urdf_is_universal_robots_dh_table() {
    let ur = arm("ur5e.urdf", "base_link", "tool0");
    assert_eq!(ur.dof(), 6);
    // Universal Robots' standard DH table for the UR5e (d1, a2, a3, d4, d5, d6).
    let rows = [
        (FRAC_PI_2, 0.0, 0.1625),
        (0.0, -0.425, 0.0),
        (0.0, -0.3922, 0.0),
        (FRAC_PI_2, 0.0, 0.1333),
        (-FRAC_PI_2, 0.0, 0.0997),
        (0.0, 0.0, 0.0996),
    ];
    let table = ModelBuilder::new("ur-dh")
        .standard_dh(&dh("j", &rows, &ur))
        .build()
        .unwrap();
    // ROS's base_link is UR's DH base frame turned half a turn about z; the
    // URDF's tool0 is the DH flange frame.
    let base_link = Frame::rotation(&Vector3::z(), PI);
    agree(&ur, &table, &base_link, 1e-9);
    // The published tool position at zero, in the DH base frame:
    // (a2 + a3, -(d4 + d6), d1 - d5) = (-0.8172, -0.2329, 0.0628).
    let zero = table.tip(&JointVector::zeros());
    assert!((zero.p - Vector3::new(-0.8172, -0.2329, 0.0628)).norm() < 1e-12);
    let urdf_zero = ur.tip(&JointVector::zeros());
    assert!((urdf_zero.p - Vector3::new(0.8172, 0.2329, 0.0628)).norm() < 1e-9);
}

#[test]
fn the_iiwa_14_urdf_is_kukas_dh_arm_within_its_cad_offsets() {
    let iiwa = arm("iiwa14.urdf", "base_link", "tool0");
    assert_eq!(iiwa.dof(), 7);
    // KUKA's dimensions for the LBR iiwa 14 R820: d = 0.36, 0.42, 0.40 and
    // 0.126 to the flange, every a = 0 (standard DH).
    let rows = [
        (-FRAC_PI_2, 0.0, 0.36),
        (FRAC_PI_2, 0.0, 0.0),
        (FRAC_PI_2, 0.0, 0.42),
        (-FRAC_PI_2, 0.0, 0.0),
        (-FRAC_PI_2, 0.0, 0.4),
        (FRAC_PI_2, 0.0, 0.0),
        (0.0, 0.0, 0.126),
    ];
    let table = ModelBuilder::new("kuka-dh")
        .standard_dh(&dh("a", &rows, &iiwa))
        .build()
        .unwrap();
    // The file's 0.43624 mm x offsets at a2 and a4 (not in KUKA's table).
    agree(&iiwa, &table, &Frame::IDENTITY, 1e-3);
    // Straight up at zero: 1.306 m, the offsets cancel.
    let zero = iiwa.tip(&JointVector::zeros());
    assert!(
        (zero.p - Vector3::new(0.0, 0.0, 1.306)).norm() < 1e-12,
        "{}",
        zero.p
    );
    assert!((zero.r - Matrix3::identity()).norm() < 1e-12);
    // Published limits: 170/120/170/120/170/120/175 deg; 85/85/100/75/130/135/135 deg/s.
    for (i, deg) in [170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 175.0_f64]
        .iter()
        .enumerate()
    {
        assert!(
            (iiwa.upper_limits()[i] - deg.to_radians()).abs() < 1e-3,
            "a{}",
            i + 1
        );
    }
    assert!((iiwa.velocity_limits()[3] - 75f64.to_radians()).abs() < 1e-3);
}
