//! The arms' collision geometry: body frames from the one FK pass, the
//! shapes the model files give, and the closest pair.

mod common;

use nalgebra::Vector3;
use rtik_kinematics::geometry::{capsule_capsule, Capsule, Cuboid, Plane};
use rtik_kinematics::{ChainState, Frame, Model, Obstacle, Other, UrdfChain, MAX_JOINTS};

fn urdf(file: &str, tip: &str) -> Model {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../models")
        .join(file);
    Model::from_urdf_file(
        &path,
        &UrdfChain {
            base_link: None,
            tip_link: Some(tip.into()),
        },
    )
    .unwrap()
}

#[test]
fn body_frames_come_from_the_same_pass_as_the_tip() {
    let mut rng = rtik_kinematics::rng::SplitMix64::new(7);
    for arm in [
        Model::seed_arm(),
        urdf("panda.urdf", "panda_hand_tcp"),
        urdf("ur5e.urdf", "tool0"),
    ] {
        for _ in 0..50 {
            let q = arm.random_configuration(&mut rng);
            let mut state = ChainState::default();
            let mut bodies = [Frame::IDENTITY; MAX_JOINTS + 1];
            arm.forward_bodies_into(&q, &mut state, &mut bodies);
            let plain = arm.forward(&q);
            assert_eq!(state.tip, plain.tip);
            let n = arm.dof();
            // Body i moves about joint i's axis, through its origin.
            for i in 0..n {
                let b = &bodies[i + 1];
                assert!(
                    (b.p - plain.origins[i]).norm() < 1e-9
                        || arm.joints()[i].kind != rtik_kinematics::JointKind::Revolute
                );
                let axis = arm.joints()[i].axis.vector();
                assert!((b.r * axis - plain.axes[i]).norm() < 1e-9);
            }
            assert!((bodies[n].then(&arm.tool()).p - plain.tip.p).norm() < 1e-12);
        }
    }
}

#[test]
fn the_seed_arm_is_clear_at_home_and_ready_and_hits_itself_folded() {
    let arm = Model::seed_arm();
    let c = arm.collision();
    assert_eq!(c.shapes().len(), 8, "4 rods and 4 motors");
    for q in [arm.home(), arm.ready()] {
        let d = c.closest(&arm.world_shapes(&q), &[]).unwrap();
        assert!(d.distance > 0.0, "{d:?}");
    }
    // Straight up, the closest checked pairs are a motor 28 above another
    // (each next motor, 8 apart for ever, is not checked) and a rod and the
    // motor past the next rod's end: 28 - 6 and 14 - 5.5.
    let d = c.closest(&arm.world_shapes(&arm.home()), &[]).unwrap();
    assert!((d.distance - 8.5).abs() < 1e-9, "{d:?}");
    // Folded: sphere2 and sphere3 at 120 deg bring rod 3's end, and the
    // fourth module's motor on it, back onto the base's motor: 6 deep.
    let mut q = arm.home();
    q[3] = 120f64.to_radians();
    q[5] = 120f64.to_radians();
    let d = c.closest(&arm.world_shapes(&q), &[]).unwrap();
    assert!((d.distance + 6.0).abs() < 1e-9, "{d:?}");
    let name = |i: usize| c.shapes()[i].link.as_str();
    let Other::Shape(j) = d.other else {
        panic!("no obstacles: {d:?}")
    };
    assert_eq!(name(d.shape).min(name(j)), "base", "{d:?}");
    assert_eq!(name(d.shape).max(name(j)), "cone4", "{d:?}");
}

