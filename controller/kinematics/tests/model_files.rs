//! Robot models from files: the three conventions agree, and every kind of
//! mistake in a file gets an error naming the file, the field, the value and
//! what is allowed.

mod common;

use common::*;
use nalgebra::Vector3;
use proptest::prelude::*;
use rtik_kinematics::frame::rotation_log;
use rtik_kinematics::{JointKind, Model, ModelFileError};
use std::path::Path;

const STANDARD_DH: &str = r#"
name = "scara-ish"
convention = "standard_dh"
tool = [{ tz = 1 }]
[[joints]]
theta = 0
d = 2
a = 5
alpha = 0
limits = [-170, 170]
[[joints]]
theta = 0
d = 0
a = 4
alpha = 180
limits = [-150, 150]
[[joints]]
type = "prismatic"
theta = 0
d = 0
a = 0
alpha = 0
limits = [-3, 0.5]
[[joints]]
theta = 0
d = 1
a = 0
alpha = 0
limits = [-180, 180]
"#;

// The same arm written as an elementary-transform chain.
const CHAIN: &str = r#"
name = "scara-ish"
convention = "chain"
tool = [{ tz = 2 }]
[[joints]]
axis = "z"
limits = [-170, 170]
[[joints]]
origin = [{ tz = 2 }, { tx = 5 }]
axis = "z"
limits = [-150, 150]
[[joints]]
type = "prismatic"
origin = [{ tx = 4 }, { rx = 180 }]
axis = [0, 0, 1]
limits = [-3, 0.5]
[[joints]]
axis = "z"
limits = [-180, 180]
"#;

// Odd axes, rotated origins and a prismatic joint: exercises every FK path.
const ODD_CHAIN: &str = r#"
name = "odd"
convention = "chain"
angle_unit = "rad"
base = [{ tx = 0.5 }, { rz = 0.3 }]
tool = [{ rx = 0.2 }, { ty = 0.7 }, { tz = 1.5 }]
[[joints]]
axis = [1, 1, 0]
limits = [-3, 3]
[[joints]]
origin = [{ tz = 3 }, { ry = 0.4 }]
axis = "y"
limits = [-3, 3]
[[joints]]
type = "prismatic"
origin = [{ tx = 1 }]
axis = [0.2, -0.5, 1]
limits = [-1, 2]
[[joints]]
origin = [{ rz = 1.0 }, { tz = 2 }]
axis = "x"
offset = 0.3
limits = [-3, 3]
"#;

fn parse(text: &str) -> Model {
    Model::from_toml_str(text, Path::new("test.toml")).unwrap()
}

