//! URDF models: the seed arm's URDF equals the built-in arm, every joint
//! kind and the chain choice work, and every kind of mistake is refused with
//! the file, the element and what is allowed.

use std::path::Path;

use rtik_kinematics::rng::SplitMix64;
use rtik_kinematics::{JointKind, Model, ModelFileError, UrdfChain};

fn models(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../models")
        .join(name)
}

fn load(urdf: &str, chain: &UrdfChain) -> Result<Model, ModelFileError> {
    Model::from_urdf_str(urdf, Path::new("test.urdf"), chain)
}

fn chain(base: Option<&str>, tip: Option<&str>) -> UrdfChain {
    UrdfChain {
        base_link: base.map(str::to_string),
        tip_link: tip.map(str::to_string),
    }
}

/// An error message, checked to name the file and to contain each part.
fn refused(urdf: &str, c: &UrdfChain, parts: &[&str]) {
    let e = load(urdf, c).expect_err("refused").to_string();
    assert!(e.starts_with("model file test.urdf: "), "{e}");
    for p in parts {
        assert!(e.contains(p), "`{p}` missing in: {e}");
    }
}

fn joint(name: &str, kind: &str, parent: &str, child: &str, extra: &str) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>{extra}</joint>"#
    )
}

const LIMIT: &str = r#"<axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="2"/>"#;