#[test]
fn the_panda_has_franka_s_capsules_with_their_caps_merged() {
    let arm = urdf("panda.urdf", "panda_hand_tcp");
    let c = arm.collision();
    let per_link = |l: &str| c.shapes().iter().filter(|s| s.link == l).count();
    // Each capsule is written as a cylinder and two spheres: one capsule.
    assert_eq!(c.shapes().len(), 12);
    for (link, n) in [
        ("panda_link0", 1),
        ("panda_link5", 2),
        ("panda_link7", 2),
        ("panda_hand", 2),
    ] {
        assert_eq!(per_link(link), n, "{link}");
    }
    assert!(c.unread().is_empty());
    // link1's capsule: from the base's top of joint 1's post to 5 cm below
    // joint 1, radius 6 cm, on the body joint 1 moves.
    let s = c.shapes().iter().find(|s| s.link == "panda_link1").unwrap();
    assert_eq!(s.body, 1);
    let (lo, hi) = if s.capsule.a.z < s.capsule.b.z {
        (s.capsule.a, s.capsule.b)
    } else {
        (s.capsule.b, s.capsule.a)
    };
    assert!((lo - Vector3::new(0.0, 0.0, -0.333)).norm() < 1e-12, "{lo}");
    assert!((hi - Vector3::new(0.0, 0.0, -0.05)).norm() < 1e-12, "{hi}");
    assert_eq!(s.capsule.radius, 0.06);
    // The hand rides on body 7, turned as its fixed joint turns it.
    let hand = c.shapes().iter().find(|s| s.link == "panda_hand").unwrap();
    assert_eq!(hand.body, 7);
    let along = (hand.capsule.b - hand.capsule.a).normalize();
    let want = Frame::rotation(&Vector3::z(), -std::f64::consts::FRAC_PI_4).r * Vector3::y();
    assert!((along.abs() - want.abs()).norm() < 1e-9, "{along}");
    // Clear at its ready posture.
    let d = c.closest(&arm.world_shapes(&arm.ready()), &[]).unwrap();
    assert!(d.distance > 0.0, "{d:?}");
    // The same geometry whether the chain ends at the flange or the hand.
    let flange = urdf("panda.urdf", "panda_link8");
    assert_eq!(flange.collision().shapes(), c.shapes());
}