fn err(text: &str) -> String {
    match Model::from_toml_str(text, Path::new("bad-model.toml")) {
        Ok(_) => panic!("accepted a bad model:\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn assert_mentions(msg: &str, parts: &[&str]) {
    assert!(msg.contains("bad-model.toml"), "no file name in: {msg}");
    for p in parts {
        assert!(msg.contains(p), "`{p}` missing from: {msg}");
    }
}

proptest! {
    #[test]
    fn standard_dh_and_chain_forms_agree_everywhere(
        q1 in -2.9f64..2.9, q2 in -2.6f64..2.6, q3 in -3.0f64..0.5, q4 in -3.1f64..3.1
    ) {
        let (a, b) = (parse(STANDARD_DH), parse(CHAIN));
        let q = q_of(&a, &[q1, q2, q3, q4]);
        let (ta, tb) = (a.tip(&q), b.tip(&q));
        prop_assert!((ta.p - tb.p).norm() < 1e-10, "{:?} vs {:?}", ta.p, tb.p);
        prop_assert!((ta.r - tb.r).norm() < 1e-12);
    }

    #[test]
    fn jacobian_of_an_odd_chain_matches_central_differences(
        q in prop::array::uniform4(-1.0f64..1.0)
    ) {
        let m = parse(ODD_CHAIN);
        let q = q_of(&m, &q);
        let jac = m.forward(&q).pose_jacobian();
        let h = 1e-6;
        for i in 0..m.dof() {
            let (mut qp, mut qm) = (q, q);
            qp[i] += h;
            qm[i] -= h;
            let (tp, tm) = (m.tip(&qp), m.tip(&qm));
            let dp = (tp.p - tm.p) / (2.0 * h);
            let dw = rotation_log(&(tp.r * tm.r.transpose())) / (2.0 * h);
            for k in 0..3 {
                prop_assert!((jac[(k, i)] - dp[k]).abs() < 1e-6);
                prop_assert!((jac[(k + 3, i)] - dw[k]).abs() < 1e-6);
            }
        }
    }
}

#[test]
fn prismatic_joint_moves_the_tip_along_its_axis() {
    let m = parse(CHAIN);
    assert_eq!(m.joints()[2].kind, JointKind::Prismatic);
    let a = m.tip_position(&q_of(&m, &[0.0, 0.0, 0.0, 0.0]));
    let b = m.tip_position(&q_of(&m, &[0.0, 0.0, -1.0, 0.0]));
    // rx 180 flips z, so q3 = -1 raises the tip by 1
    assert!((b - a - Vector3::new(0.0, 0.0, 1.0)).norm() < 1e-12);
}

#[test]
fn limits_and_velocities_are_read_in_the_files_angle_unit() {
    let m = seed_arm_file();
    assert!((m.upper_limits()[1] - 120f64.to_radians()).abs() < 1e-15);
    let v = err_free_velocity();
    assert!((v - 90f64.to_radians()).abs() < 1e-15);
}

fn err_free_velocity() -> f64 {
    let text = CHAIN.replacen(
        "limits = [-170, 170]",
        "limits = [-170, 170]\nmax_velocity = 90",
        1,
    );
    parse(&text).velocity_limits()[0]
}

#[test]
fn missing_file_names_the_path() {
    let e = Model::from_toml_file(Path::new("/nonexistent/arm.toml")).unwrap_err();
    assert!(matches!(e, ModelFileError::Io { .. }));
    assert!(e.to_string().contains("/nonexistent/arm.toml"), "{e}");
}

#[test]
fn toml_syntax_error_is_located() {
    let msg = err("name = \"x\"\nconvention = \n");
    assert_mentions(&msg, &["line 2"]);
}

#[test]
fn misspelled_field_is_named_with_the_allowed_ones() {
    let msg = err(&CHAIN.replacen("axis = \"z\"", "axsi = \"z\"", 1));
    assert_mentions(&msg, &["axsi", "expected one of"]);
}

#[test]
fn wrong_type_is_reported_with_the_expected_type() {
    let msg = err(&CHAIN.replacen("limits = [-170, 170]", "limits = [\"low\", 170]", 1));
    assert_mentions(&msg, &["limits", "low"]);
}

#[test]
fn missing_limits_are_required() {
    let msg = err(&CHAIN.replacen("limits = [-170, 170]", "", 1));
    assert_mentions(&msg, &["limits"]);
}

#[test]
fn unknown_convention_lists_the_allowed_ones() {
    let msg = err(&CHAIN.replace("convention = \"chain\"", "convention = \"dh\""));
    assert_mentions(
        &msg,
        &["convention", "dh", "modified_dh", "standard_dh", "chain"],
    );
}

#[test]
fn unknown_angle_unit_is_refused() {
    let msg = err(&CHAIN.replace(
        "convention = \"chain\"",
        "convention = \"chain\"\nangle_unit = \"grad\"",
    ));
    assert_mentions(&msg, &["angle_unit", "grad", "\"deg\" or \"rad\""]);
}

#[test]
fn unknown_joint_type_is_refused() {
    let msg = err(&CHAIN.replace("type = \"prismatic\"", "type = \"spherical\""));
    assert_mentions(
        &msg,
        &["joints[2].type", "spherical", "revolute", "prismatic"],
    );
}

#[test]
fn inverted_limits_are_refused() {
    let msg = err(&CHAIN.replace("limits = [-150, 150]", "limits = [150, -150]"));
    assert_mentions(&msg, &["joints[1].limits", "lower < upper"]);
}

#[test]
fn non_finite_numbers_are_refused() {
    let msg = err(&CHAIN.replace("{ tx = 5 }", "{ tx = nan }"));
    assert_mentions(&msg, &["joints[1].origin[1].tx", "NaN", "finite"]);
}

#[test]
fn chain_fields_in_a_dh_model_are_refused() {
    let msg = err(&STANDARD_DH.replacen("alpha = 0\n", "alpha = 0\naxis = \"z\"\n", 1));
    assert_mentions(&msg, &["joints[0].axis", "chain"]);
}

#[test]
fn dh_fields_in_a_chain_model_are_refused() {
    let msg = err(&CHAIN.replacen("axis = \"z\"", "axis = \"z\"\nalpha = 3", 1));
    assert_mentions(&msg, &["joints[0].alpha", "DH"]);
}

#[test]
fn missing_dh_parameter_is_named() {
    let msg = err(&STANDARD_DH.replacen("a = 5\n", "", 1));
    assert_mentions(&msg, &["joints[0].a", "missing", "required"]);
}

#[test]
fn zero_axis_is_refused() {
    let msg = err(&CHAIN.replace("axis = [0, 0, 1]", "axis = [0, 0, 0]"));
    assert_mentions(&msg, &["joints[2].axis", "non-zero"]);
}

#[test]
fn unknown_axis_name_is_refused() {
    let msg = err(&CHAIN.replacen("axis = \"z\"", "axis = \"w\"", 1));
    assert_mentions(&msg, &["joints[0].axis = w", "\"x\""]);
}

#[test]
fn bad_elementary_transform_is_refused() {
    let msg = err(&CHAIN.replace("{ tx = 4 }", "{ tw = 4 }"));
    assert_mentions(&msg, &["joints[2].origin[0]", "tw", "tx, ty, tz"]);
    let msg = err(&CHAIN.replace("{ tx = 4 }", "{ tx = 4, tz = 1 }"));
    assert_mentions(&msg, &["joints[2].origin[0]", "exactly one"]);
}

#[test]
fn a_velocity_limit_outside_its_range_is_refused_with_the_range() {
    for bad in ["-1", "0", "inf", "nan", "1e9"] {
        let msg = err(&CHAIN.replacen(
            "limits = [-170, 170]",
            &format!("limits = [-170, 170]\nmax_velocity = {bad}"),
            1,
        ));
        // The file is in degrees: so is the message.
        assert_mentions(
            &msg,
            &["joints[0].max_velocity", "deg/s", "0.0573 to 57300"],
        );
    }
}

#[test]
fn absurd_acceleration_and_jerk_limits_are_refused_with_the_range() {
    for (key, what, range) in [
        (
            "max_acceleration",
            "acceleration",
            "0.573 to 5730000 deg/s^2",
        ),
        ("max_jerk", "jerk", "57.3 to 1719000 deg/s^3"),
    ] {
        // A jerk of 1e-12 degrees/s^3 is beyond what the trajectory
        // generator keeps: its rounding would exceed it many times over.
        for bad in ["0", "-5", "nan", "inf", "1e-12", "1e12"] {
            let msg = err(&CHAIN.replacen(
                "limits = [-170, 170]",
                &format!("limits = [-170, 170]\n{key} = {bad}"),
                1,
            ));
            assert_mentions(&msg, &[&format!("joints[0].{key}"), what, range]);
        }
    }
}

#[test]
fn acceleration_and_jerk_limits_are_read_in_the_files_angle_unit() {
    let text = CHAIN.replacen(
        "limits = [-170, 170]",
        "limits = [-170, 170]\nmax_acceleration = 600\nmax_jerk = 30000",
        1,
    );
    let m = parse(&text);
    assert!((m.acceleration_limits()[0] - 600f64.to_radians()).abs() < 1e-12);
    assert!((m.jerk_limits()[0] - 30000f64.to_radians()).abs() < 1e-9);
    // Not given: infinite, for the controller's default to apply.
    assert!(m.acceleration_limits()[1].is_infinite() && m.jerk_limits()[1].is_infinite());
}

#[test]
fn too_many_and_too_few_joints_are_refused() {
    let joint = "[[joints]]\naxis = \"z\"\nlimits = [-1, 1]\n";
    let msg = err(&format!(
        "name = \"x\"\nconvention = \"chain\"\n{}",
        joint.repeat(17)
    ));
    assert_mentions(&msg, &["joints", "17 joints", "between 1 and 16"]);
    let msg = err("name = \"x\"\nconvention = \"chain\"\njoints = []\n");
    assert_mentions(&msg, &["0 joints"]);
}

#[test]
fn sixteen_joints_are_supported() {
    let joint = "[[joints]]\norigin = [{ tz = 1 }]\naxis = \"x\"\nlimits = [-1, 1]\n";
    let m = parse(&format!(
        "name = \"snake\"\nconvention = \"chain\"\n{}",
        joint.repeat(16)
    ));
    assert_eq!(m.dof(), 16);
    let tip = m.tip_position(&m.home());
    assert!((tip.z - 16.0).abs() < 1e-12);
}

#[test]
fn ready_posture_of_the_wrong_length_is_refused() {
    let msg = err(&CHAIN.replace(
        "convention = \"chain\"",
        "convention = \"chain\"\nready = [0, 0]",
    ));
    assert_mentions(&msg, &["ready", "4 joint values"]);
}

#[test]
fn a_chain_too_long_for_f64_arithmetic_is_refused() {
    // Each number is finite; their sum is not (or is absurd): FK, Jacobians
    // and the SVD of the seed method would see infinities.
    let msg = err(&CHAIN.replace("{ tx = 5 }", "{ tx = 1e300 }, { tx = 1e300 }"));
    assert_mentions(&msg, &["joints", "at most 1e6 length units"]);
    let msg = err(&CHAIN.replace("tool = [{ tz = 2 }]", "tool = [{ tz = 2e6 }]"));
    assert_mentions(&msg, &["at most 1e6 length units"]);
}

#[test]
fn errors_of_a_file_in_degrees_show_degrees() {
    let msg = err(&CHAIN.replacen("limits = [-170, 170]", "limits = [-1000, 1000]", 1));
    assert_mentions(
        &msg,
        &[
            "joints[0].limits",
            "[-1000, 1000] deg",
            "[-720, 720] degrees",
        ],
    );
    let msg = err(&CHAIN.replacen("limits = [-170, 170]", "limits = [170, -170]", 1));
    assert_mentions(&msg, &["[170, -170] deg", "lower < upper"]);
}

#[test]
fn malformed_collision_shapes_are_refused_with_what_is_allowed() {
    let arm = |extra: &str, shapes: &str| {
        format!(
            "name = \"x\"\nconvention = \"chain\"\n{extra}\n[[joints]]\nname = \"j1\"\naxis = \"z\"\nlimits = [-1, 1]\n[[joints]]\nname = \"j2\"\norigin = [{{ tz = 1 }}]\naxis = \"x\"\nlimits = [-1, 1]\n{shapes}"
        )
    };
    let shape = |link: &str, radius: &str| {
        format!(
            "[[collision]]\nlink = \"{link}\"\na = [0, 0, 0]\nb = [0, 0, 1]\nradius = {radius}\n"
        )
    };
    let ok = parse(&arm(
        "",
        &format!("{}{}", shape("base", "0.1"), shape("j2", "0.1")),
    ));
    assert_eq!(ok.collision().shapes()[1].body, 2);
    assert_eq!(ok.collision().pairs().collect::<Vec<_>>(), vec![(0, 1)]);
    let msg = err(&arm("", &shape("j3", "0.1")));
    assert_mentions(
        &msg,
        &[
            "collision[0].link",
            "\"j3\"",
            "\"base\" or a joint's name",
            "\"j1\", \"j2\"",
        ],
    );
    let msg = err(&arm("", &shape("j1", "-0.1")));
    assert_mentions(
        &msg,
        &["collision[0] (link `j1`) radius", "-0.1", "above 0"],
    );
    let msg = err(&arm("", &shape("j1", "0.1").replace("radius", "radius_m")));
    assert_mentions(&msg, &["radius_m"]);
    let msg = err(&arm("allowed_collisions = [[\"j1\", \"j2\"]]", ""));
    assert_mentions(&msg, &["allowed_collisions", "has none"]);
    let msg = err(&arm(
        "allowed_collisions = [[\"base\", \"j9\"]]",
        &format!("{}{}", shape("base", "0.1"), shape("j2", "0.1")),
    ));
    assert_mentions(&msg, &["allowed_collisions[0]", "`j9`", "`base`, `j2`"]);
    // Allowed, the pair is not checked.
    let m = parse(&arm(
        "allowed_collisions = [[\"j2\", \"base\"]]",
        &format!("{}{}", shape("base", "0.1"), shape("j2", "0.1")),
    ));
    assert_eq!(m.collision().pairs().count(), 0);
}