fn robot(links: &[&str], joints: &[String]) -> String {
    let links: String = links
        .iter()
        .map(|l| format!(r#"<link name="{l}"/>"#))
        .collect();
    format!(r#"<robot name="r">{links}{}</robot>"#, joints.concat())
}

#[test]
fn the_seed_arm_urdf_gives_the_built_in_arms_fk_and_limits() {
    let file = Model::from_file(&models("seed-arm.urdf"), &UrdfChain::default()).unwrap();
    let arm = Model::seed_arm();
    assert_eq!(file.dof(), 8);
    assert_eq!(file.name, "seed-arm");
    assert_eq!(file.lower_limits(), arm.lower_limits());
    assert_eq!(file.upper_limits(), arm.upper_limits());
    let mut rng = SplitMix64::new(5);
    for _ in 0..1000 {
        let q = arm.random_configuration(&mut rng);
        let (a, b) = (arm.tip(&q), file.tip(&q));
        assert!((a.p - b.p).norm() < 1e-12, "{q:?}");
        assert!((a.r - b.r).norm() < 1e-12, "{q:?}");
    }
}

#[test]
fn fixed_joints_fold_into_the_next_origin_and_the_tool() {
    let urdf = robot(
        &["base", "a", "b", "c", "tip"],
        &[
            joint("f1", "fixed", "base", "a", r#"<origin xyz="0 0 1"/>"#),
            joint("j1", "revolute", "a", "b", LIMIT),
            joint(
                "f2",
                "fixed",
                "b",
                "c",
                r#"<origin xyz="2 0 0" rpy="0 0 1.5707963267948966"/>"#,
            ),
            joint("f3", "fixed", "c", "tip", r#"<origin xyz="1 0 0"/>"#),
        ],
    );
    let m = load(&urdf, &UrdfChain::default()).unwrap();
    assert_eq!(m.dof(), 1);
    let tip = m.tip_position(&m.home());
    // Tz(1) Rz(q) Tx(2) Rz(90 deg) Tx(1): at q = 0 the tip is (2, 1, 1).
    assert!(
        (tip - nalgebra::Vector3::new(2.0, 1.0, 1.0)).norm() < 1e-12,
        "{tip}"
    );
}

#[test]
fn continuous_and_prismatic_joints_and_velocity_limits_are_read() {
    let urdf = robot(
        &["base", "a", "tip"],
        &[
            joint("spin", "continuous", "base", "a", r#"<axis xyz="0 0 2"/>"#),
            joint(
                "slide",
                "prismatic",
                "a",
                "tip",
                r#"<axis xyz="1 0 0"/><limit lower="0" upper="0.5" velocity="0.25"/>"#,
            ),
        ],
    );
    let m = load(&urdf, &UrdfChain::default()).unwrap();
    assert_eq!(m.joints()[0].kind, JointKind::Revolute);
    assert_eq!(m.joints()[1].kind, JointKind::Prismatic);
    let tau = std::f64::consts::TAU;
    assert_eq!((m.lower_limits()[0], m.upper_limits()[0]), (-tau, tau));
    assert_eq!((m.lower_limits()[1], m.upper_limits()[1]), (0.0, 0.5));
    assert_eq!(m.velocity_limits()[1], 0.25);
    assert!(m.velocity_limits()[0].is_infinite(), "none given");
    // The axis is normalised.
    let mut q = m.home();
    q[1] = 0.5;
    assert!((m.tip_position(&q).x - 0.5).abs() < 1e-12);
}

#[test]
fn the_chain_is_chosen_by_base_and_tip_links_and_branches_off_it_are_ignored() {
    // A hand with two fingers, one a mimic: the arm chain ends at `hand`.
    let urdf = robot(
        &["base", "l1", "hand", "left", "right"],
        &[
            joint("j1", "revolute", "base", "l1", LIMIT),
            joint("j2", "revolute", "l1", "hand", LIMIT),
            joint("fl", "prismatic", "hand", "left", LIMIT),
            joint(
                "fr",
                "prismatic",
                "hand",
                "right",
                &format!(r#"{LIMIT}<mimic joint="fl"/>"#),
            ),
        ],
    );
    let arm = load(&urdf, &chain(None, Some("hand"))).unwrap();
    assert_eq!(arm.dof(), 2);
    let finger = load(&urdf, &chain(Some("l1"), Some("left"))).unwrap();
    assert_eq!(finger.dof(), 2, "j2 and fl");
    // Two leaves and no tip named: the error lists both.
    refused(
        &urdf,
        &UrdfChain::default(),
        &["tip link", "`left`", "`right`", "--tip-link"],
    );
    // The mimic joint on the chain is refused.
    refused(
        &urdf,
        &chain(None, Some("right")),
        &["joint `fr` <mimic>", "mimics `fl`"],
    );
}

#[test]
fn every_kind_of_mistake_is_refused_with_the_element_and_what_is_allowed() {
    let one = |j: String| robot(&["base", "tip"], &[j]);
    let default = UrdfChain::default();
    refused("<robot><link", &default, &["not a valid URDF document"]);
    refused(
        &one(joint("j", "revolute", "base", "nowhere", LIMIT)),
        &default,
        &[
            "joint `j` <child link> = `nowhere`",
            "one of the file's links",
        ],
    );
    refused(
        &one(joint(
            "j",
            "revolute",
            "base",
            "tip",
            r#"<axis xyz="0 0 1"/>"#,
        )),
        &default,
        &["joint `j` <limit lower upper> = [0, 0]", "needs a <limit>"],
    );
    refused(
        &one(joint(
            "j",
            "revolute",
            "base",
            "tip",
            r#"<axis xyz="0 0 0"/><limit lower="-1" upper="1" velocity="1"/>"#,
        )),
        &default,
        &["joint `j` <axis xyz>", "non-zero"],
    );
    refused(
        &one(joint("j", "floating", "base", "tip", "")),
        &default,
        &[
            "joint `j` type = floating",
            "revolute, continuous, prismatic or fixed",
        ],
    );
    refused(
        &robot(
            &["base", "a", "tip"],
            &[
                joint("j1", "revolute", "base", "tip", LIMIT),
                joint("j2", "revolute", "a", "tip", LIMIT),
            ],
        ),
        &default,
        &["joint `j2` <child link> = `tip`", "a URDF is a tree"],
    );
    refused(
        &robot(
            &["a", "b", "c", "d"],
            &[
                joint("j1", "revolute", "a", "b", LIMIT),
                joint("j2", "revolute", "c", "d", LIMIT),
            ],
        ),
        &default,
        &["base link", "2 roots", "`a`", "`c`", "--base-link"],
    );
    let two = robot(
        &["base", "mid", "tip"],
        &[
            joint("j1", "revolute", "base", "mid", LIMIT),
            joint("j2", "revolute", "mid", "tip", LIMIT),
        ],
    );
    refused(
        &two,
        &chain(Some("tip"), Some("base")),
        &["tip link = `base`", "below the base `tip`"],
    );
    refused(
        &two,
        &chain(Some("hand"), None),
        &["base link = `hand`", "one of the file's links"],
    );
    refused(
        &two,
        &chain(None, Some("gripper")),
        &["tip link = `gripper`"],
    );
    refused(
        &robot(&["base", "base"], &[]),
        &default,
        &["<link name>", "used twice"],
    );
}

#[test]
fn model_files_are_told_apart_by_extension() {
    let toml = Model::from_file(&models("seed-arm.toml"), &UrdfChain::default()).unwrap();
    assert_eq!(toml.dof(), 8);
    let e = Model::from_file(&models("seed-arm.toml"), &chain(Some("base"), None))
        .unwrap_err()
        .to_string();
    assert!(e.contains("none for a TOML model"), "{e}");
    let e = Model::from_file(Path::new("arm.xml"), &UrdfChain::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("arm.xml") && e.contains("a .toml model file or a .urdf"),
        "{e}"
    );
    let e = Model::from_file(Path::new("/nonexistent/arm.urdf"), &UrdfChain::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("/nonexistent/arm.urdf") && e.contains("cannot read"),
        "{e}"
    );
}

#[test]
fn deeply_nested_xml_is_refused_before_the_parser_recurses_into_it() {
    // 20,000 levels overflowed the parser's stack (exit 134); 200,000 spun
    // for 45 s first.
    for n in [65, 20_000, 200_000] {
        let text = format!(
            "<robot name=\"deep\">\n{}{}</robot>",
            "<link name=\"a\">".repeat(n),
            "</link>".repeat(n)
        );
        refused(
            &text,
            &chain(None, None),
            &[
                "nested",
                "deep at line 2",
                "at most 64",
                "Is this the robot's URDF?",
            ],
        );
    }
}