#[test]
fn urdf_primitives_become_capsules_that_hold_them() {
    let text = |geometry: &str| {
        format!(
            r#"<robot name="one">
  <link name="base"/>
  <link name="l1"><collision><origin xyz="1 0 0" rpy="0 0 0"/><geometry>{geometry}</geometry></collision></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="2"/></joint>
</robot>"#
        )
    };
    let load = |g: &str| {
        Model::from_urdf_str(&text(g), "one.urdf".as_ref(), &UrdfChain::default()).unwrap()
    };
    // A box 0.2 x 0.4 x 1.0: along z, a capsule of radius half its x-y diagonal.
    let m = load(r#"<box size="0.2 0.4 1.0"/>"#);
    let s = &m.collision().shapes()[0];
    assert_eq!(s.body, 1);
    assert!((s.capsule.radius - (0.1f64.hypot(0.2))).abs() < 1e-12);
    assert!(((s.capsule.b - s.capsule.a).norm() - 1.0).abs() < 1e-12);
    assert!((0.5 * (s.capsule.a + s.capsule.b) - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-12);
    // A lone sphere: a capsule of no length.
    let m = load(r#"<sphere radius="0.3"/>"#);
    let s = &m.collision().shapes()[0];
    assert_eq!((s.capsule.a, s.capsule.radius), (s.capsule.b, 0.3));
    // A mesh is not read, and the link is named for it.
    let m = load(r#"<mesh filename="package://x/l1.stl"/>"#);
    assert!(m.collision().is_empty());
    assert_eq!(m.collision().unread(), ["l1".to_string()]);
    // A negative radius is refused with the link's name.
    let e = Model::from_urdf_str(
        &text(r#"<sphere radius="-1"/>"#),
        "one.urdf".as_ref(),
        &UrdfChain::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("link `l1`") && e.contains("radius"), "{e}");
}

#[test]
fn the_srdf_beside_a_urdf_gives_the_pairs_that_cannot_touch() {
    let arm = urdf("panda.urdf", "panda_hand_tcp");
    let allowed = arm.collision().allowed();
    let has = |a: &str, b: &str| allowed.contains(&[a.to_string(), b.to_string()]);
    // MoveIt's "Never" pairs, from models/panda.srdf.
    assert!(has("panda_link1", "panda_link3"));
    assert!(has("panda_hand", "panda_link3"));
    // The hand and the wrist touch at the zero posture ("Default").
    assert!(has("panda_hand", "panda_link5"));
    // The hand against the base is checked.
    assert!(!has("panda_hand", "panda_link0"));
    assert!(arm.collision().pairs().any(|(i, j)| {
        let s = arm.collision().shapes();
        let mut p = [s[i].link.as_str(), s[j].link.as_str()];
        p.sort();
        p == ["panda_hand", "panda_link0"]
    }));

    let dir = std::env::temp_dir().join(format!("rtik-srdf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let models = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models");
    std::fs::copy(models.join("panda.urdf"), dir.join("arm.urdf")).unwrap();
    let hand = UrdfChain {
        base_link: None,
        tip_link: Some("panda_hand_tcp".into()),
    };
    let load = |srdf: &str| {
        std::fs::write(dir.join("arm.srdf"), srdf).unwrap();
        Model::from_urdf_file(&dir.join("arm.urdf"), &hand).map(|_| ())
    };
    let e = load(r#"<robot><disable_collisions link1="panda_link1" link2="panda_lnk3"/></robot>"#)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`panda_lnk3`") && e.contains("a link of the URDF"),
        "{e}"
    );
    let e = load(r#"<robot><disable_collisions link1="panda_link1"/></robot>"#)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("arm.srdf") && e.contains("needs both link1 and link2"),
        "{e}"
    );
    let e = load(r#"<robot><disable_collisions link1="a" link2="b"></robot>"#)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("arm.srdf") && e.contains("not a valid SRDF"),
        "{e}"
    );
    // Without it, only neighbours and the zero posture's contacts.
    std::fs::remove_file(dir.join("arm.srdf")).unwrap();
    let bare = Model::from_urdf_file(&dir.join("arm.urdf"), &hand).unwrap();
    assert!(!bare
        .collision()
        .allowed()
        .contains(&["panda_link1".to_string(), "panda_link3".to_string()]));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_seed_arm_file_places_the_same_shapes_as_the_built_in_arm() {
    let file = common::seed_arm_file();
    let built = Model::seed_arm();
    assert_eq!(
        file.collision().shapes().len(),
        built.collision().shapes().len()
    );
    assert_eq!(file.collision().allowed(), built.collision().allowed());
    assert_eq!(
        file.collision().pairs().collect::<Vec<_>>(),
        built.collision().pairs().collect::<Vec<_>>()
    );
    let mut rng = rtik_kinematics::rng::SplitMix64::new(11);
    for _ in 0..200 {
        let q = built.random_configuration(&mut rng);
        let (wf, wb) = (file.world_shapes(&q), built.world_shapes(&q));
        for i in 0..built.collision().shapes().len() {
            let (f, b) = (&wf[i], &wb[i]);
            assert!(
                (f.a - b.a).norm() < 1e-9 && (f.b - b.b).norm() < 1e-9,
                "shape {i} at {q:?}"
            );
            assert_eq!(f.radius, b.radius);
        }
        let (cf, cb) = (
            file.collision().closest(&wf, &[]).unwrap(),
            built.collision().closest(&wb, &[]).unwrap(),
        );
        assert!((cf.distance - cb.distance).abs() < 1e-9);
    }
}

fn cell() -> Vec<Obstacle> {
    vec![
        Obstacle::Plane(Plane {
            normal: Vector3::z(),
            offset: -0.02,
        }),
        Obstacle::Cuboid(Cuboid {
            centre: Vector3::new(0.5, 0.1, 0.3),
            r: Frame::rotation(&Vector3::new(0.2, 0.5, 1.0).normalize(), 0.5).r,
            half: Vector3::new(0.15, 0.2, 0.1),
        }),
        Obstacle::Capsule(Capsule {
            a: Vector3::new(-0.3, 0.4, 0.0),
            b: Vector3::new(-0.3, 0.4, 0.8),
            radius: 0.05,
        }),
    ]
}

#[test]
fn distance_gradients_match_central_differences() {
    let arm = urdf("panda.urdf", "panda_hand_tcp");
    let obstacles = cell();
    let mut rng = rtik_kinematics::rng::SplitMix64::new(5);
    let mut out = [arm
        .collision()
        .closest(&arm.world_shapes(&arm.ready()), &[])
        .unwrap(); 64];
    let mut checked = 0;
    for _ in 0..100 {
        let q = arm.random_configuration(&mut rng);
        let state = arm.forward(&q);
        let n = arm.collision().near_into(
            &arm.world_shapes(&q),
            &obstacles,
            &[],
            f64::INFINITY,
            &mut out,
        );
        for c in &out[..n] {
            // An axis inside the other (deeper than the radii) has no
            // smooth distance: the depth of a segment in a box turns at
            // kinks. The guard acts long before.
            let radii = arm.collision().shapes()[c.shape].capsule.radius
                + match c.other {
                    Other::Shape(j) => arm.collision().shapes()[j].capsule.radius,
                    Other::Obstacle(_) => 0.0,
                };
            if c.distance + radii <= 1e-3 {
                continue;
            }
            // The same pair's distance a little either way along each joint.
            let pair_at = |q: &rtik_kinematics::JointVector| {
                let w = arm.world_shapes(q);
                match c.other {
                    Other::Shape(j) => capsule_capsule(&w[c.shape], &w[j]).0,
                    Other::Obstacle(k) => obstacles[k].distance(&w[c.shape]).0,
                }
            };
            let g = arm.collision().gradient(&state, c);
            let h = 1e-6;
            for j in 0..arm.dof() {
                let (mut qp, mut qm) = (q, q);
                qp[j] += h;
                qm[j] -= h;
                let fd = (pair_at(&qp) - pair_at(&qm)) / (2.0 * h);
                // Where two capsules' axes are parallel the closest points
                // jump; elsewhere the distance is smooth.
                assert!(
                    (g[j] - fd).abs() < 1e-5 * (1.0 + fd.abs()),
                    "joint {j}: {} vs {fd} for {c:?}",
                    g[j]
                );
            }
            checked += 1;
        }
    }
    assert!(checked > 3000, "{checked}");
}

#[test]
fn near_pairs_are_the_nearest_in_order() {
    let arm = urdf("panda.urdf", "panda_hand_tcp");
    let obstacles = cell();
    let mut rng = rtik_kinematics::rng::SplitMix64::new(9);
    let blank = arm
        .collision()
        .closest(&arm.world_shapes(&arm.ready()), &[])
        .unwrap();
    for _ in 0..200 {
        let q = arm.random_configuration(&mut rng);
        let w = arm.world_shapes(&q);
        let mut all = [blank; 64];
        let n_all = arm
            .collision()
            .near_into(&w, &obstacles, &[], f64::INFINITY, &mut all);
        // Every checked pair: 24 of the arm, 11 moving shapes x 3 obstacles.
        assert_eq!(n_all, 24 + 11 * 3);
        let mut want: Vec<f64> = all[..n_all].iter().map(|c| c.distance).collect();
        want.sort_by(f64::total_cmp);
        let within = want[10];
        let mut few = [blank; 4];
        let n = arm
            .collision()
            .near_into(&w, &obstacles, &[], within, &mut few);
        assert_eq!(n, 4);
        let got: Vec<f64> = few.iter().map(|c| c.distance).collect();
        assert_eq!(got, want[..4].to_vec());
        let closest = arm.collision().closest(&w, &obstacles).unwrap();
        assert_eq!(closest.distance, want[0]);
    }
}

#[test]
fn shapes_touching_an_obstacle_at_home_are_allowed_to_and_skipped() {
    let arm = urdf("panda.urdf", "panda_hand_tcp");
    // A floor at the base's foot: link1's capsule reaches 6 cm below it.
    let floor = [Obstacle::Plane(Plane {
        normal: Vector3::z(),
        offset: 0.0,
    })];
    let allowed = arm.touching_obstacles_at(&arm.home(), &floor);
    let names: Vec<&str> = (0..32)
        .filter(|i| allowed[0] & (1 << i) != 0)
        .map(|i| arm.collision().shapes()[i].link.as_str())
        .collect();
    assert_eq!(names, ["panda_link1"]);
    let w = arm.world_shapes(&arm.ready());
    let blank = arm.collision().closest(&w, &[]).unwrap();
    let mut out = [blank; 64];
    let all = arm
        .collision()
        .near_into(&w, &floor, &[], f64::INFINITY, &mut out);
    let skipped = arm
        .collision()
        .near_into(&w, &floor, &allowed, f64::INFINITY, &mut out);
    assert_eq!(all, skipped + 1);
    assert!(out[..skipped].iter().all(|c| c.distance > 0.0));
}
